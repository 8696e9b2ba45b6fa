//! The `rotor` command line: argument parsing, model and parameter
//! selection, and the analyses' machine-readable outputs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Result, anyhow, bail};
use clap::{Args, Parser, Subcommand};
use rotor::interp::InterpretedModel;
use rotor_sim::{
    CampbellOptions, EquilibriumOptions, Matrices, ModeOptions, Model, Modes, StabilityOptions,
    Whirl, linear,
};
use serde_json::{Map, Value, json};

use crate::output::{check_target, staged};
use crate::plot;

/// Small-oscillation dynamics of supercritical rotors: equilibrium, normal
/// modes, Campbell diagrams and instability regions of a model file.
#[derive(Debug, Parser)]
#[command(name = "rotor", version, about, long_about = None, max_term_width = 100)]
pub struct Cli {
    /// What to compute.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the bundled models with their coordinates and parameters.
    Models,
    /// Compile a model file and report its diagnostics, or its size and operation counts.
    Check {
        /// The model file.
        #[arg(value_name = "PATH")]
        file: PathBuf,
    },
    /// Equilibrium and normal modes at one spin.
    Modes {
        #[command(flatten)]
        model: ModelArgs,
        /// Spin frequency ν_s (Hz).
        #[arg(long, value_name = "HZ")]
        spin: f64,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// The matrices M, A2, C2, A1, B1 and the state matrix A at the equilibrium.
    Matrices {
        #[command(flatten)]
        model: ModelArgs,
        /// Spin frequency ν_s (Hz).
        #[arg(long, value_name = "HZ")]
        spin: f64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Campbell diagram: modes tracked over a spin sweep, as CSV and a plot.
    Campbell {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        sweep: SweepArgs,
        /// CSV output: nu_s, the signed non-rotating frequency and Re s of each tracked mode.
        #[arg(long, value_name = "FILE", default_value = "campbell.csv")]
        csv: PathBuf,
        /// Plot output (.png or .svg): |ν| against ν_s, with growth rates in a second panel.
        #[arg(long, value_name = "FILE", default_value = "campbell.png")]
        plot: PathBuf,
        /// Stop at the first spin whose analysis fails, instead of reporting it and going on.
        #[arg(long)]
        fail_fast: bool,
    },
    /// Self-centering: each reported centre of mass's distance from the spin axis at equilibrium.
    Selfcenter {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        sweep: SweepArgs,
        /// CSV output: nu_s and the distance (cm) of each vector report from the axis.
        #[arg(long, value_name = "FILE", default_value = "selfcenter.csv")]
        csv: PathBuf,
        /// Plot output (.png or .svg), distances on a log scale.
        #[arg(long, value_name = "FILE", default_value = "selfcenter.png")]
        plot: PathBuf,
    },
    /// Linear time response at constant spin (exact propagator exp(A Δt)):
    /// from an offset or an impulse, or under an external force.
    Simulate {
        #[command(flatten)]
        model: ModelArgs,
        /// Spin frequency ν_s (Hz).
        #[arg(long, value_name = "HZ")]
        spin: f64,
        /// Length of the run (s).
        #[arg(long, value_name = "S")]
        duration: f64,
        /// Output step (s); default duration/2000.
        #[arg(long, value_name = "S")]
        dt: Option<f64>,
        /// Initial offset of a coordinate from the equilibrium (repeatable), e.g. `theta_i=1e-5`.
        #[arg(long, value_name = "COORD=VALUE")]
        offset: Vec<String>,
        /// Initial value of a coordinate itself (repeatable), e.g. `theta=0` to start hanging straight.
        #[arg(long = "at", value_name = "COORD=VALUE")]
        at: Vec<String>,
        /// Initial rate of a coordinate (an impulse), e.g. `dtheta=1e-4`.
        #[arg(long, value_name = "RATE=VALUE")]
        impulse: Vec<String>,
        /// Constant input: a parameter (e.g. a force amplitude) stepped by VALUE at t = 0.
        #[arg(long, value_name = "PARAM=VALUE")]
        force: Vec<String>,
        /// A force of magnitude F fixed in the non-rotating frame along X, given by
        /// the parameters of its rotating-frame components: `F_x,F_y=1e-3`.
        #[arg(long, value_name = "PX,PY=F")]
        inertial_force: Option<String>,
        /// CSV output: t, each coordinate's deviation, each vector report in the
        /// rotating (x', y') and non-rotating (X, Y) frames.
        #[arg(long, value_name = "FILE", default_value = "simulate.csv")]
        csv: PathBuf,
        /// Orbit plot (rotating frame X'–Y', .png or .svg); the time series go to FILE-time.png/.svg.
        #[arg(long, value_name = "FILE", default_value = "simulate.png")]
        plot: PathBuf,
    },
    /// Instability regions over a spin range: fine scan, then bisection of each edge.
    Instability {
        #[command(flatten)]
        model: ModelArgs,
        /// Lowest spin (Hz).
        #[arg(long, value_name = "HZ", default_value_t = 0.001)]
        from: f64,
        /// Highest spin (Hz).
        #[arg(long, value_name = "HZ", default_value_t = 10.0)]
        to: f64,
        /// Scan step (Hz).
        #[arg(long, value_name = "HZ", default_value_t = 1e-3)]
        step: f64,
        /// Switch damping off first: parameters named Q set to inf, Gamma* to 0.
        #[arg(long)]
        undamped: bool,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
    },
}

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

/// A spin sweep.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// First spin (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 0.0)]
    pub from: f64,
    /// Last spin (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    pub to: f64,
    /// Number of spins, evenly spaced, ends included.
    #[arg(long, value_name = "N", default_value_t = 400)]
    pub points: usize,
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
}

/// Load the model named by the options and apply `--set`.
pub fn load(args: &ModelArgs) -> Result<Loaded> {
    let (model, source, interp): (Box<dyn Model>, String, Option<InterpretedModel>) = match &args
        .model_file
    {
        Some(path) => {
            let m = InterpretedModel::from_file(path)
                .map_err(|e| anyhow!("{}", e.render().trim_end()))?;
            (Box::new(m.clone()), path.display().to_string(), Some(m))
        }
        None => match rotor::bundled_model(&args.model) {
            Some(m) => (m, format!("bundled model `{}`", args.model), None),
            None => bail!(
                "--model {}: no such bundled model; valid: {} (or --model-file PATH for any model file)",
                args.model,
                rotor::bundled_names().join(", ")
            ),
        },
    };
    let info = model.info().clone();
    let mut params = info.default_params();
    for s in &args.set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| anyhow!("--set {s}: expected NAME=VALUE, e.g. --set Q=inf"))?;
        let (name, value) = (name.trim(), value.trim());
        let Some(k) = info.param_index(name) else {
            if let Some((_, formula)) = info.derived.iter().find(|(d, _)| d == name) {
                bail!(
                    "--set {s}: `{name}` is derived ({name} = {formula}); set the parameters it is computed from"
                );
            }
            let valid: Vec<&str> = info.params.iter().map(|p| p.name.as_str()).collect();
            bail!(
                "--set {s}: `{name}` is not a parameter of {}; valid: {}",
                info.name,
                valid.join(", ")
            );
        };
        let v: f64 = match value.to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "infinity" => f64::INFINITY,
            "-inf" | "-infinity" => f64::NEG_INFINITY,
            _ => value.parse().ok().filter(|v: &f64| v.is_finite()).ok_or_else(|| {
                anyhow!("--set {s}: `{value}` is not a number; write a decimal like 510, 2e-3, or inf")
            })?,
        };
        params[k] = v;
    }
    let derived = match &interp {
        Some(m) => m.derived_values(&params),
        None => derived_of(&args.model, &params)?,
    };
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
    };
    validate(&loaded, &args.set)?;
    Ok(loaded)
}

