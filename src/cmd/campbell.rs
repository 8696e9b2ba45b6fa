//! `rotor campbell`: modes tracked over a spin sweep, as CSV and a plot.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use rotor_sim::CampbellOptions;

use crate::load::{ModelArgs, hint_for, load};
use crate::output::{check_target, staged};
use crate::plot;
use crate::sweep::{SweepArgs, progress, report_failures};

#[derive(Debug, Args)]
pub struct CampbellArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub sweep: SweepArgs,
    /// CSV output: nu_s, the signed non-rotating frequency and Re s of each tracked mode.
    #[arg(long, value_name = "FILE", default_value = "campbell.csv")]
    pub csv: PathBuf,
    /// Plot output (.png or .svg): |ν| against ν_s, with growth rates in a second panel.
    #[arg(long, value_name = "FILE", default_value = "campbell.png")]
    pub plot: PathBuf,
    /// Stop at the first spin whose analysis fails, instead of reporting it and going on.
    #[arg(long)]
    pub fail_fast: bool,
}

pub fn run(a: CampbellArgs) -> Result<()> {
    let l = load(&a.model)?;
    let spins = a.sweep.spins()?;
    plot::format_of(&a.plot, "--plot")?;
    check_target(&a.csv, "--csv")?;
    check_target(&a.plot, "--plot")?;
    let info = l.model.info();
    let bar = progress(
        spins.len() as u64,
        &format!("Campbell sweep of {}", info.name),
    );
    let c = rotor_sim::campbell_with_progress(
        l.model.as_ref(),
        &l.params,
        &spins,
        &info.initial_guess,
        &CampbellOptions::default(),
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    if let Some(f) = c.failures.first() {
        if a.fail_fast {
            bail!(
                "at ν_s = {} Hz: {}{}",
                f.spin_hz,
                f.message,
                hint_for(&l, &f.error)
            );
        }
    }
    report_failures(&c.failures);
    let csv_file = staged(&a.csv, "--csv", csv(&c).as_bytes())?;
    let title = format!("Campbell diagram: {} ({})", info.name, info.title);
    plot::campbell_plot(&a.plot, "--plot", &c, &title)?;
    csv_file.commit()?;
    eprintln!(
        "wrote {} and {} ({} spins, {} tracked modes, {} failed points)",
        a.csv.display(),
        a.plot.display(),
        spins.len(),
        c.modes.len(),
        c.failures.len()
    );
    Ok(())
}

/// The CSV: `nu_s`, then `nu_k` and `re_k` of each tracked mode.
fn csv(c: &rotor_sim::Campbell) -> String {
    let m = c.modes.len();
    let mut out = String::from("nu_s");
    for k in 1..=m {
        let _ = write!(out, ",nu_{k}");
    }
    for k in 1..=m {
        let _ = write!(out, ",re_{k}");
    }
    out.push('\n');
    for (i, nu) in c.spins_hz.iter().enumerate() {
        let _ = write!(out, "{nu}");
        for md in &c.modes {
            let _ = write!(out, ",{}", md.freq_hz[i]);
        }
        for md in &c.modes {
            let _ = write!(out, ",{}", md.re[i]);
        }
        out.push('\n');
    }
    out
}
