//! `rotor noise`: the thermal noise of one output component at one spin by
//! fluctuation–dissipation, split by damping source (docs/physics.md §9),
//! optionally referred to an input (the sensitivity floor).

use std::io::{self, Write};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::Num;
use rotor_sim::forced::{NoisePoint, Plant, Workspace};
use serde_json::{Map, Value, json};

use crate::args::{FileArgs, Files, JsonOption, Npz as NpzOption};
use crate::csv;
use crate::forced::{
    FreqArgs, SignalArg, input_unit, lab_twin, mode_freqs, note_if_unstable, plant_at, plant_modes,
};
use crate::load::{Loaded, ModelArgs, load};
use crate::npz::Npz;
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot::{Format, LinePlot};
use crate::report::{Figure, Report, Table, emit};

#[derive(Debug, Args)]
pub struct NoiseArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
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
        allow_hyphen_values = true
    )]
    pub temperature: f64,
    #[command(flatten)]
    pub freqs: FreqArgs,
    /// Also give the noise referred to this input (e.g. `d_x`): the input's amplitude
    /// spectral density that would read the same (the sensitivity floor).
    #[arg(long, value_name = "NAME")]
    pub refer_to: Option<String>,
    /// With --refer-to: the signal the noise is referred to, fixed in the laboratory
    /// (default: the input with its Y' twin as the pair (1, i), a lab-static signal at
    /// f = ν_s) or fixed in the rotor (the input alone).
    #[arg(long, value_enum, requires = "refer_to")]
    pub signal: Option<SignalArg>,
    #[command(flatten)]
    pub stdout: JsonOption,
    #[command(flatten)]
    pub files: FileArgs<NoiseFiles>,
}

/// noise's files: the budget at each frequency, as a table and as arrays,
/// and its plot; written only when named.
#[derive(Debug)]
pub struct NoiseFiles;

impl Files for NoiseFiles {
    const CSV_HELP: &'static str =
        "CSV output: f_hz, psd, asd, each source's psd (and the referred asd)";
    const NPZ_HELP: &'static str =
        "NumPy output (.npz, for numpy.load): the CSV's columns as arrays of the same names";
    const PLOT_HELP: &'static str =
        "Plot (.png or .svg): ASD against f (log–log), the total and each source";
    type Npz = NpzOption<Self>;
}

pub fn run(a: NoiseArgs) -> Result<()> {
    let l = load(&a.model)?;
    let info = l.model.info();
    let freqs = a.freqs.freqs()?;
    if !(a.temperature.is_finite() && a.temperature >= 0.0) {
        bail!(
            "--temperature {}: give a finite temperature ≥ 0 K",
            Num(a.temperature)
        );
    }
    let units = info.units.ok_or_else(|| {
        anyhow!(
            "model {} declares no unit system, so Boltzmann's constant, and with it the \
             thermal noise, is unknown: add `units cgs` (cm, g, s; k_B in erg/K) or `units si` \
             (m, kg, s; k_B in J/K) to its model file",
            info.name
        )
    })?;
    let kt = units.boltzmann() * a.temperature;
    let request = a.files.request(Outputs::new(), a.stdout.json)?;
    let referral = a
        .refer_to
        .as_deref()
        .map(|u| Referral::new(info, u, a.signal))
        .transpose()?;
    let inputs: Vec<&str> = referral.iter().flat_map(|r| r.inputs()).collect();
    let plant = plant_at(
        &l,
        a.spin,
        &inputs,
        &[&a.output],
        ("--refer-to", "--output"),
    )?;
    let row = output_row(&plant, &a.output, &a.component)?;
    let modes = plant_modes(&l, &plant);
    note_if_unstable(&l, &plant, modes.as_ref());
    check_sources(info, &plant)?;
    let (points, referred) = noise_points(&plant, &freqs, kt, row, referral.as_ref())?;
    let budget = Budget {
        loaded: &l,
        spin_hz: a.spin,
        temperature_k: a.temperature,
        names: plant.thermal_sources().map(|d| d.0.as_str()).collect(),
        active: &info.active,
        output: &plant.outputs[row],
        freqs,
        points,
        referral: referral.as_ref(),
        referred,
        mode_freqs: mode_freqs(modes.as_ref()),
    };
    emit(&budget, request)
}

