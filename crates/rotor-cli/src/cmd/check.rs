//! `rotor check`: compile a model file and report its diagnostics, or its
//! size and operation counts.

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use clap::Args;

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The model file.
    #[arg(value_name = "PATH")]
    pub file: PathBuf,
}

pub fn run(a: CheckArgs) -> Result<()> {
    let file = a.file;
    let m = rotor_gen::compile_file(&file).map_err(|e| anyhow!("{}", e.render().trim_end()))?;
    if !m.warnings_text.is_empty() {
        eprintln!("{}", m.warnings_text.trim_end());
    }
    println!(
        "{}: ok — {} coordinates, {} parameters, {} derived, {} reports",
        file.display(),
        m.n(),
        m.meta.params.len(),
        m.meta.derived.len(),
        m.meta.reports.len()
    );
    println!("  frame:   {}", super::models::frame_and_units(&m.meta));
    println!("  inputs:  {}", super::models::list_or_none(&m.meta.inputs));
    println!("  damping: {}", super::models::damping_list(&m.meta));
    println!("  residual + Jacobian: {}", m.residual.counts);
    println!("  five matrices:       {}", m.matrices.counts);
    println!(
        "  derivation {:.2} ms, CSE {:.2} ms",
        m.timings.derive.as_secs_f64() * 1e3,
        m.timings.cse.as_secs_f64() * 1e3
    );
    for note in not_dissipative(&crate::interp::InterpretedModel::new(m)) {
        eprintln!("{note}");
    }
    Ok(())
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
