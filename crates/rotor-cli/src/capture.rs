//! Running a command line inside another program (the Python package):
//! the same parsing, option checks and analyses as the `rotor` binary, with
//! the `--json` objects handed back instead of printed, the notes about
//! files written left unsaid, and a way to stop a long sweep from another
//! thread.

use std::any::Any;
use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use serde_json::Value;

use crate::registry::ModelCtor;

thread_local! {
    /// The `--json` objects of the command running on this thread, when it
    /// runs under [`run`].
    static CAPTURED: RefCell<Option<Vec<Value>>> = const { RefCell::new(None) };
}

/// Set by [`interrupt`]; sweeps check it between points ([`checkpoint`]).
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Why a captured run failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Failure {
    /// The command line itself: an unknown option, a value that does not
    /// parse (clap's message, without the usage lines).
    Usage(String),
    /// A model file that does not compile (its rendered diagnostics,
    /// `error[E…]: … --> file:line:col`).
    Model(String),
    /// The run refused an option or value, or the analysis failed (the
    /// message `rotor` prints after `error:`).
    Run(String),
    /// [`interrupt`] was called while the run was going.
    Interrupted,
    /// A bug: the run panicked (the panic's message).
    Panic(String),
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Model(m) | Failure::Run(m) => f.write_str(m),
            Failure::Interrupted => f.write_str("interrupted"),
            Failure::Panic(m) => write!(f, "internal error (a bug in rotor): {m}"),
        }
    }
}

/// The payload of the unwinding that [`checkpoint`] starts.
struct Interrupted;

/// Hand the bundled models to the command line (once; as the binary does
/// at start).
pub fn set_bundled(models: Vec<(&'static str, ModelCtor)>, sources: &'static str) {
    crate::registry::set(models, sources);
}

/// Run `rotor ARGS` (`args` without the program name, e.g. `["modes",
/// "--spin", "2", "--json"]`) on this thread and return the JSON objects
/// it would have printed. Files it writes are written as by `rotor`.
pub fn run(args: &[String]) -> Result<Vec<Value>, Failure> {
    let argv = std::iter::once("rotor".to_string()).chain(args.iter().cloned());
    let cli = crate::cli::Cli::try_parse_from(argv).map_err(|e| Failure::Usage(usage_words(&e)))?;
    INTERRUPTED.store(false, Ordering::SeqCst);
    rotor_sim::interrupt::clear();
    CAPTURED.with(|c| *c.borrow_mut() = Some(Vec::new()));
    let outcome = catch_unwind(AssertUnwindSafe(|| crate::cli::run(cli)));
    let captured = CAPTURED.with(|c| c.borrow_mut().take()).unwrap_or_default();
    settle(outcome).map(|()| captured)
}

/// The model options `--model NAME` or `--model-file PATH`, and `--set`.
fn model_args(
    model: &str,
    model_file: Option<&std::path::Path>,
    set: &[String],
) -> crate::load::ModelArgs {
    crate::load::ModelArgs {
        model: model.to_string(),
        model_file: model_file.map(|p| p.to_path_buf()),
        set: set.to_vec(),
    }
}

/// What a run under `catch_unwind` came to, as a [`Failure`] where it
/// failed: its error, an interruption ([`checkpoint`]), or a panic.
fn settle<T>(outcome: std::thread::Result<anyhow::Result<T>>) -> Result<T, Failure> {
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(failure(&e)),
        Err(payload) if payload.is::<Interrupted>() => Err(Failure::Interrupted),
        Err(payload) => Err(Failure::Panic(panic_words(payload.as_ref()))),
    }
}

/// Ask the runs under way to stop at their next checkpoint (a Campbell
/// sweep checks between two spins).
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
    rotor_sim::interrupt::request();
}

/// Between two points of a sweep: stop the run (unwinding to [`run`]) if
/// [`interrupt`] was called.
pub(crate) fn checkpoint() {
    if INTERRUPTED.load(Ordering::SeqCst) {
        resume_unwind(Box::new(Interrupted));
    }
}

/// Whether this thread's command runs under [`run`] (its notes about the
/// files it wrote are then left unsaid: the caller reads the files).
pub(crate) fn active() -> bool {
    CAPTURED.with(|c| c.borrow().is_some())
}