/// Derived values of a bundled model (through its interpreted twin's
/// derived tape, which is tiny; the generated code has the same numbers).
fn derived_of(name: &str, params: &[f64]) -> Result<Vec<f64>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.rotor"));
    match rotor_gen::compile_file(&path) {
        Ok(m) => Ok(m.derived.eval_vec(params)),
        // The bundled model's source is not beside the binary: derived
        // values are then reported empty rather than failing the run.
        Err(_) => Ok(Vec::new()),
    }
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
            bail!(
                "--set {}={v}: {} is a mass (g) and must be positive and finite",
                p.name,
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
            "the parameters make the kinetic energy not positive definite (coordinates {:?}): a mass, \
             length or moment of inertia is zero or negative{}",
            if bad.is_empty() {
                info.coordinates.iter().map(String::as_str).collect()
            } else {
                bad
            },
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

fn param_map(
    info: &rotor_sim::ModelInfo,
    params: &[f64],
    derived: &[(String, f64)],
) -> (Value, Value) {
    let num = |v: f64| {
        if v.is_finite() {
            json!(v)
        } else {
            json!(if v > 0.0 { "inf" } else { "-inf" })
        }
    };
    let p: Map<String, Value> = info
        .params
        .iter()
        .zip(params)
        .map(|(pi, &v)| (pi.name.clone(), num(v)))
        .collect();
    let d: Map<String, Value> = derived.iter().map(|(n, v)| (n.clone(), num(*v))).collect();
    (Value::Object(p), Value::Object(d))
}

/// The equilibrium at one spin: Newton from the model's start; if that
/// fails, continuation from a low spin in small steps.
fn equilibrium_at(l: &Loaded, spin_hz: f64) -> Result<rotor_sim::Equilibrium> {
    let info = l.model.info();
    let opts = EquilibriumOptions::default();
    let direct = rotor_sim::solve_equilibrium(
        l.model.as_ref(),
        rotor_sim::omega_of_hz(spin_hz),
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

fn hint_for(l: &Loaded, e: &rotor_sim::SimError) -> String {
    let info = l.model.info();
    match e {
        rotor_sim::SimError::SingularMass { .. } | rotor_sim::SimError::SingularJacobian { .. } => {
            let regular: Vec<&str> = rotor::bundled_names()
                .into_iter()
                .filter(|n| n.starts_with(&info.name) && *n != info.name)
                .collect();
            if regular.is_empty() {
                String::new()
            } else {
                format!(
                    "\nhint: the same physics in coordinates regular at rest: --model {}",
                    regular.join(" or --model ")
                )
            }
        }
        _ => String::new(),
    }
}

fn modes_at_spin(l: &Loaded, spin_hz: f64) -> Result<(rotor_sim::Equilibrium, Modes)> {
    if !spin_hz.is_finite() {
        bail!("--spin {spin_hz}: the spin must be a finite number of Hz");
    }
    let eq = equilibrium_at(l, spin_hz)?;
    let modes =
        rotor_sim::modes::modes_at(l.model.as_ref(), &eq, &l.params, &ModeOptions::default())
            .map_err(|e| anyhow!("{e}{}", hint_for(l, &e)))?;
    Ok((eq, modes))
}

fn whirl_str(w: Whirl) -> &'static str {
    match w {
        Whirl::Forward => "forward",
        Whirl::Backward => "backward",
        Whirl::Static => "static",
    }
}

fn rows(n: usize, v: &[f64]) -> Value {
    Value::Array((0..n).map(|i| json!(v[i * n..(i + 1) * n])).collect())
}

/// Run a parsed command line; output goes to stdout, files are written atomically.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Models => {
            let mut out = String::new();
            for name in rotor::bundled_names() {
                let m = rotor::bundled_model(name)
                    .ok_or_else(|| anyhow!("bundled model {name} vanished"))?;
                let i = m.info();
                let _ = writeln!(out, "{name}: {}", i.title);
                let _ = writeln!(out, "  coordinates: {}", i.coordinates.join(", "));
                let ps: Vec<String> = i
                    .params
                    .iter()
                    .map(|p| format!("{}={}", p.name, p.default))
                    .collect();
                let _ = writeln!(out, "  parameters:  {}", ps.join(" "));
                if !i.derived.is_empty() {
                    let ds: Vec<String> = i
                        .derived
                        .iter()
                        .map(|(n, f)| format!("{n} = {f}"))
                        .collect();
                    let _ = writeln!(out, "  derived:     {}", ds.join("; "));
                }
            }
            print!("{out}");
        }
        Command::Check { file } => {
            let m =
                rotor_gen::compile_file(&file).map_err(|e| anyhow!("{}", e.render().trim_end()))?;
            println!(
                "{}: ok — {} coordinates, {} parameters, {} derived, {} reports",
                file.display(),
                m.n(),
                m.meta.params.len(),
                m.meta.derived.len(),
                m.meta.reports.len()
            );
            println!("  residual + Jacobian: {}", m.residual.counts);
            println!("  five matrices:       {}", m.matrices.counts);
            println!(
                "  derivation {:.2} ms, CSE {:.2} ms",
                m.timings.derive.as_secs_f64() * 1e3,
                m.timings.cse.as_secs_f64() * 1e3
            );
        }
        Command::Modes { model, spin, json } => {
            let l = load(&model)?;
            let (eq, modes) = modes_at_spin(&l, spin)?;
            let info = l.model.info();
            if json {
                let (p, d) = param_map(info, &l.params, &l.derived);
                let ms: Vec<Value> = modes
                    .modes
                    .iter()
                    .map(|m| {
                        json!({"re": m.re, "im": m.im, "freq_rot_hz": m.freq_rot_hz, "freq_hz": m.freq_hz,
                               "whirl": whirl_str(m.whirl)})
                    })
                    .collect();
                let growth = modes.max_growth().map_or(0.0, |m| m.re);
                let instability = modes
                    .max_growth()
                    .filter(|g| g.re > 1e-9 * modes.spectral_radius)
                    .map(|g| {
                        if g.im.abs() <= 1e-9 * modes.spectral_radius {
                            "divergence"
                        } else {
                            "flutter"
                        }
                    });
                let obj = json!({
                    "model": info.name, "spin_hz": spin, "coordinates": info.coordinates,
                    "params": p, "derived": d, "equilibrium": eq.q, "residual_norm": eq.residual,
                    "newton_iterations": eq.iterations, "stable": growth <= 1e-9 * modes.spectral_radius,
                    "max_growth": growth, "instability": instability, "modes": ms,
                });
                println!("{}", serde_json::to_string_pretty(&obj)?);
            } else {
                println!("{} ({}) at ν_s = {spin} Hz", info.name, l.source);
                println!(
                    "equilibrium (residual {:.3e}, {} Newton iterations):",
                    eq.residual, eq.iterations
                );
                for (c, q) in info.coordinates.iter().zip(&eq.q) {
                    println!("  {c:>10} = {q:+.12e}");
                }
                println!(
                    "{:>16} {:>16} {:>14} {:>14}  whirl",
                    "Re s (1/s)", "Im s (1/s)", "ν_rot (Hz)", "ν (Hz)"
                );
                for m in &modes.modes {
                    println!(
                        "{:>16.6e} {:>16.9} {:>14.9} {:>14.9}  {}",
                        m.re,
                        m.im,
                        m.freq_rot_hz,
                        m.freq_hz,
                        whirl_str(m.whirl)
                    );
                }
                if let Some(g) = modes
                    .max_growth()
                    .filter(|g| g.re > 1e-9 * modes.spectral_radius)
                {
                    println!(
                        "UNSTABLE: max Re s = {:.3e} 1/s (ν = {:.6} Hz, {} whirl)",
                        g.re,
                        g.freq_hz,
                        whirl_str(g.whirl)
                    );
                    if g.im.abs() <= 1e-9 * modes.spectral_radius {
                        println!(
                            "  a real positive eigenvalue: the equilibrium is statically unstable (divergence) — \
                             the net restoring stiffness of a mode is negative here (e.g. dL past its maximum, \
                             or between the two critical speeds of an anisotropic suspension)"
                        );
                    } else {
                        println!(
                            "  a complex pair with Re s > 0: a growing whirl (flutter), e.g. rotating damping \
                             in supercritical rotation, or coalescing modes"
                        );
                    }
                }
            }
        }
        Command::Matrices { model, spin, json } => {
            let l = load(&model)?;
            if !spin.is_finite() {
                bail!("--spin {spin}: the spin must be a finite number of Hz");
            }
            let eq = equilibrium_at(&l, spin)?;
            let info = l.model.info();
            let n = info.n();
            let (mats, a) = linear::linearize(
                l.model.as_ref(),
                &eq.q,
                spin,
                &l.params,
                &Default::default(),
            )
            .map_err(|e| anyhow!("{e}{}", hint_for(&l, &e)))?;
            let a_rows: Vec<Value> = (0..2 * n)
                .map(|i| json!((0..2 * n).map(|j| a[(i, j)]).collect::<Vec<_>>()))
                .collect();
            let obj = json!({
                "model": info.name, "spin_hz": spin, "coordinates": info.coordinates, "equilibrium": eq.q,
                "M": rows(n, &mats.m), "A2": rows(n, &mats.a2), "C2": rows(n, &mats.c2),
                "A1": rows(n, &mats.a1), "B1": rows(n, &mats.b1), "A": a_rows,
            });
            if json {
                println!("{}", serde_json::to_string_pretty(&obj)?);
            } else {
                println!("{} at ν_s = {spin} Hz, q0 = {:?}", info.name, eq.q);
                for (name, v) in [
                    ("M", &mats.m),
                    ("A2", &mats.a2),
                    ("C2", &mats.c2),
                    ("A1", &mats.a1),
                    ("B1", &mats.b1),
                ] {
                    println!("{name}:");
                    for i in 0..n {
                        let row: Vec<String> = v[i * n..(i + 1) * n]
                            .iter()
                            .map(|x| format!("{x:>13.5e}"))
                            .collect();
                        println!("  {}", row.join(" "));
                    }
                }
            }
        }
        Command::Campbell {
            model,
            sweep,
            csv,
            plot: plot_path,
            fail_fast,
        } => {
            let l = load(&model)?;
            let spins = sweep_spins(&sweep)?;
            plot::format_of(&plot_path, "--plot")?;
            check_target(&csv, "--csv")?;
            check_target(&plot_path, "--plot")?;
            let info = l.model.info();
            let bar = progress(
                spins.len() as u64,
                &format!("Campbell sweep of {}", info.name),
            );
            let c = rotor_sim::campbell_with_progress(
                l.model.as_ref(),
                &l.params,
                &spins,
                &info.initial_guess,
                &CampbellOptions::default(),
                &|| bar.inc(1),
            );
            bar.finish_and_clear();
            if let Some(f) = c.failures.first() {
                if fail_fast {
                    bail!(
                        "at ν_s = {} Hz: {}{}",
                        f.spin_hz,
                        f.message,
                        hint_for(&l, &f.error)
                    );
                }
            }
            report_failures(&c.failures);
            let csv_file = staged(&csv, "--csv", campbell_csv(&c).as_bytes())?;
            let title = format!("Campbell diagram: {} ({})", info.name, info.title);
            plot::campbell_plot(&plot_path, "--plot", &c, &title)?;
            csv_file.commit()?;
            eprintln!(
                "wrote {} and {} ({} spins, {} tracked modes, {} failed points)",
                csv.display(),
                plot_path.display(),
                spins.len(),
                c.modes.len(),
                c.failures.len()
            );
        }
        Command::Selfcenter {
            model,
            sweep,
            csv,
            plot: plot_path,
        } => {
            let l = load(&model)?;
            let spins = sweep_spins(&sweep)?;
            plot::format_of(&plot_path, "--plot")?;
            check_target(&csv, "--csv")?;
            check_target(&plot_path, "--plot")?;
            selfcenter(&l, &spins, &csv, &plot_path)?;
        }
        Command::Simulate {
            model,
            spin,
            duration,
            dt,
            offset,
            at,
            impulse,
            force,
            inertial_force,
            csv,
            plot: plot_path,
        } => {
            let l = load(&model)?;
            let sim = SimulateArgs {
                spin,
                duration,
                dt,
                offset,
                at,
                impulse,
                force,
                inertial_force,
            };
            simulate(&l, &sim, &csv, &plot_path)?;
        }
        Command::Instability {
            model,
            from,
            to,
            step,
            undamped,
            json,
        } => {
            let mut l = load(&model)?;
            if !(from.is_finite() && to.is_finite() && from < to) {
                bail!("--from {from} --to {to}: the range must be finite and increasing");
            }
            if !(step > 0.0 && step.is_finite()) {
                bail!("--step {step}: the scan step must be a positive number of Hz");
            }
            let info = l.model.info().clone();
            let mut switched = Vec::new();
            if undamped {
                for (k, p) in info.params.iter().enumerate() {
                    if p.name == "Q" || p.name.starts_with("Q_") {
                        l.params[k] = f64::INFINITY;
                        switched.push(format!("{}=inf", p.name));
                    } else if p.name.starts_with("Gamma") {
                        l.params[k] = 0.0;
                        switched.push(format!("{}=0", p.name));
                    }
                }
            }
            let opts = StabilityOptions {
                step_hz: step,
                ..Default::default()
            };
            let bar = spinner(&format!(
                "stability scan of {} over {from}..{to} Hz",
                info.name
            ));
            let st = rotor_sim::instability_regions(
                l.model.as_ref(),
                &l.params,
                from,
                to,
                &info.initial_guess,
                &opts,
            )
            .map_err(|e| anyhow!("{e}"))?;
            bar.finish_and_clear();
            report_failures(&st.failures);
            let damping = if undamped {
                format!("off ({})", switched.join(", "))
            } else {
                "as set".to_string()
            };
            if json {
                let regions: Vec<Value> = st
                    .regions
                    .iter()
                    .map(|r| {
                        json!({"from_hz": r.from_hz, "to_hz": r.to_hz, "max_growth": r.max_growth,
                               "max_growth_at_hz": r.max_growth_at_hz, "kind": r.kind.to_string(),
                               "freq_hz": r.freq_hz, "whirl": whirl_str(r.whirl),
                               "from_err_hz": r.from_err_hz, "to_err_hz": r.to_err_hz,
                               "from_is_range_limit": r.from_is_range_limit, "to_is_range_limit": r.to_is_range_limit})
                    })
                    .collect();
                let failures: Vec<Value> = st
                    .failures
                    .iter()
                    .map(|f| json!({"spin_hz": f.spin_hz, "error": f.message}))
                    .collect();
                let obj = json!({"model": info.name, "damping": damping, "regions": regions,
                                 "method": st.method, "failures": failures});
                println!("{}", serde_json::to_string_pretty(&obj)?);
            } else {
                println!(
                    "{}: {} instability region(s) in {from}..{to} Hz, damping {damping}",
                    info.name,
                    st.regions.len()
                );
                for r in &st.regions {
                    println!(
                        "  {:.9} .. {:.9} Hz  max Re s = {:.3e} 1/s at {:.6} Hz  ({}, {} whirl at {:.6} Hz)",
                        r.from_hz,
                        r.to_hz,
                        r.max_growth,
                        r.max_growth_at_hz,
                        r.kind,
                        whirl_str(r.whirl),
                        r.freq_hz
                    );
                }
                println!("method: {}", st.method);
            }
        }
    }
    Ok(())
}

