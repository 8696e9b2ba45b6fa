//! The interface every rotor model implements, generated or interpreted.
//!
//! A model is a Lagrangian system with `n` generalized coordinates `q`, their
//! rates `q̇`, a spin rate `ω_s` (rad/s) and a vector of free parameters `p`.
//! Everything numeric is evaluated at `q̇ = 0` (the linearization point), as
//! `docs/physics.md` §4 defines it.

use crate::number::Num;

/// One free parameter of a model, as declared in its model file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamInfo {
    /// Name as written in the model file (e.g. `m_a`).
    pub name: String,
    /// Default value from the model file.
    pub default: f64,
    /// Unit or description taken from the trailing comment, possibly empty.
    pub unit: String,
    /// The valid range declared in the model file (`param Q = 510 in (0, inf]`),
    /// or `None`: then every value but NaN is accepted, ±inf included.
    pub range: Option<ParamRange>,
}

impl ParamInfo {
    /// Whether `value` is a valid value of this parameter: never NaN, and
    /// inside the declared range if there is one (see [`ModelInfo::check_param`]).
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        let ok = !value.is_nan() && self.range.is_none_or(|r| r.contains(value));
        if ok {
            Ok(())
        } else {
            Err(ParamError {
                name: self.name.clone(),
                value,
                range: self.range,
            })
        }
    }
}

/// An interval of valid values (of a parameter, or of a coordinate at
/// equilibrium), each end open or closed; the ends
/// may be infinite (`[0, inf]` admits +inf, `[0, inf)` does not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamRange {
    /// Lower end (may be `-inf`).
    pub lo: f64,
    /// Whether `lo` itself is valid (`[`) or not (`(`).
    pub lo_closed: bool,
    /// Upper end (may be `inf`).
    pub hi: f64,
    /// Whether `hi` itself is valid (`]`) or not (`)`).
    pub hi_closed: bool,
}

impl ParamRange {
    /// Whether `x` lies in the range (NaN never does).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_closed {
            x >= self.lo
        } else {
            x > self.lo
        };
        let below = if self.hi_closed {
            x <= self.hi
        } else {
            x < self.hi
        };
        above && below
    }
}

/// The model file's notation: `(0, inf]`, `[-1, 1]`.
impl std::fmt::Display for ParamRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}{}, {}{}",
            if self.lo_closed { '[' } else { '(' },
            Num(self.lo),
            Num(self.hi),
            if self.hi_closed { ']' } else { ')' }
        )
    }
}

/// A parameter value that the model does not accept: NaN, or outside the
/// parameter's declared range. Its message names the parameter, the value
/// and the valid range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// The parameter's name.
    pub name: String,
    /// The rejected value.
    pub value: f64,
    /// The declared range (`None`: the parameter accepts any number, and the
    /// value was NaN).
    pub range: Option<ParamRange>,
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = &self.name;
        match (self.value.is_nan(), &self.range) {
            (false, Some(r)) => write!(
                f,
                "parameter `{name}` = {} is outside its valid range {r}",
                Num(self.value)
            ),
            (true, Some(r)) => write!(
                f,
                "parameter `{name}` = NaN is not a number; its valid range is {r}"
            ),
            (_, None) => write!(
                f,
                "parameter `{name}` = NaN is not a number; `{name}` accepts any number, inf and -inf included"
            ),
        }
    }
}

impl std::error::Error for ParamError {}

/// One reported quantity (a scalar or a 3-vector) of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportInfo {
    /// Name as written in the model file (e.g. `R_i`).
    pub name: String,
    /// 1 for a scalar, 3 for a vector (components x, y, z in the rotating frame).
    pub dim: usize,
}

/// Static description of a model: names, defaults, the equilibrium start.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    /// Model name (the file stem, e.g. `ggg`).
    pub name: String,
    /// One-line title from the model file.
    pub title: String,
    /// Generalized coordinate names, in order.
    pub coordinates: Vec<String>,
    /// Rate names, one per coordinate.
    pub rates: Vec<String>,
    /// Name of the spin-rate symbol (rad/s).
    pub spin: String,
    /// Free parameters, in the order of the `p` slices.
    pub params: Vec<ParamInfo>,
    /// Derived parameters (computed from the free ones; not settable), with their formulas.
    pub derived: Vec<(String, String)>,
    /// Start of the equilibrium search (one value per coordinate).
    pub initial_guess: Vec<f64>,
    /// The range each coordinate's equilibrium must lie in, as the model
    /// file declares it (`coord theta rate dtheta in [-pi, pi]`: one turn of
    /// an angle, the chart the model is written in), one per coordinate;
    /// `None`, or an empty list, admits any finite value. The equilibrium
    /// solver refuses a root outside it ([`crate::SimError::OutsideRange`]).
    pub coordinate_ranges: Vec<Option<ParamRange>>,
    /// Reported quantities, in the order of [`Model::report`]'s output.
    pub reports: Vec<ReportInfo>,
    /// The parameters that are inputs (force amplitudes: they enter only
    /// `force` values, linearly; docs/physics.md §9), in parameter order.
    pub inputs: Vec<String>,
    /// The damping sources (each rate-dependent `force` and each
    /// `dissipation` term), in the order of [`Model::damping_terms`].
    pub damping: Vec<String>,
    /// The `kinetic` statements that have a part of the mass matrix, in the
    /// order of [`Model::kinetic_terms`] (written one per body, they give
    /// each body's share of a mode's kinetic energy).
    pub kinetic: Vec<String>,
}

