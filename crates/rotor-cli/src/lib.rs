//! The `rotor` command line (see `rotor --help`): the subcommands, their
//! options and outputs, and the interpreted path for model files.
//!
//! This crate does not depend on the generated models: the `rotor` binary
//! hands them over at start ([`main`]), so that editing a model file
//! rebuilds only the models and the small binary, not the command line.

pub mod capture;
mod cli;
mod cmd;
mod csv;
mod forced;
mod growth;
pub mod interp;
mod json;
mod load;
mod output;
mod plot;
pub mod registry;
mod signals;
mod sweep;

use std::process::ExitCode;

use clap::Parser;

pub use registry::ModelCtor;

/// Run the command line with the bundled models `bundled` (name and
/// constructor, as the generated registry lists them) whose model files
/// are in the folder `model_sources`; returns the process's exit code.
pub fn main(bundled: Vec<(&'static str, ModelCtor)>, model_sources: &'static str) -> ExitCode {
    registry::set(bundled, model_sources);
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
    let why = msg.split_once(": ").map_or(msg, |(_, w)| w);
    let why = why.split(" (os error").next().unwrap_or(why);
    why.to_lowercase()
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
    let (csv, picture) = cmd::campbell::render(c, info, format, &Default::default());
    Ok((csv, picture?))
}
