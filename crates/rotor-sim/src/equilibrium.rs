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

use nalgebra::{DMatrix, DVector};

use crate::error::{SimError, check_len, dominant_coordinates, hz, rad};
use crate::model::Model;
use crate::{Size, dense};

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

/// Evaluation buffers for one model.
struct Eval<'a> {
    model: &'a dyn Model,
    omega: f64,
    spin_hz: f64,
    p: &'a [f64],
    r: &'a mut [f64],
    jac: &'a mut [f64],
}

impl Eval<'_> {
    /// The residual and Jacobian at `q`, both checked finite.
    fn at(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.model.residual(q, self.omega, self.p, self.r, self.jac);
        self.check_residual(q)?;
        let names = &self.model.info().coordinates;
        let n = q.len();
        if let Some(k) = crate::first_non_finite(self.jac) {
            return Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!(
                    "the equilibrium Jacobian ∂r[{}]/∂{} = {} at {}",
                    names[k / n],
                    names[k % n],
                    self.jac[k],
                    named_values(names, q)
                ),
            });
        }
        Ok(())
    }

    /// The residual alone at `q` (checked finite); the Jacobian is left as
    /// it was.
    fn value_at(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.model.residual_value(q, self.omega, self.p, self.r);
        self.check_residual(q)
    }

    fn check_residual(&self, q: &[f64]) -> Result<(), SimError> {
        match crate::first_non_finite(self.r) {
            Some(j) => Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!(
                    "the equilibrium residual r[{}] = {} at {}",
                    self.model.info().coordinates[j],
                    self.r[j],
                    named_values(&self.model.info().coordinates, q)
                ),
            }),
            None => Ok(()),
        }
    }
}

/// A vector of length `n` (coordinates), on the stack for up to 8: the
/// per-step vectors of a solve, so a continued path allocates none.
type Small = smallvec::SmallVec<[f64; 8]>;

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// A Newton step and the row weights of the Jacobian it came from.
struct NewtonStep {
    dq: Small,
    row_weights: Small,
    /// The step came from the LU factors now in this thread's [`LU_WORK`]
    /// (so [`chord_step`] can reuse them).
    lu: bool,
}

/// A singular Jacobian: σ_min/σ_max and the near-null direction.
struct Singular {
    rcond: f64,
    null: Vec<f64>,
}

/// The weight that scales `row` to max-abs 1 (1 for a zero row).
fn row_weight(row: &[f64]) -> f64 {
    let m = row.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m > 0.0 { 1.0 / m } else { 1.0 }
}

/// Scales each row of the row-major `n × n` `a` to max-abs 1 in place (a
/// zero row stays as it is), writing the row weights to `dr` and the max-abs
/// of each scaled column to `col`.
fn equilibrate_rows(n: usize, a: &mut [f64], dr: &mut [f64], col: &mut [f64]) {
    for (row, d) in a.chunks_exact_mut(n).zip(dr.iter_mut()) {
        *d = row_weight(row);
        row.iter_mut().for_each(|x| *x *= *d);
    }
    for (k, c) in col.iter_mut().enumerate() {
        *c = (0..n).fold(0.0f64, |m, i| m.max(a[i * n + k].abs()));
    }
}

/// The Jacobian with each row scaled to max-abs 1 (row-major), the row
/// weights, and the max-abs of each scaled column ([`equilibrate_rows`]).
fn row_equilibrated(n: usize, jac: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut a = jac[..n * n].to_vec();
    let (mut dr, mut col) = (vec![1.0; n], vec![0.0; n]);
    equilibrate_rows(n, &mut a, &mut dr, &mut col);
    (a, dr, col)
}

/// The max-abs of each column of the row-equilibrated Jacobian (the `col`
/// of [`equilibrate_rows`]), without a scaled copy.
fn scaled_column_max(n: usize, jac: &[f64]) -> Small {
    let mut col = Small::from_elem(0.0, n);
    for row in jac[..n * n].chunks_exact(n) {
        let d = row_weight(row);
        for (c, x) in col.iter_mut().zip(row) {
            *c = c.max((x * d).abs());
        }
    }
    col
}

