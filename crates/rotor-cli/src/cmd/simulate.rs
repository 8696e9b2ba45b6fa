//! `rotor simulate`: the linear time response at constant spin (exact
//! propagator exp(A Δt)) from an offset or an impulse, or under a force.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::{ModelInfo, Num, Response};

use crate::args::{FileArgs, Files, NoNpz};
use crate::csv;
use crate::load::{ModelArgs, equilibrium_at, hint_for, load, vector_reports};
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot;
use crate::report::{Figure, Report, Request, Table, emit};

#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    /// Length of the run (s).
    #[arg(value_parser = crate::cli::number, long, value_name = "S", allow_hyphen_values = true)]
    pub duration: f64,
    /// Output step (s); default duration/2000.
    #[arg(value_parser = crate::cli::number, long, value_name = "S", allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Initial offset of a coordinate from the equilibrium (repeatable), e.g. `theta_i=1e-5`.
    #[arg(long, value_name = "COORD=VALUE")]
    pub offset: Vec<String>,
    /// Initial value of a coordinate itself (repeatable), e.g. `theta=0` to start hanging straight.
    #[arg(long = "at", value_name = "COORD=VALUE")]
    pub at: Vec<String>,
    /// Initial rate of a coordinate (an impulse), e.g. `dtheta=1e-4`.
    #[arg(long, value_name = "RATE=VALUE")]
    pub impulse: Vec<String>,
    /// Constant input: a parameter (e.g. a force amplitude) stepped by VALUE at t = 0.
    #[arg(long, value_name = "PARAM=VALUE")]
    pub force: Vec<String>,
    /// A force of magnitude F fixed in the non-rotating frame along X, given by
    /// the parameters of its rotating-frame components: `F_x,F_y=1e-3`.
    #[arg(long, value_name = "PX,PY=F")]
    pub inertial_force: Option<String>,
    #[command(flatten)]
    pub files: FileArgs<SimulateFiles>,
}

/// simulate's files: the trajectory as a table, and its orbit and time
/// series plots, written by default (they are what the command computes).
#[derive(Debug)]
pub struct SimulateFiles;

impl Files for SimulateFiles {
    const CSV_HELP: &'static str = "CSV output: t, each coordinate's deviation, each vector \
        report in the rotating (x', y') and non-rotating (X, Y) frames";
    const PLOT_HELP: &'static str = "Orbit plot (rotating frame X'–Y', .png or .svg, or \
        `none`); the time series go to FILE-time.png/.svg";
    const CSV: Option<&'static str> = Some("simulate.csv");
    const PLOT: Option<&'static str> = Some("simulate.png");
    type Npz = NoNpz;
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

pub fn run(a: SimulateArgs) -> Result<()> {
    let l = load(&a.model)?;
    crate::load::note_viscous_equivalent(l.model.info());
    let info = l.model.info();
    let n = info.n();
    if !a.spin.is_finite() {
        bail!("--spin {}: the spin must be a finite number of Hz", a.spin);
    }
    let (dt, steps) = time_grid(&a)?;
    let plot_path = a.files.plot();
    let time_path = plot_path.map(|p| with_suffix(p, "-time"));
    let mut outputs = Outputs::new();
    let planned = a.files.plan(&mut outputs, a.files.csv())?;
    let time = match (planned.plot, time_path.as_deref()) {
        (Some((_, format)), Some(time)) => {
            Some((outputs.plan(time, "--plot (its time series)")?, format))
        }
        _ => None,
    };
    let eq = equilibrium_at(&l, a.spin)?;
    let sys = rotor_sim::linear_system(
        l.model.as_ref(),
        &eq.q,
        a.spin,
        &l.params,
        &Default::default(),
    )
    .map_err(|e| anyhow!("{e}{}", hint_for(&l, &e)))?;
    let x0 = initial_state(&a, info, &eq.q)?;
    let forcing = forcing_of(&a, info)?;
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
    let request = Request::new(outputs, false)
        .table(planned.csv, Table::Csv, a.files.csv())
        .figure(planned.plot, Figure::Plot, plot_path)
        .figure(time, Figure::TimeSeries, time_path.as_deref());
    let report = Trajectory {
        info,
        spin_hz: a.spin,
        dt,
        steps,
        vectors: vector_reports(info),
        report_at_rest: p0,
        report_jacobian: jac,
        response: resp,
    };
    emit(&report, request)
}

/// A linear time response: the state at each step, and what the reports
/// are along it.
pub struct Trajectory<'a> {
    /// The model's description.
    pub info: &'a ModelInfo,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The step (s).
    pub dt: f64,
    /// The number of steps.
    pub steps: usize,
    /// The vector reports (name and offset among the reports).
    pub vectors: Vec<(String, usize)>,
    /// The reports' values at the equilibrium.
    pub report_at_rest: Vec<f64>,
    /// The reports' Jacobian there (reports × coordinates, row-major).
    pub report_jacobian: Vec<f64>,
    /// The deviation from the equilibrium at each time.
    pub response: Response,
}

