//! `rotor cmrr`: the common-mode rejection over a spin sweep (the Part II
//! picture, docs/physics.md §9): at each spin, how much of a common-mode
//! input reaches the output, relative to a differential one, for a signal
//! fixed in the laboratory (by default) or fixed in the rotor.

use std::io::{self, Write};

use anyhow::{Result, bail};
use clap::Args;
use rotor_sim::{CmrrPoint, CmrrSignal, Num, PointFailure, SimError};
use serde_json::{Value, json};

use crate::args::{FileArgs, Files, JsonOption, NoNpz};
use crate::csv;
use crate::forced::{SignalArg, cmrr_setup, complex, complex_header, push_complex};
use crate::load::{Loaded, ModelArgs, hint_for, load};
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot::{Format, LinePlot};
use crate::report::{Figure, Report, Table, emit};
use crate::sweep::{SweepArgs, check_failures};

#[derive(Debug, Args)]
pub struct CmrrArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The common-mode input (e.g. `a_x`).
    #[arg(long, value_name = "NAME")]
    pub common: String,
    /// The differential input (e.g. `d_x`).
    #[arg(long, value_name = "NAME")]
    pub differential: String,
    /// The output: a vector report; the norms run over its x and y components.
    #[arg(long, value_name = "REPORT")]
    pub output: String,
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// Explicit spins instead of the sweep: `--spins 0.5,1,2` (Hz).
    #[arg(
        long,
        value_name = "S1,S2,…",
        value_delimiter = ',',
        value_parser = crate::cli::number,
        allow_hyphen_values = true,
        conflicts_with_all = ["from", "to", "points"]
    )]
    pub spins: Option<Vec<f64>>,
    /// Where the signal is fixed: `lab` (a terrain tilt, an EP signal of a fixed
    /// source: each input is driven with its Y' twin) or `rotor` (the X' inputs alone).
    #[arg(long, value_enum, default_value_t = SignalArg::Lab)]
    pub signal: SignalArg,
    /// With --signal lab: the signal's frequency in the laboratory (Hz; default 0,
    /// static). It reaches the rotating frame at ν_s + f_lab and |ν_s − f_lab|.
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub f_lab: Option<f64>,
    /// With --signal rotor: the rotating-frame frequency (Hz) of the comparison;
    /// default f = ν_s at each spin.
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub f_rot: Option<f64>,
    #[command(flatten)]
    pub stdout: JsonOption,
    #[command(flatten)]
    pub files: FileArgs<CmrrFiles>,
    /// Fail, writing nothing, if any spin fails (by default such spins are reported
    /// and left out).
    #[arg(long)]
    pub strict: bool,
}

/// cmrr's files: the rejection and the phasors at each spin, and its
/// plot; written only when named.
#[derive(Debug)]
pub struct CmrrFiles;

impl Files for CmrrFiles {
    const CSV_HELP: &'static str = "CSV output: spin_hz, cmrr, then |H|, phase, Re, Im of each \
        input's x and y response (with --f-lab > 0: f_hz and these for each of the two lines, \
        `upper_`, `lower_`)";
    const PLOT_HELP: &'static str = "Plot (.png or .svg): CMRR against spin (log), the spins \
        where a mode crosses the signal's rotating-frame frequency marked";
    type Npz = NoNpz;
}

/// The refined minima are located to this (Hz).
const MINIMUM_TOL_HZ: f64 = 1e-6;