fn sweep_spins(s: &SweepArgs) -> Result<Vec<f64>> {
    if !(s.from.is_finite() && s.to.is_finite()) || s.to < s.from {
        bail!(
            "--from {} --to {}: the spin range must be finite with --from ≤ --to",
            s.from,
            s.to
        );
    }
    if s.points < 2 {
        bail!("--points {}: a sweep needs at least 2 points", s.points);
    }
    if s.points > 10_000_000 {
        bail!("--points {}: at most 10000000", s.points);
    }
    let n = s.points;
    Ok((0..n)
        .map(|k| s.from + (s.to - s.from) * k as f64 / (n - 1) as f64)
        .collect())
}

fn campbell_csv(c: &rotor_sim::Campbell) -> String {
    let m = c.modes.len();
    let mut out = String::from("nu_s");
    for k in 1..=m {
        let _ = write!(out, ",nu_{k}");
    }
    for k in 1..=m {
        let _ = write!(out, ",re_{k}");
    }
    out.push('\n');
    for (i, nu) in c.spins_hz.iter().enumerate() {
        let _ = write!(out, "{nu}");
        for md in &c.modes {
            let _ = write!(out, ",{}", md.freq_hz[i]);
        }
        for md in &c.modes {
            let _ = write!(out, ",{}", md.re[i]);
        }
        out.push('\n');
    }
    out
}

