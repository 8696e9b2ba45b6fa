//! The `rotor` command line (see `rotor --help`).

mod cli;
mod cmd;
mod growth;
mod json;
mod load;
mod output;
mod plot;
mod sweep;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
