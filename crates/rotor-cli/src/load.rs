//! Model selection and loading: a bundled model or a model file, the
//! `--set` overrides, the sanity checks of a parameter set, and the
//! equilibrium and modes at one spin with the hints the errors carry.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::{EquilibriumOptions, Matrices, ModeOptions, Model, Modes, Num};

/// Which model, with which parameters.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// A bundled model (see `rotor models`).
    #[arg(
        long,
        value_name = "NAME",
        default_value = "ggg",
        conflicts_with = "model_file"
    )]
    pub model: String,
    /// Any model file, compiled and interpreted at run time (no rebuild).
    #[arg(long, value_name = "PATH")]
    pub model_file: Option<PathBuf>,
    /// Override a parameter (repeatable), e.g. `--set Q=inf --set eps=1e-3`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}

impl ModelArgs {
    /// The `--set NAME=VALUE` that names `name`, as given, if any.
    pub fn set_of(&self, name: &str) -> Option<&str> {
        self.set
            .iter()
            .find(|s| s.split_once('=').is_some_and(|(n, _)| n.trim() == name))
            .map(String::as_str)
    }
}

/// A model ready to analyse, with its parameter vector.
pub struct Loaded {
    /// The model (generated, or interpreted from a file).
    pub model: Box<dyn Model>,
    /// Parameters, defaults with the `--set` overrides applied.
    pub params: Vec<f64>,
    /// Derived parameter values for `params`.
    pub derived: Vec<(String, f64)>,
    /// Where it came from (for messages).
    pub source: String,
    /// For a model file: a hash of what it compiled to (its description
    /// and every tape), which a scan's fingerprint covers.
    pub digest: Option<u64>,
}

/// Refuse an analysis (`what`) that is defined for a model written in the
/// rotating frame when the model is written in the laboratory frame, with
/// the reason (`why`).
pub fn rotating_frame_only(info: &rotor_sim::ModelInfo, what: &str, why: &str) -> Result<()> {
    if info.frame == rotor_sim::model::Frame::Lab {
        bail!(
            "{what}: model {} is written in the laboratory frame (`frame lab`); {why}",
            info.name
        );
    }
    Ok(())
}

/// Why `selfcenter` needs a rotating-frame model ([`rotating_frame_only`]).
pub const SELFCENTER_NEEDS_ROTATING: &str = "self-centering is the equilibrium offset of the mass centres, fixed in a frame \
         turning with the rotor; in the laboratory an unbalance is a force at ν_s, whose \
         answer is `rotor response` at f = ν_s";

/// For the time-domain commands (`simulate`, `statespace`): say that a
/// model's structural losses (`potential … loss PHI`) are their viscous
/// equivalents at f = ν_s there, exact only at that frequency.
pub fn note_viscous_equivalent(info: &rotor_sim::ModelInfo) {
    if !info.loss.is_empty() {
        eprintln!(
            "note: the structural loss of {} is its viscous equivalent at f = ν_s here (a state \
             space cannot hold a loss whose sign follows the frequency's); `response`, `noise`, \
             `cmrr` and the modes use the exact loss",
            info.loss.join(", ")
        );
    }
}

/// Load the model named by the options and apply `--set`.
pub fn load(args: &ModelArgs) -> Result<Loaded> {
    let (model, source, digest): (Box<dyn Model>, String, _) = match &args.model_file {
        Some(path) => {
            crate::output::input(path, "--model-file")?;
            let m = crate::interp::from_file_cached(path)
                .map_err(|e| anyhow!("{}", e.render().trim_end()))?;
            let c = m.compiled();
            let tapes = [
                &c.residual,
                &c.residual_value,
                &c.matrices,
                &c.report,
                &c.derived,
                &c.residual_params,
                &c.damping,
                &c.kinetic,
                &c.loss,
                &c.matrices_tangent,
                &c.lagrangian,
            ];
            let digest = rotor_gen::fnv1a(format!("{:?}{tapes:?}", c.meta).as_bytes());
            (Box::new(m), path.display().to_string(), Some(digest))
        }
        None => match crate::registry::model(&args.model) {
            Some(m) => (m, format!("bundled model `{}`", args.model), None),
            None => bail!(
                "--model {}: no such bundled model; valid: {} (or --model-file PATH for any model file)",
                args.model,
                crate::registry::names().join(", ")
            ),
        },
    };
    let info = model.info().clone();
    let mut params = info.default_params();
    let mut given: Vec<(&str, &str)> = Vec::new();
    for s in &args.set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| anyhow!("--set {s}: expected NAME=VALUE, e.g. --set Q=inf"))?;
        let (name, value) = (name.trim(), value.trim());
        if let Some((_, formula)) = info.derived.iter().find(|(d, _)| d == name) {
            bail!(
                "--set {s}: `{name}` is derived ({name} = {formula}); set the parameters it is computed from"
            );
        }
        let k = param_index(&info, name).map_err(|why| anyhow!("--set {s}: {why}"))?;
        if let Some((_, first)) = given.iter().find(|(n, _)| *n == name) {
            bail!("--set {first} --set {s}: `{name}` is set twice; give it once");
        }
        given.push((name, s));
        let v = parse_number(value).map_err(|why| anyhow!("--set {s}: {why}"))?;
        info.check_param(k, v)
            .map_err(|e| anyhow!("--set {s}: {e}"))?;
        params[k] = v;
    }
    let mut derived = vec![0.0; info.derived.len()];
    model.derived(&params, &mut derived);
    let derived: Vec<(String, f64)> = info
        .derived
        .iter()
        .map(|(n, _)| n.clone())
        .zip(derived)
        .collect();
    let loaded = Loaded {
        model,
        params,
        derived,
        source,
        digest,
    };
    validate(&loaded, &args.set)?;
    Ok(loaded)
}