/// Coordinates whose scaled Jacobian column is `≤ threshold ·` the largest
/// (all of them when the Jacobian is zero): the residual does not see them.
fn degenerate(col_max: &[f64], threshold: f64) -> Option<Singular> {
    let n = col_max.len();
    let cmax = col_max.iter().cloned().fold(0.0, f64::max);
    let idx: Vec<usize> = (0..n)
        .filter(|&k| cmax == 0.0 || col_max[k] <= threshold * cmax)
        .collect();
    if idx.is_empty() {
        return None;
    }
    let rcond = if cmax > 0.0 {
        idx.iter().map(|&k| col_max[k]).fold(0.0, f64::max) / cmax
    } else {
        0.0
    };
    let null = (0..n)
        .map(|k| if idx.contains(&k) { 1.0 } else { 0.0 })
        .collect();
    Some(Singular { rcond, null })
}

/// The LU solve is used when `1/(‖J‖_F ‖J⁻¹‖_F)` of the equilibrated
/// Jacobian is at least this.
const LU_RCOND: f64 = 1e-6;

/// The well-conditioned case of [`newton_step`] on flat buffers: the
/// row- and column-equilibrated Jacobian `J̃ = D_r J D_c`, its LU
/// factorization with partial pivoting, and `J̃⁻¹` from it. When
/// `1/(‖J̃‖_F ‖J̃⁻¹‖_F)` (a lower bound of σ_min/σ_max) clears
/// `LU_RCOND.max(1e4 · singular_rcond)`, the SVD would not report a singular
/// Jacobian and both give the same step to rounding; then the step is
/// `D_c J̃⁻¹ (−D_r r)`. `None` otherwise (degenerate columns included), and
/// the caller takes the SVD path.
fn lu_step(
    n: usize,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
) -> Option<NewtonStep> {
    LU_WORK.with(|w| {
        let mut w = w.borrow_mut();
        let w = &mut *w;
        with_size!(n, n => lu_step_in(w, n, jac, r, singular_rcond, degenerate_column))
    })
}

/// Buffers of [`lu_step`] (per thread, so a path allocates them once).
#[derive(Default)]
struct LuWork {
    a: Vec<f64>,
    dc: Vec<f64>,
    piv: Vec<usize>,
    e: Vec<f64>,
    /// `‖J̃⁻¹‖_F` of the last factorization.
    inv_norm: f64,
}

thread_local! {
    static LU_WORK: std::cell::RefCell<LuWork> = std::cell::RefCell::default();
}

/// [`lu_step`] with the buffers `w`.
fn lu_step_in(
    w: &mut LuWork,
    n: impl crate::Size,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
) -> Option<NewtonStep> {
    let n = n.get();
    let (jac, r) = (&jac[..n * n], &r[..n]);
    let LuWork {
        a,
        dc,
        piv,
        e,
        inv_norm: inv_norm_out,
    } = w;
    a.clear();
    a.extend_from_slice(jac);
    dc.clear();
    dc.resize(n, 0.0);
    piv.clear();
    piv.resize(n, 0);
    e.clear();
    e.resize(n * n, 0.0);
    let (a, dc, piv, e) = (
        &mut a[..n * n],
        &mut dc[..n],
        &mut piv[..n],
        &mut e[..n * n],
    );
    let mut dr = Small::from_elem(1.0, n);
    equilibrate_rows(n, a, &mut dr, dc);
    if degenerate(dc, degenerate_column).is_some() {
        return None;
    }
    for row in a.chunks_exact_mut(n) {
        for (x, d) in row.iter_mut().zip(dc.iter()) {
            *x /= d;
        }
    }
    dc.iter_mut().for_each(|d| *d = 1.0 / *d);
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !dense::lu_factor(n, a, piv) {
        return None;
    }
    // ‖J̃⁻¹‖_F: the solves of all n unit vectors at once, by rows.
    e.iter_mut().for_each(|x| *x = 0.0);
    for c in 0..n {
        e[c * n + c] = 1.0;
    }
    dense::lu_solve(n, a, piv, e, n);
    let inv_norm: f64 = e.iter().map(|x| x * x).sum();
    *inv_norm_out = inv_norm.sqrt();
    let rcond = 1.0 / (norm * inv_norm.sqrt());
    if !(rcond.is_finite() && rcond >= LU_RCOND.max(1e4 * singular_rcond)) {
        return None;
    }
    Some(NewtonStep {
        dq: equilibrated_solve(n, a, piv, dc, r, &dr)?,
        row_weights: dr,
        lu: true,
    })
}

