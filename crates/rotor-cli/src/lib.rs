//! The `rotor` command line (see `rotor --help`): the subcommands, their
//! options and outputs, and the interpreted path for model files.
//!
//! This crate does not depend on the generated models: the `rotor` binary
//! hands them over at start ([`main`]), so that editing a model file
//! rebuilds only the models and the small binary, not the command line.

mod args;
pub mod capture;
mod cli;
mod cmd;
mod csv;
mod forced;
mod growth;
pub mod interp;
mod json;
mod load;
mod npz;
mod output;
mod plot;
pub mod registry;
mod report;
mod signals;
mod sweep;

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;

pub use registry::ModelCtor;

/// Run the command line with the bundled models `bundled` (name and
/// constructor, as the generated registry lists them) whose model files
/// are in the folder `model_sources`; returns the process's exit code.
pub fn main(bundled: Vec<(&'static str, ModelCtor)>, model_sources: &'static str) -> ExitCode {
    registry::set(bundled, model_sources);
    if let Err(code) = standard_streams() {
        return code;
    }
    signals::install();
    // A `--json` run answers in JSON on stdout even when it fails.
    let json = std::env::args_os().any(|a| a == "--json");
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            if json && e.use_stderr() {
                let msg = e.render().to_string();
                let msg = msg.trim().trim_start_matches("error: ");
                println!("{}", json::error(msg));
            }
            e.exit()
        }
    };
    // A reader that stops early (`rotor instability | head`) closes stdout:
    // printing then panics inside std. That is the reader's choice, not a
    // failure: end quietly, as a pipe's writer does (128 + SIGPIPE), after
    // unwinding, so that staged output files are removed.
    // Any other failure to print (a full disk behind stdout, a closed
    // stderr) is an error of the run, said in words where it can be.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if print_failure(info.payload()).is_none() {
            default_hook(info);
        }
    }));
    let outcome = std::panic::catch_unwind(|| cli::run(args));
    let outcome = match outcome {
        Ok(r) => r,
        Err(payload) if is_broken_pipe(payload.as_ref()) => return ExitCode::from(141),
        Err(payload) => match print_failure(payload.as_ref()) {
            Some(stream) => {
                use std::io::Write as _;
                let _ = writeln!(
                    std::io::stderr(),
                    "error: cannot write to the standard {stream}: {}",
                    print_failure_words(payload.as_ref())
                );
                return ExitCode::FAILURE;
            }
            None => std::panic::resume_unwind(payload),
        },
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<report::StreamFailed>() => stream_failed(&e),
        Err(e) => {
            use std::io::Write as _;
            let msg = shown_safely(&format!("{e:#}"));
            // (Written without panicking: a full or closed stream loses the
            // message, and the exit code still says the run failed.)
            if json {
                let _ = writeln!(std::io::stdout(), "{}", json::error(&msg));
            }
            // A model file's diagnostics already say `error[E…]:` each.
            let _ = if msg.starts_with("error[") || msg.starts_with("warning[") {
                writeln!(std::io::stderr(), "{msg}")
            } else {
                writeln!(std::io::stderr(), "error: {msg}")
            };
            ExitCode::FAILURE
        }
    }
}

