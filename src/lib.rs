//! The `rotor` package: the bundled models (generated from `models/*.rotor`
//! at build time), the interpreted path for model files that were never
//! compiled, and the CLI's analyses.
#![warn(missing_docs)]

pub use rotor_cli::interp;

/// The models generated from `models/*.rotor` by `build.rs`.
pub mod models {
    include!(concat!(env!("OUT_DIR"), "/rotor_models/mod.rs"));
}

use rotor_sim::Model;

/// Names of the bundled models.
pub fn bundled_names() -> Vec<&'static str> {
    models::bundled().into_iter().map(|(n, _)| n).collect()
}

/// A bundled model by name.
pub fn bundled_model(name: &str) -> Option<Box<dyn Model>> {
    models::bundled()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, f)| f())
}