/// `−J⁻¹ r = D_c J̃⁻¹ (−D_r r)` from the LU factors `a`, `piv` of
/// `J̃ = D_r J D_c` (as [`lu_step_in`] leaves them, `dc` holding `D_c`).
/// `None` when it is not finite.
#[inline(always)]
fn equilibrated_solve(
    n: usize,
    a: &[f64],
    piv: &[usize],
    dc: &[f64],
    r: &[f64],
    dr: &[f64],
) -> Option<Small> {
    let mut x: Small = (0..n).map(|i| -r[i] * dr[i]).collect();
    dense::lu_solve(n, a, piv, &mut x, 1);
    x.iter_mut().zip(dc).for_each(|(x, d)| *x *= d);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Largest full Newton step (relative) after which the new point's last
/// step may be the chord step of [`final_chord_step`].
const CHORD_MAX_STEP: f64 = 1e-3;

/// Largest `‖J̃⁻¹‖_F ‖D_r (J₁ − J) D_c‖_F` (the change of the Jacobian from
/// the factored point to the new one, relative to the factored one's
/// conditioning) for which [`final_chord_step`] stands in for a Newton step
/// at the new point: the chord step is then the Newton step to this
/// relative accuracy, and the new Jacobian is as regular as the factored
/// one to this factor, so the conditioning checks of a new factorization
/// would pass too.
const CHORD_MAX_CHANGE: f64 = 1e-3;

/// The last step from a point just reached by a full Newton step, when the
/// chord step there ([`chord_step`] with the factors of that Newton step,
/// which `factored` says are in this thread's [`LU_WORK`]) is at machine
/// precision (`≤ step_rtol` relative to `scale`) and the Jacobian `jac`
/// there differs from the factored one, `jac0`, by at most
/// [`CHORD_MAX_CHANGE`]: then it is as good as a Newton step, and the
/// iteration ends after it without another factorization (the usual end
/// of a continued solve). `None` otherwise.
fn final_chord_step(
    factored: bool,
    r: &[f64],
    dr: &[f64],
    (jac0, jac): (&[f64], &[f64]),
    scale: f64,
    step_rtol: f64,
) -> Option<NewtonStep> {
    if !factored {
        return None;
    }
    let n = r.len();
    let change = LU_WORK.with(|w| {
        let w = w.borrow();
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let d = (jac[i * n + j] - jac0[i * n + j]) * dr[i] * w.dc[j];
                sum += d * d;
            }
        }
        sum.sqrt() * w.inv_norm
    });
    if change.is_nan() || change > CHORD_MAX_CHANGE {
        return None;
    }
    let dq = chord_step(n, r, dr)?;
    (max_abs(&dq) / scale <= step_rtol).then(|| NewtonStep {
        dq,
        row_weights: Small::from_slice(dr),
        lu: false,
    })
}

/// The step `−J⁻¹ r` for a new residual `r` with the Jacobian `J` of the
/// last [`lu_step`] of this thread (its factors and equilibration, row
/// weights `dr`): a simplified-Newton (chord) step. Near a root it equals
/// the Newton step at the new point to the relative size of the last step,
/// so it measures the new point's remaining error. `None` when it is not
/// finite.
fn chord_step(n: usize, r: &[f64], dr: &[f64]) -> Option<Small> {
    LU_WORK.with(|w| {
        let w = w.borrow();
        with_size!(n, n => equilibrated_solve(n.get(), &w.a, &w.piv, &w.dc, &r[..n.get()], dr))
    })
}

