//! `rotor sensitivity`: which parameter moves which mode. Exact first-order
//! sensitivities of every mode's frequency and growth rate to the
//! parameters, the equilibrium's shift included (rotor-sim's
//! `sensitivity`).

use std::io::{self, Write};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::naming::ModeCharacter;
use rotor_sim::{Equilibrium, ModeSensitivity, Modes, Num, Sensitivities};
use serde_json::{Map, Value, json};

use crate::args::JsonOption;
use crate::load::{Loaded, ModelArgs, load, modes_at_spin, param_index};
use crate::report::{Report, Request, emit};

#[derive(Debug, Args)]
pub struct SensitivityArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    /// The parameters to differentiate by, comma-separated (default: every
    /// free parameter of the model).
    #[arg(long, value_name = "NAME,…", value_delimiter = ',')]
    pub params: Vec<String>,
    /// In the table, show only the K most influential parameters of each
    /// mode (the JSON always has all).
    #[arg(long, value_name = "K", value_parser = crate::cli::count, allow_hyphen_values = true)]
    pub top: Option<usize>,
    #[command(flatten)]
    pub stdout: JsonOption,
}

/// The indices of the parameters named by `--params`, or all.
fn chosen_params(l: &Loaded, names: &[String]) -> Result<Vec<usize>> {
    let info = l.model.info();
    if names.is_empty() {
        return Ok((0..info.params.len()).collect());
    }
    let mut out = Vec::new();
    for name in names {
        let name = name.trim();
        if name.is_empty() {
            bail!(
                "--params {}: an empty name; give NAME,NAME,…",
                names.join(",")
            );
        }
        let k = param_index(info, name).map_err(|why| anyhow!("--params {name}: {why}"))?;
        if out.contains(&k) {
            bail!("--params: `{name}` is named twice");
        }
        out.push(k);
    }
    Ok(out)
}

/// A number for JSON: finite, or null.
fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The sensitivities of every mode at one spin to the chosen parameters.
pub struct SensitivityReport<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The parameters differentiated by (indices into the model's).
    pub which: Vec<usize>,
    /// The equilibrium.
    pub equilibrium: Equilibrium,
    /// The modes.
    pub modes: Modes,
    /// Each mode's derivatives, in the order of `modes`.
    pub sensitivities: Sensitivities,
    /// Each mode in words, in the order of `modes`.
    pub characters: Vec<ModeCharacter>,
    /// How many parameters the table shows per mode (all: `None`).
    pub top: Option<usize>,
}

pub fn run(a: SensitivityArgs) -> Result<()> {
    let l = load(&a.model)?;
    let which = chosen_params(&l, &a.params)?;
    if a.top == Some(0) {
        bail!("--top 0: show at least one parameter per mode (K ≥ 1), or leave --top out for all");
    }
    let (eq, modes) = modes_at_spin(&l, a.spin)?;
    let sensitivities =
        rotor_sim::sensitivities(l.model.as_ref(), &eq.q, a.spin, &l.params, &modes, &which)
            .map_err(|e| anyhow!("{e}"))?;
    let characters = rotor_sim::naming::characterize(l.model.as_ref(), &eq.q, &l.params, &modes);
    let report = SensitivityReport {
        loaded: &l,
        spin_hz: a.spin,
        which,
        equilibrium: eq,
        modes,
        sensitivities,
        characters,
        top: a.top,
    };
    emit(&report, Request::stdout(a.stdout.json))
}

impl SensitivityReport<'_> {
    /// The chosen parameters' names.
    fn names(&self) -> Vec<&str> {
        let info = self.loaded.model.info();
        self.which
            .iter()
            .map(|&j| info.params[j].name.as_str())
            .collect()
    }
}