/// The end of a run whose standard stream could not be written
/// ([`report::StreamFailed`]): quietly with 141 when the reader of stdout
/// closed it, as a pipe's writer does; otherwise the failure in words, on
/// stderr if it can be (a run that prints `--json` prints no error object:
/// stdout is what failed).
fn stream_failed(e: &anyhow::Error) -> ExitCode {
    use std::io::Write as _;
    match e.downcast_ref::<report::StreamFailed>() {
        Some(f) if f.is_closed_pipe() => ExitCode::from(141),
        _ => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Whether the standard output was closed when the process started. Rust's
/// runtime opens `/dev/null` on a closed standard stream before `main`, so
/// printing then goes nowhere and succeeds; this is read earlier, by a
/// function the loader runs before the runtime starts.
static STDOUT_CLOSED_AT_START: AtomicBool = AtomicBool::new(false);

/// Record whether the standard output is closed, before the runtime opens
/// `/dev/null` on it.
extern "C" fn record_closed_stdout() {
    // SAFETY: F_GETFD only reads the descriptor's flags.
    let closed = unsafe { libc::fcntl(1, libc::F_GETFD) } == -1;
    STDOUT_CLOSED_AT_START.store(closed, Ordering::Relaxed);
}

/// [`record_closed_stdout`] in the list of functions the loader runs
/// before `main`.
#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array")]
static RECORD_CLOSED_STDOUT: extern "C" fn() = record_closed_stdout;

/// [`record_closed_stdout`] in the list of functions the loader runs
/// before `main`.
#[cfg(target_os = "macos")]
#[used]
#[unsafe(link_section = "__DATA,__mod_init_func")]
static RECORD_CLOSED_STDOUT: extern "C" fn() = record_closed_stdout;

/// The standard output, checked before any work: closed when the process
/// started (`rotor modes >&-`), nothing the run prints could be read, so
/// that is an error (as a closed pipe ends the run with 141), said on
/// stderr.
fn standard_streams() -> Result<(), ExitCode> {
    // (Read through the pointer, so that the linker keeps the
    // registration above, which nothing else refers to.)
    #[cfg(any(target_os = "linux", target_os = "macos"))]
    let _ = unsafe { std::ptr::read_volatile(&raw const RECORD_CLOSED_STDOUT) };
    if STDOUT_CLOSED_AT_START.load(Ordering::Relaxed) {
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "error: the standard output is closed, so nothing the run prints could be read; \
             run it with the standard output open (a terminal, a pipe or a file: `> out.txt`)"
        );
        return Err(ExitCode::FAILURE);
    }
    Ok(())
}

/// A message with every control character but the newline written as
/// `<U+001B>`: what the user typed (a name with an escape sequence in it)
/// never reaches the terminal raw.
fn shown_safely(msg: &str) -> String {
    msg.chars()
        .map(|c| {
            if c.is_control() && c != '\n' {
                format!("<U+{:04X}>", c as u32)
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A panic's message.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("")
}

/// Whether a panic is std's "failed printing to stdout" on a closed pipe.
fn is_broken_pipe(payload: &(dyn std::any::Any + Send)) -> bool {
    let msg = panic_message(payload);
    msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe")
}

/// `Some("output")` or `Some("error")` when a panic is std's failure to
/// print to stdout or stderr.
fn print_failure(payload: &(dyn std::any::Any + Send)) -> Option<&'static str> {
    let msg = panic_message(payload);
    if msg.starts_with("failed printing to stdout") {
        Some("output")
    } else if msg.starts_with("failed printing to stderr") {
        Some("error")
    } else {
        None
    }
}

/// Why printing failed, in words (std's reason without its error number).
fn print_failure_words(payload: &(dyn std::any::Any + Send)) -> String {
    let msg = panic_message(payload);
    report::io_error_words(msg.split_once(": ").map_or(msg, |(_, w)| w))
}

/// What `rotor symbolic ARGS` prints, as text (for benchmarks and tools):
/// `args` are the options after `symbolic`, e.g.
/// `["--model-file", "models/ggg.rotor", "--what", "A2"]`.
pub fn symbolic(args: &[&str]) -> anyhow::Result<String> {
    let argv = ["rotor", "symbolic"]
        .into_iter()
        .chain(args.iter().copied());
    let cli = cli::Cli::try_parse_from(argv)?;
    let cli::Command::Symbolic(a) = cli.command else {
        anyhow::bail!("not a `rotor symbolic` command line");
    };
    cmd::symbolic::render(&a)
}

/// What `rotor campbell` writes for the sweep `c` of the model `info`: the
/// CSV text and, with `plot` = `"png"` or `"svg"`, the plot's bytes with the
/// default axes (for benchmarks: the command's own output, next to the
/// analysis).
pub fn campbell_outputs(
    c: &rotor_sim::Campbell,
    info: &rotor_sim::ModelInfo,
    plot: Option<&str>,
) -> anyhow::Result<(String, Option<Vec<u8>>)> {
    let format = plot
        .map(|ext| plot::format_of(std::path::Path::new(&format!("plot.{ext}")), "--plot"))
        .transpose()?;
    let (csv, picture) = cmd::campbell::render(c, info, true, format, &Default::default());
    Ok((csv.unwrap_or_default(), picture?))
}