pub fn run(a: CmrrArgs) -> Result<()> {
    let l = load(&a.model)?;
    let info = l.model.info();
    let spins = spins_of(&a)?;
    let f_hz = signal_frequency(&a)?;
    let request = a.files.request(Outputs::new(), a.stdout.json)?;
    let setup = cmrr_setup(info, &a.common, &a.differential, &a.output, a.signal, f_hz)?;
    let sweep = rotor_sim::cmrr_sweep(l.model.as_ref(), &l.params, &setup, &spins);
    let failures: Vec<PointFailure> = sweep
        .iter()
        .zip(&spins)
        .filter_map(|(r, &spin_hz)| {
            r.as_ref().err().map(|e| PointFailure {
                spin_hz,
                message: e.to_string(),
                error: e.clone(),
            })
        })
        .collect();
    check_failures(&failures, spins.len(), a.strict, true, |e| hint_for(&l, e))?;
    let minima = if a.spins.is_some() {
        Vec::new()
    } else {
        smooth_minima(&l, &setup, &sweep)
    };
    let crossings = if request.draws(Figure::Plot) {
        mode_crossings(&l, &spins, &setup.signal)
    } else {
        Vec::new()
    };
    let report = CmrrReport {
        loaded: &l,
        common: &a.common,
        differential: &a.differential,
        output: &a.output,
        signal: setup.signal,
        spins,
        sweep,
        minima,
        crossings,
    };
    emit(&report, request)
}

/// The sweep's refined minima, where they are smooth; a note on stderr for
/// each lowest grid point that is not (at a critical speed).
fn smooth_minima(
    l: &Loaded,
    setup: &rotor_sim::CmrrSetup,
    sweep: &[Result<CmrrPoint, SimError>],
) -> Vec<CmrrPoint> {
    let minima = rotor_sim::cmrr_minima(l.model.as_ref(), &l.params, setup, sweep, MINIMUM_TOL_HZ);
    minima
        .into_iter()
        .filter_map(|m| {
            m.map_err(|skipped| {
                eprintln!(
                    "note: the CMRR's lowest grid point between {} and {} Hz is not a smooth \
                     minimum: {}",
                    skipped.between.0, skipped.between.1, skipped.reason
                )
            })
            .ok()
        })
        .collect()
}

/// The common-mode rejection over a sweep of spins.
pub struct CmrrReport<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The common-mode input.
    pub common: &'a str,
    /// The differential input.
    pub differential: &'a str,
    /// The output (a vector report).
    pub output: &'a str,
    /// The signal the rejection is taken for.
    pub signal: CmrrSignal,
    /// The spins (Hz).
    pub spins: Vec<f64>,
    /// The rejection at each spin, or why it failed there.
    pub sweep: Vec<Result<CmrrPoint, SimError>>,
    /// The refined minima (smooth ones only), in spin order.
    pub minima: Vec<CmrrPoint>,
    /// The spins where a mode crosses the signal's rotating-frame
    /// frequency (found only for the plot, which marks them).
    pub crossings: Vec<f64>,
}

impl CmrrReport<'_> {
    /// The spins where the rejection was found.
    fn ok(&self) -> impl Iterator<Item = &CmrrPoint> {
        self.sweep.iter().flatten()
    }
}

impl Report for CmrrReport<'_> {
    fn json(&self) -> Value {
        let signal = &self.signal;
        json!({
            "model": self.loaded.model.info().name, "output": self.output, "common": self.common,
            "differential": self.differential, "signal": signal.name(),
            "f_lab_hz": match *signal { CmrrSignal::Lab { f_lab_hz, .. } => Some(f_lab_hz), _ => None },
            "f_rot_hz": match *signal { CmrrSignal::Rotor { f_rot_hz } => f_rot_hz, _ => None },
            "points": self.ok().map(point_json).collect::<Vec<_>>(),
            "minima": self.minima.iter().map(|m| m.spin_hz).collect::<Vec<_>>(),
        })
    }

    fn table(&self, _: Table, file: &mut Staged<'_>) -> io::Result<()> {
        file.write_all(table(&self.sweep, &self.spins, &self.signal).as_bytes())
    }

    fn figure(&self, _: Figure, format: Format) -> anyhow::Result<Vec<u8>> {
        figure(self).render(format)
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let info = self.loaded.model.info();
        writeln!(
            out,
            "{} ({}): CMRR of {} for {} against {}, {}",
            info.name,
            self.loaded.source,
            self.output,
            self.common,
            self.differential,
            signal_words(&self.signal)
        )?;
        writeln!(out, "{:>14} {:>14}", "ν_s (Hz)", "CMRR")?;
        for p in self.ok() {
            writeln!(out, "{:>14.9} {:>14.6e}", p.spin_hz, p.cmrr)?;
        }
        Ok(())
    }

    fn closing(&self, out: &mut dyn Write) -> io::Result<()> {
        for m in &self.minima {
            writeln!(
                out,
                "minimum: ν_s = {:.9} Hz, CMRR = {:.6e}",
                m.spin_hz, m.cmrr
            )?;
        }
        Ok(())
    }
}