fn report_failures(failures: &[rotor_sim::PointFailure]) {
    if failures.is_empty() {
        return;
    }
    eprintln!(
        "warning: {} spin(s) failed and are left out (NaN in the CSV):",
        failures.len()
    );
    for f in failures.iter().take(5) {
        eprintln!("  ν_s = {} Hz: {}", f.spin_hz, f.message);
    }
    if failures.len() > 5 {
        eprintln!("  … and {} more", failures.len() - 5);
    }
}

/// A progress bar over `len` points on stderr (hidden when it is not a terminal).
fn progress(len: u64, msg: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} spins, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(msg.to_string());
    bar
}

fn spinner(msg: &str) -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.set_message(msg.to_string());
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// Appendix C's closed form for one cylinder (MODEL.md §8, s_cor = +1):
/// ΔX = ε − ε / ((L'/L)² − (ω_n/ω_s)²) with L'² = L² + (I_ξ − 2 I_ζ)/m and
/// ω_n² = g/L + K l²/(m L²).
struct ClosedForm {
    eps: f64,
    ratio2: f64,
    wn2: f64,
    /// L' (cm).
    l_prime: f64,
    /// L̃ = L'²/L (cm): the point along the beam that self-centers perfectly.
    l_tilde: f64,
}

impl ClosedForm {
    fn of(l: &Loaded) -> Option<ClosedForm> {
        let info = l.model.info();
        let get = |n: &str| info.param_index(n).map(|k| l.params[k]);
        let (m, ri, re, rh, len) = (get("m")?, get("R_I")?, get("R_E")?, get("R_H")?, get("L")?);
        let (k, ll, eps, g) = (get("K")?, get("l")?, get("eps")?, get("g")?);
        let i_xi = m * (3.0 * ri * ri + 3.0 * re * re + rh * rh) / 12.0;
        let i_zeta = m * (ri * ri + re * re) / 2.0;
        let lp2 = len * len + (i_xi - 2.0 * i_zeta) / m;
        (lp2 > 0.0).then(|| ClosedForm {
            eps,
            ratio2: lp2 / (len * len),
            wn2: g / len + k * ll * ll / (m * len * len),
            l_prime: lp2.sqrt(),
            l_tilde: lp2 / len,
        })
    }