/// The plant's output row of `output`'s `component` (a scalar report's
/// only row), or the error naming the components there are.
fn output_row(plant: &Plant, output: &str, component: &str) -> Result<usize> {
    plant
        .outputs
        .iter()
        .position(|o| {
            *o == format!("{output}.{component}") || (*o == output && plant.outputs.len() == 1)
        })
        .ok_or_else(|| {
            anyhow!(
                "--component {component}: output {output} has the components {}",
                plant
                    .outputs
                    .iter()
                    .map(|o| o.rsplit('.').next().unwrap_or(o))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Refuse a plant with no thermal noise: no damping source, only active
/// ones, or a loss that is not dissipative.
fn check_sources(info: &rotor_sim::ModelInfo, plant: &Plant) -> Result<()> {
    if plant.damping.is_empty() {
        bail!(
            "model {} has no damping source (no rate-dependent `force`, no `dissipation`): \
             by fluctuation–dissipation it has no thermal noise",
            info.name
        );
    }
    if plant.thermal_sources().next().is_none() {
        bail!(
            "model {}: its damping sources are all active forces ({}), which have no thermal \
             noise (fluctuation–dissipation covers passive losses only)",
            info.name,
            info.active.join(", ")
        );
    }
    plant
        .check_dissipative()
        .map_err(|e| anyhow!("model {}: {}", info.name, crate::forced::plain(&e)))
}

/// The noise of output row `row` at each of `freqs` (energy `kt`), and with
/// a referral the referred ASD at each (`None` where the input does not
/// reach the output; an error where it reaches it nowhere).
fn noise_points(
    plant: &Plant,
    freqs: &[f64],
    kt: f64,
    row: usize,
    referral: Option<&Referral>,
) -> Result<(Vec<NoisePoint>, Vec<Option<f64>>)> {
    let mut ws = Workspace::default();
    let mut h = Vec::new();
    let mut points = Vec::with_capacity(freqs.len());
    let mut referred = Vec::new();
    for &f in freqs {
        let pt = plant
            .thermal_noise(f, kt, row, &mut ws)
            .map_err(|e| anyhow!("{e}"))?;
        if let Some(r) = referral {
            plant
                .transfer_into(f, &mut ws, &mut h)
                .map_err(|e| anyhow!("{e}"))?;
            // No transfer at this frequency: nothing to refer to (None).
            let gain = r.gain(&h, row).norm();
            referred.push((gain > 0.0).then(|| pt.psd.sqrt() / gain));
        }
        points.push(pt);
    }
    if let Some(r) = referral {
        if !referred.is_empty() && referred.iter().all(Option::is_none) {
            bail!(
                "--refer-to {}: {} does not reach {} (its response is 0 at every frequency asked), \
                 so the noise cannot be referred to it; choose another --component or input",
                r.input,
                r.input,
                plant.outputs[row]
            );
        }
    }
    Ok((points, referred))
}

/// What `--refer-to` refers the noise to: an input, alone (fixed in the
/// rotor) or with its Y′ twin (fixed in the laboratory), and its unit.
pub struct Referral {
    /// The input.
    pub input: String,
    /// The Y′ twin, for a lab-fixed signal of a rotating-frame model.
    pub twin: Option<String>,
    /// Whether the model is written in the laboratory frame: then the
    /// input itself is a lab quantity, and no twin is needed.
    pub lab_model: bool,
    /// The input's unit: the first field of its parameter's comment.
    pub unit: String,
}

impl Referral {
    fn new(
        info: &rotor_sim::ModelInfo,
        input: &str,
        signal: Option<SignalArg>,
    ) -> Result<Referral> {
        let lab_model = info.frame == rotor_sim::model::Frame::Lab;
        if let (true, Some(s)) = (lab_model, signal) {
            let s = clap::ValueEnum::to_possible_value(&s).map(|v| v.get_name().to_string());
            bail!(
                "--signal {}: model {} is written in the laboratory frame (`frame lab`), so its \
                 input {input} is already fixed in the laboratory; leave --signal out",
                s.unwrap_or_default(),
                info.name
            );
        }
        let twin = match (lab_model, signal.unwrap_or(SignalArg::Lab)) {
            (false, SignalArg::Lab) => Some(lab_twin(info, "--refer-to", input)?),
            _ => None,
        };
        let unit = input_unit(info, input);
        Ok(Referral {
            input: input.to_string(),
            twin,
            lab_model,
            unit,
        })
    }

    /// The plant's inputs: the input, then its twin if any.
    fn inputs(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.input.as_str()).chain(self.twin.as_deref())
    }

    /// The signal's name, as `--signal` gives it.
    fn signal(&self) -> &'static str {
        if self.twin.is_some() || self.lab_model {
            "lab"
        } else {
            "rotor"
        }
    }

    /// The output `row`'s response to a unit signal, from `H` (outputs ×
    /// [`Referral::inputs`]): `H_x + i H_y` for the lab pair `(1, i)`.
    fn gain(&self, h: &[rotor_sim::c64], row: usize) -> rotor_sim::c64 {
        match self.twin {
            Some(_) => h[2 * row] + rotor_sim::c64::new(0.0, 1.0) * h[2 * row + 1],
            None => h[row],
        }
    }

    /// The referral in words, for the table.
    fn words(&self) -> String {
        let unit = if self.unit.is_empty() {
            "its unit".to_string()
        } else {
            self.unit.clone()
        };
        match &self.twin {
            Some(t) => format!(
                "referred to {}: a signal fixed in the laboratory ({} with {t} as the pair (1, i): \
                 static at f = ν_s, turning at ν_s − f in the lab at f), in {unit} /√Hz",
                self.input, self.input
            ),
            None if self.lab_model => format!(
                "referred to {}: a signal fixed in the laboratory ({} at f; the model is written \
                 in the laboratory frame), in {unit} /√Hz",
                self.input, self.input
            ),
            None => format!(
                "referred to {}: a signal fixed in the rotor ({} alone at f), in {unit} /√Hz",
                self.input, self.input
            ),
        }
    }
}

/// A noise budget: the thermal noise of one output at each frequency, by
/// damping source, and referred to an input where asked.
pub struct Budget<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The temperature (K).
    pub temperature_k: f64,
    /// The frequencies (Hz).
    pub freqs: Vec<f64>,
    /// The positive rotating-frame frequencies of the modes (Hz), marked on
    /// the plot.
    pub mode_freqs: Vec<f64>,
    /// The passive damping sources, in the order of each point's terms.
    pub names: Vec<&'a str>,
    /// The active forces, left out (no thermal noise).
    pub active: &'a [String],
    /// The output (a report's component).
    pub output: &'a str,
    /// The noise at each frequency.
    pub points: Vec<NoisePoint>,
    /// What the noise is referred to, if anything.
    pub referral: Option<&'a Referral>,
    /// The ASD referred to the `--refer-to` input, per point (or empty);
    /// `None` where the input does not reach the output.
    pub referred: Vec<Option<f64>>,
}

impl Report for Budget<'_> {
    fn json(&self) -> Value {
        let pts: Vec<Value> = self
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let terms: Map<String, Value> = self
                    .names
                    .iter()
                    .zip(&p.terms)
                    .map(|(n, v)| (n.to_string(), json!(v)))
                    .collect();
                let mut o =
                    json!({"f_hz": p.f_hz, "psd": p.psd, "asd": p.psd.sqrt(), "terms": terms});
                match self.referred.get(k) {
                    Some(Some(r)) => o["referred_asd"] = json!(r),
                    Some(None) => {
                        o["referred_asd"] = Value::Null;
                        o["referred_note"] = json!("no transfer from the input to the output here");
                    }
                    None => {}
                }
                o
            })
            .collect();
        json!({
            "model": self.loaded.model.info().name, "spin_hz": self.spin_hz, "output": self.output,
            "temperature_k": self.temperature_k, "refer_to": self.referral.map(|r| r.input.as_str()),
            "signal": self.referral.map(Referral::signal),
            "referred_unit": self.referral.map(|r| r.unit.as_str()),
            "left_out_active": self.active,
            "points": pts,
        })
    }

    fn table(&self, which: Table, file: &mut Staged<'_>) -> io::Result<()> {
        match which {
            Table::Npz => self.npz(file),
            _ => file.write_all(self.csv().as_bytes()),
        }
    }

    fn figure(&self, _: Figure, format: Format) -> Result<Vec<u8>> {
        let title = format!(
            "{}: thermal noise of {} at ν_s = {} Hz, T = {} K",
            self.loaded.model.info().name,
            self.output,
            Num(self.spin_hz),
            Num(self.temperature_k)
        );
        self.plot(title).render(format)
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz: thermal noise of {} at T = {} K (one-sided)",
            self.loaded.model.info().name,
            self.loaded.source,
            Num(self.spin_hz),
            self.output,
            Num(self.temperature_k)
        )?;
        self.print_table(out)
    }
}

