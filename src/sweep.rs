//! Spin sweeps: the `--from/--to/--points` options, the points that failed,
//! and the progress shown while a sweep runs.

use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

/// A spin sweep.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// First spin (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 0.0)]
    pub from: f64,
    /// Last spin (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    pub to: f64,
    /// Number of spins, evenly spaced, ends included.
    #[arg(long, value_name = "N", default_value_t = 400)]
    pub points: usize,
}

impl SweepArgs {
    /// The spins of the sweep (Hz).
    pub fn spins(&self) -> Result<Vec<f64>> {
        let s = self;
        if !(s.from.is_finite() && s.to.is_finite()) || s.to < s.from {
            bail!(
                "--from {} --to {}: the spin range must be finite with --from ≤ --to",
                s.from,
                s.to
            );
        }
        if s.points < 2 {
            bail!("--points {}: a sweep needs at least 2 points", s.points);
        }
        if s.points > 10_000_000 {
            bail!("--points {}: at most 10000000", s.points);
        }
        let n = s.points;
        Ok((0..n)
            .map(|k| s.from + (s.to - s.from) * k as f64 / (n - 1) as f64)
            .collect())
    }
}

/// Say on stderr which spins failed (the first five with their reasons).
pub fn report_failures(failures: &[rotor_sim::PointFailure]) {
    if failures.is_empty() {
        return;
    }
    eprintln!(
        "warning: {} spin(s) failed and are left out (NaN in the CSV):",
        failures.len()
    );
    for f in failures.iter().take(5) {
        eprintln!("  ν_s = {} Hz: {}", f.spin_hz, f.message);
    }
    if failures.len() > 5 {
        eprintln!("  … and {} more", failures.len() - 5);
    }
}

/// A progress bar over `len` points on stderr (hidden when it is not a terminal).
pub fn progress(len: u64, msg: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} spins, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(msg.to_string());
    bar
}

/// A spinner with elapsed time on stderr, for work without a point count.
pub fn spinner(msg: &str) -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.set_message(msg.to_string());
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}