    /// ΔX at spin ν_s (Hz).
    fn dx(&self, nu: f64) -> f64 {
        let ws = 2.0 * std::f64::consts::PI * nu;
        self.eps - self.eps / (self.ratio2 - self.wn2 / (ws * ws))
    }
}

fn selfcenter(l: &Loaded, spins: &[f64], csv: &Path, plot_path: &Path) -> Result<()> {
    let info = l.model.info();
    let vectors = vector_reports(info);
    if vectors.is_empty() {
        bail!(
            "model {} reports no vector (e.g. `report R_i`): nothing to measure from the axis",
            info.name
        );
    }
    let bar = spinner(&format!(
        "equilibria of {} over {} spins",
        info.name,
        spins.len()
    ));
    let eqs =
        rotor_sim::solve_equilibrium_path(l.model.as_ref(), &l.params, spins, &info.initial_guess);
    bar.finish_and_clear();
    let (n, len) = (info.n(), info.report_len());
    let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * n]);
    let mut dist: Vec<Vec<f64>> = vec![Vec::with_capacity(spins.len()); vectors.len()];
    let mut failures = Vec::new();
    for (k, eq) in eqs.iter().enumerate() {
        match eq {
            Ok(eq) => {
                l.model.report(
                    &eq.q,
                    rotor_sim::omega_of_hz(spins[k]),
                    &l.params,
                    &mut val,
                    &mut jac,
                );
                for (j, (_, o)) in vectors.iter().enumerate() {
                    dist[j].push(val[*o].hypot(val[o + 1]));
                }
            }
            Err(e) => {
                failures.push(rotor_sim::PointFailure {
                    spin_hz: spins[k],
                    message: e.to_string(),
                    error: e.clone(),
                });
                for d in &mut dist {
                    d.push(f64::NAN);
                }
            }
        }
    }
    report_failures(&failures);
    let closed = if info.name == "one-cylinder" {
        ClosedForm::of(l)
    } else {
        None
    };
    let mut out = String::from("nu_s");
    for (name, _) in &vectors {
        let _ = write!(out, ",{name}_r");
    }
    if closed.is_some() {
        out.push_str(",closed_form_r");
    }
    out.push('\n');
    for (k, nu) in spins.iter().enumerate() {
        let _ = write!(out, "{nu}");
        for d in &dist {
            let _ = write!(out, ",{}", d[k]);
        }
        if let Some(cf) = &closed {
            let _ = write!(out, ",{}", cf.dx(*nu).abs());
        }
        out.push('\n');
    }
    let csv_file = staged(csv, "--csv", out.as_bytes())?;
    let mut series: Vec<plot::Series> = vectors
        .iter()
        .zip(&dist)
        .map(|((name, _), d)| plot::Series {
            label: format!("|{name}| from the axis"),
            points: spins.iter().copied().zip(d.iter().copied()).collect(),
        })
        .collect();
    if let Some(cf) = &closed {
        series.push(plot::Series {
            label: "Appendix C closed form".into(),
            points: spins.iter().map(|&nu| (nu, cf.dx(nu).abs())).collect(),
        });
        println!(
            "one cylinder: L' = {:.9} cm; the point L~ = L'^2/L = {:.9} cm along the beam self-centers perfectly",
            cf.l_prime, cf.l_tilde
        );
    }
    let title = format!("Self-centering: {}", info.name);
    plot::line_plot(
        plot_path,
        "--plot",
        &title,
        "spin frequency ν_s (Hz)",
        "distance from the spin axis (cm)",
        &series,
        true,
    )?;
    csv_file.commit()?;
    eprintln!("wrote {} and {}", csv.display(), plot_path.display());
    Ok(())
}

