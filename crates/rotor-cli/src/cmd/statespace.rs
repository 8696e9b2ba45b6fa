//! `rotor statespace`: the state-space form `Ẋ = A X + B u`, `y = C X + D u`
//! at the equilibrium of one spin, with the names of states, inputs and
//! outputs, for python-control's `ss` or MATLAB's.

use std::io::{self, Write};

use anyhow::Result;
use clap::Args;
use rotor_sim::{Num, StateSpace};
use serde_json::{Value, json};

use crate::args::JsonOption;
use crate::forced::{names, plant_at};
use crate::json::matrix;
use crate::load::{Loaded, ModelArgs, load};
use crate::report::{Report, Request, emit};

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
    #[command(flatten)]
    pub stdout: JsonOption,
}

/// The state-space form at the equilibrium of one spin.
pub struct StatespaceReport<'a> {
    /// The model, its parameters and where it came from.
    pub loaded: &'a Loaded,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The equilibrium.
    pub equilibrium: Vec<f64>,
    /// A, B, C, D with the names of states, inputs and outputs.
    pub ss: StateSpace,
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
    let report = StatespaceReport {
        loaded: &l,
        spin_hz: a.spin,
        equilibrium: plant.q0,
        ss,
    };
    emit(&report, Request::stdout(a.stdout.json))
}

impl Report for StatespaceReport<'_> {
    fn json(&self) -> Value {
        let ss = &self.ss;
        let (nx, m, p) = (ss.states.len(), ss.inputs.len(), ss.outputs.len());
        json!({
            "model": self.loaded.model.info().name, "spin_hz": self.spin_hz,
            "equilibrium": self.equilibrium,
            "states": ss.states, "inputs": ss.inputs, "outputs": ss.outputs,
            "A": matrix(nx, nx, &ss.a), "B": matrix(nx, m, &ss.b), "C": matrix(p, nx, &ss.c),
            "D": matrix(p, m, &ss.d),
        })
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let ss = &self.ss;
        let (nx, m, p) = (ss.states.len(), ss.inputs.len(), ss.outputs.len());
        writeln!(
            out,
            "{} ({}) at ν_s = {} Hz: {nx} states, {m} inputs, {p} outputs",
            self.loaded.model.info().name,
            self.loaded.source,
            Num(self.spin_hz)
        )?;
        writeln!(out, "states:  {}", ss.states.join(", "))?;
        writeln!(out, "inputs:  {}", ss.inputs.join(", "))?;
        writeln!(out, "outputs: {}", ss.outputs.join(", "))?;
        let mut show = |name: &str, r: usize, c: usize, v: &[f64]| -> io::Result<()> {
            writeln!(out, "{name} ({r} × {c}):")?;
            for i in 0..r {
                let line: Vec<String> =
                    (0..c).map(|j| format!("{:>13.6e}", v[i * c + j])).collect();
                writeln!(out, "  {}", line.join(" "))?;
            }
            Ok(())
        };
        show("A", nx, nx, &ss.a)?;
        show("B", nx, m, &ss.b)?;
        show("C", p, nx, &ss.c)?;
        writeln!(
            out,
            "D = 0 ({p} × {m}): the inputs do not enter the reports"
        )
    }
}