impl Budget<'_> {
    /// The names of the CSV's columns after `f_hz, psd, asd`.
    fn source_columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = self.names.iter().map(|n| format!("psd_{n}")).collect();
        if let Some(r) = self.referral {
            cols.push(format!("asd_referred_to_{}", r.input));
        }
        cols
    }

    fn csv(&self) -> String {
        let mut out = String::from("f_hz,psd,asd");
        for c in self.source_columns() {
            out.push(',');
            out.push_str(&c);
        }
        out.push('\n');
        for (k, p) in self.points.iter().enumerate() {
            csv::push(&mut out, p.f_hz);
            csv::push_fields(&mut out, [p.psd, p.psd.sqrt()]);
            csv::push_fields(&mut out, p.terms.iter().copied());
            if let Some(r) = self.referred.get(k) {
                csv::push_fields(&mut out, [r.unwrap_or(f64::NAN)]);
            }
            out.push('\n');
        }
        out
    }

    /// The CSV's columns as arrays of the same names.
    fn npz(&self, file: &mut Staged<'_>) -> io::Result<()> {
        let n = [self.points.len()];
        let mut npz = Npz::new(file);
        npz.real("f_hz", &n, self.points.iter().map(|p| p.f_hz))?;
        npz.real("psd", &n, self.points.iter().map(|p| p.psd))?;
        npz.real("asd", &n, self.points.iter().map(|p| p.psd.sqrt()))?;
        let cols = self.source_columns();
        for (k, name) in cols.iter().enumerate().take(self.names.len()) {
            npz.real(name, &n, self.points.iter().map(|p| p.terms[k]))?;
        }
        if let Some(name) = cols.get(self.names.len()) {
            npz.real(
                name,
                &n,
                self.referred.iter().map(|r| r.unwrap_or(f64::NAN)),
            )?;
        }
        npz.finish().map(drop)
    }

    /// The ASD of each source that contributes, the total dashed on top, and
    /// the modes' frequencies marked.
    fn plot(&self, title: String) -> LinePlot {
        let mut fig = LinePlot::new(
            title,
            "frequency f (Hz, rotating frame)",
            "amplitude spectral density (output unit / √Hz)",
        )
        .log_y();
        if self.freqs.iter().all(|f| *f > 0.0) {
            fig = fig.log_x();
        }
        for (k, n) in self.names.iter().enumerate() {
            if self.points.iter().any(|p| p.terms[k] > 0.0) {
                fig.series(
                    n.to_string(),
                    self.points
                        .iter()
                        .map(|p| (p.f_hz, p.terms[k].sqrt()))
                        .collect(),
                );
            }
        }
        // Last and dashed, so that it shows over the source that dominates.
        fig.series_dashed(
            "total".into(),
            self.points.iter().map(|p| (p.f_hz, p.psd.sqrt())).collect(),
        );
        fig.markers("modes (rotating frame)".into(), self.mode_freqs.clone());
        fig
    }

    /// The referral and what is left out, in words, then a line per
    /// frequency: the total ASD, each source's and the referred one.
    fn print_table(&self, out: &mut dyn Write) -> io::Result<()> {
        if let Some(r) = self.referral {
            writeln!(out, "{}", r.words())?;
        }
        if !self.active.is_empty() {
            writeln!(
                out,
                "left out: {} (active: a feedback force has no thermal noise of its own; its \
                 sensor's and actuator's noise is not in this model)",
                self.active.join(", ")
            )?;
        }
        let mut head = format!("{:>14} {:>13}", "f (Hz)", "ASD (/√Hz)");
        for n in &self.names {
            head.push_str(&format!(" {:>13}", format!("ASD {n}")));
        }
        if let Some(r) = self.referral {
            head.push_str(&format!(" {:>16}", format!("referred to {}", r.input)));
        }
        writeln!(out, "{head}")?;
        for (k, p) in self.points.iter().enumerate() {
            let mut line = format!("{:>14.9} {:>13.6e}", p.f_hz, p.psd.sqrt());
            for t in &p.terms {
                line.push_str(&format!(" {:>13.6e}", t.sqrt()));
            }
            match self.referred.get(k) {
                Some(Some(r)) => line.push_str(&format!(" {r:>16.6e}")),
                Some(None) => line.push_str(&format!(" {:>16}", "no transfer")),
                None => {}
            }
            writeln!(out, "{line}")?;
        }
        Ok(())
    }
}
