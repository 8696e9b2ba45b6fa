//! The `rotor` command line (see `rotor --help`).

mod cli;
mod cmd;
mod csv;
mod forced;
mod growth;
mod json;
mod load;
mod output;
mod plot;
mod signals;
mod sweep;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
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
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_broken_pipe(info.payload()) {
            default_hook(info);
        }
    }));
    let outcome = std::panic::catch_unwind(|| cli::run(args));
    let outcome = match outcome {
        Ok(r) => r,
        Err(payload) if is_broken_pipe(payload.as_ref()) => return ExitCode::from(141),
        Err(payload) => std::panic::resume_unwind(payload),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = format!("{e:#}");
            if json {
                println!("{}", json::error(&msg));
            }
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}

/// Whether a panic is std's "failed printing to stdout" on a closed pipe.
fn is_broken_pipe(payload: &(dyn std::any::Any + Send)) -> bool {
    let msg = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe")
}
