//! The error type of every analysis in this crate.
//!
//! Each variant says what went wrong, at which spin (in Hz, ν_s = ω_s / 2π)
//! and, where there is one, what to try instead.

use thiserror::Error;

use crate::number::Num;

/// Everything that can go wrong in an analysis.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The analysis was asked to stop ([`crate::interrupt::request`]).
    #[error("interrupted")]
    Interrupted,
    /// A slice handed to an analysis has the wrong length for the model.
    #[error("{what} has {got} entries but model `{model}` needs {expected}")]
    BadLength {
        /// Which input (e.g. "parameter vector", "start").
        what: &'static str,
        /// Model name.
        model: String,
        /// Length the model needs.
        expected: usize,
        /// Length given.
        got: usize,
    },

    /// An option or argument is out of its valid range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),

    /// Newton's method did not reach the equilibrium.
    #[error(
        "equilibrium not converged at ν_s = {spin} Hz after {iterations} iterations: \
         residual max|r| = {residual:e}, last Newton step |Δq|/|q| = {step:e} ({reason}); \
         try a finer spin sweep (continuation from a nearby root), a start closer to the root, \
         or coordinates that are regular here",
        spin = Num(*.spin_hz)
    )]
    NotConverged {
        /// Spin (Hz).
        spin_hz: f64,
        /// Max-abs residual at the last iterate.
        residual: f64,
        /// Last Newton step relative to the coordinate scale.
        step: f64,
        /// Iterations done.
        iterations: usize,
        /// Why Newton stopped (e.g. "line search failed", "iteration limit").
        reason: String,
    },

    /// The equilibrium Jacobian `∂r/∂q = A2 + A1` is singular (after row and
    /// column equilibration) so the Newton step is undefined.
    #[error(
        "singular equilibrium Jacobian at ν_s = {spin} Hz (iteration {iteration}): \
         reciprocal condition {rcond:e}, null direction mostly along {coords}; \
         this is a critical speed or a coordinate singularity: step around this spin, \
         or use coordinates that are regular here",
        spin = Num(*.spin_hz),
        coords = .coordinates.join(", ")
    )]
    SingularJacobian {
        /// Spin (Hz).
        spin_hz: f64,
        /// Newton iteration at which it happened.
        iteration: usize,
        /// σ_min / σ_max of the equilibrated Jacobian.
        rcond: f64,
        /// Coordinates that dominate the near-null direction.
        coordinates: Vec<String>,
    },

    /// The mass matrix is (nearly) singular: the coordinates cannot describe
    /// the motion here (docs/physics.md §6), so modes would be noise.
    #[error(
        "singular mass matrix at ν_s = {spin} Hz (conditioning {ratio:e}); \
         the coordinates {coords} are singular here (e.g. an azimuth φ undefined \
         at tilt θ = 0); use coordinates that are regular here (e.g. the horizontal \
         components of each beam's unit vector) or a spin where the tilt is not zero",
        spin = Num(*.spin_hz),
        coords = .coordinates.join(", ")
    )]
    SingularMass {
        /// Spin (Hz).
        spin_hz: f64,
        /// Coordinates that dominate the near-null eigenvectors of M.
        coordinates: Vec<String>,
        /// `min|eig| / max|eig|` of `D M D` (`D = diag(1/√|M_jj|)`), or of the
        /// raw M when not equilibrating; for a vanished diagonal entry, its
        /// ratio to the largest diagonal entry.
        ratio: f64,
    },

    /// A matrix entry returned by the model is NaN or infinite.
    #[error(
        "non-finite {matrix}[{row_name}, {col_name}] (entry ({row}, {col})) = {value} \
         at ν_s = {spin} Hz; check the parameters (division by zero, Q or a stiffness \
         of 0) and whether the coordinates are singular here",
        spin = Num(*.spin_hz)
    )]
    NonFiniteMatrix {
        /// Spin (Hz).
        spin_hz: f64,
        /// Matrix name (M, A2, C2, A1, B1).
        matrix: &'static str,
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
        /// Coordinate of the row.
        row_name: String,
        /// Coordinate of the column.
        col_name: String,
        /// The offending value.
        value: f64,
    },

    /// Some other computed quantity is NaN or infinite.
    #[error("{quantity} is not finite at ν_s = {spin} Hz; check the parameters and the start", spin = Num(*.spin_hz))]
    NonFinite {
        /// Spin (Hz).
        spin_hz: f64,
        /// What was not finite, with its index if any.
        quantity: String,
    },

    /// The equilibrium solver converged to a root with a coordinate outside
    /// the range the model file declares for it (e.g. an angle wound by
    /// thousands of turns): a root of the equations, but not a point of the
    /// chart the model is written in.
    #[error(
        "the equilibrium found at ν_s = {spin} Hz has {coordinate} = {value:e}, outside \
         the range {range} the model declares for it: Newton's method reached a root of \
         the equilibrium equations that is not a point of the model's chart (a far root, \
         e.g. an angle wound by many turns); check the parameters",
        spin = Num(*.spin_hz)
    )]
    OutsideRange {
        /// Spin (Hz).
        spin_hz: f64,
        /// The coordinate's name.
        coordinate: String,
        /// Its value at the root.
        value: f64,
        /// Its declared range, in the model file's notation.
        range: String,
    },

    /// A sensitivity does not exist at this point: the equilibrium does not
    /// move smoothly with the parameters (a singular Jacobian, a critical
    /// speed), or a mode is defective (two eigenvalues coalesce).
    #[error("not differentiable at ν_s = {spin} Hz: {reason}", spin = Num(*.spin_hz))]
    NotDifferentiable {
        /// Spin (Hz).
        spin_hz: f64,
        /// Why, in words.
        reason: String,
    },

    /// The eigenvalue iteration itself failed.
    #[error(
        "eigenvalue iteration did not converge at ν_s = {spin} Hz; \
         the state matrix may be badly scaled or contain huge entries",
        spin = Num(*.spin_hz)
    )]
    EigenFailed {
        /// Spin (Hz).
        spin_hz: f64,
    },

    /// An eigenpair does not satisfy `A v = s v` to the required accuracy.
    #[error(
        "eigenpair residual ||A v − s v|| / (||A|| ||v||) = {worst:e} at ν_s = {spin} Hz \
         exceeds the tolerance; the spectrum is ill-conditioned here (near-defective \
         eigenvalues, badly scaled coordinates): try a nearby spin or rescaled coordinates",
        spin = Num(*.spin_hz)
    )]
    EigenResidual {
        /// Spin (Hz).
        spin_hz: f64,
        /// Worst relative residual over all eigenpairs.
        worst: f64,
    },
}

