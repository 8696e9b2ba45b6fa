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

use faer::c64;

use crate::Size;
use crate::dense::{lu_factor, lu_solve};
use crate::error::{SimError, rad};
use crate::linear::check_finite;
use crate::model::{Matrices, Model, ModelInfo};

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
        let omega = rad(spin_hz);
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

    /// The dynamic stiffness `Z(Ω) = −Ω² M − iΩ (C2 + B1) − (A2 + A1)` at
    /// `f_hz`, into `z` (n × n, row-major).
    fn dynamic_stiffness(&self, f_hz: f64, z: &mut Vec<c64>) {
        let mt = &self.matrices;
        let w = rad(f_hz);
        z.clear();
        z.extend((0..mt.m.len()).map(|e| {
            c64::new(
                -w * w * mt.m[e] - (mt.a2[e] + mt.a1[e]),
                -w * (mt.c2[e] + mt.b1[e]),
            )
        }));
        if !self.loss_sum.is_empty() {
            // The viscous equivalents swapped for the structural loss.
            let c = crate::hysteretic::frequency_factor(f_hz, self.spin_hz);
            for (z, k) in z.iter_mut().zip(&self.loss_sum) {
                z.im += c * k;
            }
        }
    }

    /// `Z(Ω)⁻¹ R` for the real `n × w` block `rhs`, into `x` (complex, n × w).
    fn solve(&self, f_hz: f64, rhs: &[f64], w: usize, ws: &mut Workspace) -> Result<(), SimError> {
        self.dynamic_stiffness(f_hz, &mut ws.z);
        self.factor_into_x(f_hz, rhs, w, ws)
    }

    /// `Z(Ω)⁻ᵀ r` for one real right-hand side `r`, into `ws.x`.
    fn solve_transposed(&self, f_hz: f64, rhs: &[f64], ws: &mut Workspace) -> Result<(), SimError> {
        let n = self.n();
        self.dynamic_stiffness(f_hz, &mut ws.z);
        for j in 0..n {
            for k in j + 1..n {
                ws.z.swap(j * n + k, k * n + j);
            }
        }
        self.factor_into_x(f_hz, rhs, 1, ws)
    }

    /// Factor `ws.z` and solve it for the real `n × w` block `rhs`, into `ws.x`.
    fn factor_into_x(
        &self,
        f_hz: f64,
        rhs: &[f64],
        w: usize,
        ws: &mut Workspace,
    ) -> Result<(), SimError> {
        let n = self.n();
        ws.piv.resize(n, 0);
        ws.x.clear();
        ws.x.extend(rhs.iter().map(|&v| c64::new(v, 0.0)));
        // (With the size known at compile time for small models: unrolled.)
        let regular =
            with_size!(n, s => factor_solve(s.get(), &mut ws.z, &mut ws.piv, &mut ws.x, w));
        if !regular {
            return Err(SimError::InvalidArgument(format!(
                "the dynamic stiffness is singular at f = {} Hz (ν_s = {} Hz): \
                 an undamped mode sits exactly at this frequency",
                crate::Num(f_hz),
                crate::Num(self.spin_hz)
            )));
        }
        if ws.x.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!("the response at f = {} Hz", crate::Num(f_hz)),
            });
        }
        Ok(())
    }

    /// `H(f) = C Z(Ω)⁻¹ B` (outputs × inputs, row-major) into `h`.
    pub fn transfer_into(
        &self,
        f_hz: f64,
        ws: &mut Workspace,
        h: &mut Vec<c64>,
    ) -> Result<(), SimError> {
        let (n, m, p) = (self.n(), self.inputs.len(), self.outputs.len());
        self.solve(f_hz, &self.b, m, ws)?;
        h.clear();
        for r in 0..p {
            for k in 0..m {
                let mut s = c64::new(0.0, 0.0);
                for j in 0..n {
                    s += ws.x[j * m + k] * self.c[r * n + j];
                }
                h.push(s);
            }
        }
        Ok(())
    }

    /// `H(f)` (outputs × inputs, row-major).
    pub fn transfer(&self, f_hz: f64) -> Result<Vec<c64>, SimError> {
        let mut h = Vec::new();
        self.transfer_into(f_hz, &mut Workspace::default(), &mut h)?;
        Ok(h)
    }

    /// `H(f)` at each frequency: one block of outputs × inputs per frequency.
    pub fn frequency_response(&self, freqs_hz: &[f64]) -> Result<Vec<Vec<c64>>, SimError> {
        let mut ws = Workspace::default();
        freqs_hz
            .iter()
            .map(|&f| {
                let mut h = Vec::new();
                self.transfer_into(f, &mut ws, &mut h).map(|()| h)
            })
            .collect()
    }

    /// The state-space form `Ẋ = A X + B u`, `y = C X + D u` in the
    /// interleaved state of docs/physics.md §4 (`X = [q_1, q̇_1, q_2, …]`).
    pub fn state_space(&self, info: &ModelInfo) -> Result<StateSpace, SimError> {
        let (n, m, p) = (self.n(), self.inputs.len(), self.outputs.len());
        let a = crate::linear::state_matrix(
            info,
            &self.matrices,
            self.spin_hz,
            &crate::LinearOptions::default(),
        )?;
        // B's even rows are M⁻¹ B.
        let mut mass = self.matrices.m.clone();
        let mut piv = vec![0; n];
        let mut minv_b = self.b.clone();
        if !lu_factor(n, &mut mass, &mut piv) {
            return Err(SimError::SingularMass {
                spin_hz: self.spin_hz,
                coordinates: Vec::new(),
                ratio: 0.0,
            });
        }
        lu_solve(n, &mass, &piv, &mut minv_b, m);
        let mut b = vec![0.0; 2 * n * m];
        for j in 0..n {
            b[(2 * j + 1) * m..(2 * j + 2) * m].copy_from_slice(&minv_b[j * m..(j + 1) * m]);
        }
        let mut c = vec![0.0; p * 2 * n];
        for r in 0..p {
            for j in 0..n {
                c[r * 2 * n + 2 * j] = self.c[r * n + j];
            }
        }
        let states = info
            .coordinates
            .iter()
            .zip(&info.rates)
            .flat_map(|(q, u)| [q.clone(), u.clone()])
            .collect();
        Ok(StateSpace {
            a: (0..2 * n)
                .flat_map(|i| (0..2 * n).map(move |j| (i, j)))
                .map(|(i, j)| a[(i, j)])
                .collect(),
            b,
            c,
            d: vec![0.0; p * m],
            states,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
        })
    }

    /// The response to an input fixed in the non-rotating frame: the input
    /// pair `(x, y)` (indices into [`Plant::inputs`]) are the rotating-frame
    /// components of a unit vector along the non-rotating X, harmonic at
    /// `f_hz` (`cos 2πf t`; 0 for a static input), and the output pair
    /// `(x, y)` (indices into [`Plant::outputs`]) the rotating-frame
    /// components of a vector read in the non-rotating frame (X, Y).
    ///
    /// The input reaches the rotor at the rotating frequencies `f − ν_s` and
    /// `f + ν_s`; read back in the non-rotating frame the response has a term
    /// at `f` and images at `|f − 2ν_s|` and `f + 2ν_s` (docs/physics.md §9).
    /// Terms at the same frequency are added (at `f = 0` both images are at
    /// `2ν_s`; at `f = ν_s` one image is at `f`).
    pub fn inertial(
        &self,
        f_hz: f64,
        input: (usize, usize),
        output: (usize, usize),
    ) -> Result<InertialResponse, SimError> {
        let (m, p) = (self.inputs.len(), self.outputs.len());
        if input.0 >= m || input.1 >= m || output.0 >= p || output.1 >= p {
            return Err(SimError::InvalidArgument(format!(
                "input pair ({}, {}) or output pair ({}, {}) out of range \
                 ({m} inputs, {p} outputs)",
                input.0, input.1, output.0, output.1
            )));
        }
        if !(f_hz.is_finite() && f_hz >= 0.0) {
            return Err(SimError::InvalidArgument(format!(
                "the frequency of an input fixed in the non-rotating frame is {f_hz} Hz; \
                 it must be ≥ 0 (0 for a static input)"
            )));
        }
        let nu = self.spin_hz;
        let i = c64::new(0.0, 1.0);
        let half = 0.5;
        let mut ws = Workspace::default();
        let mut h = Vec::new();
        // The rotating-frame response to û at the (signed) frequency ν, as
        // the complex amplitudes of the output pair.
        let mut pair = |nu_rot: f64, sign: f64| -> Result<(c64, c64), SimError> {
            self.transfer_into(nu_rot, &mut ws, &mut h)?;
            let at = |r: usize| (h[r * m + input.0] + i * sign * h[r * m + input.1]) * half;
            Ok((at(output.0), at(output.1)))
        };
        // u' = ½ Re[(1, −i) e^{i(Ω−ω)t}] + ½ Re[(1, i) e^{i(Ω+ω)t}].
        let (a1x, a1y) = pair(f_hz - nu, -1.0)?;
        let (a2x, a2y) = pair(f_hz + nu, 1.0)?;
        // Read in the non-rotating frame, X + iY = e^{iωt} (x' + i y').
        let c1 = (a1x + i * a1y) * half; // e^{iΩt}
        let c3 = (a1x.conj() + i * a1y.conj()) * half; // e^{i(2ω−Ω)t}
        let c4 = (a2x + i * a2y) * half; // e^{i(2ω+Ω)t}
        let c2 = (a2x.conj() + i * a2y.conj()) * half; // e^{−iΩt}
        // Each exponential c e^{iθt} as the phasors of X = Re and Y = Im.
        let phasors = |c: c64| [c, -i * c];
        let direct = {
            let [x1, y1] = phasors(c1);
            let [x2, y2] = phasors(c2);
            [x1 + x2.conj(), y1 + y2.conj()]
        };
        let mut terms = vec![InertialTerm {
            f_hz,
            kind: InertialKind::Direct,
            h: direct,
        }];
        let lower = 2.0 * nu - f_hz;
        let [qx, qy] = phasors(c3);
        let image_lower = if lower < 0.0 {
            [qx.conj(), qy.conj()]
        } else {
            [qx, qy]
        };
        for (f, kind, h) in [
            (lower.abs(), InertialKind::ImageLower, image_lower),
            (f_hz + 2.0 * nu, InertialKind::ImageUpper, phasors(c4)),
        ] {
            match terms.iter_mut().find(|t| t.f_hz == f) {
                Some(t) => {
                    t.h[0] += h[0];
                    t.h[1] += h[1];
                }
                None => terms.push(InertialTerm { f_hz: f, kind, h }),
            }
        }
        Ok(InertialResponse {
            spin_hz: nu,
            f_hz,
            terms,
        })
    }

    /// The damping sources that have thermal noise (all but the active
    /// forces), with their parts of B1, in the order of [`Plant::damping`].
    pub fn thermal_sources(&self) -> impl Iterator<Item = &(String, Vec<f64>)> {
        self.thermal_indices().map(|d| &self.damping[d])
    }

    /// The indices in [`Plant::damping`] of [`Plant::thermal_sources`].
    fn thermal_indices(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.damping.len()).filter(|&d| !self.active[d])
    }

    /// Check that every passive damping source ([`Plant::thermal_sources`])
    /// dissipates at this equilibrium, as fluctuation–dissipation needs
    /// ([`dissipation_of`]); the first that does not is named, with its most
    /// negative eigenvalue.
    pub fn check_dissipative(&self) -> Result<(), SimError> {
        let n = self.n();
        for (name, b1) in self.thermal_sources() {
            match dissipation_of(n, b1) {
                Dissipation::Dissipative => {}
                Dissipation::NotFinite => {
                    return Err(SimError::InvalidArgument(format!(
                        "the damping source `{name}` is not finite at the equilibrium"
                    )));
                }
                Dissipation::FeedsEnergy { lowest, largest } => {
                    return Err(SimError::InvalidArgument(format!(
                        "the damping source `{name}` is not dissipative at the equilibrium: its \
                         part of the dissipation matrix -sym(B1) has the eigenvalue {lowest:e} \
                         (its largest magnitude is {largest:e}); fluctuation-dissipation needs \
                         it positive semi-definite, so this source has no thermal noise (a \
                         negative damping coefficient or a negative dissipation term?)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The one-sided thermal-noise PSD of output `row` at `f_hz` for the
    /// thermal energy `kt` = k_B T, in the model's energy unit (Boltzmann's
    /// constant of the model's declared units, [`crate::model::Units::boltzmann`],
    /// times the temperature), by fluctuation–dissipation: each passive
    /// damping source `d` ([`Plant::thermal_sources`], whose order the terms
    /// follow) drives the generalized forces with `S_F = −4 k_B T sym(B1_d)`,
    /// and `S_y = h S_F h^†` with `h` the output's row of `C Z(Ω)⁻¹`.
    pub fn thermal_noise(
        &self,
        f_hz: f64,
        kt: f64,
        row: usize,
        ws: &mut Workspace,
    ) -> Result<NoisePoint, SimError> {
        let n = self.n();
        if row >= self.outputs.len() {
            return Err(SimError::InvalidArgument(format!(
                "output row {row} out of range ({} outputs)",
                self.outputs.len()
            )));
        }
        // The output's row of C Z⁻¹ is h with Zᵀ hᵀ = cᵀ (one right-hand side).
        self.solve_transposed(f_hz, &self.c[row * n..(row + 1) * n], ws)?;
        let h = &ws.x;
        let quad = |b: &[f64]| {
            let mut s = 0.0;
            for j in 0..n {
                for k in 0..n {
                    let sym = 0.5 * (b[j * n + k] + b[k * n + j]);
                    s += (h[j] * h[k].conj()).re * sym;
                }
            }
            s
        };
        let terms: Vec<f64> = self
            .thermal_indices()
            .map(|d| {
                // A lossy potential's viscous equivalent is replaced by the
                // structural loss: S_F = 4 k_B T φK / (2π|f|).
                match self.loss.iter().find(|l| l.0 == Some(d)) {
                    Some((_, phi_k)) => 4.0 * kt * quad(phi_k) / rad(f_hz.abs()) + 0.0,
                    // (+ 0.0: a source that does not act gives 0, not −0.)
                    None => -4.0 * kt * quad(&self.damping[d].1) + 0.0,
                }
            })
            .collect();
        Ok(NoisePoint {
            f_hz,
            psd: terms.iter().sum(),
            terms,
        })
    }
}

/// Factor `z` and solve `z X = x` in place; `false` when `z` is singular.
#[inline(always)]
fn factor_solve(n: usize, z: &mut [c64], piv: &mut [usize], x: &mut [c64], w: usize) -> bool {
    if !lu_factor(n, z, piv) {
        return false;
    }
    lu_solve(n, z, piv, x, w);
    true
}

/// Reusable buffers for the per-frequency solves.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    z: Vec<c64>,
    piv: Vec<usize>,
    x: Vec<c64>,
}

/// A state-space realization, row-major, with the names of its states,
/// inputs and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// A (2n × 2n).
    pub a: Vec<f64>,
    /// B (2n × inputs).
    pub b: Vec<f64>,
    /// C (outputs × 2n).
    pub c: Vec<f64>,
    /// D (outputs × inputs), zero: inputs do not enter the reports.
    pub d: Vec<f64>,
    /// State names (coordinate, rate, coordinate, …).
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
}

/// Which term of the response to an input fixed in the non-rotating frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertialKind {
    /// At the input's frequency f.
    Direct,
    /// The image at |f − 2ν_s|.
    ImageLower,
    /// The image at f + 2ν_s.
    ImageUpper,
}

impl InertialKind {
    /// The name used in tables and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            InertialKind::Direct => "direct",
            InertialKind::ImageLower => "image_lower",
            InertialKind::ImageUpper => "image_upper",
        }
    }
}

/// One frequency of the non-rotating-frame response.
#[derive(Debug, Clone, PartialEq)]
pub struct InertialTerm {
    /// Frequency (Hz, ≥ 0).
    pub f_hz: f64,
    /// Which term (the first, when terms at one frequency were added).
    pub kind: InertialKind,
    /// The phasors of the output's X and Y per unit input: the signal is
    /// `Re[h e^{2πi f t}]` (only the real part counts at `f = 0`).
    pub h: [c64; 2],
}

/// The non-rotating-frame response to an input fixed in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct InertialResponse {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// The input's frequency (Hz).
    pub f_hz: f64,
    /// The terms, by frequency: the direct term first.
    pub terms: Vec<InertialTerm>,
}

