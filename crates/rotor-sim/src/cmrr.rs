//! Common-mode rejection (docs/physics.md §9): at a spin, how much of a
//! common-mode input reaches an output, relative to a differential one,
//! for a signal fixed in the laboratory or fixed in the rotor; over a spin
//! sweep, and its refined minima.
//!
//! A lab-fixed vector `a X` (static) reads in the frame turning at `+ω_s`
//! as `a′ = a (cos ω_s t, −sin ω_s t) = Re[(1, i) a e^{iω_s t}]`: the input
//! and its Y′ twin driven as the pair `(1, i)` at `f = ν_s`. So the sensor
//! reads `Re[(H_x + i H_y)(ν_s) a e^{iω_s t}]`, and the rejection is
//! `‖H_ax + i H_ay‖ / ‖H_dx + i H_dy‖`. A lab signal harmonic at `f_lab`,
//! `a cos(2π f_lab t) X`, is half such a pair at `ν_s + f_lab` and half at
//! `ν_s − f_lab`. A signal fixed in the rotor is the x-polarized input alone
//! at a rotating-frame frequency (`f = ν_s` by default).

use faer::c64;

use crate::dense::lu_factor;
use crate::error::SimError;
use crate::forced::{Plant, Workspace};
use crate::model::Model;
use crate::omega_of_hz;

/// Which signal a rejection compares the inputs for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CmrrSignal {
    /// A signal fixed in the laboratory along X: static (`f_lab_hz = 0`,
    /// a terrain tilt, an EP signal of a fixed source) or harmonic at
    /// `f_lab_hz` there. Each input is driven with its Y′ twin.
    Lab {
        /// The Y′ twin of the common-mode input (parameter index).
        common_y: usize,
        /// The Y′ twin of the differential input (parameter index).
        differential_y: usize,
        /// The signal's frequency in the laboratory (Hz, ≥ 0).
        f_lab_hz: f64,
    },
    /// A signal fixed in the rotor: the x-polarized inputs alone, at the
    /// rotating-frame frequency `f_rot_hz` (`None`: `f = ν_s` at each spin).
    Rotor {
        /// The rotating-frame frequency (Hz), or `None` for ν_s.
        f_rot_hz: Option<f64>,
    },
}

impl CmrrSignal {
    /// `lab` or `rotor`, as the CLI and JSON name it.
    pub fn name(&self) -> &'static str {
        match self {
            CmrrSignal::Lab { .. } => "lab",
            CmrrSignal::Rotor { .. } => "rotor",
        }
    }

    /// The signed rotating-frame frequencies (Hz) at which the signal
    /// reaches the output at spin `spin_hz`, each with its share of the
    /// signal: a lab signal `a cos(2π f_lab t) X` is `½ (1, i) a` at
    /// `ν_s + f_lab` and at `ν_s − f_lab` (one line at ν_s when static); a
    /// rotor signal is its input alone at `f_rot` (ν_s by default).
    pub fn lines(&self, spin_hz: f64) -> Vec<(f64, f64)> {
        match *self {
            CmrrSignal::Lab { f_lab_hz: 0.0, .. } => vec![(spin_hz, 1.0)],
            CmrrSignal::Lab { f_lab_hz, .. } => {
                vec![(spin_hz + f_lab_hz, 0.5), (spin_hz - f_lab_hz, 0.5)]
            }
            CmrrSignal::Rotor { f_rot_hz } => vec![(f_rot_hz.unwrap_or(spin_hz), 1.0)],
        }
    }
}

/// What a common-mode rejection compares.
#[derive(Debug, Clone)]
pub struct CmrrSetup {
    /// The common-mode input (parameter index; its X′ component).
    pub common: usize,
    /// The differential input (parameter index; its X′ component).
    pub differential: usize,
    /// The output components the norms run over (report rows and names).
    pub outputs: Vec<(usize, String)>,
    /// The signal: fixed in the laboratory or in the rotor.
    pub signal: CmrrSignal,
}

impl CmrrSetup {
    /// The plant's inputs, in the order [`line_phasors`] reads them.
    fn inputs(&self) -> Vec<usize> {
        match self.signal {
            CmrrSignal::Lab {
                common_y,
                differential_y,
                ..
            } => vec![self.common, self.differential, common_y, differential_y],
            CmrrSignal::Rotor { .. } => vec![self.common, self.differential],
        }
    }
}

