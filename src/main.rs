//! The `rotor` command line (see `rotor --help`).

mod cli;
mod cmd;
mod csv;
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
    match cli::run(args) {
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
