//! The interpreted path: a model file compiled at run time and evaluated by
//! walking its CSE tapes, with no rebuild. Same numbers as the generated
//! code (a test holds them to 1e-12).

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rotor_gen::{CompiledModel, ModelError};
use rotor_sim::{Matrices, Model, ModelInfo};
use symlag::Tape;

/// A model evaluated by interpreting its tapes.
#[derive(Debug, Clone)]
pub struct InterpretedModel {
    compiled: CompiledModel,
}

thread_local! {
    static BUFFERS: RefCell<(Vec<f64>, Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new(), Vec::new())) };
}

impl InterpretedModel {
    /// Wrap a compiled model.
    pub fn new(compiled: CompiledModel) -> Self {
        InterpretedModel { compiled }
    }

    /// Compile a model file and wrap it.
    pub fn from_file(path: &Path) -> Result<Self, ModelError> {
        rotor_gen::compile_file(path).map(Self::new)
    }

    /// The compilation behind this model.
    pub fn compiled(&self) -> &CompiledModel {
        &self.compiled
    }

    /// Values of the derived parameters for the free parameters `p`.
    pub fn derived_values(&self, p: &[f64]) -> Vec<f64> {
        self.compiled.derived.eval_vec(p)
    }

    /// Run `tape` on `[q, omega, p]` and hand its outputs to `sink`.
    fn run(&self, tape: &Tape, q: &[f64], omega: f64, p: &[f64], sink: impl FnOnce(&[f64])) {
        BUFFERS.with(|b| {
            let (inputs, work, out) = &mut *b.borrow_mut();
            inputs.clear();
            inputs.extend_from_slice(q);
            inputs.push(omega);
            inputs.extend_from_slice(p);
            work.resize(tape.work_len(), 0.0);
            out.resize(tape.outputs.len(), 0.0);
            tape.eval(inputs, work, out);
            sink(out);
        });
    }
}

/// The model files compiled so far, by path, with the bytes they were
/// compiled from.
static COMPILED: Mutex<Vec<(PathBuf, Vec<u8>, InterpretedModel)>> = Mutex::new(Vec::new());

/// A model file compiled, or its earlier compilation when the file's bytes
/// are the same as then: a program that runs many analyses of one file
/// (the Python package) compiles it once, and an edit is seen at the next
/// call.
pub fn from_file_cached(path: &Path) -> Result<InterpretedModel, ModelError> {
    let Ok(bytes) = std::fs::read(path) else {
        return InterpretedModel::from_file(path);
    };
    let cache = || COMPILED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, _, m)) = cache().iter().find(|(p, b, _)| p == path && *b == bytes) {
        return Ok(m.clone());
    }
    let m = InterpretedModel::from_file(path)?;
    let mut c = cache();
    c.retain(|(p, _, _)| p != path);
    c.push((path.to_path_buf(), bytes, m.clone()));
    Ok(m)
}

impl Model for InterpretedModel {
    fn info(&self) -> &ModelInfo {
        &self.compiled.meta
    }

    fn derived(&self, p: &[f64], out: &mut [f64]) {
        let v = self.derived_values(p);
        out[..v.len()].copy_from_slice(&v);
    }

    fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let n = self.compiled.meta.n();
        self.run(&self.compiled.residual, q, omega, p, |out| {
            r[..n].copy_from_slice(&out[..n]);
            jac[..n * n].copy_from_slice(&out[n..n + n * n]);
        });
    }

    fn residual_value(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64]) {
        let n = self.compiled.meta.n();
        self.run(&self.compiled.residual_value, q, omega, p, |out| {
            r[..n].copy_from_slice(&out[..n])
        });
    }

    fn matrices(&self, q: &[f64], omega: f64, p: &[f64], m: &mut Matrices) {
        self.run(&self.compiled.matrices, q, omega, p, |out| unpack(out, m));
    }

    fn residual_params(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let len = self.compiled.meta.n() * self.compiled.meta.params.len();
        self.run(&self.compiled.residual_params, q, omega, p, |o| {
            out[..len].copy_from_slice(&o[..len])
        });
    }

    fn damping_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let len =
            self.compiled.meta.damping.len() * self.compiled.meta.n() * self.compiled.meta.n();
        self.run(&self.compiled.damping, q, omega, p, |o| {
            out[..len].copy_from_slice(&o[..len])
        });
    }

    fn loss_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let len = self.compiled.meta.loss.len() * self.compiled.meta.n() * self.compiled.meta.n();
        self.run(&self.compiled.loss, q, omega, p, |o| {
            out[..len].copy_from_slice(&o[..len])
        });
    }

    fn kinetic_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let len =
            self.compiled.meta.kinetic.len() * self.compiled.meta.n() * self.compiled.meta.n();
        self.run(&self.compiled.kinetic, q, omega, p, |o| {
            out[..len].copy_from_slice(&o[..len])
        });
    }

    fn matrices_tangent(
        &self,
        q: &[f64],
        omega: f64,
        p: &[f64],
        dq: &[f64],
        dp: &[f64],
        m: &mut Matrices,
    ) {
        let ins: Vec<f64> = q
            .iter()
            .chain([&omega])
            .chain(p)
            .chain(dq)
            .chain(dp)
            .copied()
            .collect();
        unpack(&self.compiled.matrices_tangent.eval_vec(&ins), m);
    }

    fn report(&self, q: &[f64], omega: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        let (len, n) = (self.compiled.meta.report_len(), self.compiled.meta.n());
        self.run(&self.compiled.report, q, omega, p, |out| {
            val[..len].copy_from_slice(&out[..len]);
            jac[..len * n].copy_from_slice(&out[len..len + len * n]);
        });
    }
}

/// The outputs of a five-matrix tape (M, A2, C2, A1, B1, each n × n) into `m`.
fn unpack(out: &[f64], m: &mut Matrices) {
    let nn = m.n * m.n;
    for (dst, src) in m.parts_mut().into_iter().zip(out.chunks_exact(nn.max(1))) {
        dst[..nn].copy_from_slice(src);
    }
}