/// One frequency at which the rotating-frame output carries the signal.
#[derive(Debug, Clone, PartialEq)]
pub struct CmrrLine {
    /// The rotating-frame frequency (Hz, ≥ 0).
    pub f_hz: f64,
    /// The common-mode input's response per unit input, one phasor per
    /// output component: the output reads `Re[h e^{2πi f t}]`.
    pub common: Vec<c64>,
    /// The differential input's response, likewise.
    pub differential: Vec<c64>,
}

/// One spin of a common-mode rejection sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CmrrPoint {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// `‖common‖ / ‖differential‖`, the 2-norms over the output components
    /// and over the frequencies of the lines (lines at one frequency add).
    pub cmrr: f64,
    /// The lines of the response: one, except for a lab signal harmonic at
    /// `f_lab > 0`, whose two are at `ν_s + f_lab` and `|ν_s − f_lab|`, in
    /// that order.
    pub lines: Vec<CmrrLine>,
    /// The equilibrium q⁰ at this spin.
    pub equilibrium: Vec<f64>,
}

/// The common-mode rejection at the equilibrium `q0` of spin `spin_hz`.
pub fn cmrr_at(
    model: &dyn Model,
    params: &[f64],
    setup: &CmrrSetup,
    spin_hz: f64,
    q0: &[f64],
) -> Result<CmrrPoint, SimError> {
    let mut ws = Workspace::default();
    cmrr_with(&mut None, &mut ws, model, params, setup, spin_hz, q0)
}

/// [`cmrr_at`] with the plant of an earlier spin, updated in place (made
/// on the first call), and reused solver buffers.
fn cmrr_with(
    plant: &mut Option<Plant>,
    ws: &mut Workspace,
    model: &dyn Model,
    params: &[f64],
    setup: &CmrrSetup,
    spin_hz: f64,
    q0: &[f64],
) -> Result<CmrrPoint, SimError> {
    let plant = match plant {
        Some(p) => {
            p.update(model, q0, spin_hz, params)?;
            p
        }
        None => plant.insert(Plant::without_damping(
            model,
            q0,
            spin_hz,
            params,
            &setup.inputs(),
            &setup.outputs,
        )?),
    };
    let lines = lines(plant, ws, setup, spin_hz)?;
    let (common, differential) = (
        norm(&lines, |l| &l.common),
        norm(&lines, |l| &l.differential),
    );
    if !(differential > 0.0 && differential.is_finite() && common.is_finite()) {
        return Err(SimError::InvalidArgument(format!(
            "at ν_s = {} Hz the differential input does not reach the output (its response \
             is {differential:e}, the common input's {common:e}): there is no rejection to take; \
             choose an output that the differential input moves",
            crate::Num(spin_hz)
        )));
    }
    Ok(CmrrPoint {
        spin_hz,
        cmrr: common / differential,
        lines,
        equilibrium: q0.to_vec(),
    })
}

/// The 2-norm of the output over its components and frequencies: lines at
/// the same frequency add (phasor by phasor) before the norm is taken.
fn norm(lines: &[CmrrLine], part: fn(&CmrrLine) -> &Vec<c64>) -> f64 {
    let mut total = 0.0;
    for (k, line) in lines.iter().enumerate() {
        if lines[..k].iter().any(|l| l.f_hz == line.f_hz) {
            continue;
        }
        let mut sum = part(line).clone();
        for other in lines[k + 1..].iter().filter(|l| l.f_hz == line.f_hz) {
            for (a, b) in sum.iter_mut().zip(part(other)) {
                *a += b;
            }
        }
        total += sum.iter().map(|z| z.norm_sqr()).sum::<f64>();
    }
    total.sqrt()
}

/// The response's lines at `spin_hz` for the setup's signal.
fn lines(
    plant: &Plant,
    ws: &mut Workspace,
    setup: &CmrrSetup,
    spin_hz: f64,
) -> Result<Vec<CmrrLine>, SimError> {
    let mut h = Vec::with_capacity(setup.inputs().len() * setup.outputs.len());
    let paired = matches!(setup.signal, CmrrSignal::Lab { .. });
    let mut out = Vec::with_capacity(2);
    for (w, scale) in setup.signal.lines(spin_hz) {
        plant.transfer_into(w, ws, &mut h)?;
        let (common, differential) = line_phasors(&h, setup.outputs.len(), paired, w < 0.0, scale);
        out.push(CmrrLine {
            f_hz: w.abs(),
            common,
            differential,
        });
    }
    Ok(out)
}

