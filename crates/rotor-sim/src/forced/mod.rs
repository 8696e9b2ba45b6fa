//! Forced response about an equilibrium (docs/physics.md §9): transfer
//! functions, the state-space form, inputs fixed in the non-rotating frame
//! and thermal noise (the common-mode rejection is [`crate::cmrr`]).
//!
//! Inputs `u` are parameters that are force amplitudes
//! ([`crate::ModelInfo::inputs`]), outputs `y` are the components of reports.
//! About the equilibrium q⁰ at spin ω_s,
//! `M q̈ = (A2 + A1) q + (C2 + B1) q̇ + B u`, `y = C q`, with `B = ∂𝓕/∂u` and
//! `C = ∂y/∂q` at `(q⁰, q̇ = 0)`. For `u = Re[û e^{iΩt}]` the steady state is
//! `y = Re[H(f) û e^{iΩt}]`, `Ω = 2π f`, with the rotating-frame transfer
//! function
//!
//! `H(f) = C Z(Ω)⁻¹ B`, `Z(Ω) = −Ω² M − iΩ (C2 + B1) − (A2 + A1)`,
//!
//! solved directly (one complex LU of `Z` per frequency), so it is exact
//! also where modes nearly coincide.

mod inertial;
mod lanes;
mod noise;
mod state_space;
mod transfer;

pub use inertial::{InertialKind, InertialResponse, InertialTerm};
pub use noise::{Dissipation, NoisePoint, dissipation_of};
pub use state_space::StateSpace;
pub use transfer::{FrequencyResponse, Workspace};

use crate::error::SimError;
use crate::linear::check_finite;
use crate::model::{Matrices, Model, ModelInfo};
use crate::omega_of_hz;

/// The linear plant about one equilibrium, with chosen inputs and outputs.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// Equilibrium coordinates q⁰.
    pub q0: Vec<f64>,
    /// The five matrices at q⁰.
    pub matrices: Matrices,
    /// Input names (parameters), the columns of `b`.
    pub inputs: Vec<String>,
    /// Output names (`REPORT.x`, or `REPORT` for a scalar), the rows of `c`.
    pub outputs: Vec<String>,
    /// `B = ∂𝓕/∂u` (n × inputs, row-major): generalized force per unit input.
    pub b: Vec<f64>,
    /// `C = ∂y/∂q` (outputs × n, row-major).
    pub c: Vec<f64>,
    /// The damping sources' parts of B1 (name, n × n row-major), in the
    /// order of [`ModelInfo::damping`]; they add up to B1.
    pub damping: Vec<(String, Vec<f64>)>,
    /// Whether each damping source is an active force ([`ModelInfo::active`]),
    /// left out of the thermal noise.
    pub active: Vec<bool>,
    /// Each lossy potential's φ·K_el (n × n row-major), in the order of
    /// [`ModelInfo::loss`], with the index of its viscous equivalent in
    /// [`Plant::damping`] (if the damping parts are kept): the frequency
    /// response and the noise use the exact structural loss
    /// ([`crate::hysteretic`]).
    pub loss: Vec<(Option<usize>, Vec<f64>)>,
    /// Σ φ·K_el over [`Plant::loss`] (empty without a loss factor).
    loss_sum: Vec<f64>,
    /// The inputs' parameter indices and the outputs' report rows.
    input_index: Vec<usize>,
    output_rows: Vec<usize>,
    scratch: Scratch,
}

/// The model's full outputs, from which a plant picks its entries.
#[derive(Debug, Clone, Default)]
struct Scratch {
    rp: Vec<f64>,
    val: Vec<f64>,
    jac: Vec<f64>,
    parts: Vec<f64>,
}

/// The names of a report's components: `R.x`, `R.y`, `R.z`, or `R`.
pub fn component_names(name: &str, dim: usize) -> Vec<String> {
    match dim {
        3 => ["x", "y", "z"]
            .iter()
            .map(|c| format!("{name}.{c}"))
            .collect(),
        _ => vec![name.to_string()],
    }
}

/// The index of each named input parameter, or an error that lists the inputs.
pub fn input_indices(info: &ModelInfo, names: &[&str]) -> Result<Vec<usize>, SimError> {
    names
        .iter()
        .map(|&name| match info.param_index(name) {
            Some(k) if info.is_input(name) => Ok(k),
            found => Err(SimError::InvalidArgument(format!(
                "`{name}` is {} of model `{}`; its inputs (force amplitudes) are: {}",
                if found.is_some() {
                    "a parameter but not an input"
                } else {
                    "not a parameter"
                },
                info.name,
                list(&info.inputs)
            ))),
        })
        .collect()
}

