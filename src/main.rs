//! The `rotor` command line (see `rotor --help`), with the bundled models.

use std::process::ExitCode;

fn main() -> ExitCode {
    rotor_cli::main(
        rotor::models::bundled(),
        concat!(env!("CARGO_MANIFEST_DIR"), "/models"),
    )
}
