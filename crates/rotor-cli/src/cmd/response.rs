//! `rotor response`: the frequency response (Bode) of one output to one
//! input at one spin, in the rotating frame, or for an input fixed in the
//! non-rotating frame read back in that frame (docs/physics.md §9).

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use clap::{Args, ValueEnum};
use rotor_sim::c64;
use serde_json::{Value, json};

use crate::csv;
use crate::forced::{
    Files, FreqArgs, complex, complex_header, mode_freqs, note_if_unstable, plant_at, plant_modes,
    push_complex, y_twin,
};
use crate::load::{ModelArgs, load};
use crate::npz::Npz;
use crate::output::Outputs;
use crate::plot::{self, LinePlot};
use rotor_sim::Num;

/// The frame the input is fixed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputFrame {
    /// Fixed in the rotating frame: the input's own components, harmonic at f.
    Rotating,
    /// Fixed in the non-rotating frame along X, harmonic at f (0 = static);
    /// the output is read in the non-rotating frame.
    Inertial,
}

#[derive(Debug, Args)]
pub struct ResponseArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    /// The input: a parameter that is a force amplitude (`rotor models` lists them).
    #[arg(long, value_name = "NAME")]
    pub input: String,
    /// The output: a report (all its components).
    #[arg(long, value_name = "REPORT")]
    pub output: String,
    #[command(flatten)]
    pub freqs: FreqArgs,
    /// The frame the input is fixed in; `inertial` pairs the input with its Y' twin
    /// (`a_x` with `a_y`) and reads the output in the non-rotating frame. For a model
    /// written in the laboratory frame (`frame lab`) both mean its own inputs and outputs.
    #[arg(long, value_enum, default_value = "rotating")]
    pub input_frame: InputFrame,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
    /// CSV output: f_hz, then |H|, phase (degrees), Re and Im per output component.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// NumPy output (.npz, for numpy.load): the CSV's data as arrays, f_hz and one complex
    /// array per output component, named as in the CSV (x, y, z or value).
    #[arg(long, value_name = "FILE")]
    pub npz: Option<PathBuf>,
    /// Bode plot (.png or .svg): magnitude (log–log) over phase, the modes marked.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

/// The dimension of the report `output` (1 or 3), or the error naming the
/// reports there are.
pub fn output_dim(info: &rotor_sim::ModelInfo, output: &str) -> Result<usize> {
    let (_, dim) = info.report_offset(output).ok_or_else(|| {
        let names: Vec<&str> = info.reports.iter().map(|r| r.name.as_str()).collect();
        anyhow!(
            "--output {output}: not a report of model {}; its reports are: {}",
            info.name,
            names.join(", ")
        )
    })?;
    Ok(dim)
}

pub fn run(a: ResponseArgs) -> Result<()> {
    let l = load(&a.model)?;
    let info = l.model.info();
    let freqs = a.freqs.freqs()?;
    let mut outputs = Outputs::new();
    let files = Files::plan(
        &mut outputs,
        a.csv.as_deref(),
        a.npz.as_deref(),
        a.plot.as_deref(),
    )?;
    let dim = output_dim(info, &a.output)?;
    // A lab-frame model's inputs and outputs are lab quantities already:
    // `inertial` is its own frame.
    let lab_model = info.frame == rotor_sim::model::Frame::Lab;
    match a.input_frame {
        InputFrame::Inertial if !lab_model => inertial(&a, &l, &freqs, dim, outputs, files),
        _ => rotating(&a, &l, &freqs, dim, outputs, files),
    }
}

/// The components of an output of dimension `dim`, as `response` names them.
pub fn component_names(dim: usize) -> Vec<&'static str> {
    if dim == 3 {
        vec!["x", "y", "z"]
    } else {
        vec!["value"]
    }
}

