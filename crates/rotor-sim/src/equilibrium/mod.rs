//! Equilibrium: the root q⁰ of `r(q) = ∂L/∂q + 𝓕 = 0` at `q̇ = 0` (docs/physics.md §4).
//!
//! Newton's method on [`Model::residual`] with a backtracking (Armijo) line
//! search on ‖D r‖², and continuation in spin for sweeps. `D` is the row
//! equilibration of the current Jacobian (1 / largest entry of each row): the
//! Newton step is a descent direction for any such weighting, and with it a
//! row in large units (a torque of 10⁸ dyne·cm beside a force of 10⁴ dyne)
//! cannot stall the line search while the other rows still have progress to
//! make.
//!
//! Convergence is judged on the Newton step, not on ‖r‖: the residuals of a
//! cgs model are sums of terms of 10⁶–10⁸ whose round-off alone is far above
//! any absolute threshold, while the step `Δq = −J⁻¹ r` measures the remaining
//! error in the coordinates directly. The iteration stops when
//! `‖Δq‖∞ ≤ step_rtol · scale` (machine precision), or when the line search can
//! no longer reduce ‖r‖ (round-off floor) and the step is already below
//! `stall_rtol · scale`. Here `scale = max(‖q‖∞, ‖start‖∞, q_floor)`.
//!
//! After a full Newton step of at most `10⁻³ · scale`, the next step is the
//! chord step with the factors just used, instead of a new factorization,
//! when the Jacobian has changed little relative to the factored one's
//! conditioning and that step is already at machine precision: it is then
//! the Newton step to that relative accuracy, and it ends the iteration.
//! A continued point thus costs one factorization and three evaluations,
//! the last of the residual alone ([`Model::residual_value`]: the Jacobian
//! whose columns the final check looks at is the one the chord step was
//! compared against).

mod newton;
mod path;
mod step;

pub(crate) use path::continue_to;
pub use path::{solve_equilibrium_path, solve_equilibrium_path_with};

use crate::error::{SimError, dominant_coordinates};
use crate::model::Model;
use crate::omega_of_hz;
use newton::solve_newton;
use step::{Singular, newton_step};

/// Options of the Newton solve and of continuation.
#[derive(Debug, Clone, PartialEq)]
pub struct EquilibriumOptions {
    /// Maximum Newton iterations (accepted steps) per solve.
    pub max_iter: usize,
    /// Converged when the Newton step `‖Δq‖∞ ≤ step_rtol · scale`.
    pub step_rtol: f64,
    /// When the line search cannot reduce ‖r‖ any more (round-off floor), the
    /// point is accepted if its Newton step is `≤ stall_rtol · scale`.
    pub stall_rtol: f64,
    /// Lower bound of the coordinate scale (guards a root at exactly `q = 0`
    /// reached from `start = 0`).
    pub q_floor: f64,
    /// The Jacobian counts as singular when σ_min/σ_max of its row- and
    /// column-equilibrated form is below this.
    pub singular_rcond: f64,
    /// A coordinate whose column of the row-equilibrated Jacobian is below
    /// `degenerate_column` times the largest column has (numerically) no
    /// effect on the residual: the coordinate is degenerate here (e.g. φ at
    /// θ → 0) and its Newton step would be noise, so the Jacobian is singular.
    pub degenerate_column: f64,
    /// Optional cap on `‖Δq‖∞` per step (in coordinate units): a trust-region
    /// guard against jumps to far roots. `None` for plain damped Newton.
    pub max_step: Option<f64>,
    /// In a path, a failed step is retried with 2, 4, … `2^path_halvings`
    /// sub-steps from the last good root.
    pub path_halvings: u32,
    /// In a path, keep to the small-amplitude branch: near critical speeds
    /// the equilibria fold and continuation can stay on a far branch, so when
    /// the continued root exceeds `branch_factor` times the start's scale (or
    /// continuation fails) the point is also solved from `start`, and the
    /// smaller root (max |q|) is kept.
    pub prefer_small_root: bool,
    /// See [`EquilibriumOptions::prefer_small_root`].
    pub branch_factor: f64,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        EquilibriumOptions {
            max_iter: 100,
            step_rtol: 4.0 * f64::EPSILON,
            stall_rtol: 1e-9,
            q_floor: 1e-300,
            singular_rcond: 1e-14,
            degenerate_column: 1e-30,
            max_step: None,
            path_halvings: 6,
            prefer_small_root: true,
            branch_factor: 10.0,
        }
    }
}

