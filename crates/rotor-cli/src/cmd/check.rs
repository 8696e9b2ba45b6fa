//! `rotor check`: compile a model file and report its diagnostics, or its
//! size and operation counts.

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Result, anyhow};
use clap::Args;
use rotor_sim::ModelInfo;

use crate::report::{Report, Request, emit};

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The model file.
    #[arg(value_name = "PATH")]
    pub file: PathBuf,
}

/// A model file that compiled: its description, its size and operation
/// counts, the time its derivation took, and the damping sources that are
/// not dissipative.
pub struct CheckReport {
    /// The file, as given.
    pub file: PathBuf,
    /// What it describes.
    pub info: ModelInfo,
    /// The operation counts of the residual and Jacobian tape.
    pub residual_counts: String,
    /// The operation counts of the five matrices' tape.
    pub matrix_counts: String,
    /// The derivation's and the CSE's time (ms).
    pub derive_ms: f64,
    /// The CSE's time (ms).
    pub cse_ms: f64,
    /// A warning for each damping source that feeds energy in.
    pub not_dissipative: Vec<String>,
}

pub fn run(a: CheckArgs) -> Result<()> {
    emit(&check(a.file)?, Request::stdout(false))
}

/// Compile `file`, its warnings said on stderr.
pub fn check(file: PathBuf) -> Result<CheckReport> {
    let m = rotor_gen::compile_file(&file).map_err(|e| anyhow!("{}", e.render().trim_end()))?;
    if !m.warnings_text.is_empty() {
        eprintln!("{}", m.warnings_text.trim_end());
    }
    let (residual_counts, matrix_counts) =
        (m.residual.counts.to_string(), m.matrices.counts.to_string());
    let (derive_ms, cse_ms) = (
        m.timings.derive.as_secs_f64() * 1e3,
        m.timings.cse.as_secs_f64() * 1e3,
    );
    let info = m.meta.clone();
    let not_dissipative = not_dissipative(&crate::interp::InterpretedModel::new(m));
    Ok(CheckReport {
        file,
        info,
        residual_counts,
        matrix_counts,
        derive_ms,
        cse_ms,
        not_dissipative,
    })
}

impl Report for CheckReport {
    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let i = &self.info;
        writeln!(
            out,
            "{}: ok — {} coordinates, {} parameters, {} derived, {} reports",
            self.file.display(),
            i.n(),
            i.params.len(),
            i.derived.len(),
            i.reports.len()
        )?;
        writeln!(out, "  frame:   {}", super::models::frame_and_units(i))?;
        writeln!(out, "  inputs:  {}", super::models::list_or_none(&i.inputs))?;
        writeln!(out, "  damping: {}", super::models::damping_list(i))?;
        writeln!(out, "  residual + Jacobian: {}", self.residual_counts)?;
        writeln!(out, "  five matrices:       {}", self.matrix_counts)?;
        writeln!(
            out,
            "  derivation {:.2} ms, CSE {:.2} ms",
            self.derive_ms, self.cse_ms
        )
    }

    fn closing(&self, out: &mut dyn Write) -> io::Result<()> {
        out.flush()?;
        for note in &self.not_dissipative {
            eprintln!("{note}");
        }
        Ok(())
    }
}

/// Warnings for the damping sources that are not dissipative at the start
/// point with the default parameters, at rest and at a spin of 1 Hz: each
/// source's part of `-sym(B1)` must be positive semi-definite for
/// fluctuation-dissipation (`rotor noise` refuses such a source).
fn not_dissipative(model: &dyn rotor_sim::Model) -> Vec<String> {
    use rotor_sim::forced::{Dissipation, dissipation_of};
    let info = model.info();
    let (n, k) = (info.n(), info.damping.len());
    let (q, p) = (&info.initial_guess, info.default_params());
    let mut warned: Vec<&str> = Vec::new();
    let mut out = Vec::new();
    for spin_hz in [0.0, 1.0] {
        let mut parts = vec![0.0; k * n * n];
        model.damping_terms(q, rotor_sim::omega_of_hz(spin_hz), &p, &mut parts);
        for (name, b1) in info.damping.iter().zip(parts.chunks_exact(n * n)) {
            // (An active force may feed energy: it has no thermal noise.)
            if warned.contains(&name.as_str()) || info.is_active(name) {
                continue;
            }
            if let Dissipation::FeedsEnergy { lowest, .. } = dissipation_of(n, b1) {
                warned.push(name);
                out.push(format!(
                    "warning: the damping source `{name}` is not dissipative at the start point \
                     with the default parameters (ν_s = {spin_hz} Hz): its part of -sym(B1) has \
                     the eigenvalue {lowest:e}; it feeds energy in, and `rotor noise` refuses it"
                ));
            }
        }
    }
    out
}