/// The flat report rows of each named report (all its components), or an
/// error that lists the reports.
pub fn output_rows(info: &ModelInfo, names: &[&str]) -> Result<Vec<(usize, String)>, SimError> {
    let mut rows = Vec::new();
    for &name in names {
        let (off, dim) = info.report_offset(name).ok_or_else(|| {
            let reports: Vec<String> = info.reports.iter().map(|r| r.name.clone()).collect();
            SimError::InvalidArgument(format!(
                "`{name}` is not a report of model `{}`; its outputs (reports) are: {}",
                info.name,
                list(&reports)
            ))
        })?;
        rows.extend(
            component_names(name, dim)
                .into_iter()
                .enumerate()
                .map(|(k, c)| (off + k, c)),
        );
    }
    Ok(rows)
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

impl Plant {
    /// The plant of `model` at the equilibrium `q0` (spin in Hz), with the
    /// input parameters `inputs` (indices into the parameters; each must be
    /// an input) and the report rows `outputs` (as from [`output_rows`]).
    pub fn new(
        model: &dyn Model,
        q0: &[f64],
        spin_hz: f64,
        params: &[f64],
        inputs: &[usize],
        outputs: &[(usize, String)],
    ) -> Result<Plant, SimError> {
        Plant::build(model, q0, spin_hz, params, inputs, outputs, true)
    }

    /// [`Plant::new`] with the damping parts left empty: for transfer
    /// functions alone, as in the CMRR sweep.
    pub(crate) fn without_damping(
        model: &dyn Model,
        q0: &[f64],
        spin_hz: f64,
        params: &[f64],
        inputs: &[usize],
        outputs: &[(usize, String)],
    ) -> Result<Plant, SimError> {
        Plant::build(model, q0, spin_hz, params, inputs, outputs, false)
    }

    /// [`Plant::new`]; without `with_damping` the damping parts are left
    /// empty.
    fn build(
        model: &dyn Model,
        q0: &[f64],
        spin_hz: f64,
        params: &[f64],
        inputs: &[usize],
        outputs: &[(usize, String)],
        with_damping: bool,
    ) -> Result<Plant, SimError> {
        let info = model.info();
        let (n, np, len) = (info.n(), info.params.len(), info.report_len());
        if let Some(&k) = inputs
            .iter()
            .find(|&&k| k >= np || !info.is_input(&info.params[k].name))
        {
            return Err(SimError::InvalidArgument(format!(
                "parameter index {k} is not an input of model `{}` (inputs: {})",
                info.name,
                list(&info.inputs)
            )));
        }
        if let Some((row, name)) = outputs.iter().find(|o| o.0 >= len) {
            return Err(SimError::InvalidArgument(format!(
                "output `{name}` is report row {row}, but model `{}` has {len}",
                info.name
            )));
        }
        let nd = if with_damping { info.damping.len() } else { 0 };
        let mut plant = Plant {
            spin_hz,
            q0: q0.to_vec(),
            matrices: Matrices::zeros(n),
            inputs: inputs
                .iter()
                .map(|&k| info.params[k].name.clone())
                .collect(),
            outputs: outputs.iter().map(|o| o.1.clone()).collect(),
            b: vec![0.0; n * inputs.len()],
            c: vec![0.0; outputs.len() * n],
            damping: info
                .damping
                .iter()
                .take(nd)
                .map(|name| (name.clone(), vec![0.0; n * n]))
                .collect(),
            active: info
                .damping
                .iter()
                .take(nd)
                .map(|d| info.is_active(d))
                .collect(),
            loss: info
                .loss
                .iter()
                .map(|l| {
                    let at = info.damping.iter().take(nd).position(|d| d == l);
                    (at, vec![0.0; n * n])
                })
                .collect(),
            loss_sum: if info.loss.is_empty() {
                Vec::new()
            } else {
                vec![0.0; n * n]
            },
            input_index: inputs.to_vec(),
            output_rows: outputs.iter().map(|o| o.0).collect(),
            scratch: Scratch::default(),
        };
        plant.update(model, q0, spin_hz, params)?;
        Ok(plant)
    }

    /// The same plant (inputs, outputs, and damping parts if it has them)
    /// at another equilibrium: every matrix evaluated anew, in place.
    pub fn update(
        &mut self,
        model: &dyn Model,
        q0: &[f64],
        spin_hz: f64,
        params: &[f64],
    ) -> Result<(), SimError> {
        let info = model.info();
        let (n, np, len) = (info.n(), info.params.len(), info.report_len());
        if q0.len() != n || params.len() != np || self.matrices.n != n {
            let (what, expected, got) = if params.len() != np {
                ("parameter vector", np, params.len())
            } else {
                ("equilibrium", self.matrices.n, q0.len())
            };
            return Err(SimError::BadLength {
                what,
                model: info.name.clone(),
                expected,
                got,
            });
        }
        let omega = omega_of_hz(spin_hz);
        self.spin_hz = spin_hz;
        self.q0.clear();
        self.q0.extend_from_slice(q0);
        model.matrices(q0, omega, params, &mut self.matrices);
        check_finite(info, &self.matrices, spin_hz)?;

        let Scratch {
            rp,
            val,
            jac,
            parts,
        } = &mut self.scratch;
        rp.resize(n * np, 0.0);
        model.residual_params(q0, omega, params, rp);
        let m = self.input_index.len();
        for j in 0..n {
            for (c, &k) in self.input_index.iter().enumerate() {
                self.b[j * m + c] = rp[j * np + k];
            }
        }
        val.resize(len, 0.0);
        jac.resize(len * n, 0.0);
        model.report(q0, omega, params, val, jac);
        for (r, &row) in self.output_rows.iter().enumerate() {
            self.c[r * n..(r + 1) * n].copy_from_slice(&jac[row * n..(row + 1) * n]);
        }
        if !self.damping.is_empty() {
            parts.resize(info.damping.len() * n * n, 0.0);
            model.damping_terms(q0, omega, params, parts);
            for (d, part) in self.damping.iter_mut().zip(parts.chunks(n * n)) {
                d.1.copy_from_slice(part);
            }
        }
        if !self.loss.is_empty() {
            crate::hysteretic::loss_matrices(
                model,
                q0,
                spin_hz,
                params,
                parts,
                &mut self.loss_sum,
            )?;
            for (l, part) in self.loss.iter_mut().zip(parts.chunks(n * n)) {
                l.1.copy_from_slice(part);
            }
        }
        for (what, v) in [("B", &self.b), ("C", &self.c)] {
            if let Some(k) = crate::first_non_finite(v) {
                return Err(SimError::NonFinite {
                    spin_hz,
                    quantity: format!("entry {k} of the {what} matrix"),
                });
            }
        }
        Ok(())
    }

    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.matrices.n
    }
}
