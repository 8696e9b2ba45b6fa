//! `rotor response`: the frequency response (Bode) of one output to one
//! input at one spin, in the rotating frame, or for an input fixed in the
//! non-rotating frame read back in that frame (docs/physics.md §9).

use std::io::{self, Write};

use anyhow::{Result, anyhow};
use clap::{Args, ValueEnum};
use rotor_sim::{FrequencyResponse, InertialResponse, ModelInfo, Modes, Num, c64};
use serde_json::{Value, json};

use crate::args::{FileArgs, Files, JsonOption, Npz as NpzOption};
use crate::csv;
use crate::forced::{
    FreqArgs, complex, complex_header, mode_freqs, note_if_unstable, plant_at, plant_modes,
    push_complex, unit_suffix, y_twin,
};
use crate::load::{Loaded, ModelArgs, load};
use crate::npz::Npz;
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot::{self, LinePlot};
use crate::report::{Figure, Report, Table, emit};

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
    #[command(flatten)]
    pub stdout: JsonOption,
    #[command(flatten)]
    pub files: FileArgs<ResponseFiles>,
}

/// response's files: H at each frequency, as a table and as arrays, and its
/// Bode plot; written only when named.
#[derive(Debug)]
pub struct ResponseFiles;

impl Files for ResponseFiles {
    const CSV_HELP: &'static str =
        "CSV output: f_hz, then |H|, phase (degrees), Re and Im per output component";
    const NPZ_HELP: &'static str = "NumPy output (.npz, for numpy.load): the CSV's data as \
        arrays, f_hz and one complex array per output component, named as in the CSV (x, y, z \
        or value)";
    const PLOT_HELP: &'static str =
        "Bode plot (.png or .svg): magnitude (log–log) over phase, the modes marked";
    type Npz = NpzOption<Self>;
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
    let request = a.files.request(Outputs::new(), a.stdout.json)?;
    let dim = output_dim(info, &a.output)?;
    // A lab-frame model's inputs and outputs are lab quantities already:
    // `inertial` is its own frame.
    let lab_model = info.frame == rotor_sim::model::Frame::Lab;
    let what = What {
        loaded: &l,
        spin_hz: a.spin,
        input: &a.input,
        output: &a.output,
    };
    match a.input_frame {
        InputFrame::Inertial if !lab_model => emit(&inertial(what, freqs, dim)?, request),
        _ => emit(&rotating(what, freqs, dim)?, request),
    }
}

/// What a response is of: the model, the spin (Hz), the input and the output.
#[derive(Clone, Copy)]
pub struct What<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The input parameter.
    pub input: &'a str,
    /// The output report.
    pub output: &'a str,
}

impl What<'_> {
    fn info(&self) -> &ModelInfo {
        self.loaded.model.info()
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
) -> Result<(FrequencyResponse, Option<rotor_sim::Modes>)> {
    let plant = plant_at(l, spin, &[input], &[output], ("--input", "--output"))?;
    let modes = plant_modes(l, &plant);
    note_if_unstable(l, &plant, modes.as_ref());
    let h = plant
        .frequency_response(freqs)
        .map_err(|e| anyhow!("{e}"))?;
    Ok((h, modes))
}

/// The response to an input fixed in the model's frame: `H` of each
/// output component at each frequency.
pub struct RotatingResponse<'a> {
    /// What it is the response of.
    pub of: What<'a>,
    /// The frequencies (Hz).
    pub freqs: Vec<f64>,
    /// The output's components (`x`, `y`, `z`, or `value`).
    pub components: Vec<&'static str>,
    /// `H` per frequency: one per component.
    pub h: FrequencyResponse,
    /// The modes at the spin, if they were found (marked on the plot).
    pub modes: Option<Modes>,
}

fn rotating<'a>(of: What<'a>, freqs: Vec<f64>, dim: usize) -> Result<RotatingResponse<'a>> {
    let (h, modes) = model_frame_response(of.loaded, of.spin_hz, of.input, of.output, &freqs)?;
    Ok(RotatingResponse {
        of,
        freqs,
        components: component_names(dim),
        h,
        modes,
    })
}

impl Report for RotatingResponse<'_> {
    fn json(&self) -> Value {
        let (of, info) = (&self.of, self.of.info());
        let points: Vec<Value> = self
            .freqs
            .iter()
            .zip(self.h.iter())
            .map(
                |(f, h)| json!({"f_hz": f, "H": h.iter().map(|z| complex(*z)).collect::<Vec<_>>()}),
            )
            .collect();
        json!({
            "model": info.name, "spin_hz": of.spin_hz, "frame": info.frame.as_str(), "input": of.input,
            "output": of.output, "components": self.components, "points": points,
        })
    }

    fn table(&self, which: Table, file: &mut Staged<'_>) -> io::Result<()> {
        match which {
            Table::Npz => {
                let (freqs, h) = (&self.freqs, &self.h);
                let mut npz = Npz::new(file);
                npz.real("f_hz", &[freqs.len()], freqs.iter().copied())?;
                for (k, c) in self.components.iter().enumerate() {
                    npz.complex(c, &[freqs.len()], h.iter().map(|hf| hf[k]))?;
                }
                npz.finish().map(drop)
            }
            _ => {
                let mut out = csv::Chunked::new(file);
                let text = out.text();
                text.push_str("f_hz");
                for c in &self.components {
                    text.push(',');
                    text.push_str(&complex_header(c));
                }
                out.end_row()?;
                for (f, hf) in self.freqs.iter().zip(self.h.iter()) {
                    let text = out.text();
                    csv::push(text, *f);
                    for z in hf {
                        push_complex(text, *z);
                    }
                    out.end_row()?;
                }
                out.finish()
            }
        }
    }

    fn figure(&self, _: Figure, format: plot::Format) -> Result<Vec<u8>> {
        let (of, info) = (&self.of, self.of.info());
        let series: Vec<(String, Vec<c64>)> = self
            .components
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    format!("{}.{c}", of.output),
                    self.h.iter().map(|hf| hf[k]).collect(),
                )
            })
            .collect();
        let title = format!(
            "{} at ν_s = {} Hz: {} / {} (rotating frame)",
            info.name,
            Num(of.spin_hz),
            of.output,
            of.input
        );
        let marks = mode_freqs(self.modes.as_ref());
        bode(&title, &self.freqs, &series, &marks, format)
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (of, info) = (&self.of, self.of.info());
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz: {} per unit {}{} in the rotating frame",
            info.name,
            of.loaded.source,
            Num(of.spin_hz),
            of.output,
            of.input,
            unit_suffix(info, of.input)
        )?;
        let mut head = format!("{:>14}", "f (Hz)");
        for c in &self.components {
            head.push_str(&format!(
                " {:>13} {:>10}",
                format!("|H_{c}|"),
                format!("∠H_{c} (°)")
            ));
        }
        writeln!(out, "{head}")?;
        for (f, hf) in self.freqs.iter().zip(self.h.iter()) {
            let mut line = format!("{f:>14.9}");
            for z in hf {
                line.push_str(&format!(
                    " {:>13.6e} {:>10.3}",
                    z.norm(),
                    z.arg().to_degrees()
                ));
            }
            writeln!(out, "{line}")?;
        }
        Ok(())
    }
}

