//! Spin sweeps: the `--from/--to/--points` options, the points that failed,
//! and the progress shown while a sweep runs.

use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;
use rotor_sim::{Num, PointFailure, SimError};

use crate::args::{Ends, Range};
use crate::load::{Loaded, is_chart_singularity, regular_twins};

/// A spin sweep.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub range: Range<Spins>,
    /// Number of spins, evenly spaced, ends included (at most 100000).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 400,
        value_parser = crate::cli::count,
        allow_hyphen_values = true
    )]
    pub points: usize,
}

/// The most spins of one sweep: every point's modes and equilibrium are
/// kept in memory until the sweep is tracked (about 8 kB per point for the
/// 6-coordinate GGG model, so 0.8 GB at the limit).
pub const MAX_POINTS: usize = 100_000;

/// Check an instability search's `--step` over `from..to` for a model of
/// `n` coordinates: a positive number of Hz, and not so fine that the
/// search would take more steps than it allows.
pub fn check_step(from: f64, to: f64, step: f64, n: usize) -> Result<()> {
    if !(step > 0.0 && step.is_finite()) {
        bail!(
            "--step {}: the scan step must be a positive number of Hz",
            Num(step)
        );
    }
    rotor_sim::stability::scan_steps(from, to, step, n)
        .map(drop)
        .map_err(|e| anyhow::anyhow!("--step {}: {}", Num(step), crate::forced::plain(&e)))
}

/// Check a spin range given by `--from` and `--to`: both finite, `from <
/// to`, and the width itself finite.
pub fn check_range(from: f64, to: f64) -> Result<()> {
    let (f, t) = (Num(from), Num(to));
    for (opt, v, s) in [("--from", from, f), ("--to", to, t)] {
        if !v.is_finite() {
            bail!("{opt} {s}: the spin must be a finite number of Hz");
        }
    }
    if from >= to {
        bail!("--from {f} --to {t}: --from must be below --to");
    }
    if !(to - from).is_finite() {
        bail!(
            "--from {f} --to {t}: the range is wider than the largest number ({:e}); \
             use spins of physical size",
            f64::MAX
        );
    }
    Ok(())
}

/// The spin range of a sweep: from rest to 10 Hz by default.
#[derive(Debug)]
pub struct Spins;

impl Ends for Spins {
    const FROM_HELP: &'static str = "First spin (Hz)";
    const TO_HELP: &'static str = "Last spin (Hz)";
    const FROM: Option<&'static str> = Some("0");
    const TO: Option<&'static str> = Some("10");
}

impl SweepArgs {
    /// The sweep `from`..`to` (Hz) in `points` spins.
    pub fn new(from: f64, to: f64, points: usize) -> SweepArgs {
        SweepArgs {
            range: Range::new(Some(from), Some(to)),
            points,
        }
    }

    /// The spins of the sweep (Hz).
    pub fn spins(&self) -> Result<Vec<f64>> {
        let Some((from, to)) = self.range.both() else {
            bail!("give the spin range: --from HZ --to HZ");
        };
        check_range(from, to)?;
        let n = self.points;
        if n < 2 {
            bail!("--points {n}: a sweep needs at least 2 points");
        }
        if n > MAX_POINTS {
            bail!(
                "--points {n}: at most {MAX_POINTS} (each point's modes are kept in memory); \
                 split the range into several runs"
            );
        }
        Ok((0..n)
            .map(|k| from + (to - from) * k as f64 / (n - 1) as f64)
            .collect())
    }
}

/// An explicit list of spins for a sweep (the Python package's
/// `m.campbell(spins=…)`): 2 to the sweep's point limit, finite, strictly
/// increasing (the tracking continues each mode from the spin before).
pub fn check_spins(spins: &[f64]) -> Result<()> {
    if spins.len() < 2 || spins.len() > MAX_POINTS {
        bail!(
            "spins: {} given; a sweep needs 2 to {MAX_POINTS} (each point's modes are kept in memory)",
            spins.len()
        );
    }
    if let Some(k) = spins.iter().position(|s| !s.is_finite()) {
        bail!(
            "spins: entry {k} is {}: give finite spins (Hz)",
            rotor_sim::Num(spins[k])
        );
    }
    if let Some(k) = spins.windows(2).position(|w| w[1] <= w[0]) {
        bail!(
            "spins: entry {} ({} Hz) does not exceed the one before ({} Hz): give them in increasing order",
            k + 1,
            rotor_sim::Num(spins[k + 1]),
            rotor_sim::Num(spins[k])
        );
    }
    Ok(())
}