/// Newton step `Δq = −J⁻¹ r` through the SVD of the equilibrated Jacobian
/// `D_r J D_c`, so that badly scaled rows (forces vs torques) do not fake a
/// singularity. Returns the step and the row weights `D_r`, or the
/// reciprocal condition and the near-null direction when singular.
fn newton_step(
    n: usize,
    jac: &[f64],
    r: &[f64],
    singular_rcond: f64,
    degenerate_column: f64,
    lu: bool,
) -> Result<NewtonStep, Singular> {
    if lu {
        if let Some(step) = lu_step(n, jac, r, singular_rcond, degenerate_column) {
            return Ok(step);
        }
    }
    let (rows, dr, col_max) = row_equilibrated(n, jac);
    if let Some(singular) = degenerate(&col_max, degenerate_column) {
        return Err(singular);
    }
    let mut j = DMatrix::from_row_slice(n, n, &rows);
    let mut dc = vec![1.0; n];
    for (k, d) in dc.iter_mut().enumerate() {
        *d = 1.0 / col_max[k];
        j.column_mut(k).scale_mut(*d);
    }
    let rhs = DVector::from_iterator(n, (0..n).map(|i| -r[i] * dr[i]));
    let svd = j.svd(true, true);
    let s = &svd.singular_values;
    let smax = s[0];
    let smin = s[n - 1];
    let rcond = if smax > 0.0 { smin / smax } else { 0.0 };
    let v_t = svd.v_t.as_ref().expect("computed V");
    if rcond.is_nan() || rcond < singular_rcond {
        let null: Vec<f64> = (0..n).map(|k| v_t[(n - 1, k)] * dc[k]).collect();
        return Err(Singular { rcond, null });
    }
    let u = svd.u.as_ref().expect("computed U");
    let utb = u.transpose() * rhs;
    let mut y = DVector::zeros(n);
    for i in 0..n {
        y[i] = utb[i] / s[i];
    }
    let x = v_t.transpose() * y;
    Ok(NewtonStep {
        dq: (0..n).map(|k| x[k] * dc[k]).collect(),
        row_weights: Small::from_vec(dr),
        lu: false,
    })
}

/// The merit function `‖D r‖²` with the row weights `D` of the current
/// Jacobian: the Newton step is a descent direction for any fixed positive
/// weighting, and the equilibrated one keeps a stiff row (a large torque
/// scale) from hiding the progress of the others.
fn merit(r: &[f64], w: &[f64]) -> f64 {
    r.iter().zip(w).map(|(r, w)| (r * w) * (r * w)).sum()
}

/// Solve the equilibrium at spin `omega` (rad/s, ω_s = 2π ν_s) from `start`.
///
/// Newton's method with a backtracking line search on the row-equilibrated
/// ‖D r‖² (Armijo, α = 10⁻⁴, step halving down to 2⁻³⁰). See the module docs for the
/// convergence test. Errors: [`SimError::SingularJacobian`] when `A2 + A1`
/// is singular at an iterate, [`SimError::NotConverged`] when the line search
/// stalls far from a root or the iteration limit is hit,
/// [`SimError::NonFinite`] for NaN/∞ residuals.
pub fn solve_equilibrium(
    model: &dyn Model,
    omega: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    solve_at(model, omega, hz(omega), params, start, opts)
}

/// [`solve_equilibrium`] at the spin `spin_hz` (Hz), which the result and
/// its errors carry as given (not as ω_s / 2π, which may read
/// 29.999999999999996 for 30).
pub fn solve_equilibrium_hz(
    model: &dyn Model,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    solve_at(model, rad(spin_hz), spin_hz, params, start, opts)
}

