//! Helpers shared by the workspace tests.
#![allow(dead_code)]

pub mod cli;

use std::path::PathBuf;

use rotor::interp::InterpretedModel;
use rotor_sim::{EquilibriumOptions, Matrices, ModeOptions, Model, Modes};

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

/// Parameters of a model: its defaults with some overridden by name.
pub fn params(m: &dyn Model, set: &[(&str, f64)]) -> Vec<f64> {
    let info = m.info();
    let mut p = info.default_params();
    for (n, v) in set {
        p[info
            .param_index(n)
            .unwrap_or_else(|| panic!("no parameter {n}"))] = *v;
    }
    p
}

/// The equilibrium at ν_s (Hz) from the model's start, or a panic naming the model.
pub fn equilibrium(m: &dyn Model, p: &[f64], nu: f64) -> rotor_sim::Equilibrium {
    rotor_sim::solve_equilibrium(
        m,
        nu,
        p,
        &m.info().initial_guess,
        &EquilibriumOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", m.info().name))
}

/// The linear plant at the equilibrium at ν_s (Hz), with the named inputs
/// and outputs.
pub fn plant(
    m: &dyn Model,
    p: &[f64],
    nu: f64,
    inputs: &[&str],
    outputs: &[&str],
) -> rotor_sim::forced::Plant {
    let eq = equilibrium(m, p, nu);
    let info = m.info();
    let ins = rotor_sim::forced::input_indices(info, inputs).expect("inputs");
    let outs = rotor_sim::forced::output_rows(info, outputs).expect("outputs");
    rotor_sim::forced::Plant::new(m, &eq.q, nu, p, &ins, &outs).expect("plant")
}

/// The modes at the equilibrium at ν_s (Hz).
pub fn modes(m: &dyn Model, p: &[f64], nu: f64) -> Modes {
    let eq = equilibrium(m, p, nu);
    rotor_sim::modes::modes_at(m, &eq, p, &ModeOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// |a − b| relative to the larger magnitude.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

/// A model that delegates only the required methods of [`Model`], so the
/// trait's defaults (`residual_value`, the finite-difference
/// `residual_params`) stand for the rest.
pub struct TraitDefaults<'a>(pub &'a dyn Model);

impl Model for TraitDefaults<'_> {
    fn info(&self) -> &rotor_sim::ModelInfo {
        self.0.info()
    }
    fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        self.0.residual(q, omega, p, r, jac)
    }
    fn matrices(&self, q: &[f64], omega: f64, p: &[f64], out: &mut Matrices) {
        self.0.matrices(q, omega, p, out)
    }
    fn report(&self, q: &[f64], omega: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        self.0.report(q, omega, p, val, jac)
    }
}
