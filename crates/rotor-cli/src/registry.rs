//! The bundled models, handed over by the binary that compiled them.

use std::sync::OnceLock;

use rotor_sim::Model;

/// A bundled model's constructor.
pub type ModelCtor = fn() -> Box<dyn Model>;

struct Registry {
    models: Vec<(&'static str, ModelCtor)>,
    sources: &'static str,
}

static BUNDLED: OnceLock<Registry> = OnceLock::new();

/// Set the bundled models (once; later calls are ignored).
pub fn set(models: Vec<(&'static str, ModelCtor)>, sources: &'static str) {
    let _ = BUNDLED.set(Registry { models, sources });
}

/// Names of the bundled models.
pub fn names() -> Vec<&'static str> {
    BUNDLED
        .get()
        .map(|r| r.models.iter().map(|m| m.0).collect())
        .unwrap_or_default()
}

/// A bundled model by name.
pub fn model(name: &str) -> Option<Box<dyn Model>> {
    BUNDLED
        .get()?
        .models
        .iter()
        .find(|m| m.0 == name)
        .map(|m| (m.1)())
}

/// The folder of the bundled models' files (for their derived parameters).
pub fn sources() -> &'static str {
    BUNDLED.get().map_or("models", |r| r.sources)
}