/// A number as the options write it: a decimal, or `inf`, `+inf`,
/// `infinity`, `-inf`, `-infinity` (any case); `None` for anything else
/// (NaN, and decimals beyond the range of an `f64`: `1e400`, `1e-400`).
pub fn parse_number(text: &str) -> std::result::Result<f64, String> {
    match crate::cli::number(text)? {
        v if v.is_nan() => Err(format!("`{text}` is not a number; write a decimal or inf")),
        v => Ok(v),
    }
}

/// The index of the free parameter `name`, or why there is none, with the
/// valid names (for an option's error message).
pub fn param_index(info: &rotor_sim::ModelInfo, name: &str) -> std::result::Result<usize, String> {
    info.param_index(name).ok_or_else(|| {
        let valid: Vec<&str> = info.params.iter().map(|p| p.name.as_str()).collect();
        format!(
            "`{name}` is not a parameter of {}; valid: {}",
            info.name,
            valid.join(", ")
        )
    })
}

/// Reject parameter sets that make the model meaningless: the kinetic
/// energy must stay positive definite (masses, lengths and moments of
/// inertia positive) at the model's start point.
fn validate(l: &Loaded, set: &[String]) -> Result<()> {
    let info = l.model.info();
    // A parameter whose unit is grams is a mass.
    for (p, &v) in info.params.iter().zip(&l.params) {
        let unit = p.unit.split([',', ' ']).next().unwrap_or("");
        if unit == "g" && !(v > 0.0 && v.is_finite()) {
            let given = set
                .iter()
                .find(|s| s.split_once('=').is_some_and(|(n, _)| n.trim() == p.name));
            let what = match given {
                Some(s) => format!("--set {s}"),
                None => format!("the default {}={}", p.name, Num(v)),
            };
            bail!(
                "{what}: {} is a mass (g) and must be positive and finite",
                p.name
            );
        }
    }
    if let Some((d, v)) = l.derived.iter().find(|(_, v)| !v.is_finite()) {
        bail!(
            "the parameters make the derived parameter {d} = {v}; check --set {}",
            set.join(" --set ")
        );
    }
    let n = info.n();
    let mut mats = Matrices::zeros(n);
    l.model
        .matrices(&info.initial_guess, 0.0, &l.params, &mut mats);
    let m = nalgebra::DMatrix::from_row_slice(n, n, &mats.m);
    if m.iter().any(|x| !x.is_finite()) {
        bail!(
            "the parameters make the mass matrix non-finite (a zero length or a division by zero?){}",
            set_hint(set)
        );
    }
    // Scale-free test: D M D with D = diag(1/sqrt|M_jj|).
    let d: Vec<f64> = (0..n)
        .map(|j| 1.0 / m[(j, j)].abs().sqrt().max(f64::MIN_POSITIVE))
        .collect();
    let dm = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)] * d[i] * d[j]);
    let eig = dm.symmetric_eigen();
    let min = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if (0..n).any(|j| m[(j, j)] <= 0.0) || min <= 1e-12 {
        let bad: Vec<&str> = (0..n)
            .filter(|&j| m[(j, j)] <= 0.0)
            .map(|j| info.coordinates[j].as_str())
            .collect();
        bail!(
            "the parameters make the kinetic energy not positive definite (coordinates {}): a mass, \
             length or moment of inertia is zero or negative, or the kinetic energy does not \
             depend on those coordinates' rates{}",
            if bad.is_empty() {
                info.coordinates
                    .iter()
                    .map(String::as_str)
                    .collect::<Vec<_>>()
            } else {
                bad
            }
            .join(", "),
            set_hint(set)
        );
    }
    Ok(())
}

fn set_hint(set: &[String]) -> String {
    if set.is_empty() {
        String::new()
    } else {
        format!("; you set: {}", set.join(", "))
    }
}

/// The equilibrium at one spin: Newton from the model's start; if that
/// fails, continuation from a low spin in small steps.
pub fn equilibrium_at(l: &Loaded, spin_hz: f64) -> Result<rotor_sim::Equilibrium> {
    let eq = solve_at_spin(l, spin_hz)?;
    note_if_not_isolated(l, &eq);
    Ok(eq)
}

