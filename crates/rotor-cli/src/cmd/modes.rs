//! `rotor modes`: the equilibrium and the normal modes at one spin.

use std::io::{self, Write};

use anyhow::Result;
use clap::Args;
use rotor_sim::naming::ModeCharacter;
use rotor_sim::{Equilibrium, Growth, InstabilityKind, ModelInfo, Modes, Num};
use serde_json::{Value, json};

use crate::args::JsonOption;
use crate::growth;
use crate::json::param_map;
use crate::load::{Loaded, ModelArgs, load, modes_at_spin};
use crate::report::{Report, Request, emit};

#[derive(Debug, Args)]
pub struct ModesArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    #[command(flatten)]
    pub stdout: JsonOption,
}

/// The equilibrium and the modes of a model at one spin, each mode in
/// words, and the verdict on its stability.
pub struct ModesReport<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The equilibrium.
    pub equilibrium: Equilibrium,
    /// Whether the equilibrium is isolated (its Jacobian regular).
    pub isolated: bool,
    /// The modes.
    pub modes: Modes,
    /// Each mode's shape, energy shares and label, in the order of `modes`.
    pub characters: Vec<ModeCharacter>,
    /// The stability verdict, where it could be reached.
    pub verdict: Option<Growth>,
}

pub fn run(a: ModesArgs) -> Result<()> {
    let l = load(&a.model)?;
    emit(&modes_report(&l, a.spin)?, Request::stdout(a.stdout.json))
}

/// The modes of `l` at `spin` (Hz), with their words and verdict.
pub fn modes_report(l: &Loaded, spin: f64) -> Result<ModesReport<'_>> {
    let (eq, modes) = modes_at_spin(l, spin)?;
    let verdict = growth::verdict(l, &eq.q, &modes).ok();
    let characters = rotor_sim::naming::characterize(l.model.as_ref(), &eq.q, &l.params, &modes);
    let isolated =
        rotor_sim::not_isolated(l.model.as_ref(), &eq, &l.params, &Default::default()).is_none();
    Ok(ModesReport {
        loaded: l,
        spin_hz: spin,
        equilibrium: eq,
        isolated,
        modes,
        characters,
        verdict,
    })
}

impl ModesReport<'_> {
    fn info(&self) -> &ModelInfo {
        self.loaded.model.info()
    }

    /// The verdict, when it is unstable.
    fn unstable(&self) -> Option<&Growth> {
        self.verdict.as_ref().filter(|v| v.unstable)
    }

    /// The table of modes: frequencies, lab weight, whirl, label and
    /// energy shares, a line each.
    fn mode_table(&self, out: &mut dyn Write) -> io::Result<()> {
        writeln!(
            out,
            "{:>5} {:>16} {:>16} {:>14} {:>14} {:>8}  {:<8} {:<12} kinetic energy by body",
            "mode", "Re s (1/s)", "Im s (1/s)", "ν_rot (Hz)", "ν (Hz)", "lab wt", "whirl", "label"
        )?;
        for (k, (m, c)) in self.modes.modes.iter().zip(&self.characters).enumerate() {
            let shares: Vec<String> = c
                .energy_shares
                .iter()
                .map(|(b, v)| format!("{b} {:.0}%", 100.0 * v))
                .collect();
            writeln!(
                out,
                "{:>5} {:>16.6e} {:>16.9} {:>14.9} {:>14.9} {:>8}  {:<8} {:<12} {}",
                k + 1,
                m.re,
                m.im,
                m.freq_rot_hz,
                m.freq_hz,
                weight_text(m.nr_weight),
                m.whirl.as_str(),
                c.label.map_or("-", |l| l.as_str()),
                shares.join(" ")
            )?;
        }
        Ok(())
    }

    /// The verdict in words: stable up to rounding, or unstable and how.
    fn verdict_text(&self, out: &mut dyn Write) -> io::Result<()> {
        if let Some(v) = self
            .verdict
            .as_ref()
            .filter(|v| !v.unstable && v.threshold_is_rounding && v.max_re > 0.0)
        {
            writeln!(
                out,
                "stable up to rounding: max Re s = {:.3e} 1/s is within the rounding of its \
                 eigenvalue ({:.3e} 1/s), which nearly coincides with another (a multiple, \
                 nearly defective eigenvalue, e.g. of a free body): Re s = 0 up to rounding",
                v.max_re, v.threshold
            )?;
        }
        let Some(v) = self.unstable() else {
            return Ok(());
        };
        writeln!(
            out,
            "UNSTABLE: max Re s = {:.3e} 1/s (a {} whirl at ν = {:.6} Hz in the laboratory)",
            v.max_re,
            v.whirl.as_str(),
            v.whirl_hz
        )?;
        match v.kind {
            InstabilityKind::Divergence => writeln!(
                out,
                "  a real positive eigenvalue: the equilibrium is statically unstable (divergence) — \
                 the net restoring stiffness of a mode is negative here (e.g. dL past its maximum, \
                 or between the two critical speeds of an anisotropic suspension)"
            ),
            InstabilityKind::Flutter => writeln!(
                out,
                "  a complex pair with Re s > 0: a growing whirl (flutter), e.g. rotating damping \
                 in supercritical rotation, or coalescing modes"
            ),
        }
    }
}