impl InertialResponse {
    /// The output pair (X, Y) at time `t` (s).
    pub fn at(&self, t: f64) -> [f64; 2] {
        let mut y = [0.0; 2];
        for term in &self.terms {
            let e = c64::cis(rad(term.f_hz) * t);
            y[0] += (term.h[0] * e).re;
            y[1] += (term.h[1] * e).re;
        }
        y
    }
}

/// The thermal noise of one output at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct NoisePoint {
    /// Frequency (Hz).
    pub f_hz: f64,
    /// Total one-sided PSD (output unit² / Hz).
    pub psd: f64,
    /// Each passive damping source's part, in the order of
    /// [`Plant::thermal_sources`].
    pub terms: Vec<f64>,
}

/// How a damping source's part of B1 stands against fluctuation–dissipation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dissipation {
    /// `−sym(B1)` is positive semi-definite: the source only takes energy.
    Dissipative,
    /// An entry is not finite.
    NotFinite,
    /// `−sym(B1)` has an eigenvalue below `−1e-9` times its largest
    /// magnitude: the source feeds energy in, and has no thermal noise.
    FeedsEnergy {
        /// The most negative eigenvalue.
        lowest: f64,
        /// The largest eigenvalue magnitude.
        largest: f64,
    },
}

/// [`Dissipation`] of a source's part of B1 (`n × n`, row-major): the
/// force spectral density over `4 k_B T` is `−sym(B1)`, which must be
/// positive semi-definite.
pub fn dissipation_of(n: usize, b1: &[f64]) -> Dissipation {
    let d = nalgebra::DMatrix::from_fn(n, n, |j, k| -0.5 * (b1[j * n + k] + b1[k * n + j]));
    if d.iter().any(|x| !x.is_finite()) {
        return Dissipation::NotFinite;
    }
    let eig = nalgebra::SymmetricEigen::new(d).eigenvalues;
    let largest = eig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let lowest = eig.iter().copied().fold(f64::INFINITY, f64::min);
    if largest > 0.0 && lowest < -1e-9 * largest {
        Dissipation::FeedsEnergy { lowest, largest }
    } else {
        Dissipation::Dissipative
    }
}
