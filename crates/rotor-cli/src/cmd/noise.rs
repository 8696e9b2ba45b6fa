//! `rotor noise`: the thermal noise of one output component at one spin by
//! fluctuation–dissipation, split by damping source (docs/physics.md §9),
//! optionally referred to an input (the sensitivity floor).

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::forced::Workspace;
use serde_json::{Map, Value, json};

use crate::csv;
use crate::forced::{Files, FreqArgs, mode_freqs, note_if_unstable, plant_at, plant_modes};
use crate::load::{ModelArgs, load};
use crate::output::Outputs;
use crate::plot::LinePlot;

#[derive(Debug, Args)]
pub struct NoiseArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_negative_numbers = true)]
    pub spin: f64,
    /// The output: a report.
    #[arg(long, value_name = "REPORT")]
    pub output: String,
    /// The output's component (x, y or z of a vector report).
    #[arg(long, value_name = "C", default_value = "x")]
    pub component: String,
    /// Temperature (K).
    #[arg(
        value_parser = crate::cli::number,
        long,
        value_name = "K",
        default_value_t = 300.0,
        allow_negative_numbers = true
    )]
    pub temperature: f64,
    #[command(flatten)]
    pub freqs: FreqArgs,
    /// Also give the noise referred to this input (e.g. `d_x`): the input's amplitude
    /// spectral density that would read the same (the sensitivity floor).
    #[arg(long, value_name = "NAME")]
    pub refer_to: Option<String>,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
    /// CSV output: f_hz, psd, asd, each source's psd (and the referred asd).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Plot (.png or .svg): ASD against f (log–log), the total and each source.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

pub fn run(a: NoiseArgs) -> Result<()> {
    let l = load(&a.model)?;
    let info = l.model.info();
    let freqs = a.freqs.freqs()?;
    if !(a.temperature.is_finite() && a.temperature >= 0.0) {
        bail!(
            "--temperature {}: give a finite temperature ≥ 0 K",
            csv::short(a.temperature)
        );
    }
    let mut outputs = Outputs::new();
    let files = Files::plan(&mut outputs, a.csv.as_deref(), a.plot.as_deref())?;
    let inputs: Vec<&str> = a.refer_to.iter().map(String::as_str).collect();
    let plant = plant_at(
        &l,
        a.spin,
        &inputs,
        &[&a.output],
        ("--refer-to", "--output"),
    )?;
    let modes = plant_modes(&l, &plant);
    note_if_unstable(modes.as_ref());
    let row = plant
        .outputs
        .iter()
        .position(|o| {
            *o == format!("{}.{}", a.output, a.component)
                || (*o == a.output && plant.outputs.len() == 1)
        })
        .ok_or_else(|| {
            anyhow!(
                "--component {}: output {} has the components {}",
                a.component,
                a.output,
                plant
                    .outputs
                    .iter()
                    .map(|o| o.rsplit('.').next().unwrap_or(o))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
    if plant.damping.is_empty() {
        bail!(
            "model {} has no damping source (no rate-dependent `force`, no `dissipation`): \
             by fluctuation–dissipation it has no thermal noise",
            info.name
        );
    }
    let mut ws = Workspace::default();
    let mut h = Vec::new();
    let mut points = Vec::with_capacity(freqs.len());
    let mut referred = Vec::new();
    for &f in &freqs {
        let pt = plant
            .thermal_noise(f, a.temperature, row, &mut ws)
            .map_err(|e| anyhow!("{e}"))?;
        if a.refer_to.is_some() {
            plant
                .transfer_into(f, &mut ws, &mut h)
                .map_err(|e| anyhow!("{e}"))?;
            referred.push(pt.psd.sqrt() / h[row].norm());
        }
        points.push(pt);
    }
    let names: Vec<&str> = plant.damping.iter().map(|d| d.0.as_str()).collect();
    let out_name = &plant.outputs[row];
    if a.json {
        let pts: Vec<Value> = points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let terms: Map<String, Value> = names
                    .iter()
                    .zip(&p.terms)
                    .map(|(n, v)| (n.to_string(), json!(v)))
                    .collect();
                let mut o =
                    json!({"f_hz": p.f_hz, "psd": p.psd, "asd": p.psd.sqrt(), "terms": terms});
                if let Some(r) = referred.get(k) {
                    o["referred_asd"] = json!(r);
                }
                o
            })
            .collect();
        let obj = json!({
            "model": info.name, "spin_hz": a.spin, "output": out_name,
            "temperature_k": a.temperature, "refer_to": a.refer_to, "points": pts,
        });
        println!("{}", serde_json::to_string_pretty(&obj)?);
    }
    if let Some(id) = files.csv {
        let mut out = String::from("f_hz,psd,asd");
        for n in &names {
            out.push_str(&format!(",psd_{n}"));
        }
        if let Some(r) = &a.refer_to {
            out.push_str(&format!(",asd_referred_to_{r}"));
        }
        out.push('\n');
        for (k, p) in points.iter().enumerate() {
            csv::push(&mut out, p.f_hz);
            csv::push_fields(&mut out, [p.psd, p.psd.sqrt()]);
            csv::push_fields(&mut out, p.terms.iter().copied());
            if let Some(r) = referred.get(k) {
                csv::push_fields(&mut out, [*r]);
            }
            out.push('\n');
        }
        outputs.stage(id, out.as_bytes())?;
    }
    if let Some((id, format)) = files.plot {
        let mut fig = LinePlot::new(
            format!(
                "{}: thermal noise of {out_name} at ν_s = {} Hz, T = {} K",
                info.name, a.spin, a.temperature
            ),
            "frequency f (Hz, rotating frame)",
            "amplitude spectral density (output unit / √Hz)",
        )
        .log_y();
        if freqs.iter().all(|f| *f > 0.0) {
            fig = fig.log_x();
        }
        for (k, n) in names.iter().enumerate() {
            if points.iter().any(|p| p.terms[k] > 0.0) {
                fig.series(
                    n.to_string(),
                    points.iter().map(|p| (p.f_hz, p.terms[k].sqrt())).collect(),
                );
            }
        }
        // Last and dashed, so that it shows over the source that dominates.
        fig.series_dashed(
            "total".into(),
            points.iter().map(|p| (p.f_hz, p.psd.sqrt())).collect(),
        );
        fig.markers("modes (rotating frame)".into(), mode_freqs(modes.as_ref()));
        outputs.stage(id, &fig.render(format)?)?;
    }
    if !a.json && !files.named() {
        println!(
            "{} ({}) at ν_s = {} Hz: thermal noise of {out_name} at T = {} K (one-sided)",
            info.name, l.source, a.spin, a.temperature
        );
        let mut head = format!("{:>14} {:>13}", "f (Hz)", "ASD (/√Hz)");
        for n in &names {
            head.push_str(&format!(" {:>13}", format!("ASD {n}")));
        }
        if let Some(r) = &a.refer_to {
            head.push_str(&format!(" {:>16}", format!("referred to {r}")));
        }
        println!("{head}");
        for (k, p) in points.iter().enumerate() {
            let mut line = format!("{:>14.9} {:>13.6e}", p.f_hz, p.psd.sqrt());
            for t in &p.terms {
                line.push_str(&format!(" {:>13.6e}", t.sqrt()));
            }
            if let Some(r) = referred.get(k) {
                line.push_str(&format!(" {r:>16.6e}"));
            }
            println!("{line}");
        }
    }
    outputs.commit()?;
    if !a.json {
        files.note_written();
    }
    Ok(())
}
