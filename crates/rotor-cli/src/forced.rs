//! What the forced-response commands (`statespace`, `response`, `cmrr`,
//! `noise`) share: the frequency options, the plant at one spin, the input
//! twins of the non-rotating frame, complex numbers in JSON and CSV.

use anyhow::{Result, anyhow, bail};
use clap::{Args, ValueEnum};
use rotor_sim::forced::{input_indices, output_rows};
use rotor_sim::{Num, Plant, c64};
use serde_json::{Value, json};

use crate::args::{Ends, Range};
use crate::csv;
use crate::load::{Loaded, equilibrium_at, hint_for};

/// The most frequencies of one run.
pub const MAX_FREQS: usize = 100_000;

/// How `--from … --to` is divided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Spacing {
    /// Evenly on a log scale (needs `--from` > 0).
    Log,
    /// Evenly.
    Linear,
}

/// The frequencies of a response: `--from/--to/--points` or `--freq`.
#[derive(Debug, Args)]
pub struct FreqArgs {
    #[command(flatten)]
    pub range: Range<Frequencies>,
    /// Number of frequencies, ends included.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1000,
        conflicts_with = "freq",
        value_parser = crate::cli::count,
        allow_hyphen_values = true
    )]
    pub points: usize,
    /// Spacing of `--from … --to`: log (the default when --from > 0) or linear.
    #[arg(long, value_enum, conflicts_with = "freq")]
    pub spacing: Option<Spacing>,
    /// Explicit frequencies instead of a range: `--freq 0.5,1,2` (Hz).
    #[arg(
        long,
        conflicts_with_all = ["from", "to"],
        value_name = "F1,F2,…",
        value_delimiter = ',',
        value_parser = crate::cli::number,
        allow_hyphen_values = true
    )]
    pub freq: Option<Vec<f64>>,
}

/// A frequency range: no default (`--freq` is the other way to give the
/// frequencies).
#[derive(Debug)]
pub struct Frequencies;

impl Ends for Frequencies {
    const FROM_HELP: &'static str = "Lowest frequency (Hz)";
    const TO_HELP: &'static str = "Highest frequency (Hz)";
}

impl FreqArgs {
    /// The options `--freq F1,F2,…` with these frequencies.
    pub fn list(freqs: Vec<f64>) -> FreqArgs {
        FreqArgs {
            range: Range::new(None, None),
            points: 1000,
            spacing: None,
            freq: Some(freqs),
        }
    }

    /// The frequencies (Hz, ≥ 0, finite).
    pub fn freqs(&self) -> Result<Vec<f64>> {
        if let Some(list) = &self.freq {
            if list.is_empty() || list.len() > MAX_FREQS {
                bail!("--freq: give 1 to {MAX_FREQS} frequencies");
            }
            if let Some(f) = list.iter().find(|f| !(f.is_finite() && **f >= 0.0)) {
                bail!("--freq {}: frequencies must be finite and ≥ 0 Hz", Num(*f));
            }
            return Ok(list.clone());
        }
        let Some((from, to)) = self.range.both() else {
            bail!("give the frequencies: --from HZ --to HZ [--points N], or --freq F1,F2,…");
        };
        let (fs, ts) = (Num(from), Num(to));
        if !(from.is_finite() && from >= 0.0) {
            bail!("--from {fs}: the frequency must be finite and ≥ 0 Hz");
        }
        if !(to.is_finite() && to > from) {
            bail!("--from {fs} --to {ts}: --to must be finite and above --from");
        }
        let n = self.points;
        if !(2..=MAX_FREQS).contains(&n) {
            bail!("--points {n}: give 2 to {MAX_FREQS} frequencies");
        }
        let spacing = self.spacing.unwrap_or(if from > 0.0 {
            Spacing::Log
        } else {
            Spacing::Linear
        });
        let t = |k: usize| k as f64 / (n - 1) as f64;
        Ok(match spacing {
            Spacing::Linear => (0..n).map(|k| from + (to - from) * t(k)).collect(),
            Spacing::Log => {
                if from <= 0.0 {
                    bail!("--spacing log --from {fs}: a log scale needs --from > 0");
                }
                let (a, b) = (from.ln(), to.ln());
                (0..n)
                    .map(|k| match k {
                        0 => from,
                        k if k == n - 1 => to,
                        k => (a + (b - a) * t(k)).exp(),
                    })
                    .collect()
            }
        })
    }
}

