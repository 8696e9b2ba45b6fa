//! `rotor matrices`: M, A2, C2, A1, B1 and the state matrix A at the
//! equilibrium of one spin.

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::Num;
use rotor_sim::linear;
use serde_json::{Value, json};

use crate::json::rows;
use crate::load::{ModelArgs, equilibrium_at, hint_for, load};

#[derive(Debug, Args)]
pub struct MatricesArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Spin frequency ν_s (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: f64,
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
}

pub fn run(a: MatricesArgs) -> Result<()> {
    let spin = a.spin;
    let l = load(&a.model)?;
    if !spin.is_finite() {
        bail!("--spin {spin}: the spin must be a finite number of Hz");
    }
    let eq = equilibrium_at(&l, spin)?;
    let info = l.model.info();
    let n = info.n();
    let (mats, am) = linear::linearize(
        l.model.as_ref(),
        &eq.q,
        spin,
        &l.params,
        &Default::default(),
    )
    .map_err(|e| anyhow!("{e}{}", hint_for(&l, &e)))?;
    if a.json {
        let a_rows: Vec<Value> = (0..2 * n)
            .map(|i| json!((0..2 * n).map(|j| am[(i, j)]).collect::<Vec<_>>()))
            .collect();
        let obj = json!({
            "model": info.name, "spin_hz": spin, "coordinates": info.coordinates, "equilibrium": eq.q,
            "M": rows(n, &mats.m), "A2": rows(n, &mats.a2), "C2": rows(n, &mats.c2),
            "A1": rows(n, &mats.a1), "B1": rows(n, &mats.b1), "A": a_rows,
        });
        crate::capture::json(obj)?;
        return Ok(());
    }
    let q0: Vec<String> = info
        .coordinates
        .iter()
        .zip(&eq.q)
        .map(|(c, v)| format!("{c} = {}", Num(*v)))
        .collect();
    println!(
        "{} at ν_s = {} Hz, q0: {}",
        info.name,
        Num(spin),
        q0.join(", ")
    );
    for (name, v) in [
        ("M", &mats.m),
        ("A2", &mats.a2),
        ("C2", &mats.c2),
        ("A1", &mats.a1),
        ("B1", &mats.b1),
    ] {
        println!("{name}:");
        for i in 0..n {
            let row: Vec<String> = v[i * n..(i + 1) * n]
                .iter()
                .map(|x| format!("{x:>13.5e}"))
                .collect();
            println!("  {}", row.join(" "));
        }
    }
    Ok(())
}