/// The response of `output` to `input` at `spin` and each of `freqs` (Hz),
/// an input fixed in the model's frame (`--input-frame rotating`): one row
/// of the output's components per frequency, after the note on an unstable
/// rotor; with the modes there (for marking a plot), if they were found.
/// The computation of `rotor response`, for it and for callers that want
/// the numbers themselves (the Python package).
pub fn model_frame_response(
    l: &crate::load::Loaded,
    spin: f64,
    input: &str,
    output: &str,
    freqs: &[f64],
) -> Result<(rotor_sim::FrequencyResponse, Option<rotor_sim::Modes>)> {
    let plant = plant_at(l, spin, &[input], &[output], ("--input", "--output"))?;
    let modes = plant_modes(l, &plant);
    note_if_unstable(l, &plant, modes.as_ref());
    let h = plant
        .frequency_response(freqs)
        .map_err(|e| anyhow!("{e}"))?;
    Ok((h, modes))
}

fn rotating(
    a: &ResponseArgs,
    l: &crate::load::Loaded,
    freqs: &[f64],
    dim: usize,
    mut outputs: Outputs,
    files: Files,
) -> Result<()> {
    let info = l.model.info();
    let (h, modes) = model_frame_response(l, a.spin, &a.input, &a.output, freqs)?;
    let comps = component_names(dim);
    if a.json {
        let points: Vec<Value> = freqs
            .iter()
            .zip(h.iter())
            .map(
                |(f, h)| json!({"f_hz": f, "H": h.iter().map(|z| complex(*z)).collect::<Vec<_>>()}),
            )
            .collect();
        let obj = json!({
            "model": info.name, "spin_hz": a.spin, "frame": info.frame.as_str(), "input": a.input,
            "output": a.output, "components": comps, "points": points,
        });
        crate::capture::json(obj)?;
    }
    if let Some(id) = files.csv {
        outputs.stage_with(id, |file| {
            let mut out = csv::Chunked::new(file);
            let text = out.text();
            text.push_str("f_hz");
            for c in &comps {
                text.push(',');
                text.push_str(&complex_header(c));
            }
            out.end_row()?;
            for (f, hf) in freqs.iter().zip(h.iter()) {
                let text = out.text();
                csv::push(text, *f);
                for z in hf {
                    push_complex(text, *z);
                }
                out.end_row()?;
            }
            out.finish()
        })?;
    }
    if let Some(id) = files.npz {
        outputs.stage_with(id, |file| {
            let mut npz = Npz::new(file);
            npz.real("f_hz", &[freqs.len()], freqs.iter().copied())?;
            for (k, c) in comps.iter().enumerate() {
                npz.complex(c, &[freqs.len()], h.iter().map(|hf| hf[k]))?;
            }
            npz.finish().map(drop)
        })?;
    }
    if let Some((id, format)) = files.plot {
        let series: Vec<(String, Vec<c64>)> = comps
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    format!("{}.{c}", a.output),
                    h.iter().map(|hf| hf[k]).collect(),
                )
            })
            .collect();
        let title = format!(
            "{} at ν_s = {} Hz: {} / {} (rotating frame)",
            info.name,
            Num(a.spin),
            a.output,
            a.input
        );
        let marks = mode_freqs(modes.as_ref());
        outputs.stage(id, &bode(&title, freqs, &series, &marks, format)?)?;
    }
    if !a.json && !files.named() {
        let ps = &l.source;
        println!(
            "{} ({ps}) at ν_s = {} Hz: {} per unit {}{} in the rotating frame",
            info.name,
            Num(a.spin),
            a.output,
            a.input,
            crate::forced::unit_suffix(info, &a.input)
        );
        print_table(freqs, &comps, &h);
    }
    outputs.commit()?;
    if !a.json {
        files.note_written();
    }
    Ok(())
}