impl ModelInfo {
    /// Number of generalized coordinates `n`.
    pub fn n(&self) -> usize {
        self.coordinates.len()
    }

    /// Total number of scalar report values (vectors count 3).
    pub fn report_len(&self) -> usize {
        self.reports.iter().map(|r| r.dim).sum()
    }

    /// Default parameter vector.
    pub fn default_params(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.default).collect()
    }

    /// Index of a free parameter by name.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// Whether `value` is valid for the parameter at `index` (in the order of
    /// [`ModelInfo::params`]): `Err` for NaN, and for a value outside the
    /// range the model file declares (`param Q = 510 in (0, inf]`).
    /// Parameters without a declared range accept every other value, ±inf
    /// included.
    ///
    /// # Panics
    /// If `index` is not a parameter index.
    pub fn check_param(&self, index: usize, value: f64) -> Result<(), ParamError> {
        self.params[index].check(value)
    }

    /// [`ModelInfo::check_param`] for a whole parameter vector (in order):
    /// the first invalid value's error.
    pub fn check_params(&self, p: &[f64]) -> Result<(), ParamError> {
        self.params
            .iter()
            .zip(p)
            .try_for_each(|(info, &v)| info.check(v))
    }

    /// The first coordinate of `q` outside its declared range (see
    /// [`ModelInfo::coordinate_ranges`]), with its range.
    pub fn outside_range(&self, q: &[f64]) -> Option<(usize, ParamRange)> {
        self.coordinate_ranges
            .iter()
            .zip(q)
            .enumerate()
            .find_map(|(j, (r, &x))| r.filter(|r| !r.contains(x)).map(|r| (j, r)))
    }

    /// Whether the parameter `name` is an input (see [`ModelInfo::inputs`]).
    pub fn is_input(&self, name: &str) -> bool {
        self.inputs.iter().any(|i| i == name)
    }

    /// Offset of a report in the flat report output, with its dimension.
    pub fn report_offset(&self, name: &str) -> Option<(usize, usize)> {
        let mut off = 0;
        for r in &self.reports {
            if r.name == name {
                return Some((off, r.dim));
            }
            off += r.dim;
        }
        None
    }
}

/// The five linearized matrices at `(q⁰, q̇ = 0)`, each `n×n`, row-major.
///
/// * `m  = ∂²L/∂q̇∂q̇` (symmetric)
/// * `a2 = ∂²L/∂q∂q` (symmetric)
/// * `c2 = C − Cᵀ`, `C_jk = ∂²L/∂q_j∂q̇_k` (antisymmetric)
/// * `a1 = ∂𝓕/∂q`, `b1 = ∂𝓕/∂q̇`
///
/// Linearized motion: `M q̈ = (A2 + A1) q + (C2 + B1) q̇`.
#[derive(Debug, Clone, PartialEq)]
pub struct Matrices {
    /// Number of coordinates.
    pub n: usize,
    /// Mass matrix.
    pub m: Vec<f64>,
    /// Stiffness part of the Lagrangian Hessian.
    pub a2: Vec<f64>,
    /// Gyroscopic part (antisymmetric).
    pub c2: Vec<f64>,
    /// Linearized generalized forces, position part.
    pub a1: Vec<f64>,
    /// Linearized generalized forces, velocity part.
    pub b1: Vec<f64>,
}

impl Matrices {
    /// Zeroed matrices for `n` coordinates.
    pub fn zeros(n: usize) -> Self {
        let z = vec![0.0; n * n];
        Matrices {
            n,
            m: z.clone(),
            a2: z.clone(),
            c2: z.clone(),
            a1: z.clone(),
            b1: z,
        }
    }

    /// The five matrices in their order M, A2, C2, A1, B1 (the order of the
    /// generated functions' outputs).
    pub fn parts(&self) -> [&[f64]; 5] {
        [&self.m, &self.a2, &self.c2, &self.a1, &self.b1]
    }