/// The common and differential phasors of each output from `H` (outputs ×
/// inputs, in [`CmrrSetup::inputs`]' order), times `scale`. With `paired`
/// each input is driven with its twin as `(1, i)`; with `conj` the line
/// is at a negative frequency and is read at `|f|` (`Re[h e^{−iθ}] =
/// Re[h̄ e^{iθ}]`).
fn line_phasors(
    h: &[c64],
    outputs: usize,
    paired: bool,
    conj: bool,
    scale: f64,
) -> (Vec<c64>, Vec<c64>) {
    let m = h.len() / outputs;
    let i = c64::new(0.0, 1.0);
    let at = |r: usize, k: usize| -> c64 {
        let mut z = h[r * m + k];
        if paired {
            z += i * h[r * m + k + 2];
        }
        z *= scale;
        if conj { z.conj() } else { z }
    };
    (
        (0..outputs).map(|r| at(r, 0)).collect(),
        (0..outputs).map(|r| at(r, 1)).collect(),
    )
}

/// The common-mode rejection over a spin sweep, the equilibria continued
/// from spin to spin ([`crate::solve_equilibrium_path`]).
pub fn cmrr_sweep(
    model: &dyn Model,
    params: &[f64],
    setup: &CmrrSetup,
    spins_hz: &[f64],
) -> Vec<Result<CmrrPoint, SimError>> {
    let start = model.info().initial_guess.clone();
    let (mut plant, mut ws) = (None, Workspace::default());
    crate::solve_equilibrium_path(model, params, spins_hz, &start)
        .into_iter()
        .zip(spins_hz)
        .map(|(eq, &spin)| {
            crate::interrupt::check()?;
            eq.and_then(|eq| cmrr_with(&mut plant, &mut ws, model, params, setup, spin, &eq.q))
        })
        .collect()
}

/// A local minimum of a CMRR sweep that could not be refined.
#[derive(Debug, Clone, PartialEq)]
pub struct MinimumSkipped {
    /// The bracketing grid spins (Hz).
    pub between: (f64, f64),
    /// Why: the refinement left the bracket, or an equilibrium failed in it.
    pub reason: String,
}

/// The local minima of a CMRR sweep, each refined by golden-section search
/// between its neighbours to `tol_hz`: a grid point lower than both
/// neighbours brackets one. Each trial spin's equilibrium starts from the
/// nearest spin already solved.
///
/// A bracket is skipped (with the reason) when an equilibrium in it fails,
/// when the equilibrium changes branch in it or between its grid points (a
/// coordinate of the static deflection, or the sign of `det ∂r/∂q`, flips:
/// a critical speed, where the CMRR jumps), or when the refined point is not
/// lower than its neighbours at `± tol_hz`.
pub fn cmrr_minima(
    model: &dyn Model,
    params: &[f64],
    setup: &CmrrSetup,
    sweep: &[Result<CmrrPoint, SimError>],
    tol_hz: f64,
) -> Vec<Result<CmrrPoint, MinimumSkipped>> {
    let mut out = Vec::new();
    for k in 1..sweep.len().saturating_sub(1) {
        let (Ok(a), Ok(b), Ok(c)) = (&sweep[k - 1], &sweep[k], &sweep[k + 1]) else {
            continue;
        };
        if !(b.cmrr < a.cmrr && b.cmrr <= c.cmrr) {
            continue;
        }
        let between = (a.spin_hz, c.spin_hz);
        let branch = |pt: &CmrrPoint| stiffness_sign(model, &pt.equilibrium, pt.spin_hz, params);
        let jumps = |x: &CmrrPoint, y: &CmrrPoint| {
            flips(&x.equilibrium, &y.equilibrium) || branch(x) != branch(y)
        };
        if jumps(a, b) || jumps(b, c) {
            out.push(Err(MinimumSkipped {
                between,
                reason: "the equilibrium changes branch in this interval (a critical speed): \
                         the CMRR jumps here"
                    .to_string(),
            }));
            continue;
        }
        out.push(
            golden_minimum(model, params, setup, between, b, tol_hz)
                .map_err(|reason| MinimumSkipped { between, reason }),
        );
    }
    out
}