fn inertial(
    a: &ResponseArgs,
    l: &crate::load::Loaded,
    freqs: &[f64],
    dim: usize,
    mut outputs: Outputs,
    files: Files,
) -> Result<()> {
    let info = l.model.info();
    if dim != 3 {
        anyhow::bail!(
            "--output {} --input-frame inertial: the output must be a vector report \
             (its X and Y are read in the non-rotating frame)",
            a.output
        );
    }
    let Some(twin) = y_twin(info, &a.input) else {
        anyhow::bail!(
            "--input {} --input-frame inertial: the input must be the X' component of a pair \
             whose Y' twin is also an input (`a_x` with `a_y`); the inputs of model {} are: {}",
            a.input,
            info.name,
            info.inputs.join(", ")
        );
    };
    let plant = plant_at(
        l,
        a.spin,
        &[&a.input, &twin],
        &[&a.output],
        ("--input", "--output"),
    )?;
    let modes = plant_modes(l, &plant);
    note_if_unstable(l, &plant, modes.as_ref());
    let resp: Vec<_> = freqs
        .iter()
        .map(|&f| plant.inertial(f, (0, 1), (0, 1)))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow!("{e}"))?;
    if a.json {
        let obj = inertial_json(a, &info.name, &twin, &resp);
        crate::capture::json(obj)?;
    }
    if let Some(id) = files.csv {
        outputs.stage(id, inertial_csv(&resp).as_bytes())?;
    }
    if let Some(id) = files.npz {
        outputs.stage_with(id, |file| inertial_npz(&resp, file))?;
    }
    if let Some((id, format)) = files.plot {
        let series = inertial_series(&a.output, &resp);
        let title = format!(
            "{} at ν_s = {} Hz: {} (non-rotating) / {} fixed in the non-rotating frame",
            info.name,
            Num(a.spin),
            a.output,
            a.input
        );
        outputs.stage(id, &bode(&title, freqs, &series, &[], format)?)?;
    }
    if !a.json && !files.named() {
        println!(
            "{} ({}) at ν_s = {} Hz: {} in the non-rotating frame per unit {}{} fixed there \
             (along X, with {twin})",
            info.name,
            l.source,
            Num(a.spin),
            a.output,
            a.input,
            crate::forced::unit_suffix(info, &a.input)
        );
        print_inertial(&resp);
    }
    outputs.commit()?;
    if !a.json {
        files.note_written();
    }
    Ok(())
}

/// The `--json` object of an inertial-frame response.
fn inertial_json(
    a: &ResponseArgs,
    model: &str,
    twin: &str,
    resp: &[rotor_sim::InertialResponse],
) -> Value {
    let points: Vec<Value> = resp
        .iter()
        .map(|r| {
            let terms: Vec<Value> = r
                .terms
                .iter()
                .map(|t| {
                    json!({"kind": t.kind.as_str(), "f_hz": t.f_hz,
                           "H": [complex(t.h[0]), complex(t.h[1])]})
                })
                .collect();
            json!({"f_hz": r.f_hz, "terms": terms})
        })
        .collect();
    json!({
        "model": model, "spin_hz": a.spin, "frame": "inertial", "input": a.input,
        "input_pair": [a.input, twin], "output": a.output, "components": ["X", "Y"],
        "points": points,
    })
}

/// The CSV of an inertial-frame response: one row per frequency and term.
fn inertial_csv(resp: &[rotor_sim::InertialResponse]) -> String {
    let mut out = format!(
        "f_hz,term,term_f_hz,{},{}\n",
        complex_header("X"),
        complex_header("Y")
    );
    for r in resp {
        for t in &r.terms {
            csv::push(&mut out, r.f_hz);
            out.push(',');
            out.push_str(t.kind.as_str());
            csv::push_fields(&mut out, [t.f_hz]);
            push_complex(&mut out, t.h[0]);
            push_complex(&mut out, t.h[1]);
            out.push('\n');
        }
    }
    out
}

/// The `.npz` of an inertial-frame response: the CSV's columns as arrays,
/// one row per frequency and term (`f_hz`, `term`, `term_f_hz`, and the
/// complex `X`, `Y`).
fn inertial_npz(
    resp: &[rotor_sim::InertialResponse],
    file: &mut crate::output::Staged<'_>,
) -> std::io::Result<()> {
    let rows = || {
        resp.iter()
            .flat_map(|r| r.terms.iter().map(move |t| (r.f_hz, t)))
    };
    let n = [rows().count()];
    let mut npz = Npz::new(file);
    npz.real("f_hz", &n, rows().map(|(f, _)| f))?;
    npz.words("term", &n, rows().map(|(_, t)| t.kind.as_str()))?;
    npz.real("term_f_hz", &n, rows().map(|(_, t)| t.f_hz))?;
    npz.complex("X", &n, rows().map(|(_, t)| t.h[0]))?;
    npz.complex("Y", &n, rows().map(|(_, t)| t.h[1]))?;
    npz.finish().map(drop)
}