impl Report for SensitivityReport<'_> {
    fn json(&self) -> Value {
        let (l, info) = (self.loaded, self.loaded.model.info());
        let names = self.names();
        let ms: Vec<Value> = self
            .modes
            .modes
            .iter()
            .zip(&self.sensitivities.modes)
            .map(|(m, s)| {
                let by_name = |f: &dyn Fn(usize) -> f64| -> Map<String, Value> {
                    names
                        .iter()
                        .enumerate()
                        .map(|(c, n)| (n.to_string(), num(f(c))))
                        .collect()
                };
                let value = |c: usize| l.params[self.which[c]];
                json!({
                    "re": m.re, "im": m.im, "freq_hz": m.freq_hz,
                    "d_freq_hz": by_name(&|c| s.d_freq_hz(c)),
                    "d_re": by_name(&|c| s.d_re(c)),
                    "p_d_freq_hz": by_name(&|c| value(c) * s.d_freq_hz(c)),
                    "p_d_re": by_name(&|c| value(c) * s.d_re(c)),
                    "defective": s.defective,
                })
            })
            .collect();
        // The parameters set to ±inf, by name (their p·∂/∂p are null).
        let (_, _, nonfinite) = crate::json::param_map(info, &l.params, &l.derived);
        json!({
            "model": info.name, "spin_hz": self.spin_hz, "params": names,
            "nonfinite": nonfinite, "equilibrium": self.equilibrium.q, "modes": ms,
        })
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (l, info) = (self.loaded, self.loaded.model.info());
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz: sensitivities of {} modes to {} parameters",
            info.name,
            l.source,
            Num(self.spin_hz),
            self.modes.modes.len(),
            self.which.len()
        )?;
        writeln!(
            out,
            "∂ν/∂p in Hz and ∂Re s/∂p in 1/s per unit of p; sorted by influence |p·∂ν/∂p| \
             (the frequency change for a 100 % change of p), then |∂ν/∂p|"
        )?;
        let rows = self
            .modes
            .modes
            .iter()
            .zip(&self.sensitivities.modes)
            .zip(&self.characters);
        for (k, ((m, s), c)) in rows.enumerate() {
            writeln!(out)?;
            writeln!(
                out,
                "mode {}: ν = {:.9} Hz, Re s = {:.6e} 1/s, {} whirl{}",
                k + 1,
                m.freq_hz,
                m.re,
                m.whirl.as_str(),
                c.label
                    .map_or(String::new(), |l| format!(", {}", l.as_str()))
            )?;
            if s.defective {
                writeln!(
                    out,
                    "  defective (two eigenvalues coalesce here): no derivative exists at this spin"
                )?;
                continue;
            }
            mode_table(out, l, &self.which, s, self.top)?;
        }
        Ok(())
    }
}

/// One mode's table, most influential parameter first.
fn mode_table(
    out: &mut dyn Write,
    l: &Loaded,
    which: &[usize],
    s: &ModeSensitivity,
    top: Option<usize>,
) -> io::Result<()> {
    let info = l.model.info();
    let influence = |c: usize| {
        let p = l.params[which[c]];
        let rel = (p * s.d_freq_hz(c)).abs();
        (
            if rel.is_finite() { rel } else { 0.0 },
            s.d_freq_hz(c).abs(),
        )
    };
    let mut order: Vec<usize> = (0..which.len()).collect();
    order.sort_by(|&x, &y| {
        let (a, b) = (influence(x), influence(y));
        b.0.total_cmp(&a.0).then(b.1.total_cmp(&a.1))
    });
    let width = which
        .iter()
        .map(|&j| info.params[j].name.chars().count())
        .max()
        .unwrap_or(0)
        .max(9);
    writeln!(
        out,
        "  {:<width$} {:>13} {:>15} {:>16} {:>15} {:>17}",
        "parameter", "value", "∂ν/∂p", "p·∂ν/∂p (Hz)", "∂Re s/∂p", "p·∂Re s/∂p (1/s)"
    )?;
    // A product p·∂/∂p of a parameter set to ±inf has no value: shown as
    // `-`, and said why below the table (the JSON has null).
    let cell = |x: f64, w: usize| {
        if x.is_finite() {
            format!("{:>w$.6e}", unsigned_zero(x))
        } else {
            format!("{:>w$}", "-")
        }
    };
    let mut infinite = Vec::new();
    for &c in order.iter().take(top.unwrap_or(usize::MAX)) {
        let j = which[c];
        let p = l.params[j];
        if !p.is_finite() {
            infinite.push(format!("{} = {}", info.params[j].name, Num(p)));
        }
        writeln!(
            out,
            "  {:<width$} {:>13.6e} {} {} {} {}",
            info.params[j].name,
            p,
            cell(s.d_freq_hz(c), 15),
            cell(p * s.d_freq_hz(c), 16),
            cell(s.d_re(c), 15),
            cell(p * s.d_re(c), 17)
        )?;
    }
    if !infinite.is_empty() {
        writeln!(
            out,
            "  (-: no p·∂/∂p for {}: a change relative to an infinite value has no size; \
             ∂/∂p is per unit of p)",
            infinite.join(", ")
        )?;
    }
    if let Some(k) = top.filter(|&k| k < which.len()) {
        writeln!(out, "  … {} more (--top {k})", which.len() - k)?;
    }
    Ok(())
}

/// `x`, with −0 as 0 (a table shows no sign on a zero).
fn unsigned_zero(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x }
}