/// [`solve_equilibrium`] with the spin in Hz given exactly (for labels).
pub(crate) fn solve_at(
    model: &dyn Model,
    omega: f64,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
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

/// The buffers of [`solve_newton`], per thread (a path allocates them once).
#[derive(Default)]
struct NewtonScratch {
    r: Vec<f64>,
    jac: Vec<f64>,
    q_try: Vec<f64>,
    r_old: Vec<f64>,
    jac_old: Vec<f64>,
}

thread_local! {
    static NEWTON_SCRATCH: std::cell::RefCell<NewtonScratch> = std::cell::RefCell::default();
}

fn solve_newton(
    model: &dyn Model,
    omega: f64,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
    lu: bool,
) -> Result<Equilibrium, SimError> {
    crate::with_scratch(&NEWTON_SCRATCH, |s| {
        solve_newton_in(s, model, omega, spin_hz, params, start, opts, lu)
    })
}

/// [`solve_newton`] with the buffers `scratch`.
#[allow(clippy::too_many_arguments)]
fn solve_newton_in(
    scratch: &mut NewtonScratch,
    model: &dyn Model,
    omega: f64,
    spin_hz: f64,
    params: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
    lu: bool,
) -> Result<Equilibrium, SimError> {
    let info = model.info();
    let n = info.n();
    check_len(
        "parameter vector",
        &info.name,
        info.params.len(),
        params.len(),
    )?;
    check_len("equilibrium start", &info.name, n, start.len())?;
    if let Some(j) = start.iter().position(|x| !x.is_finite()) {
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!(
                "the equilibrium start {} = {}",
                info.coordinates[j], start[j]
            ),
        });
    }
    let NewtonScratch {
        r,
        jac,
        q_try,
        r_old,
        jac_old,
    } = scratch;
    for (b, len) in [
        (&mut *r, n),
        (&mut *jac, n * n),
        (&mut *q_try, n),
        (&mut *r_old, n),
        (&mut *jac_old, n * n),
    ] {
        b.clear();
        b.resize(len, 0.0);
    }
    let mut newton = Newton {
        ev: Eval {
            model,
            omega,
            spin_hz,
            p: params,
            r,
            jac,
        },
        opts,
        lu,
        q: start.to_vec(),
        q_try,
        r_old,
        jac_old,
        start_scale: max_abs(start),
        chord: None,
        last_step: f64::INFINITY,
    };
    newton.ev.at(&newton.q)?;
    for it in 0..opts.max_iter {
        if let Next::Done(eq) = newton.iterate(it)? {
            return Ok(eq);
        }
    }
    Err(SimError::NotConverged {
        spin_hz,
        residual: max_abs(newton.ev.r),
        step: newton.last_step,
        iterations: opts.max_iter,
        reason: "iteration limit reached".into(),
    })
}

/// One Newton solve (see the module docs): the iterate `q`, the residual
/// and Jacobian there (in `ev`), those of the point before the last step,
/// and the chord step to take next, if any.
struct Newton<'a> {
    ev: Eval<'a>,
    opts: &'a EquilibriumOptions,
    /// LU steps where the Jacobian is well conditioned (else SVD only).
    lu: bool,
    q: Vec<f64>,
    q_try: &'a mut [f64],
    r_old: &'a mut [f64],
    jac_old: &'a mut [f64],
    /// `‖start‖∞`, part of the coordinate scale.
    start_scale: f64,
    /// A chord step to take instead of the next Newton step
    /// ([`final_chord_step`]).
    chord: Option<NewtonStep>,
    /// The last step, relative to the scale.
    last_step: f64,
}

/// How an iteration ended.
enum Next {
    /// Converged (or at the round-off floor): the root.
    Done(Equilibrium),
    /// Another iteration follows.
    Continue,
}

