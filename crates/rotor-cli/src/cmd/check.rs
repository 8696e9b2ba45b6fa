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
    println!("  inputs:  {}", super::models::list_or_none(&m.meta.inputs));
    println!(
        "  damping: {}",
        super::models::list_or_none(&m.meta.damping)
    );
    println!("  residual + Jacobian: {}", m.residual.counts);
    println!("  five matrices:       {}", m.matrices.counts);
    println!(
        "  derivation {:.2} ms, CSE {:.2} ms",
        m.timings.derive.as_secs_f64() * 1e3,
        m.timings.cse.as_secs_f64() * 1e3
    );
    Ok(())
}