/// The response to an input fixed in the non-rotating frame, read in that
/// frame: at each frequency its terms (the direct one and the images).
pub struct InertialResponses<'a> {
    /// What it is the response of.
    pub of: What<'a>,
    /// The input's Y' twin, driven with it.
    pub twin: String,
    /// The frequencies (Hz).
    pub freqs: Vec<f64>,
    /// The response at each frequency.
    pub resp: Vec<InertialResponse>,
}

fn inertial<'a>(of: What<'a>, freqs: Vec<f64>, dim: usize) -> Result<InertialResponses<'a>> {
    let (l, info) = (of.loaded, of.info());
    if dim != 3 {
        anyhow::bail!(
            "--output {} --input-frame inertial: the output must be a vector report \
             (its X and Y are read in the non-rotating frame)",
            of.output
        );
    }
    let Some(twin) = y_twin(info, of.input) else {
        anyhow::bail!(
            "--input {} --input-frame inertial: the input must be the X' component of a pair \
             whose Y' twin is also an input (`a_x` with `a_y`); the inputs of model {} are: {}",
            of.input,
            info.name,
            info.inputs.join(", ")
        );
    };
    let plant = plant_at(
        l,
        of.spin_hz,
        &[of.input, &twin],
        &[of.output],
        ("--input", "--output"),
    )?;
    let modes = plant_modes(l, &plant);
    note_if_unstable(l, &plant, modes.as_ref());
    let resp: Vec<_> = freqs
        .iter()
        .map(|&f| plant.inertial(f, (0, 1), (0, 1)))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(InertialResponses {
        of,
        twin,
        freqs,
        resp,
    })
}

impl Report for InertialResponses<'_> {
    fn json(&self) -> Value {
        let of = &self.of;
        let points: Vec<Value> = self
            .resp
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
            "model": of.info().name, "spin_hz": of.spin_hz, "frame": "inertial", "input": of.input,
            "input_pair": [of.input, self.twin], "output": of.output, "components": ["X", "Y"],
            "points": points,
        })
    }

    fn table(&self, which: Table, file: &mut Staged<'_>) -> io::Result<()> {
        match which {
            Table::Npz => inertial_npz(&self.resp, file),
            _ => file.write_all(inertial_csv(&self.resp).as_bytes()),
        }
    }

    fn figure(&self, _: Figure, format: plot::Format) -> Result<Vec<u8>> {
        let of = &self.of;
        let series = inertial_series(of.output, &self.resp);
        let title = format!(
            "{} at ν_s = {} Hz: {} (non-rotating) / {} fixed in the non-rotating frame",
            of.info().name,
            Num(of.spin_hz),
            of.output,
            of.input
        );
        bode(&title, &self.freqs, &series, &[], format)
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (of, info) = (&self.of, self.of.info());
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz: {} in the non-rotating frame per unit {}{} fixed there \
             (along X, with {})",
            info.name,
            of.loaded.source,
            Num(of.spin_hz),
            of.output,
            of.input,
            unit_suffix(info, of.input),
            self.twin
        )?;
        writeln!(
            out,
            "{:>14} {:>12} {:>14} {:>13} {:>10} {:>13} {:>10}",
            "f (Hz)", "term", "at (Hz)", "|H_X|", "∠H_X (°)", "|H_Y|", "∠H_Y (°)"
        )?;
        for r in &self.resp {
            for t in &r.terms {
                writeln!(
                    out,
                    "{:>14.9} {:>12} {:>14.9} {:>13.6e} {:>10.3} {:>13.6e} {:>10.3}",
                    r.f_hz,
                    t.kind.as_str(),
                    t.f_hz,
                    t.h[0].norm(),
                    t.h[0].arg().to_degrees(),
                    t.h[1].norm(),
                    t.h[1].arg().to_degrees()
                )?;
            }
        }
        Ok(())
    }
}

/// The CSV of an inertial-frame response: one row per frequency and term.
fn inertial_csv(resp: &[InertialResponse]) -> String {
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
fn inertial_npz(resp: &[InertialResponse], file: &mut Staged<'_>) -> io::Result<()> {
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
fn inertial_series(output: &str, resp: &[InertialResponse]) -> Vec<(String, Vec<c64>)> {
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
