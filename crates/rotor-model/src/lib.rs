//! What a compiled rotor model is, as data: its names, parameters and their
//! valid ranges, reports, inputs and loss sources ([`ModelInfo`]).
//!
//! One description, shared by the code generator (`rotor-gen`, which builds
//! it from a model file and writes it into the generated Rust), the runtime
//! (`rotor-sim`) and the command line, without any of them linking another.
//! Its one dependency is `zmij`, for the shortest round-trip digits of a
//! number ([`number`]).

#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod number;

pub use number::Num;

/// One free parameter of a model, as declared in its model file.
#[derive(Debug, Clone, PartialEq, Default)]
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

    /// Whether no number lies in the range.
    pub fn is_empty(&self) -> bool {
        !(self.lo < self.hi || (self.lo == self.hi && self.lo_closed && self.hi_closed))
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
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReportInfo {
    /// Name as written in the model file (e.g. `R_i`).
    pub name: String,
    /// 1 for a scalar, 3 for a vector (components x, y, z in the rotating frame).
    pub dim: usize,
}

/// Static description of a model: names, defaults, the equilibrium start.
///
/// Test fixtures and other hand-built descriptions name the fields they need
/// and take the rest from [`Default`] (`ModelInfo { name, coordinates,
/// ..Default::default() }`).
#[derive(Debug, Clone, PartialEq, Default)]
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
    /// solver refuses a root outside it (rotor-sim's `SimError::OutsideRange`).
    pub coordinate_ranges: Vec<Option<ParamRange>>,
    /// Reported quantities, in the order of the model's report output
    /// (rotor-sim's `Model::report`).
    pub reports: Vec<ReportInfo>,
    /// The parameters that are inputs (force amplitudes: they enter only
    /// `force` values, linearly; docs/physics.md §9), in parameter order.
    pub inputs: Vec<String>,
    /// The damping sources (each rate-dependent `force` and each
    /// `dissipation` term), in the order of rotor-sim's `Model::damping_terms`.
    pub damping: Vec<String>,
    /// The potentials with a structural loss factor (`potential U = … loss
    /// PHI`), in file order. Each is also a damping source of the same name
    /// ([`ModelInfo::damping`]): its viscous equivalent at f = ν_s, which the
    /// time domain uses; the frequency domain and the modes use the exact
    /// complex stiffness (rotor-sim's `Model::loss_terms`).
    pub loss: Vec<String>,
    /// The damping sources that are active forces (`force … active`: a
    /// feedback force, which fluctuation–dissipation does not cover, so it
    /// has no thermal noise), a subset of [`ModelInfo::damping`].
    pub active: Vec<String>,
    /// The `kinetic` statements that have a part of the mass matrix, in the
    /// order of rotor-sim's `Model::kinetic_terms` (written one per body, they give
    /// each body's share of a mode's kinetic energy).
    pub kinetic: Vec<String>,
    /// The frame the coordinates and forces are written in (`frame` in the
    /// model file; rotating when it says nothing).
    pub frame: Frame,
    /// The unit system the model declares (`units cgs` or `units si`), if
    /// any: it fixes Boltzmann's constant for the thermal noise.
    pub units: Option<Units>,
}

/// The frame a model's coordinates and forces are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Frame {
    /// Co-rotating with the spin (`frame rotating`, the default): the
    /// coordinates turn with the rotor, and a frequency `Im s / 2π` is seen
    /// in the laboratory at `Im s / 2π + ν_s`.
    #[default]
    Rotating,
    /// The laboratory (`frame lab`): the spin enters only where the energies
    /// use it, and `Im s / 2π` is itself the lab frequency.
    Lab,
}

impl Frame {
    /// The keyword of the model file: `rotating` or `lab`.
    pub fn as_str(self) -> &'static str {
        match self {
            Frame::Rotating => "rotating",
            Frame::Lab => "lab",
        }
    }
}

impl std::fmt::Display for Frame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A unit system a model declares (`units cgs`, `units si`). The tool is
/// otherwise unit-agnostic (times in seconds, frequencies in Hz); the one
/// constant it supplies is Boltzmann's, for the thermal noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Units {
    /// Centimetre, gram, second: energies in erg.
    Cgs,
    /// Metre, kilogram, second: energies in joule.
    Si,
}

impl Units {
    /// Every unit system a model file may declare, by keyword.
    pub const ALL: [Units; 2] = [Units::Cgs, Units::Si];

    /// The keyword of the model file: `cgs` or `si`.
    pub fn as_str(self) -> &'static str {
        match self {
            Units::Cgs => "cgs",
            Units::Si => "si",
        }
    }

    /// Boltzmann's constant in the system's energy unit per kelvin (exact,
    /// SI 2019): 1.380649e-16 erg/K, 1.380649e-23 J/K.
    pub fn boltzmann(self) -> f64 {
        match self {
            Units::Cgs => 1.380649e-16,
            Units::Si => 1.380649e-23,
        }
    }

    /// The energy unit's name: `erg` or `J`.
    pub fn energy(self) -> &'static str {
        match self {
            Units::Cgs => "erg",
            Units::Si => "J",
        }
    }
}

impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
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

    /// What is added to `Im s / 2π` to give the laboratory frequency at
    /// spin `spin_hz`: the spin for a rotating-frame model, 0 for a lab one.
    pub fn lab_shift_hz(&self, spin_hz: f64) -> f64 {
        match self.frame {
            Frame::Rotating => spin_hz,
            Frame::Lab => 0.0,
        }
    }

    /// Whether the damping source `name` is an active force
    /// ([`ModelInfo::active`]).
    pub fn is_active(&self, name: &str) -> bool {
        self.active.iter().any(|a| a == name)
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
            spin: "w".into(),
            params: vec![
                p("Q", 510.0, Some(q)),
                p("Gamma", 0.0, Some(g)),
                p("x", 1.0, None),
            ],
            ..Default::default()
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