/// The Bode series of each term and component (NaN where a term is absent).
fn inertial_series(output: &str, resp: &[rotor_sim::InertialResponse]) -> Vec<(String, Vec<c64>)> {
    let mut series = Vec::new();
    for kind in [
        rotor_sim::InertialKind::Direct,
        rotor_sim::InertialKind::ImageLower,
        rotor_sim::InertialKind::ImageUpper,
    ] {
        for (c, name) in ["X", "Y"].iter().enumerate() {
            let zs: Vec<c64> = resp
                .iter()
                .map(|r| {
                    r.terms
                        .iter()
                        .find(|t| t.kind == kind)
                        .map_or(c64::new(f64::NAN, f64::NAN), |t| t.h[c])
                })
                .collect();
            series.push((format!("{output}.{name} {}", kind.as_str()), zs));
        }
    }
    series
}

/// The text table of an inertial-frame response.
fn print_inertial(resp: &[rotor_sim::InertialResponse]) {
    println!(
        "{:>14} {:>12} {:>14} {:>13} {:>10} {:>13} {:>10}",
        "f (Hz)", "term", "at (Hz)", "|H_X|", "∠H_X (°)", "|H_Y|", "∠H_Y (°)"
    );
    for r in resp {
        for t in &r.terms {
            println!(
                "{:>14.9} {:>12} {:>14.9} {:>13.6e} {:>10.3} {:>13.6e} {:>10.3}",
                r.f_hz,
                t.kind.as_str(),
                t.f_hz,
                t.h[0].norm(),
                t.h[0].arg().to_degrees(),
                t.h[1].norm(),
                t.h[1].arg().to_degrees()
            );
        }
    }
}

fn print_table(freqs: &[f64], comps: &[&str], h: &rotor_sim::FrequencyResponse) {
    let mut head = format!("{:>14}", "f (Hz)");
    for c in comps {
        head.push_str(&format!(
            " {:>13} {:>10}",
            format!("|H_{c}|"),
            format!("∠H_{c} (°)")
        ));
    }
    println!("{head}");
    for (f, hf) in freqs.iter().zip(h.iter()) {
        let mut line = format!("{f:>14.9}");
        for z in hf {
            line.push_str(&format!(
                " {:>13.6e} {:>10.3}",
                z.norm(),
                z.arg().to_degrees()
            ));
        }
        println!("{line}");
    }
}

/// A Bode plot: |H| (log–log) over the phase (degrees, log f), one curve
/// per series, the frequencies `marks` drawn as vertical lines.
pub fn bode(
    title: &str,
    freqs: &[f64],
    series: &[(String, Vec<c64>)],
    marks: &[f64],
    format: plot::Format,
) -> Result<Vec<u8>> {
    let log_f = freqs.iter().any(|f| *f > 0.0) && freqs.len() > 1;
    let mut mag = LinePlot::new(title.to_string(), "frequency f (Hz)", "|H|").log_y();
    let mut phase = LinePlot::new(String::new(), "frequency f (Hz)", "phase (degrees)");
    if log_f {
        mag = mag.log_x();
        phase = phase.log_x();
    }
    for (name, zs) in series {
        if !zs.iter().any(|z| z.norm() > 0.0) {
            continue;
        }
        mag.series(
            name.clone(),
            freqs.iter().zip(zs).map(|(f, z)| (*f, z.norm())).collect(),
        );
        // The phase breaks where it wraps (a jump of more than 180°).
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(zs.len());
        for (f, z) in freqs.iter().zip(zs) {
            let deg = z.arg().to_degrees();
            if pts.last().is_some_and(|p| (p.1 - deg).abs() > 180.0) {
                pts.push((f64::NAN, f64::NAN));
            }
            pts.push((*f, deg));
        }
        phase.series(name.clone(), pts);
    }
    if !marks.is_empty() {
        mag.markers("modes (rotating frame)".into(), marks.to_vec());
        phase.markers("modes (rotating frame)".into(), marks.to_vec());
    }
    LinePlot::render_stack(&[mag, phase], format)
}