/// A comma-separated option's names, trimmed; an empty name (`--inputs ''`,
/// `--inputs a_x,`) is an error naming the option.
pub fn names<'a>(option: &str, list: &'a [String]) -> Result<Vec<&'a str>> {
    let names: Vec<&str> = list.iter().map(|s| s.trim()).collect();
    if let Some((_, n)) = names
        .iter()
        .enumerate()
        .find(|(k, n)| !n.is_empty() && names[..*k].contains(n))
    {
        bail!(
            "{option} {}: `{n}` is named twice; name each once",
            list.join(",")
        );
    }
    if names.iter().any(|s| s.is_empty()) {
        bail!(
            "{option} {}: an empty name; give names separated by commas (e.g. a_x,d_x), or \
             leave the option out for all",
            match list.join(",") {
                j if j.is_empty() => "''".to_string(),
                j => j,
            }
        );
    }
    Ok(names)
}

/// The plant of the loaded model at `spin_hz` with the named inputs and
/// output reports; `option` names the options for errors.
pub fn plant_at(
    l: &Loaded,
    spin_hz: f64,
    inputs: &[&str],
    outputs: &[&str],
    (input_opt, output_opt): (&str, &str),
) -> Result<Plant> {
    if !spin_hz.is_finite() {
        bail!("--spin {spin_hz}: the spin must be a finite number of Hz");
    }
    let info = l.model.info();
    let ins = input_indices(info, inputs).map_err(|e| anyhow!("{input_opt}: {}", plain(&e)))?;
    let outs = output_rows(info, outputs).map_err(|e| anyhow!("{output_opt}: {}", plain(&e)))?;
    let eq = equilibrium_at(l, spin_hz)?;
    Plant::new(l.model.as_ref(), &eq.q, spin_hz, &l.params, &ins, &outs)
        .map_err(|e| anyhow!("{e}{}", hint_for(l, &e)))
}

/// An error's message without the "invalid argument: " prefix.
pub fn plain(e: &rotor_sim::SimError) -> String {
    match e {
        rotor_sim::SimError::InvalidArgument(m) => m.clone(),
        e => e.to_string(),
    }
}

/// The signal a rejection is taken for, as the CLI names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SignalArg {
    /// Fixed in the laboratory (a terrain tilt, an EP signal of a fixed
    /// source): each input driven with its Y′ twin.
    Lab,
    /// Fixed in the rotor: the X′ inputs alone.
    Rotor,
}

/// What a common-mode rejection compares, by the options' names: the
/// common and differential inputs and the output, a vector report whose x
/// and y the norms run over. For a lab signal each input's Y′ twin is
/// found by name and `f_hz` is its lab frequency (`--f-lab`); for a rotor
/// signal `f_hz` is the rotating-frame one (`--f-rot`, `None`: ν_s).
pub fn cmrr_setup(
    info: &rotor_sim::ModelInfo,
    common: &str,
    differential: &str,
    output: &str,
    signal: SignalArg,
    f_hz: Option<f64>,
) -> Result<rotor_sim::CmrrSetup> {
    crate::load::rotating_frame_only(
        info,
        "cmrr",
        "the common-mode rejection compares a signal fixed in the laboratory with one fixed \
         in the rotor, which needs the rotor-fixed inputs of a rotating-frame model; the \
         response to a lab input is `rotor response`",
    )?;
    let c = input_indices(info, &[common]).map_err(|e| anyhow!("--common: {}", plain(&e)))?;
    let d = input_indices(info, &[differential])
        .map_err(|e| anyhow!("--differential: {}", plain(&e)))?;
    if c == d {
        bail!(
            "--common {common} --differential {differential}: the same input; the CMRR compares \
             two inputs"
        );
    }
    let rows = output_rows(info, &[output]).map_err(|e| anyhow!("--output: {}", plain(&e)))?;
    if rows.len() != 3 {
        bail!(
            "--output {output}: the CMRR's norms run over a vector's x and y; give a vector report"
        );
    }
    let signal = match signal {
        SignalArg::Rotor => rotor_sim::CmrrSignal::Rotor { f_rot_hz: f_hz },
        SignalArg::Lab => {
            let twin = |opt: &str, x: &str| -> Result<usize> {
                let t = lab_twin(info, opt, x)?;
                Ok(input_indices(info, &[t.as_str()])
                    .map_err(|e| anyhow!("{opt}: {}", plain(&e)))?[0])
            };
            rotor_sim::CmrrSignal::Lab {
                common_y: twin("--common", common)?,
                differential_y: twin("--differential", differential)?,
                f_lab_hz: f_hz.unwrap_or(0.0),
            }
        }
    };
    Ok(rotor_sim::CmrrSetup {
        common: c[0],
        differential: d[0],
        outputs: rows[..2].to_vec(),
        signal,
    })
}