/// Hand a `--json` object to the caller of [`run`], or print it.
pub(crate) fn json(obj: Value) -> anyhow::Result<()> {
    let obj = CAPTURED.with(|c| match c.borrow_mut().as_mut() {
        Some(list) => {
            list.push(obj);
            None
        }
        None => Some(obj),
    });
    if let Some(obj) = obj {
        let text = serde_json::to_string_pretty(&obj)?;
        crate::report::print(|out| writeln!(out, "{text}"))?;
    }
    Ok(())
}

/// Clap's message without `error: ` and the usage lines.
fn usage_words(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let text = text.trim().trim_start_matches("error: ");
    let cut = ["\n\nUsage:", "\n\nFor more information"]
        .iter()
        .filter_map(|m| text.find(m))
        .min()
        .unwrap_or(text.len());
    text[..cut].trim_end().to_string()
}

/// A command's error: a model file's diagnostics (`error[E…]`) or a
/// refusal or failure of the run, in the words `rotor` prints.
fn failure(e: &anyhow::Error) -> Failure {
    let msg = format!("{e:#}");
    if msg.starts_with("error[") {
        Failure::Model(msg)
    } else {
        Failure::Run(msg)
    }
}

fn panic_words(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "a panic without a message".into())
}

/// A model's description, its parameter values and its derived
/// parameters by name ([`load`]).
pub type LoadedModel = (rotor_sim::ModelInfo, Vec<f64>, Vec<(String, f64)>);

/// A model as `--model NAME` (or `--model-file PATH`) with `--set` would
/// load it, checked as every command checks it: its description, its
/// parameter values and its derived parameters' values.
pub fn load(
    model: &str,
    model_file: Option<&std::path::Path>,
    set: &[String],
) -> Result<LoadedModel, Failure> {
    let args = model_args(model, model_file, set);
    let outcome = catch_unwind(AssertUnwindSafe(|| crate::load::load(&args)));
    settle(outcome).map(|l| (l.model.info().clone(), l.params, l.derived))
}

/// `rotor response` with `--freq` and the input fixed in the model's frame,
/// its numbers handed back instead of its JSON: the components of `output`
/// and `H` (one row per frequency). The same loading, option checks
/// (`--freq`, `--input`, `--output`, `--spin`) and computation as the
/// command (`cmd::response::model_frame_response`).
pub fn response(
    model: &str,
    model_file: Option<&std::path::Path>,
    set: &[String],
    spin: f64,
    input: &str,
    output: &str,
    freqs: Vec<f64>,
) -> Result<(Vec<&'static str>, rotor_sim::FrequencyResponse), Failure> {
    let args = model_args(model, model_file, set);
    let outcome = catch_unwind(AssertUnwindSafe(|| -> anyhow::Result<_> {
        let l = crate::load::load(&args)?;
        let freqs = crate::forced::FreqArgs::list(freqs).freqs()?;
        let dim = crate::cmd::response::output_dim(l.model.info(), output)?;
        let (h, _) = crate::cmd::response::model_frame_response(&l, spin, input, output, &freqs)?;
        Ok((crate::cmd::response::component_names(dim), h))
    }));
    settle(outcome)
}

/// `rotor campbell --from --to --points [--strict]`, the tracked sweep
/// handed back instead of its CSV files: the same loading, checks and
/// sweep (`cmd::campbell::tracked_sweep`), interruptible; or over the
/// explicit `spins` when given (`sweep::check_spins`).
pub fn campbell(
    model: &str,
    model_file: Option<&std::path::Path>,
    set: &[String],
    (from, to, points): (f64, f64, &str),
    spins: Option<Vec<f64>>,
    strict: bool,
) -> Result<rotor_sim::Campbell, Failure> {
    // `--points` as the command line parses it, with clap's words.
    let points = crate::cli::count(points)
        .map_err(|e| Failure::Usage(format!("invalid value '{points}' for '--points <N>': {e}")))?;
    let args = model_args(model, model_file, set);
    INTERRUPTED.store(false, Ordering::SeqCst);
    rotor_sim::interrupt::clear();
    let outcome = catch_unwind(AssertUnwindSafe(|| -> anyhow::Result<_> {
        let l = crate::load::load(&args)?;
        let spins = match &spins {
            Some(s) => crate::sweep::check_spins(s).map(|()| s.clone())?,
            None => crate::sweep::SweepArgs::new(from, to, points).spins()?,
        };
        crate::cmd::campbell::tracked_sweep(&l, &spins, strict)
    }));
    settle(outcome)
}