impl Trajectory<'_> {
    /// The vector report at `offset` in the rotating frame, linearized
    /// about the equilibrium, for the state `x`.
    fn position(&self, offset: usize, x: &[f64]) -> (f64, f64) {
        let (p0, jac, n) = (&self.report_at_rest, &self.report_jacobian, self.info.n());
        let pos = |c: usize| {
            p0[offset + c]
                + (0..n)
                    .map(|j| jac[(offset + c) * n + j] * x[2 * j])
                    .sum::<f64>()
        };
        (pos(0), pos(1))
    }
}

impl Report for Trajectory<'_> {
    fn table(&self, _: Table, file: &mut Staged<'_>) -> io::Result<()> {
        let (info, n, w) = (
            self.info,
            self.info.n(),
            rotor_sim::omega_of_hz(self.spin_hz),
        );
        let mut out = csv::Chunked::new(file);
        let text = out.text();
        text.push('t');
        for c in &info.coordinates {
            text.push_str(&format!(",d{c}"));
        }
        for (nm, _) in &self.vectors {
            text.push_str(&format!(",{nm}_x',{nm}_y',{nm}_X,{nm}_Y"));
        }
        out.end_row()?;
        for (t, x) in self.response.t.iter().zip(&self.response.x) {
            let text = out.text();
            csv::push(text, *t);
            csv::push_fields(text, (0..n).map(|j| x[2 * j]));
            for (_, o) in &self.vectors {
                let (xr, yr) = self.position(*o, x);
                let (c, s) = ((w * t).cos(), (w * t).sin());
                let (xi, yi) = (xr * c - yr * s, xr * s + yr * c);
                csv::push_fields(text, [xr, yr, xi, yi]);
            }
            out.end_row()?;
        }
        out.finish()
    }

    fn figure(&self, which: Figure, format: plot::Format) -> Result<Vec<u8>> {
        let (name, spin) = (&self.info.name, Num(self.spin_hz));
        let mut fig = match which {
            Figure::Plot => plot::LinePlot::new(
                format!("{name}: orbit in the rotating frame at ν_s = {spin} Hz"),
                "x' (cm)",
                "y' (cm)",
            ),
            Figure::TimeSeries => plot::LinePlot::new(
                format!("{name}: distance from the spin axis, ν_s = {spin} Hz"),
                "time (s)",
                "distance (cm)",
            ),
        };
        let (t, xs) = (&self.response.t, &self.response.x);
        for (nm, o) in &self.vectors {
            let at = xs.iter().map(|x| self.position(*o, x));
            match which {
                Figure::Plot => fig.series(format!("{nm} (x', y')"), at.collect()),
                Figure::TimeSeries => fig.series(
                    format!("|{nm}| from the axis"),
                    t.iter()
                        .zip(at)
                        .map(|(t, (x, y))| (*t, x.hypot(y)))
                        .collect(),
                ),
            }
        }
        fig.render(format)
    }

    fn written(&self, names: &str, _out: &mut dyn Write) -> io::Result<()> {
        let steps = if self.steps == 1 {
            "1 step".to_string()
        } else {
            format!("{} steps", self.steps)
        };
        eprintln!("wrote {names} ({steps} of {} s)", Num(self.dt));
        Ok(())
    }
}