/// The spins of `--spins`, or of the sweep options.
fn spins_of(a: &CmrrArgs) -> Result<Vec<f64>> {
    Ok(match &a.spins {
        Some(list) => {
            if list.is_empty() || list.len() > crate::sweep::MAX_POINTS {
                bail!("--spins: give 1 to {} spins", crate::sweep::MAX_POINTS);
            }
            if let Some(s) = list.iter().find(|s| !s.is_finite()) {
                bail!("--spins {}: spins must be finite (Hz)", Num(*s));
            }
            list.clone()
        }
        None => a.sweep.spins()?,
    })
}

/// `--f-lab` or `--f-rot`, each checked and only with its signal.
fn signal_frequency(a: &CmrrArgs) -> Result<Option<f64>> {
    let (given, wrong) = match a.signal {
        SignalArg::Lab => (("--f-lab", a.f_lab), ("--f-rot", a.f_rot)),
        SignalArg::Rotor => (("--f-rot", a.f_rot), ("--f-lab", a.f_lab)),
    };
    if let (opt, Some(f)) = wrong {
        let (this, valid) = match a.signal {
            SignalArg::Lab => ("lab", "--signal rotor (a signal fixed in the rotor)"),
            SignalArg::Rotor => ("rotor", "--signal lab (a signal fixed in the laboratory)"),
        };
        bail!(
            "{opt} {}: not with --signal {this}; {opt} goes with {valid}",
            Num(f)
        );
    }
    let (opt, f) = given;
    if let Some(f) = f.filter(|f| !(f.is_finite() && *f >= 0.0)) {
        bail!("{opt} {}: the frequency must be finite and ≥ 0 Hz", Num(f));
    }
    Ok(f)
}

/// The signal in words, for the table's title and the plot's.
fn signal_words(signal: &CmrrSignal) -> String {
    match *signal {
        CmrrSignal::Lab { f_lab_hz: 0.0, .. } => {
            "a static signal fixed in the lab (f = ν_s)".to_string()
        }
        CmrrSignal::Lab { f_lab_hz, .. } => format!(
            "a lab signal at {} Hz (f = ν_s ± {} Hz)",
            Num(f_lab_hz),
            Num(f_lab_hz)
        ),
        CmrrSignal::Rotor { f_rot_hz: None } => "a signal fixed in the rotor at f = ν_s".into(),
        CmrrSignal::Rotor { f_rot_hz: Some(f) } => {
            format!("a signal fixed in the rotor at f = {} Hz", Num(f))
        }
    }
}

/// One point in JSON: the spin, the rejection and each line's phasors (a
/// one-line signal's also as `common` and `differential`).
fn point_json(p: &CmrrPoint) -> Value {
    let phasors = |v: &[rotor_sim::c64]| v.iter().map(|z| complex(*z)).collect::<Vec<_>>();
    let lines: Vec<Value> = p
        .lines
        .iter()
        .map(|l| json!({"f_hz": l.f_hz, "common": phasors(&l.common), "differential": phasors(&l.differential)}))
        .collect();
    let mut obj = json!({"spin_hz": p.spin_hz, "cmrr": p.cmrr, "lines": lines});
    if let [line] = p.lines.as_slice() {
        obj["common"] = json!(phasors(&line.common));
        obj["differential"] = json!(phasors(&line.differential));
    }
    obj
}

