//! `rotor modes`: the equilibrium and the normal modes at one spin.

use anyhow::Result;
use clap::Args;
use rotor_sim::{InstabilityKind, Num};
use serde_json::{Value, json};

use crate::growth;
use crate::json::param_map;
use crate::load::{ModelArgs, load, modes_at_spin};

#[derive(Debug, Args)]
pub struct ModesArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
}

pub fn run(a: ModesArgs) -> Result<()> {
    let spin = a.spin;
    let l = load(&a.model)?;
    let (eq, modes) = modes_at_spin(&l, spin)?;
    let info = l.model.info();
    let verdict = growth::verdict(&l, &eq.q, &modes).ok();
    let named = rotor_sim::naming::characterize(l.model.as_ref(), &eq.q, &l.params, &modes);
    let unstable = verdict.as_ref().filter(|v| v.unstable);
    if a.json {
        let (p, d, nonfinite) = param_map(info, &l.params, &l.derived);
        let ms: Vec<Value> = modes
            .modes
            .iter()
            .zip(&named)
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
        let max_growth = verdict.as_ref().map_or(0.0, |v| v.max_re);
        let obj = json!({
            "model": info.name, "spin_hz": spin, "coordinates": info.coordinates,
            "params": p, "derived": d, "nonfinite": nonfinite, "equilibrium": eq.q, "residual_norm": eq.residual,
            "newton_iterations": eq.iterations,
            "equilibrium_isolated": rotor_sim::not_isolated(
                l.model.as_ref(), &eq, &l.params, &Default::default()).is_none(),
            "stable": unstable.is_none(),
            "max_growth": max_growth, "growth_threshold": verdict.as_ref().map(|v| v.threshold),
            "instability": unstable.map(|v| v.kind.to_string()),
            "modes": ms,
        });
        crate::capture::json(obj)?;
        return Ok(());
    }
    println!("{} ({}) at ν_s = {} Hz", info.name, l.source, Num(spin));
    println!(
        "equilibrium (residual {:.3e}, {} Newton iterations):",
        eq.residual, eq.iterations
    );
    for (c, q) in info.coordinates.iter().zip(&eq.q) {
        println!("  {c:>10} = {q:+.12e}");
    }
    println!(
        "{:>5} {:>16} {:>16} {:>14} {:>14} {:>8}  {:<8} {:<12} kinetic energy by body",
        "mode", "Re s (1/s)", "Im s (1/s)", "ν_rot (Hz)", "ν (Hz)", "lab wt", "whirl", "label"
    );
    for (k, (m, c)) in modes.modes.iter().zip(&named).enumerate() {
        let shares: Vec<String> = c
            .energy_shares
            .iter()
            .map(|(b, v)| format!("{b} {:.0}%", 100.0 * v))
            .collect();
        println!(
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
        );
    }
    println!("mode shapes (coordinate amplitudes, largest = 1; |q| and phase in degrees):");
    for (k, c) in named.iter().enumerate() {
        let amps: Vec<String> = info
            .coordinates
            .iter()
            .zip(&c.shape)
            .map(|(name, z)| format!("{name} {:.4}∠{:.1}", z.norm(), z.arg().to_degrees()))
            .collect();
        println!("{:>5}  {}", k + 1, amps.join("  "));
    }
    if let Some(v) = verdict
        .as_ref()
        .filter(|v| !v.unstable && v.threshold_is_rounding && v.max_re > 0.0)
    {
        println!(
            "stable up to rounding: max Re s = {:.3e} 1/s is within the rounding of its \
             eigenvalue ({:.3e} 1/s), which nearly coincides with another (a multiple, \
             nearly defective eigenvalue, e.g. of a free body): Re s = 0 up to rounding",
            v.max_re, v.threshold
        );
    }
    if let Some(v) = unstable {
        println!(
            "UNSTABLE: max Re s = {:.3e} 1/s (a {} whirl at ν = {:.6} Hz in the laboratory)",
            v.max_re,
            v.whirl.as_str(),
            v.whirl_hz
        );
        match v.kind {
            InstabilityKind::Divergence => println!(
                "  a real positive eigenvalue: the equilibrium is statically unstable (divergence) — \
                 the net restoring stiffness of a mode is negative here (e.g. dL past its maximum, \
                 or between the two critical speeds of an anisotropic suspension)"
            ),
            InstabilityKind::Flutter => println!(
                "  a complex pair with Re s > 0: a growing whirl (flutter), e.g. rotating damping \
                 in supercritical rotation, or coalescing modes"
            ),
        }
    }
    Ok(())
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
