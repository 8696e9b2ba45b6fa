//! Helpers shared by the workspace tests.
#![allow(dead_code)]

use std::path::PathBuf;

use rotor::interp::InterpretedModel;

/// Path of a bundled model file.
pub fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.rotor"))
}

/// The interpreted twin of a bundled model.
pub fn interpreted(name: &str) -> InterpretedModel {
    InterpretedModel::from_file(&model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// A small deterministic PRNG (SplitMix64) so tests need no extra crates.
pub struct Rng(pub u64);

impl Rng {
    /// Next value in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

/// Max |a − b| relative to max(|a|, |b|) over a slice, and the worst index.
pub fn max_rel_diff(a: &[f64], b: &[f64]) -> (f64, usize) {
    let scale = a
        .iter()
        .chain(b)
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let mut worst = (0.0, 0);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let d = (x - y).abs() / scale;
        if d > worst.0 || d.is_nan() {
            worst = (d, i);
        }
    }
    worst
}
