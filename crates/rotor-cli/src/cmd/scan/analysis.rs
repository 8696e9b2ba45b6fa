//! The analysis a scan runs at each point, from the command line.

use super::form::encode;
use super::{ScanAnalysis, ScanArgs, refuse_unused};
use crate::forced::{SignalArg, cmrr_setup};
use crate::load::{Loaded, vector_reports};
use anyhow::{Result, anyhow, bail};
use clap::ValueEnum;
use rotor_sim::Num;
use rotor_sim::scan::Analysis;

/// The name `--analysis` takes for `a`.
pub(super) fn analysis_name(a: ScanAnalysis) -> String {
    a.to_possible_value()
        .map_or_else(|| format!("{a:?}"), |v| v.get_name().to_string())
}

/// The analysis with its settings, and its definition for the CSV (its
/// name and settings, names encoded).
pub(super) fn analysis_of(a: &ScanArgs, l: &Loaded) -> Result<(Analysis, String)> {
    let info = l.model.info();
    let spin = || -> Result<f64> {
        let s = a
            .spin
            .ok_or_else(|| anyhow!("--analysis {} needs --spin HZ", analysis_name(a.analysis)))?;
        if !s.is_finite() {
            bail!("--spin {s}: the spin must be a finite number of Hz");
        }
        Ok(s)
    };
    refuse_unused(a)?;
    Ok(match a.analysis {
        ScanAnalysis::Modes => {
            let spin_hz = spin()?;
            (
                Analysis::Modes { spin_hz },
                format!("modes spin_hz={}", Num(spin_hz)),
            )
        }
        ScanAnalysis::ZeroSpin => {
            if let Some(s) = a.spin {
                bail!(
                    "--spin {}: the zero-spin analysis is at ν_s = 0; drop --spin (or use --analysis modes)",
                    rotor_sim::Num(s)
                );
            }
            (Analysis::Modes { spin_hz: 0.0 }, "zero-spin".into())
        }
        ScanAnalysis::Instability => {
            let (from, to) = (a.range.from.unwrap_or(0.05), a.range.to.unwrap_or(4.0));
            let step = a.step.unwrap_or(1e-3);
            crate::sweep::check_range(from, to)?;
            crate::sweep::check_step(from, to, step, l.model.info().n())?;
            (
                Analysis::Instability {
                    from_hz: from,
                    to_hz: to,
                    step_hz: step,
                },
                format!(
                    "instability from_hz={} to_hz={} step_hz={}",
                    Num(from),
                    Num(to),
                    Num(step)
                ),
            )
        }
        ScanAnalysis::Cmrr => {
            let spin_hz = spin()?;
            let need = |v: &Option<String>, opt: &str, what: &str| {
                v.clone()
                    .ok_or_else(|| anyhow!("--analysis cmrr needs {opt} ({what})"))
            };
            let common = need(&a.common, "--common NAME", "the common-mode input")?;
            let differential = need(
                &a.differential,
                "--differential NAME",
                "the differential input",
            )?;
            let output = need(&a.output, "--output REPORT", "a vector report")?;
            let signal = a.signal.unwrap_or(SignalArg::Lab);
            let setup = cmrr_setup(info, &common, &differential, &output, signal, None)?;
            let signal = setup.signal.name();
            (
                Analysis::Cmrr { spin_hz, setup },
                format!(
                    "cmrr spin_hz={} common={} differential={} output={} signal={signal}",
                    Num(spin_hz),
                    encode(&common),
                    encode(&differential),
                    encode(&output)
                ),
            )
        }
        ScanAnalysis::Selfcenter => {
            crate::load::rotating_frame_only(
                info,
                "--analysis selfcenter",
                crate::load::SELFCENTER_NEEDS_ROTATING,
            )?;
            let spin_hz = spin()?;
            let vectors = vector_reports(info);
            if vectors.is_empty() {
                bail!(
                    "--analysis selfcenter: model {} reports no vector",
                    info.name
                );
            }
            (
                Analysis::Selfcenter { spin_hz, vectors },
                format!("selfcenter spin_hz={}", Num(spin_hz)),
            )
        }
    })
}