impl Newton<'_> {
    /// `max(‖q‖∞, ‖start‖∞, q_floor)`.
    fn scale(&self, q: &[f64]) -> f64 {
        max_abs(q).max(self.start_scale).max(self.opts.q_floor)
    }

    /// Iteration `it`: a Newton (or chord) step from `q`, taken whole near
    /// the root, else along a line search.
    fn iterate(&mut self, it: usize) -> Result<Next, SimError> {
        if self.ev.r.iter().all(|&x| x == 0.0) {
            return self.done(false, 0.0, it).map(Next::Done);
        }
        let is_chord = self.chord.is_some();
        let NewtonStep {
            mut dq,
            row_weights: w,
            lu: factored,
        } = self.direction(it)?;
        let f = merit(self.ev.r, &w);
        let step = max_abs(&dq) / self.scale(&self.q);
        self.last_step = step;
        if let Some(cap) = self.opts.max_step {
            let m = max_abs(&dq);
            if m > cap {
                dq.iter_mut().for_each(|d| *d *= cap / m);
            }
        }
        self.r_old.copy_from_slice(self.ev.r);
        self.jac_old.copy_from_slice(self.ev.jac);
        let step = Step {
            dq,
            w,
            f,
            size: step,
            factored,
        };
        if step.size <= self.opts.stall_rtol {
            self.full_step(it, &step, is_chord)
        } else {
            self.line_search(it, &step)
        }
    }

    /// The chord step when one is due, else the Newton step at `q`.
    fn direction(&mut self, it: usize) -> Result<NewtonStep, SimError> {
        let step = match self.chord.take() {
            Some(step) => Ok(step),
            None => newton_step(
                self.q.len(),
                self.ev.jac,
                self.ev.r,
                self.opts.singular_rcond,
                self.opts.degenerate_column,
                self.lu,
            ),
        };
        step.map_err(|Singular { rcond, null }| SimError::SingularJacobian {
            spin_hz: self.ev.spin_hz,
            iteration: it,
            rcond,
            coordinates: dominant_coordinates(&self.ev.model.info().coordinates, &null),
        })
    }

    /// Near the root: take the full step. Keep iterating only while it
    /// still reduces the merit substantially; otherwise we are at the
    /// round-off floor and the better of the two points is the root.
    fn full_step(&mut self, it: usize, step: &Step, is_chord: bool) -> Result<Next, SimError> {
        let opts = self.opts;
        for ((t, q), d) in self.q_try.iter_mut().zip(&self.q).zip(&step.dq) {
            *t = q + d;
        }
        if is_chord && step.size <= opts.step_rtol {
            // The last step (it ends the iteration below): the residual
            // alone. The Jacobian left in `ev.jac` is the one at the point
            // the chord step started from, which differs from the one here
            // by far less than its conditioning allows (`final_chord_step`);
            // `done` checks its columns.
            self.ev.value_at(self.q_try)?;
        } else {
            self.ev.at(self.q_try)?;
        }
        let f_try = merit(self.ev.r, &step.w);
        if step.size > opts.step_rtol && f_try <= step.f {
            self.chord = final_chord_step(
                step.factored,
                self.ev.r,
                &step.w,
                (self.jac_old, self.ev.jac),
                self.scale(self.q_try),
                opts.step_rtol,
            );
            if self.chord.is_some() {
                self.q.copy_from_slice(self.q_try);
                return Ok(Next::Continue);
            }
        }
        if step.size <= opts.step_rtol || f_try >= 0.25 * step.f {
            if f_try <= step.f {
                self.q.copy_from_slice(self.q_try);
                return self.done(false, step.size, it + 1).map(Next::Done);
            }
            return self.done(true, step.size, it).map(Next::Done);
        }
        self.q.copy_from_slice(self.q_try);
        Ok(Next::Continue)
    }

    /// Backtracking line search (Armijo) on the weighted ‖D r‖² along the
    /// step; after a full step of at most [`CHORD_MAX_STEP`], the chord step
    /// there may follow.
    fn line_search(&mut self, it: usize, step: &Step) -> Result<Next, SimError> {
        let mut lambda = 1.0;
        while lambda >= 1.0 / (1u64 << 30) as f64 {
            for ((t, q), d) in self.q_try.iter_mut().zip(&self.q).zip(&step.dq) {
                *t = q + lambda * d;
            }
            match self.ev.at(self.q_try) {
                Ok(_) if merit(self.ev.r, &step.w) <= (1.0 - 2e-4 * lambda) * step.f => {
                    self.q.copy_from_slice(self.q_try);
                    if lambda == 1.0 && step.size <= CHORD_MAX_STEP {
                        self.chord = final_chord_step(
                            step.factored,
                            self.ev.r,
                            &step.w,
                            (self.jac_old, self.ev.jac),
                            self.scale(&self.q),
                            self.opts.step_rtol,
                        );
                    }
                    return Ok(Next::Continue);
                }
                // A NaN far out along the step is a reason to shorten it.
                Ok(_) | Err(SimError::NonFinite { .. }) => lambda *= 0.5,
                Err(e) => return Err(e),
            }
        }
        Err(SimError::NotConverged {
            spin_hz: self.ev.spin_hz,
            residual: max_abs(self.r_old),
            step: step.size,
            iterations: it,
            reason: "line search could not reduce ‖r‖ along the Newton direction \
                     (a local minimum of ‖r‖ that is not a root)"
                .into(),
        })
    }

    /// The root `q` with the residual and Jacobian there (those before the
    /// last step when `old`). A root reached by iterating, where the
    /// residual does not see some coordinate, is not isolated: those
    /// coordinates hold whatever the steps left in them (noise), so say so.
    /// A start that is already an exact root is returned as given.
    fn done(&mut self, old: bool, step: f64, iterations: usize) -> Result<Equilibrium, SimError> {
        let (r, jac): (&[f64], &[f64]) = if old {
            (&*self.r_old, &*self.jac_old)
        } else {
            (&*self.ev.r, &*self.ev.jac)
        };
        let n = r.len();
        let residual = max_abs(r);
        if iterations > 0 {
            let col_max = scaled_column_max(n, jac);
            if let Some(Singular { rcond, null }) =
                degenerate(&col_max, self.opts.degenerate_column)
            {
                return Err(SimError::SingularJacobian {
                    spin_hz: self.ev.spin_hz,
                    iteration: iterations,
                    rcond,
                    coordinates: dominant_coordinates(&self.ev.model.info().coordinates, &null),
                });
            }
        }
        Ok(Equilibrium {
            spin_hz: self.ev.spin_hz,
            q: std::mem::take(&mut self.q),
            residual,
            step,
            iterations,
        })
    }
}