/// Say on stderr when the equilibrium `eq` is not isolated (its Jacobian
/// is singular: a flat potential, e.g. a free body): it is a legitimate
/// equilibrium, one of a family, and the results are those at it.
fn note_if_not_isolated(l: &Loaded, eq: &rotor_sim::Equilibrium) {
    let opts = EquilibriumOptions::default();
    let Some((rcond, along)) = rotor_sim::not_isolated(l.model.as_ref(), eq, &l.params, &opts)
    else {
        return;
    };
    let names = &l.model.info().coordinates;
    let at: Vec<String> = names
        .iter()
        .zip(&eq.q)
        .map(|(n, v)| format!("{n} = {}", Num(*v)))
        .collect();
    eprintln!(
        "note: the equilibrium at ν_s = {} Hz is not isolated: the Jacobian ∂r/∂q is singular \
         there (reciprocal condition {}, null direction mostly along {}), so the nearby points \
         along that direction are equilibria too (a flat potential, e.g. a free body, or a \
         critical speed); the results are at the point found, {}",
        Num(eq.spin_hz),
        Num(rcond),
        along.join(", "),
        at.join(", ")
    );
}

/// The equilibrium at `spin_hz`: from the model's start, or, where that
/// fails, by continuation from rest.
fn solve_at_spin(l: &Loaded, spin_hz: f64) -> Result<rotor_sim::Equilibrium> {
    let info = l.model.info();
    let opts = EquilibriumOptions::default();
    let direct = rotor_sim::solve_equilibrium(
        l.model.as_ref(),
        spin_hz,
        &l.params,
        &info.initial_guess,
        &opts,
    );
    match direct {
        Ok(eq) => Ok(eq),
        Err(first) => {
            let k = 200;
            let spins: Vec<f64> = (1..=k).map(|i| spin_hz * i as f64 / k as f64).collect();
            let path = rotor_sim::solve_equilibrium_path_with(
                l.model.as_ref(),
                &l.params,
                &spins,
                &info.initial_guess,
                &opts,
            );
            match path.into_iter().last() {
                Some(Ok(eq)) => Ok(eq),
                _ => Err(anyhow!("{first}{}", hint_for(l, &first))),
            }
        }
    }
}

/// A chart singularity (mass matrix or Jacobian singular): the model's
/// coordinates cannot describe the state there.
pub fn is_chart_singularity(e: &rotor_sim::SimError) -> bool {
    matches!(
        e,
        rotor_sim::SimError::SingularMass { .. } | rotor_sim::SimError::SingularJacobian { .. }
    )
}

/// For a chart singularity, the bundled models with the same physics in
/// regular coordinates, as a hint line (empty otherwise).
pub fn hint_for(l: &Loaded, e: &rotor_sim::SimError) -> String {
    if !is_chart_singularity(e) {
        return String::new();
    }
    let regular = regular_twins(l);
    if regular.is_empty() {
        String::new()
    } else {
        format!(
            "\nhint: the same physics in coordinates regular at rest: --model {}",
            regular.join(" or --model ")
        )
    }
}

/// The bundled models with the same physics in other coordinates (e.g.
/// `ggg-tilt` for `ggg`): only when the loaded model is a bundled one, or a
/// file whose description is that of the bundled model of its name, and
/// only twins `NAME-…` with the same parameters and defaults, the same
/// structural losses and the same frame. A user's file
/// that merely shares a name's prefix gets none.
pub fn regular_twins(l: &Loaded) -> Vec<&'static str> {
    let info = l.model.info();
    let Some(bundled) = crate::registry::model(&info.name) else {
        return Vec::new();
    };
    if bundled.info() != info {
        return Vec::new();
    }
    let same_params = |other: &rotor_sim::ModelInfo| {
        // (The same losses and frame too: `ggg-tilt-hysteretic` is other physics.)
        other.loss == info.loss
            && other.frame == info.frame
            && other.params.len() == info.params.len()
            && other
                .params
                .iter()
                .zip(&info.params)
                .all(|(a, b)| a.name == b.name && a.default.to_bits() == b.default.to_bits())
    };
    let prefix = format!("{}-", info.name);
    crate::registry::names()
        .into_iter()
        .filter(|n| n.starts_with(&prefix))
        .filter(|n| crate::registry::model(n).is_some_and(|m| same_params(m.info())))
        .collect()
}

/// Equilibrium and modes at one spin (the `--spin` option).
pub fn modes_at_spin(l: &Loaded, spin_hz: f64) -> Result<(rotor_sim::Equilibrium, Modes)> {
    if !spin_hz.is_finite() {
        bail!("--spin {spin_hz}: the spin must be a finite number of Hz");
    }
    let eq = equilibrium_at(l, spin_hz)?;
    let modes =
        rotor_sim::modes::modes_at(l.model.as_ref(), &eq, &l.params, &ModeOptions::default())
            .map_err(|e| anyhow!("{e}{}", hint_for(l, &e)))?;
    Ok((eq, modes))
}

/// The vector reports of a model with their offsets in the flat report output.
pub fn vector_reports(info: &rotor_sim::ModelInfo) -> Vec<(String, usize)> {
    let mut off = 0;
    let mut out = Vec::new();
    for r in &info.reports {
        if r.dim == 3 {
            out.push((r.name.clone(), off));
        }
        off += r.dim;
    }
    out
}
