//! `rotor cmrr`: the common-mode rejection over a spin sweep (the Part II
//! picture, docs/physics.md §9): at each spin, how much of a common-mode
//! input reaches the output, relative to a differential one, at the
//! rotating-frame frequency of a signal fixed in the non-rotating frame.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use rotor_sim::Num;
use rotor_sim::PointFailure;
use serde_json::{Value, json};

use crate::csv;
use crate::forced::{Files, cmrr_setup, complex, complex_header, push_complex};
use crate::load::{ModelArgs, hint_for, load};
use crate::output::Outputs;
use crate::plot::LinePlot;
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
        allow_negative_numbers = true,
        conflicts_with_all = ["from", "to", "points"]
    )]
    pub spins: Option<Vec<f64>>,
    /// The rotating-frame frequency (Hz) of the comparison; default: f = ν_s at each
    /// spin (a signal fixed in the non-rotating frame).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_negative_numbers = true)]
    pub f_rot: Option<f64>,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
    /// CSV output: spin_hz, cmrr, then |H|, phase, Re, Im of each input's x and y response.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Plot (.png or .svg): CMRR against spin (log), the spins where a mode crosses f marked.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Fail, writing nothing, if any spin fails (by default such spins are reported
    /// and left out).
    #[arg(long)]
    pub strict: bool,
}

/// The refined minima are located to this (Hz).
const MINIMUM_TOL_HZ: f64 = 1e-6;

pub fn run(a: CmrrArgs) -> Result<()> {
    let l = load(&a.model)?;
    let info = l.model.info();
    let spins = spins_of(&a)?;
    if let Some(f) = a.f_rot.filter(|f| !(f.is_finite() && *f >= 0.0)) {
        bail!(
            "--f-rot {}: the frequency must be finite and ≥ 0 Hz",
            Num(f)
        );
    }
    let mut outputs = Outputs::new();
    let files = Files::plan(&mut outputs, a.csv.as_deref(), a.plot.as_deref())?;
    let setup = cmrr_setup(info, &a.common, &a.differential, &a.output, a.f_rot)?;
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
        rotor_sim::cmrr_minima(l.model.as_ref(), &l.params, &setup, &sweep, MINIMUM_TOL_HZ)
    };
    let found: Vec<&rotor_sim::CmrrPoint> = minima.iter().flatten().collect();
    for skipped in minima.iter().filter_map(|m| m.as_ref().err()) {
        eprintln!(
            "note: the CMRR's lowest grid point between {} and {} Hz is not a smooth minimum: {}",
            skipped.between.0, skipped.between.1, skipped.reason
        );
    }
    let ok: Vec<&rotor_sim::CmrrPoint> = sweep.iter().flatten().collect();
    if a.json {
        let points: Vec<Value> = ok
            .iter()
            .map(|p| {
                json!({"spin_hz": p.spin_hz, "cmrr": p.cmrr,
                       "common": p.common.iter().map(|z| complex(*z)).collect::<Vec<_>>(),
                       "differential": p.differential.iter().map(|z| complex(*z)).collect::<Vec<_>>()})
            })
            .collect();
        let obj = json!({
            "model": info.name, "output": a.output, "points": points,
            "minima": found.iter().map(|m| m.spin_hz).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&obj)?);
    }
    if let Some(id) = files.csv {
        outputs.stage(id, table(&sweep, &spins).as_bytes())?;
    }
    if let Some((id, format)) = files.plot {
        let crossings = mode_crossings(&l, &spins, a.f_rot);
        let fig = figure(&a, &info.name, &ok, &found, crossings);
        outputs.stage(id, &fig.render(format)?)?;
    }
    if !a.json && !files.named() {
        println!(
            "{} ({}): CMRR of {} for {} against {}",
            info.name, l.source, a.output, a.common, a.differential
        );
        println!("{:>14} {:>14}", "ν_s (Hz)", "CMRR");
        for p in &ok {
            println!("{:>14.9} {:>14.6e}", p.spin_hz, p.cmrr);
        }
    }
    outputs.commit()?;
    if !a.json {
        for m in &found {
            println!("minimum: ν_s = {:.9} Hz, CMRR = {:.6e}", m.spin_hz, m.cmrr);
        }
        files.note_written();
    }
    Ok(())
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

/// The CSV: `spin_hz`, `cmrr`, then each input's x and y response as |H|,
/// phase, Re, Im; a failed spin is a row of NaN (the warning names it).
fn table(sweep: &[Result<rotor_sim::CmrrPoint, rotor_sim::SimError>], spins: &[f64]) -> String {
    let mut out = format!(
        "spin_hz,cmrr,{},{},{},{}\n",
        complex_header("common_x"),
        complex_header("common_y"),
        complex_header("differential_x"),
        complex_header("differential_y")
    );
    for (r, spin) in sweep.iter().zip(spins) {
        csv::push(&mut out, *spin);
        match r {
            Ok(p) => {
                csv::push_fields(&mut out, [p.cmrr]);
                for z in p.common.iter().chain(&p.differential) {
                    push_complex(&mut out, *z);
                }
            }
            // A failed spin is a row of NaN (the warning names it).
            Err(_) => csv::push_fields(&mut out, [f64::NAN; 17]),
        }
        out.push('\n');
    }
    out
}

/// The CMRR against spin (log scale), the spins where a mode resonates at
/// the comparison frequency marked, and the refined minima as dots.
fn figure(
    a: &CmrrArgs,
    model: &str,
    ok: &[&rotor_sim::CmrrPoint],
    found: &[&rotor_sim::CmrrPoint],
    crossings: Vec<f64>,
) -> LinePlot {
    let what = match a.f_rot {
        Some(f) => format!("f = {} Hz", Num(f)),
        None => "f = ν_s".to_string(),
    };
    let mut fig = LinePlot::new(
        format!(
            "{}: common-mode rejection |{} / {}| at {what} ({} / {})",
            model, a.output, a.output, a.common, a.differential
        ),
        "spin frequency ν_s (Hz)",
        "CMRR = ‖H_common‖ / ‖H_differential‖",
    )
    .log_y();
    fig.series(
        "CMRR".into(),
        ok.iter().map(|p| (p.spin_hz, p.cmrr)).collect(),
    );
    fig.markers(format!("a mode at {what}"), crossings);
    if !found.is_empty() {
        fig.dots(
            "refined minima".into(),
            found.iter().map(|m| (m.spin_hz, m.cmrr)).collect(),
        );
    }
    fig
}

/// The spins where a mode's rotating-frame frequency crosses the comparison
/// frequency (`f_rot`, or ν_s itself): there the response resonates.
fn mode_crossings(l: &crate::load::Loaded, spins: &[f64], f_rot: Option<f64>) -> Vec<f64> {
    let opts = rotor_sim::CampbellOptions::default();
    let start = &l.model.info().initial_guess;
    let c = rotor_sim::campbell(l.model.as_ref(), &l.params, spins, start, &opts);
    let mut out = Vec::new();
    for m in &c.modes {
        // ν_rot = ν − ν_s; a resonance where |ν_rot| = f.
        let gap = |k: usize| {
            let f = f_rot.unwrap_or(c.spins_hz[k]);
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