/// A converged equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// The root q⁰, one value per coordinate.
    pub q: Vec<f64>,
    /// max_j |r_j(q⁰)| (in the model's units, e.g. dyne·cm).
    pub residual: f64,
    /// The last Newton step, `‖Δq‖∞ / scale` (the estimated relative error of q⁰).
    pub step: f64,
    /// Newton iterations taken.
    pub iterations: usize,
}

/// Solve the equilibrium at the spin `spin_hz` (Hz; the model is evaluated
/// at ω_s = 2π ν_s) from `start`. The result and its errors carry the spin
/// as given (not as ω_s / 2π, which may read 29.999999999999996 for 30).
///
/// Newton's method with a backtracking line search on the row-equilibrated
/// ‖D r‖² (Armijo, α = 10⁻⁴, step halving down to 2⁻³⁰). See the module docs for the
/// convergence test. Errors: [`SimError::SingularJacobian`] when `A2 + A1`
/// is singular at an iterate, [`SimError::NotConverged`] when the line search
/// stalls far from a root or the iteration limit is hit,
/// [`SimError::NonFinite`] for NaN/∞ residuals.
pub fn solve_equilibrium(
    model: &dyn Model,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    let omega = omega_of_hz(spin_hz);
    // Fast path: LU steps where the Jacobian is well conditioned. A failed
    // solve is repeated with SVD steps only, so errors (singular Jacobians,
    // non-convergence) are those of the SVD iteration, whose round-off noise
    // the diagnostics of exactly singular points depend on.
    let eq = solve_newton(model, omega, spin_hz, params, start, opts, true)
        .or_else(|_| solve_newton(model, omega, spin_hz, params, start, opts, false))?;
    let info = model.info();
    match info.outside_range(&eq.q) {
        None => Ok(eq),
        Some((j, range)) => Err(SimError::OutsideRange {
            spin_hz,
            coordinate: info.coordinates[j].clone(),
            value: eq.q[j],
            range: range.to_string(),
        }),
    }
}

/// Where the equilibrium `eq` is not isolated, why: its Jacobian `∂r/∂q`
/// is singular there, as the Newton iteration judges it (a degenerate
/// column, or σ_min/σ_max of the equilibrated form below
/// `opts.singular_rcond`), so that to first order the points along the
/// near-null direction are equilibria too (a flat potential: a free body;
/// or a critical speed). A start that is already an exact root is returned
/// by the solve as it is, without this check; this is it. Returns
/// σ_min/σ_max and the coordinates that dominate the null direction, or
/// `None` for an isolated (regular) equilibrium or a model that cannot be
/// evaluated there.
pub fn not_isolated(
    model: &dyn Model,
    eq: &Equilibrium,
    params: &[f64],
    opts: &EquilibriumOptions,
) -> Option<(f64, Vec<String>)> {
    let n = model.info().n();
    if n == 0 || eq.q.len() != n {
        return None;
    }
    let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
    model.residual(&eq.q, omega_of_hz(eq.spin_hz), params, &mut r, &mut jac);
    if crate::first_non_finite(&jac).is_some() || crate::first_non_finite(&r).is_some() {
        return None;
    }
    match newton_step(
        n,
        &jac,
        &r,
        opts.singular_rcond,
        opts.degenerate_column,
        None,
    ) {
        Ok(_) => None,
        Err(Singular { rcond, null }) => Some((
            rcond,
            dominant_coordinates(&model.info().coordinates, &null),
        )),
    }
}
