//! `rotor statespace`: the state-space form `Ẋ = A X + B u`, `y = C X + D u`
//! at the equilibrium of one spin, with the names of states, inputs and
//! outputs, for python-control's `ss` or MATLAB's.

use anyhow::Result;
use clap::Args;
use serde_json::json;

use crate::forced::{names, plant_at};
use crate::json::matrix;
use crate::load::{ModelArgs, load};
use rotor_sim::Num;

#[derive(Debug, Args)]
pub struct StatespaceArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    /// Inputs (force amplitudes), comma-separated; default: all of the model's inputs.
    #[arg(long, value_name = "NAME,…", value_delimiter = ',')]
    pub inputs: Vec<String>,
    /// Outputs (reports, all their components), comma-separated; default: every report.
    #[arg(long, value_name = "REPORT,…", value_delimiter = ',')]
    pub outputs: Vec<String>,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
}

pub fn run(a: StatespaceArgs) -> Result<()> {
    let l = load(&a.model)?;
    crate::load::note_viscous_equivalent(l.model.info());
    let info = l.model.info();
    let all_reports: Vec<String> = info.reports.iter().map(|r| r.name.clone()).collect();
    let inputs = if a.inputs.is_empty() {
        info.inputs.clone()
    } else {
        a.inputs.clone()
    };
    let outputs = if a.outputs.is_empty() {
        all_reports
    } else {
        a.outputs.clone()
    };
    let plant = plant_at(
        &l,
        a.spin,
        &names("--inputs", &inputs)?,
        &names("--outputs", &outputs)?,
        ("--inputs", "--outputs"),
    )?;
    let ss = plant
        .state_space(info)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let (nx, m, p) = (ss.states.len(), ss.inputs.len(), ss.outputs.len());
    if a.json {
        let obj = json!({
            "model": info.name, "spin_hz": a.spin, "equilibrium": plant.q0,
            "states": ss.states, "inputs": ss.inputs, "outputs": ss.outputs,
            "A": matrix(nx, nx, &ss.a), "B": matrix(nx, m, &ss.b), "C": matrix(p, nx, &ss.c),
            "D": matrix(p, m, &ss.d),
        });
        crate::capture::json(obj)?;
        return Ok(());
    }
    println!(
        "{} ({}) at ν_s = {} Hz: {nx} states, {m} inputs, {p} outputs",
        info.name,
        l.source,
        Num(a.spin)
    );
    println!("states:  {}", ss.states.join(", "));
    println!("inputs:  {}", ss.inputs.join(", "));
    println!("outputs: {}", ss.outputs.join(", "));
    let show = |name: &str, r: usize, c: usize, v: &[f64]| {
        println!("{name} ({r} × {c}):");
        for i in 0..r {
            let line: Vec<String> = (0..c).map(|j| format!("{:>13.6e}", v[i * c + j])).collect();
            println!("  {}", line.join(" "));
        }
    };
    show("A", nx, nx, &ss.a);
    show("B", nx, m, &ss.b);
    show("C", p, nx, &ss.c);
    println!("D = 0 ({p} × {m}): the inputs do not enter the reports");
    Ok(())
}