/// The CSV: `spin_hz`, `cmrr`, then each input's x and y response as |H|,
/// phase, Re, Im; for a harmonic lab signal, `f_hz` and these for each of
/// its two lines (`upper_`, `lower_`). A failed spin is a row of NaN (the
/// warning names it).
fn table(sweep: &[Result<CmrrPoint, SimError>], spins: &[f64], signal: &CmrrSignal) -> String {
    let two = matches!(*signal, CmrrSignal::Lab { f_lab_hz, .. } if f_lab_hz > 0.0);
    let prefixes: &[&str] = if two { &["upper_", "lower_"] } else { &[""] };
    let mut out = String::from("spin_hz,cmrr");
    for pre in prefixes {
        if two {
            out.push_str(&format!(",{pre}f_hz"));
        }
        for part in ["common_x", "common_y", "differential_x", "differential_y"] {
            out.push(',');
            out.push_str(&complex_header(&format!("{pre}{part}")));
        }
    }
    out.push('\n');
    let fields = 1 + prefixes.len() * (16 + usize::from(two));
    for (r, spin) in sweep.iter().zip(spins) {
        csv::push(&mut out, *spin);
        match r {
            Ok(p) => {
                csv::push_fields(&mut out, [p.cmrr]);
                for line in &p.lines {
                    if two {
                        csv::push_fields(&mut out, [line.f_hz]);
                    }
                    for z in line.common.iter().chain(&line.differential) {
                        push_complex(&mut out, *z);
                    }
                }
            }
            // A failed spin is a row of NaN (the warning names it).
            Err(_) => csv::push_fields(&mut out, std::iter::repeat_n(f64::NAN, fields)),
        }
        out.push('\n');
    }
    out
}

/// The CMRR against spin (log scale), the spins where a mode resonates at
/// the comparison frequency marked, and the refined minima as dots.
fn figure(r: &CmrrReport) -> LinePlot {
    let mut fig = LinePlot::new(
        format!(
            "{}: common-mode rejection of {} for {} / {}, {}",
            r.loaded.model.info().name,
            r.output,
            r.common,
            r.differential,
            signal_words(&r.signal)
        ),
        "spin frequency ν_s (Hz)",
        "CMRR = ‖H_common‖ / ‖H_differential‖",
    )
    .log_y();
    fig.series("CMRR".into(), r.ok().map(|p| (p.spin_hz, p.cmrr)).collect());
    fig.markers(
        "a mode at the signal's rotating-frame frequency".into(),
        r.crossings.clone(),
    );
    if !r.minima.is_empty() {
        fig.dots(
            "refined minima".into(),
            r.minima.iter().map(|m| (m.spin_hz, m.cmrr)).collect(),
        );
    }
    fig
}

/// The spins where a mode's rotating-frame frequency crosses one of the
/// signal's: there the response resonates.
fn mode_crossings(l: &crate::load::Loaded, spins: &[f64], signal: &CmrrSignal) -> Vec<f64> {
    let opts = rotor_sim::CampbellOptions::default();
    let start = &l.model.info().initial_guess;
    let c = rotor_sim::campbell(l.model.as_ref(), &l.params, spins, start, &opts);
    let mut out = Vec::new();
    let lines = signal.lines(0.0).len();
    for (m, line) in c.modes.iter().flat_map(|m| (0..lines).map(move |j| (m, j))) {
        // ν_rot = ν − ν_s; a resonance where |ν_rot| = f.
        let gap = |k: usize| {
            let f = signal.lines(c.spins_hz[k])[line].0.abs();
            (m.freq_hz[k] - c.spins_hz[k]).abs() - f
        };
        for k in 1..c.spins_hz.len() {
            let (g0, g1) = (gap(k - 1), gap(k));
            if g0.is_finite() && g1.is_finite() && g0 * g1 < 0.0 {
                let t = g0 / (g0 - g1);
                out.push(c.spins_hz[k - 1] + t * (c.spins_hz[k] - c.spins_hz[k - 1]));
            }
        }
    }
    out.sort_by(f64::total_cmp);
    out
}