/// Whether a coordinate of the equilibrium changes sign between `qa` and
/// `qb` while staying well away from zero at both (more than 1e-6 of the
/// largest coordinate): the static deflection flips across a critical speed.
fn flips(qa: &[f64], qb: &[f64]) -> bool {
    let scale = qa.iter().chain(qb).fold(0.0f64, |m, v| m.max(v.abs()));
    qa.iter()
        .zip(qb)
        .any(|(x, y)| x * y < 0.0 && x.abs().min(y.abs()) > 1e-6 * scale)
}

/// The sign of `det(∂r/∂q)` at `q`: it changes where the equilibrium
/// folds (a critical speed), and with it the branch the root is on.
fn stiffness_sign(model: &dyn Model, q: &[f64], spin_hz: f64, params: &[f64]) -> f64 {
    let n = q.len();
    let (mut r, mut jac, mut piv) = (vec![0.0; n], vec![0.0; n * n], vec![0; n]);
    model.residual(q, omega_of_hz(spin_hz), params, &mut r, &mut jac);
    if !lu_factor(n, &mut jac, &mut piv) {
        return 0.0;
    }
    let swaps = piv.iter().enumerate().filter(|(k, p)| k != *p).count();
    let mut sign = if swaps % 2 == 0 { 1.0 } else { -1.0 };
    for k in 0..n {
        sign *= jac[k * n + k].signum();
    }
    sign
}

/// Golden-section search for the minimum of the CMRR in the bracket, on
/// the equilibrium branch of the grid point `grid`; then a check that the
/// CMRR rises on both sides of it.
fn golden_minimum(
    model: &dyn Model,
    params: &[f64],
    setup: &CmrrSetup,
    (mut lo, mut hi): (f64, f64),
    grid: &CmrrPoint,
    tol_hz: f64,
) -> Result<CmrrPoint, String> {
    let opts = crate::EquilibriumOptions::default();
    let branch = stiffness_sign(model, &grid.equilibrium, grid.spin_hz, params);
    let mut solved: Vec<CmrrPoint> = vec![grid.clone()];
    let mut eval = |spin: f64| -> Result<CmrrPoint, String> {
        let near = solved
            .iter()
            .min_by(|a, b| {
                (a.spin_hz - spin)
                    .abs()
                    .total_cmp(&(b.spin_hz - spin).abs())
            })
            .map(|pt| pt.equilibrium.clone())
            .unwrap_or_default();
        let pt = crate::solve_equilibrium(model, spin, params, &near, &opts)
            .and_then(|eq| cmrr_at(model, params, setup, spin, &eq.q))
            .map_err(|e| format!("at ν_s = {} Hz: {e}", crate::Num(spin)))?;
        if stiffness_sign(model, &pt.equilibrium, spin, params) != branch
            || flips(&pt.equilibrium, &grid.equilibrium)
        {
            return Err(format!(
                "the equilibrium changes branch near ν_s = {} Hz (a critical speed): \
                 the CMRR is not smooth there",
                crate::Num(spin)
            ));
        }
        solved.push(pt.clone());
        Ok(pt)
    };
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (eval(x1)?, eval(x2)?);
    while hi - lo > tol_hz {
        if f1.cmrr <= f2.cmrr {
            (hi, x2, f2) = (x2, x1, f1);
            x1 = hi - r * (hi - lo);
            f1 = eval(x1)?;
        } else {
            (lo, x1, f1) = (x1, x2, f2);
            x2 = lo + r * (hi - lo);
            f2 = eval(x2)?;
        }
    }
    let best = if f1.cmrr <= f2.cmrr { f1 } else { f2 };
    let (left, right) = (eval(best.spin_hz - tol_hz)?, eval(best.spin_hz + tol_hz)?);
    if !(left.cmrr > best.cmrr && right.cmrr > best.cmrr) {
        return Err(format!(
            "the CMRR does not rise on both sides of ν_s = {} Hz ({:e} | {:e} | {:e})",
            crate::Num(best.spin_hz),
            left.cmrr,
            best.cmrr,
            right.cmrr
        ));
    }
    Ok(best)
}