struct SimulateArgs {
    spin: f64,
    duration: f64,
    dt: Option<f64>,
    offset: Vec<String>,
    at: Vec<String>,
    impulse: Vec<String>,
    force: Vec<String>,
    inertial_force: Option<String>,
}

fn name_value<'a>(option: &str, s: &'a str) -> Result<(&'a str, f64)> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| anyhow!("{option} {s}: expected NAME=VALUE"))?;
    let v: f64 = v
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| anyhow!("{option} {s}: `{}` is not a finite number", v.trim()))?;
    Ok((n.trim(), v))
}

fn index_of(option: &str, s: &str, name: &str, names: &[String], what: &str) -> Result<usize> {
    names.iter().position(|c| c == name).ok_or_else(|| {
        anyhow!(
            "{option} {s}: `{name}` is not a {what}; valid: {}",
            names.join(", ")
        )
    })
}

fn simulate(l: &Loaded, a: &SimulateArgs, csv: &Path, plot_path: &Path) -> Result<()> {
    let info = l.model.info();
    let (n, np) = (info.n(), info.params.len());
    if !a.spin.is_finite() {
        bail!("--spin {}: the spin must be a finite number of Hz", a.spin);
    }
    if !(a.duration.is_finite() && a.duration > 0.0) {
        bail!(
            "--duration {}: must be a positive number of seconds",
            a.duration
        );
    }
    let dt = a.dt.unwrap_or(a.duration / 2000.0);
    if !(dt.is_finite() && dt > 0.0) {
        bail!("--dt {dt}: must be a positive number of seconds");
    }
    let steps = (a.duration / dt).round() as usize;
    if steps == 0 || steps > 5_000_000 {
        bail!(
            "--duration {} --dt {dt}: {steps} steps; use between 1 and 5000000",
            a.duration
        );
    }
    plot::format_of(plot_path, "--plot")?;
    check_target(csv, "--csv")?;
    check_target(plot_path, "--plot")?;
    let eq = equilibrium_at(l, a.spin)?;
    let sys = rotor_sim::linear_system(
        l.model.as_ref(),
        &eq.q,
        a.spin,
        &l.params,
        &Default::default(),
    )
    .map_err(|e| anyhow!("{e}{}", hint_for(l, &e)))?;
    let mut x0 = vec![0.0; 2 * n];
    for s in &a.offset {
        let (c, v) = name_value("--offset", s)?;
        x0[2 * index_of("--offset", s, c, &info.coordinates, "coordinate")?] += v;
    }
    for s in &a.at {
        let (c, v) = name_value("--at", s)?;
        let j = index_of("--at", s, c, &info.coordinates, "coordinate")?;
        x0[2 * j] = v - eq.q[j];
    }
    for s in &a.impulse {
        let (c, v) = name_value("--impulse", s)?;
        x0[2 * index_of("--impulse", s, c, &info.rates, "rate")? + 1] += v;
    }
    let pnames: Vec<String> = info.params.iter().map(|p| p.name.clone()).collect();
    let mut forcing = rotor_sim::Forcing::none(np);
    for s in &a.force {
        let (p, v) = name_value("--force", s)?;
        forcing.u_cos[index_of("--force", s, p, &pnames, "parameter")?] += v;
    }
    if let Some(s) = &a.inertial_force {
        if !a.force.is_empty() {
            bail!("--inertial-force and --force cannot be combined (they differ in frequency)");
        }
        let (pair, f) = name_value("--inertial-force", s)?;
        let (px, py) = pair
            .split_once(',')
            .ok_or_else(|| anyhow!("--inertial-force {s}: expected PX,PY=F, e.g. F_x,F_y=1e-3"))?;
        let (ix, iy) = (
            index_of("--inertial-force", s, px.trim(), &pnames, "parameter")?,
            index_of("--inertial-force", s, py.trim(), &pnames, "parameter")?,
        );
        // Fixed along inertial X: rotating components (F cos ω t, −F sin ω t).
        forcing.omega = rotor_sim::omega_of_hz(a.spin);
        forcing.u_cos[ix] = f;
        forcing.u_sin[iy] = -f;
    }
    let resp = sys
        .simulate(&x0, &forcing, dt, steps)
        .map_err(|e| anyhow!("{e}"))?;
    // Reported positions, linearized about the equilibrium.
    let len = info.report_len();
    let (mut p0, mut jac) = (vec![0.0; len], vec![0.0; len * n]);
    l.model.report(
        &eq.q,
        rotor_sim::omega_of_hz(a.spin),
        &l.params,
        &mut p0,
        &mut jac,
    );
    let vectors = vector_reports(info);
    let w = rotor_sim::omega_of_hz(a.spin);
    let mut out = String::from("t");
    for c in &info.coordinates {
        let _ = write!(out, ",d{c}");
    }
    for (nm, _) in &vectors {
        let _ = write!(out, ",{nm}_x',{nm}_y',{nm}_X,{nm}_Y");
    }
    out.push('\n');
    let mut orbit: Vec<Vec<(f64, f64)>> = vec![Vec::new(); vectors.len()];
    let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); vectors.len()];
    for (t, x) in resp.t.iter().zip(&resp.x) {
        let _ = write!(out, "{t}");
        for j in 0..n {
            let _ = write!(out, ",{}", x[2 * j]);
        }
        for (k, (_, o)) in vectors.iter().enumerate() {
            let pos =
                |c: usize| p0[o + c] + (0..n).map(|j| jac[(o + c) * n + j] * x[2 * j]).sum::<f64>();
            let (xr, yr) = (pos(0), pos(1));
            let (c, s) = ((w * t).cos(), (w * t).sin());
            let (xi, yi) = (xr * c - yr * s, xr * s + yr * c);
            let _ = write!(out, ",{xr},{yr},{xi},{yi}");
            orbit[k].push((xr, yr));
            series[k].push((*t, xr.hypot(yr)));
        }
        out.push('\n');
    }
    let csv_file = staged(csv, "--csv", out.as_bytes())?;
    let labels: Vec<String> = vectors.iter().map(|(nm, _)| nm.clone()).collect();
    let orbit_series: Vec<plot::Series> = labels
        .iter()
        .zip(orbit)
        .map(|(nm, pts)| plot::Series {
            label: format!("{nm} (x', y')"),
            points: pts,
        })
        .collect();
    let title = format!(
        "{}: orbit in the rotating frame at ν_s = {} Hz",
        info.name, a.spin
    );
    plot::line_plot(
        plot_path,
        "--plot",
        &title,
        "x' (cm)",
        "y' (cm)",
        &orbit_series,
        false,
    )?;
    let time_path = with_suffix(plot_path, "-time");
    let time_series: Vec<plot::Series> = labels
        .iter()
        .zip(series)
        .map(|(nm, pts)| plot::Series {
            label: format!("|{nm}| from the axis"),
            points: pts,
        })
        .collect();
    let title = format!(
        "{}: distance from the spin axis, ν_s = {} Hz",
        info.name, a.spin
    );
    plot::line_plot(
        &time_path,
        "--plot",
        &title,
        "time (s)",
        "distance (cm)",
        &time_series,
        false,
    )?;
    csv_file.commit()?;
    eprintln!(
        "wrote {}, {} and {} ({} steps of {dt} s)",
        csv.display(),
        plot_path.display(),
        time_path.display(),
        steps
    );
    Ok(())
}

/// `dir/name.png` → `dir/name-time.png`.
fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = p
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    p.with_file_name(format!("{stem}{suffix}{ext}"))
}

/// The vector reports of a model with their offsets in the flat report output.
fn vector_reports(info: &rotor_sim::ModelInfo) -> Vec<(String, usize)> {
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