impl SimError {
    /// The spin (Hz) the error happened at, when it belongs to one.
    pub fn spin_hz(&self) -> Option<f64> {
        match self {
            SimError::NotConverged { spin_hz, .. }
            | SimError::SingularJacobian { spin_hz, .. }
            | SimError::SingularMass { spin_hz, .. }
            | SimError::NonFiniteMatrix { spin_hz, .. }
            | SimError::NonFinite { spin_hz, .. }
            | SimError::OutsideRange { spin_hz, .. }
            | SimError::NotDifferentiable { spin_hz, .. }
            | SimError::EigenFailed { spin_hz }
            | SimError::EigenResidual { spin_hz, .. } => Some(*spin_hz),
            SimError::BadLength { .. } | SimError::InvalidArgument(_) | SimError::Interrupted => {
                None
            }
        }
    }
}

/// Check a slice length against the model.
pub(crate) fn check_len(
    what: &'static str,
    model: &str,
    expected: usize,
    got: usize,
) -> Result<(), SimError> {
    if expected == got {
        Ok(())
    } else {
        Err(SimError::BadLength {
            what,
            model: model.to_string(),
            expected,
            got,
        })
    }
}

/// Names of the coordinates that dominate a (real) direction `v`: those whose
/// squared component is at least a quarter of the largest, largest first.
pub(crate) fn dominant_coordinates(names: &[String], v: &[f64]) -> Vec<String> {
    let max = v.iter().map(|x| x * x).fold(0.0, f64::max);
    let mut idx: Vec<usize> = (0..v.len())
        .filter(|&i| v[i] * v[i] >= 0.25 * max)
        .collect();
    idx.sort_by(|&a, &b| (v[b] * v[b]).total_cmp(&(v[a] * v[a])).then(a.cmp(&b)));
    idx.into_iter()
        .map(|i| names.get(i).cloned().unwrap_or_else(|| format!("q[{i}]")))
        .collect()
}