/// The Y′ twin of the input `x` given to option `opt`, for a lab-fixed
/// signal, or an error that says what would be valid.
pub fn lab_twin(info: &rotor_sim::ModelInfo, opt: &str, x: &str) -> Result<String> {
    input_indices(info, &[x]).map_err(|e| anyhow!("{opt}: {}", plain(&e)))?;
    if twin_name(x).is_none() {
        bail!(
            "{opt} {x}: a lab-fixed signal drives the X' component of an input pair (a name \
             ending in `_x` or `x`, e.g. `a_x`) with its Y' twin; give the X' component, or use \
             --signal rotor for {x} alone; the inputs are: {}",
            info.inputs.join(", ")
        );
    }
    y_twin(info, x).ok_or_else(|| {
        anyhow!(
            "{opt} {x}: a lab-fixed signal drives the input with its Y' twin, and model {} has \
             no input `{}`; give the X' component of a pair (`a_x` with `a_y`) or use \
             --signal rotor; the inputs are: {}",
            info.name,
            twin_name(x).unwrap_or_else(|| format!("{x}_y")),
            info.inputs.join(", ")
        )
    })
}

/// The Y′ twin's name of an X′ name: `a_x` → `a_y`, `Fx` → `Fy`.
fn twin_name(x: &str) -> Option<String> {
    x.strip_suffix("_x")
        .map(|stem| format!("{stem}_y"))
        .or_else(|| x.strip_suffix('x').map(|stem| format!("{stem}y")))
}

/// The Y′ twin of an X′-polarized input, when the model has it as an input.
pub fn y_twin(info: &rotor_sim::ModelInfo, x: &str) -> Option<String> {
    twin_name(x).filter(|t| info.is_input(t))
}

/// The unit of the input parameter `name`: the first comma-separated
/// field of its comment in the model file (`cm/s^2, common-mode …`), or
/// empty.
pub fn input_unit(info: &rotor_sim::ModelInfo, name: &str) -> String {
    info.params
        .iter()
        .find(|p| p.name == name)
        .map(|p| p.unit.split(',').next().unwrap_or("").trim().to_string())
        .unwrap_or_default()
}

/// ` (UNIT)` of the input `name`, or nothing when its unit is not given.
pub fn unit_suffix(info: &rotor_sim::ModelInfo, name: &str) -> String {
    match input_unit(info, name) {
        u if u.is_empty() => String::new(),
        u => format!(" ({u})"),
    }
}

/// A complex number as `[re, im]`.
pub fn complex(z: c64) -> Value {
    json!([z.re, z.im])
}

/// `|z|`, its phase in degrees, `re`, `im` as CSV fields.
pub fn push_complex(out: &mut String, z: c64) {
    csv::push_fields(out, [z.norm(), z.arg().to_degrees(), z.re, z.im]);
}

/// CSV header fields for a complex column `name`.
pub fn complex_header(name: &str) -> String {
    format!("{name}_mag,{name}_phase_deg,{name}_re,{name}_im")
}

/// The modes at the plant's equilibrium (`None` when they cannot be found:
/// then nothing is marked or noted).
pub fn plant_modes(l: &Loaded, plant: &Plant) -> Option<rotor_sim::Modes> {
    let eq = rotor_sim::Equilibrium {
        spin_hz: plant.spin_hz,
        q: plant.q0.clone(),
        residual: 0.0,
        step: 0.0,
        iterations: 0,
    };
    rotor_sim::modes::modes_at(
        l.model.as_ref(),
        &eq,
        &l.params,
        &rotor_sim::ModeOptions::default(),
    )
    .ok()
}

/// Say on stderr when the rotor is unstable at the spin of `modes`: the
/// response (and the thermal noise) is then the formal steady state, which
/// a real rotor reaches only under whirl control. The growing mode is named
/// by its line in the laboratory, the member of its conjugate pair that
/// carries the motion there (its lab weight ≥ ½), not by its image.
pub fn note_if_unstable(l: &Loaded, plant: &Plant, modes: Option<&rotor_sim::Modes>) {
    let Some(m) = modes else { return };
    if let Ok(g) = crate::growth::verdict(l, &plant.q0, m) {
        if g.unstable {
            eprintln!(
                "note: the rotor is unstable at ν_s = {} Hz (max Re s = {:.3e} 1/s, a {} whirl at \
                 {:.6} Hz in the laboratory): this is the formal steady state, reached only with \
                 the whirl controlled",
                Num(m.spin_hz),
                g.max_re,
                g.whirl,
                g.whirl_hz.abs()
            );
        }
    }
}

/// The positive rotating-frame frequencies (Hz) of `modes`, for marking
/// resonances on a plot.
pub fn mode_freqs(modes: Option<&rotor_sim::Modes>) -> Vec<f64> {
    let mut f: Vec<f64> = modes
        .map(|m| {
            m.modes
                .iter()
                .map(|m| m.freq_rot_hz.abs())
                .filter(|f| *f > 0.0)
                .collect()
        })
        .unwrap_or_default();
    f.sort_by(f64::total_cmp);
    f.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs());
    f
}
