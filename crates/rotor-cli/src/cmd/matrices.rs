//! `rotor matrices`: M, A2, C2, A1, B1 and the state matrix A at the
//! equilibrium of one spin.

use std::io::{self, Write};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::linear;
use rotor_sim::{Equilibrium, Matrices, ModelInfo, Num};
use serde_json::{Value, json};

use crate::args::JsonOption;
use crate::json::rows;
use crate::load::{ModelArgs, equilibrium_at, hint_for, load};
use crate::report::{Report, Request, emit};

#[derive(Debug, Args)]
pub struct MatricesArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    #[command(flatten)]
    pub stdout: JsonOption,
}

/// The linearized matrices at the equilibrium of one spin.
pub struct MatricesReport<'a> {
    /// The model's description.
    pub info: &'a ModelInfo,
    /// The spin (Hz).
    pub spin_hz: f64,
    /// The equilibrium.
    pub equilibrium: Equilibrium,
    /// M, A2, C2, A1 and B1 there (each n × n, row-major).
    pub matrices: Matrices,
    /// The state matrix A (2n × 2n, interleaved states).
    pub state: nalgebra::DMatrix<f64>,
}

pub fn run(a: MatricesArgs) -> Result<()> {
    let spin = a.spin;
    let l = load(&a.model)?;
    if !spin.is_finite() {
        bail!("--spin {spin}: the spin must be a finite number of Hz");
    }
    let eq = equilibrium_at(&l, spin)?;
    let (matrices, state) = linear::linearize(
        l.model.as_ref(),
        &eq.q,
        spin,
        &l.params,
        &Default::default(),
    )
    .map_err(|e| anyhow!("{e}{}", hint_for(&l, &e)))?;
    let report = MatricesReport {
        info: l.model.info(),
        spin_hz: spin,
        equilibrium: eq,
        matrices,
        state,
    };
    emit(&report, Request::stdout(a.stdout.json))
}

impl Report for MatricesReport<'_> {
    fn json(&self) -> Value {
        let (info, mats, am) = (self.info, &self.matrices, &self.state);
        let n = info.n();
        let a_rows: Vec<Value> = (0..2 * n)
            .map(|i| json!((0..2 * n).map(|j| am[(i, j)]).collect::<Vec<_>>()))
            .collect();
        json!({
            "model": info.name, "spin_hz": self.spin_hz, "coordinates": info.coordinates,
            "equilibrium": self.equilibrium.q,
            "M": rows(n, &mats.m), "A2": rows(n, &mats.a2), "C2": rows(n, &mats.c2),
            "A1": rows(n, &mats.a1), "B1": rows(n, &mats.b1), "A": a_rows,
        })
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (info, mats) = (self.info, &self.matrices);
        let n = info.n();
        let q0: Vec<String> = info
            .coordinates
            .iter()
            .zip(&self.equilibrium.q)
            .map(|(c, v)| format!("{c} = {}", Num(*v)))
            .collect();
        writeln!(
            out,
            "{} at ν_s = {} Hz, q0: {}",
            info.name,
            Num(self.spin_hz),
            q0.join(", ")
        )?;
        for (name, v) in [
            ("M", &mats.m),
            ("A2", &mats.a2),
            ("C2", &mats.c2),
            ("A1", &mats.a1),
            ("B1", &mats.b1),
        ] {
            writeln!(out, "{name}:")?;
            for i in 0..n {
                let row: Vec<String> = v[i * n..(i + 1) * n]
                    .iter()
                    .map(|x| format!("{x:>13.5e}"))
                    .collect();
                writeln!(out, "  {}", row.join(" "))?;
            }
        }
        Ok(())
    }
}