    /// [`Matrices::parts`], to write.
    pub fn parts_mut(&mut self) -> [&mut [f64]; 5] {
        [
            &mut self.m,
            &mut self.a2,
            &mut self.c2,
            &mut self.a1,
            &mut self.b1,
        ]
    }
}

/// A rotor model: generated by `rotor-gen` at build time, or interpreted from
/// a model file at run time. Implementations fill caller-provided buffers and
/// allocate nothing per call.
///
/// Slices: `q` has length `n`, `p` has `info().params.len()` entries, `omega`
/// is the spin rate ω_s in rad/s. Matrices are row-major.
pub trait Model: Send + Sync {
    /// Names, defaults and the equilibrium start.
    fn info(&self) -> &ModelInfo;

    /// The derived parameters' values for the free parameters `p`, in the
    /// order of [`ModelInfo::derived`], into `out` (`derived.len()`
    /// entries). Generated and interpreted models compute them; the default
    /// (for hand-written models, which declare none) writes NaN: unknown.
    fn derived(&self, p: &[f64], out: &mut [f64]) {
        let _ = p;
        out.iter_mut().for_each(|v| *v = f64::NAN);
    }

    /// Equilibrium residual `r_j = ∂L/∂q_j + 𝓕_j` at `(q, q̇ = 0)` and its
    /// Jacobian `∂r/∂q` (= A2 + A1), row-major `n×n`.
    fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]);

    /// The residual `r` of [`Model::residual`] alone, the same values to the
    /// bit (the equilibrium's last evaluation, where the Jacobian is not
    /// needed). Generated models compute only `r`; the default calls
    /// [`Model::residual`] with a Jacobian buffer of its own (on the stack
    /// up to `n = 8`).
    fn residual_value(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64]) {
        let nn = q.len() * q.len();
        let mut jac: smallvec::SmallVec<[f64; 64]> = smallvec::smallvec![0.0; nn];
        self.residual(q, omega, p, r, &mut jac);
    }

    /// The five matrices of [`Matrices`] at `(q, q̇ = 0)`.
    fn matrices(&self, q: &[f64], omega: f64, p: &[f64], out: &mut Matrices);

    /// Reported quantities at `(q, q̇ = 0)` (flat, vectors as 3 entries) and
    /// their Jacobian with respect to `q`, row-major `report_len × n`.
    fn report(&self, q: &[f64], omega: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]);

    /// Sensitivity of the equilibrium residual to the parameters,
    /// `∂r_j/∂p_k` at `(q, q̇ = 0)`, row-major `n × params.len()`. For a
    /// parameter that is the amplitude of an applied force it is the input
    /// matrix of the linear system (the generalized force per unit input).
    ///
    /// Generated models compute it exactly; the default takes central finite
    /// differences of [`Model::residual`] (for hand-written models).
    fn residual_params(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let n = q.len();
        let np = p.len();
        let mut pp = p.to_vec();
        let (mut rp, mut rm, mut jac) = (vec![0.0; n], vec![0.0; n], vec![0.0; n * n]);
        for k in 0..np {
            let h = 1e-4 * p[k].abs().max(1.0);
            pp[k] = p[k] + h;
            self.residual(q, omega, &pp, &mut rp, &mut jac);
            pp[k] = p[k] - h;
            self.residual(q, omega, &pp, &mut rm, &mut jac);
            pp[k] = p[k];
            for j in 0..n {
                out[j * np + k] = (rp[j] - rm[j]) / (2.0 * h);
            }
        }
    }

    /// The directional derivative of [`Model::matrices`] along `(δq, δp)`:
    /// `out = Σ_j ∂(matrices)/∂q_j δq_j + Σ_k ∂(matrices)/∂p_k δp_k`, the
    /// first-order change of M, A2, C2, A1, B1 when the coordinates move by
    /// `dq` and the parameters by `dp` (the spin is held). Parameter
    /// sensitivities are built on it.
    ///
    /// Generated models compute it exactly (forward mode on the matrix
    /// graph); the default takes central finite differences of
    /// [`Model::matrices`] (for hand-written models).
    fn matrices_tangent(
        &self,
        q: &[f64],
        omega: f64,
        p: &[f64],
        dq: &[f64],
        dp: &[f64],
        out: &mut Matrices,
    ) {
        // The step moves no variable by more than 1e-5 of its own size
        // (or of 1, for a variable near 0).
        let speed = q
            .iter()
            .zip(dq)
            .chain(p.iter().zip(dp))
            .filter(|(x, _)| x.is_finite())
            .fold(0.0f64, |m, (x, d)| m.max(d.abs() / x.abs().max(1.0)));
        let h = if speed > 0.0 { 1e-5 / speed } else { 0.0 };
        let step = |sign: f64| {
            let qs: Vec<f64> = q.iter().zip(dq).map(|(x, d)| x + sign * h * d).collect();
            let ps: Vec<f64> = p.iter().zip(dp).map(|(x, d)| x + sign * h * d).collect();
            let mut m = Matrices::zeros(q.len());
            self.matrices(&qs, omega, &ps, &mut m);
            m
        };
        let (plus, minus) = (step(1.0), step(-1.0));
        for ((dst, a), b) in out
            .parts_mut()
            .into_iter()
            .zip(plus.parts())
            .zip(minus.parts())
        {
            for ((d, x), y) in dst.iter_mut().zip(a).zip(b) {
                *d = if h > 0.0 { (x - y) / (2.0 * h) } else { 0.0 };
            }
        }
    }

    /// Each damping source's part of B1 at `(q, q̇ = 0)`, in the order of
    /// [`ModelInfo::damping`]: `damping.len()` blocks of `n×n`, row-major.
    /// They add up to [`Matrices::b1`]; the thermal-noise budget splits by
    /// them. The default is for models that declare no damping source (it
    /// writes nothing).
    fn damping_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let _ = (q, omega, p, out);
    }

    /// Each `kinetic` statement's part of M at `(q, q̇ = 0)`, in the order of
    /// [`ModelInfo::kinetic`]: `kinetic.len()` blocks of `n×n`, row-major;
    /// they add up to [`Matrices::m`]. The default is for models that name
    /// no kinetic statement (it writes nothing).
    fn kinetic_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
        let _ = (q, omega, p, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> ModelInfo {
        let p = |name: &str, default: f64, range: Option<ParamRange>| ParamInfo {
            name: name.into(),
            default,
            unit: String::new(),
            range,
        };
        let q = ParamRange {
            lo: 0.0,
            lo_closed: false,
            hi: f64::INFINITY,
            hi_closed: true,
        };
        let g = ParamRange {
            lo: 0.0,
            lo_closed: true,
            hi: 1e7,
            hi_closed: false,
        };
        ModelInfo {
            name: "t".into(),
            title: String::new(),
            coordinates: Vec::new(),
            rates: Vec::new(),
            spin: "w".into(),
            inputs: Vec::new(),
            damping: Vec::new(),
            kinetic: Vec::new(),
            params: vec![
                p("Q", 510.0, Some(q)),
                p("Gamma", 0.0, Some(g)),
                p("x", 1.0, None),
            ],
            derived: Vec::new(),
            initial_guess: Vec::new(),
            coordinate_ranges: Vec::new(),
            reports: Vec::new(),
        }
    }

    #[test]
    fn check_param_follows_the_declared_range() {
        let i = info();
        assert_eq!(i.check_param(0, 510.0), Ok(()));
        assert_eq!(i.check_param(0, f64::INFINITY), Ok(()));
        assert_eq!(i.check_param(0, 1e-300), Ok(()));
        for bad in [0.0, -0.0, -5.0, f64::NEG_INFINITY, f64::NAN] {
            assert!(i.check_param(0, bad).is_err(), "Q = {bad}");
        }
        assert_eq!(i.check_param(1, 0.0), Ok(()));
        assert!(i.check_param(1, 1e7).is_err());
        assert!(i.check_param(1, f64::INFINITY).is_err());
        // No declared range: every number, infinities included, but not NaN.
        for ok in [0.0, -1e300, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(i.check_param(2, ok), Ok(()));
        }
        assert!(i.check_param(2, f64::NAN).is_err());
        assert_eq!(i.check_params(&i.default_params()), Ok(()));
        assert_eq!(
            i.check_params(&[510.0, -1.0, f64::NAN]).unwrap_err().name,
            "Gamma"
        );
    }

    #[test]
    fn messages_name_the_parameter_the_value_and_the_range() {
        let i = info();
        let e = |k: usize, v: f64| i.check_param(k, v).unwrap_err().to_string();
        assert_eq!(
            e(0, -5.0),
            "parameter `Q` = -5 is outside its valid range (0, inf]"
        );
        assert_eq!(
            e(0, f64::NEG_INFINITY),
            "parameter `Q` = -inf is outside its valid range (0, inf]"
        );
        assert_eq!(
            e(1, 2e7),
            "parameter `Gamma` = 2e7 is outside its valid range [0, 1e7)"
        );
        assert_eq!(
            e(0, f64::NAN),
            "parameter `Q` = NaN is not a number; its valid range is (0, inf]"
        );
        assert!(e(2, f64::NAN).contains("`x` = NaN is not a number"));
    }
}