/// A step of [`Newton::iterate`]: the direction, the row weights of the
/// merit, the merit at its start, its size relative to the scale, and
/// whether it came from new LU factors.
struct Step {
    dq: Small,
    w: Small,
    f: f64,
    size: f64,
    factored: bool,
}

/// Equilibria along a spin sweep (Hz) by continuation, with default options.
/// See [`solve_equilibrium_path_with`].
pub fn solve_equilibrium_path(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
) -> Vec<Result<Equilibrium, SimError>> {
    solve_equilibrium_path_with(
        model,
        params,
        spins_hz,
        start,
        &EquilibriumOptions::default(),
    )
}

/// Equilibria along a spin sweep (Hz) by continuation.
///
/// Each point starts from the roots at the points just before it,
/// extrapolated by the Lagrange polynomial through the last two or three
/// (when the spacing allows, see `predict`), and, if that solve fails, from
/// the last good root (the first point from `start`). When
/// a point fails, it is retried from the last good root in 2, 4, …,
/// `2^path_halvings` equal sub-steps of spin; if that fails too, the point's
/// original error is returned and the sweep continues from the last good root.
pub fn solve_equilibrium_path_with(
    model: &dyn Model,
    params: &[f64],
    spins_hz: &[f64],
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Vec<Result<Equilibrium, SimError>> {
    let mut out = Vec::with_capacity(spins_hz.len());
    let mut last: Option<(f64, Vec<f64>)> = None;
    // The roots at the (up to) three points just before, newest first,
    // for the predictor; emptied by a failure.
    let mut recent: Vec<(f64, Vec<f64>)> = Vec::with_capacity(3);
    let mut predicted = vec![0.0; start.len()];
    for &nu in spins_hz {
        let from = last.as_ref().map_or(start, |(_, q)| q.as_slice());
        let mut res = match predict(&recent, nu, &mut predicted) {
            // From the extrapolated root; from the last root if that fails.
            true => solve_at(model, rad(nu), nu, params, &predicted, opts)
                .or_else(|_| solve_at(model, rad(nu), nu, params, from, opts)),
            false => solve_at(model, rad(nu), nu, params, from, opts),
        };
        if let (Err(e), Some((nu_good, q_good))) = (&res, &last) {
            if !matches!(e, SimError::BadLength { .. }) {
                if let Some(eq) = substeps(model, params, *nu_good, q_good, nu, opts) {
                    res = Ok(eq);
                }
            }
        }
        if opts.prefer_small_root {
            res = prefer_small(model, params, nu, start, res, opts);
        }
        match &res {
            Ok(eq) => {
                let mut slot = if recent.len() == 3 {
                    recent.pop().expect("three roots")
                } else {
                    (nu, Vec::new())
                };
                slot.0 = nu;
                slot.1.clear();
                slot.1.extend_from_slice(&eq.q);
                recent.insert(0, slot);
                // (The last root's buffer is reused.)
                match &mut last {
                    Some((nu_last, q_last)) => {
                        *nu_last = nu;
                        q_last.clear();
                        q_last.extend_from_slice(&eq.q);
                    }
                    None => last = Some((nu, eq.q.clone())),
                }
            }
            Err(_) => recent.clear(),
        }
        out.push(res);
    }
    out
}

/// The start for the root at spin `nu` from the roots at the points just
/// before (`recent`, newest first): the Lagrange polynomial through them
/// (two or three), extrapolated one spacing ahead, into `out`. `false`
/// (no prediction) with fewer than two roots, for a step longer than twice
/// the last spacing, or when the spins are not distinct.
fn predict(recent: &[(f64, Vec<f64>)], nu: f64, out: &mut [f64]) -> bool {
    let m = recent.len().min(3);
    if m < 2 {
        return false;
    }
    let (nu0, nu1) = (recent[0].0, recent[1].0);
    let h = (nu - nu0).abs();
    if !(h > 0.0 && h <= 2.0 * (nu0 - nu1).abs()) {
        return false;
    }
    let nodes: [f64; 3] = std::array::from_fn(|k| recent[k.min(m - 1)].0);
    let Some(w) = crate::lagrange_weights(&nodes[..m], nu) else {
        return false;
    };
    for (j, x) in out.iter_mut().enumerate() {
        *x = (0..m).map(|k| w[k] * recent[k].1[j]).sum();
    }
    out.iter().all(|x| x.is_finite())
}

/// The root at `nu` continued from the root `q0` at `nu0` as one step of
/// [`solve_equilibrium_path_with`] takes it (without the predictor): from
/// `q0`, else in sub-steps from it, and, with
/// [`EquilibriumOptions::prefer_small_root`], the small root from `start`
/// where the continued one is large or missing. So a spin between two
/// points of a path is solved on the branch the path would follow.
pub(crate) fn continue_to(
    model: &dyn Model,
    params: &[f64],
    (nu0, q0): (f64, &[f64]),
    nu: f64,
    start: &[f64],
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    let mut res = solve_at(model, rad(nu), nu, params, q0, opts);
    if let Err(e) = &res {
        if !matches!(e, SimError::BadLength { .. }) {
            if let Some(eq) = substeps(model, params, nu0, q0, nu, opts) {
                res = Ok(eq);
            }
        }
    }
    if opts.prefer_small_root {
        res = prefer_small(model, params, nu, start, res, opts);
    }
    res
}

/// The smaller of the continued root and a fresh solve from `start`, when the
/// continued root is large or missing (see [`EquilibriumOptions::prefer_small_root`]).
fn prefer_small(
    model: &dyn Model,
    params: &[f64],
    nu: f64,
    start: &[f64],
    res: Result<Equilibrium, SimError>,
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, SimError> {
    let scale = max_abs(start).max(opts.q_floor);
    let large = match &res {
        Ok(eq) => max_abs(&eq.q) > opts.branch_factor * scale,
        Err(SimError::BadLength { .. }) => false,
        Err(_) => true,
    };
    if !large {
        return res;
    }
    match (solve_at(model, rad(nu), nu, params, start, opts), res) {
        (Ok(fresh), Ok(cont)) if max_abs(&fresh.q) < max_abs(&cont.q) => Ok(fresh),
        (Ok(fresh), Err(_)) => Ok(fresh),
        (_, res) => res,
    }
}

/// Continuation from `(nu0, q0)` to `nu1` in 2, 4, … equal sub-steps.
fn substeps(
    model: &dyn Model,
    params: &[f64],
    nu0: f64,
    q0: &[f64],
    nu1: f64,
    opts: &EquilibriumOptions,
) -> Option<Equilibrium> {
    'levels: for level in 1..=opts.path_halvings {
        let m = 1usize << level;
        let mut q = q0.to_vec();
        for j in 1..=m {
            let nu = if j == m {
                nu1
            } else {
                nu0 + (nu1 - nu0) * j as f64 / m as f64
            };
            match solve_at(model, rad(nu), nu, params, &q, opts) {
                Ok(eq) if j == m => return Some(eq),
                Ok(eq) => q = eq.q,
                Err(_) => continue 'levels,
            }
        }
    }
    None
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
    model.residual(&eq.q, rad(eq.spin_hz), params, &mut r, &mut jac);
    if crate::first_non_finite(&jac).is_some() || crate::first_non_finite(&r).is_some() {
        return None;
    }
    match newton_step(
        n,
        &jac,
        &r,
        opts.singular_rcond,
        opts.degenerate_column,
        false,
    ) {
        Ok(_) => None,
        Err(Singular { rcond, null }) => Some((
            rcond,
            dominant_coordinates(&model.info().coordinates, &null),
        )),
    }
}

/// `x = 1e-4, y = 0` for the coordinates `names` at `q`, for messages.
fn named_values(names: &[String], q: &[f64]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n} = {}", crate::Num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}