impl Report for ModesReport<'_> {
    fn json(&self) -> Value {
        let (info, l, eq) = (self.info(), self.loaded, &self.equilibrium);
        let (p, d, nonfinite) = param_map(info, &l.params, &l.derived);
        let ms: Vec<Value> = self
            .modes
            .modes
            .iter()
            .zip(&self.characters)
            .map(|(m, c)| {
                let shape: Vec<Value> = c.shape.iter().map(|z| json!([z.re, z.im])).collect();
                let shares: serde_json::Map<String, Value> = c
                    .energy_shares
                    .iter()
                    .map(|(b, v)| (b.clone(), json!(v)))
                    .collect();
                json!({"re": m.re, "im": m.im, "freq_rot_hz": m.freq_rot_hz, "freq_hz": m.freq_hz,
                       "nr_weight": m.nr_weight.is_finite().then_some(m.nr_weight),
                       "whirl": m.whirl.as_str(), "label": c.label.map(|l| l.as_str()),
                       "shape": shape, "energy_shares": shares})
            })
            .collect();
        let verdict = self.verdict.as_ref();
        let unstable = self.unstable();
        json!({
            "model": info.name, "spin_hz": self.spin_hz, "coordinates": info.coordinates,
            "params": p, "derived": d, "nonfinite": nonfinite, "equilibrium": eq.q, "residual_norm": eq.residual,
            "newton_iterations": eq.iterations,
            "equilibrium_isolated": self.isolated,
            "stable": unstable.is_none(),
            "max_growth": verdict.map_or(0.0, |v| v.max_re), "growth_threshold": verdict.map(|v| v.threshold),
            "instability": unstable.map(|v| v.kind.to_string()),
            "modes": ms,
        })
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (info, eq) = (self.info(), &self.equilibrium);
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz",
            info.name,
            self.loaded.source,
            Num(self.spin_hz)
        )?;
        writeln!(
            out,
            "equilibrium (residual {:.3e}, {} Newton iterations):",
            eq.residual, eq.iterations
        )?;
        for (c, q) in info.coordinates.iter().zip(&eq.q) {
            writeln!(out, "  {c:>10} = {q:+.12e}")?;
        }
        self.mode_table(out)?;
        writeln!(
            out,
            "mode shapes (coordinate amplitudes, largest = 1; |q| and phase in degrees):"
        )?;
        for (k, c) in self.characters.iter().enumerate() {
            let amps: Vec<String> = info
                .coordinates
                .iter()
                .zip(&c.shape)
                .map(|(name, z)| format!("{name} {:.4}∠{:.1}", z.norm(), z.arg().to_degrees()))
                .collect();
            writeln!(out, "{:>5}  {}", k + 1, amps.join("  "))?;
        }
        self.verdict_text(out)
    }
}

/// A lab weight in the table: four decimals, an exponent below 1e-3 (an
/// image's weight is the size of the rotor's asymmetry), `-` without one.
pub fn weight_text(w: f64) -> String {
    if !w.is_finite() {
        "-".into()
    } else if w == 0.0 || w >= 1e-3 {
        format!("{w:.4}")
    } else {
        format!("{w:.1e}")
    }
}