/// The most time steps of a run.
const MAX_STEPS: usize = 5_000_000;

/// The time step and the number of steps of `--duration` and `--dt`.
fn time_grid(a: &SimulateArgs) -> Result<(f64, usize)> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        bail!(
            "--duration {}: must be a positive number of seconds",
            Num(a.duration)
        );
    }
    let dt = a.dt.unwrap_or(a.duration / 2000.0);
    if !(dt.is_finite() && dt > 0.0) {
        bail!("--dt {}: must be a positive number of seconds", Num(dt));
    }
    if dt > a.duration {
        bail!(
            "--dt {} --duration {}: the step is longer than the run",
            Num(dt),
            Num(a.duration)
        );
    }
    // Counted in f64, so that a count past the integers is not saturated
    // into a number of steps.
    let steps = (a.duration / dt).round();
    if !(steps >= 1.0 && steps <= MAX_STEPS as f64) {
        let count = if steps.is_finite() {
            format!("{} steps", Num(steps))
        } else {
            "more steps than a number can hold".to_string()
        };
        bail!(
            "--duration {} --dt {}: {count}, more than the {MAX_STEPS} a run may take; give a \
             longer --dt or a shorter --duration (at most {MAX_STEPS} steps of --dt)",
            Num(a.duration),
            Num(dt),
        );
    }
    let steps = steps as usize;
    Ok((dt, steps))
}

/// The start, as a deviation from the equilibrium `q0`: `--offset`, `--at`
/// and `--impulse`.
fn initial_state(a: &SimulateArgs, info: &ModelInfo, q0: &[f64]) -> Result<Vec<f64>> {
    let n = info.n();
    let mut x0 = vec![0.0; 2 * n];
    // Which option gave each state component, so that none is given twice.
    let mut given: Vec<Option<String>> = vec![None; 2 * n];
    let mut give = |k: usize, opt: &str, s: &str| -> Result<()> {
        if let Some(first) = &given[k] {
            bail!("{opt} {s}: {first} gives that start already; give each once");
        }
        given[k] = Some(format!("{opt} {s}"));
        Ok(())
    };
    for s in &a.offset {
        let (c, v) = name_value("--offset", s)?;
        let j = index_of("--offset", s, c, &info.coordinates, "coordinate")?;
        give(2 * j, "--offset", s)?;
        x0[2 * j] = v;
    }
    for s in &a.at {
        let (c, v) = name_value("--at", s)?;
        let j = index_of("--at", s, c, &info.coordinates, "coordinate")?;
        give(2 * j, "--at", s)?;
        x0[2 * j] = v - q0[j];
    }
    for s in &a.impulse {
        let (c, v) = name_value("--impulse", s)?;
        let j = index_of("--impulse", s, c, &info.rates, "rate")?;
        give(2 * j + 1, "--impulse", s)?;
        x0[2 * j + 1] = v;
    }
    Ok(x0)
}

/// The forcing of `--force` (fixed in the rotating frame) or
/// `--inertial-force` (fixed along inertial X).
fn forcing_of(a: &SimulateArgs, info: &ModelInfo) -> Result<rotor_sim::Forcing> {
    let np = info.params.len();
    let pnames: Vec<String> = info.params.iter().map(|p| p.name.clone()).collect();
    let mut forcing = rotor_sim::Forcing::none(np);
    for s in &a.force {
        let (p, v) = name_value("--force", s)?;
        let k = index_of("--force", s, p, &pnames, "parameter")?;
        if forcing.u_cos[k] != 0.0 {
            bail!("--force {s}: {p} is stepped by another --force already; give it once");
        }
        forcing.u_cos[k] = v;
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
        if ix == iy {
            bail!(
                "--inertial-force {s}: PX and PY must be two parameters (the x' and y' components)"
            );
        }
        // Fixed along inertial X: rotating components (F cos ω t, −F sin ω t).
        forcing.omega = rotor_sim::omega_of_hz(a.spin);
        forcing.u_cos[ix] = f;
        forcing.u_sin[iy] = -f;
    }
    Ok(forcing)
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