/// What to do with the spins that failed, of `total` tried: an error when
/// all of them failed, or any of them with `--strict`; otherwise a warning
/// that names them. `hint` adds advice for an error (e.g. a regular model).
pub fn check_failures(
    failures: &[PointFailure],
    total: usize,
    strict: bool,
    in_csv: bool,
    hint: impl Fn(&SimError) -> String,
) -> Result<()> {
    let Some(first) = failures.first() else {
        return Ok(());
    };
    if failures.len() == total {
        bail!(
            "every spin failed ({} of {total}), nothing was written; the first, at ν_s = {} Hz: {}{}",
            failures.len(),
            Num(first.spin_hz),
            first.message,
            hint(&first.error)
        );
    }
    if strict {
        // The error alone: the spins are not left out but stop the run.
        bail!(
            "{} of {total} spin(s) failed and --strict is set, nothing was written:\n{}{}",
            failures.len(),
            failure_lines(failures),
            hint(&first.error)
        );
    }
    report_failures(failures, in_csv);
    Ok(())
}

/// Say on stderr which spins failed (the first five with their reasons);
/// `in_csv`: their rows are in the CSV, with NaN values.
pub fn report_failures(failures: &[PointFailure], in_csv: bool) {
    if failures.is_empty() {
        return;
    }
    eprintln!(
        "warning: {} spin(s) failed and are left out{}:\n{}",
        failures.len(),
        if in_csv { " (NaN in the CSV)" } else { "" },
        failure_lines(failures)
    );
}

/// The first five failed spins with their reasons, a line each (indented),
/// and how many more.
fn failure_lines(failures: &[PointFailure]) -> String {
    let mut lines: Vec<String> = failures
        .iter()
        .take(5)
        .map(|f| format!("  ν_s = {} Hz: {}", Num(f.spin_hz), f.message))
        .collect();
    if failures.len() > 5 {
        lines.push(format!("  … and {} more", failures.len() - 5));
    }
    lines.join("\n")
}

/// How many leading spins of a sweep failed only because the model's
/// coordinates are singular there (as ν_s = 0 is for the paper's polar
/// angles at zero tilt). `failures` are in spin order.
pub fn leading_singular(spins: &[f64], failures: &[PointFailure]) -> usize {
    spins
        .iter()
        .zip(failures)
        .take_while(|(s, f)| f.spin_hz == **s && is_chart_singularity(&f.error))
        .count()
}

/// The one line that says a sweep starts past its singular first spins.
pub fn note_singular_start(l: &Loaded, spins: &[f64], skipped: usize, first: &PointFailure) {
    let coords = match &first.error {
        SimError::SingularMass { coordinates, .. }
        | SimError::SingularJacobian { coordinates, .. } => coordinates.join(", "),
        _ => String::new(),
    };
    let twins = regular_twins(l);
    let alt = if twins.is_empty() {
        String::new()
    } else {
        format!("; --model {} is regular there", twins.join(" or --model "))
    };
    let what = if skipped == 1 {
        format!("ν_s = {} Hz is", Num(spins[0]))
    } else {
        format!(
            "ν_s = {}..{} Hz are",
            Num(spins[0]),
            Num(spins[skipped - 1])
        )
    };
    eprintln!(
        "note: {what} singular in the coordinates of {} ({coords}); the sweep starts at the \
         first regular spin, {} Hz{alt}",
        l.model.info().name,
        Num(spins[skipped])
    );
}

/// A progress bar over `len` items (`unit`: "spins", "points") on stderr
/// (hidden when it is not a terminal).
pub fn progress(len: u64, unit: &str, msg: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} (eta {{eta}})"
        ))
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
