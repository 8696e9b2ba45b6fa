//! `rotor instability`: instability regions over a spin range.

use std::io::{self, Write};

use anyhow::{Result, anyhow, bail};
use clap::Args;
use rotor_sim::{Num, Stability, StabilityOptions};
use serde_json::{Value, json};

use crate::args::{Ends, JsonOption, Range};
use crate::load::{Loaded, ModelArgs, hint_for, load};
use crate::report::{Report, Request, emit};
use crate::sweep::{Spins, check_failures, check_range, check_step, spinner};

#[derive(Debug, Args)]
pub struct InstabilityArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub range: Range<SearchedSpins>,
    /// Scan step (Hz).
    #[arg(
        value_parser = crate::cli::number,
        long,
        value_name = "HZ",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    pub step: f64,
    /// Switch damping off first: parameters named Q or Q_… set to inf, Gamma… to 0
    /// (refused if a damping source still damps then, or if --set gives one of them).
    #[arg(long)]
    pub undamped: bool,
    /// Fail if the analysis fails at any spin (by default such spins are reported and
    /// skipped).
    #[arg(long)]
    pub strict: bool,
    #[command(flatten)]
    pub stdout: JsonOption,
}

/// The spins an instability search covers: as a sweep's (the first spin
/// and the last), but from 0.001 Hz by default, not from rest: the search
/// has no singular first spin to skip, as a sweep has (ν_s = 0 is singular
/// in the polar coordinates of the default model, ggg), and at rest there
/// is no instability that spin drives.
#[derive(Debug)]
pub struct SearchedSpins;

impl Ends for SearchedSpins {
    const FROM_HELP: &'static str = <Spins as Ends>::FROM_HELP;
    const TO_HELP: &'static str = <Spins as Ends>::TO_HELP;
    const FROM: Option<&'static str> = Some("0.001");
    const TO: Option<&'static str> = <Spins as Ends>::TO;
}

pub fn run(a: InstabilityArgs) -> Result<()> {
    let Some((from, to)) = a.range.both() else {
        bail!("give the spin range: --from HZ --to HZ");
    };
    let step = a.step;
    let mut l = load(&a.model)?;
    check_range(from, to)?;
    check_step(from, to, step, l.model.info().n())?;
    let info = l.model.info().clone();
    let switched = if a.undamped {
        switch_damping_off(&mut l, &a.model, [0.5 * (from + to), to])?
    } else {
        Vec::new()
    };
    let opts = StabilityOptions {
        step_hz: step,
        ..Default::default()
    };
    let bar = spinner(&format!(
        "stability scan of {} over {}..{} Hz",
        info.name,
        Num(from),
        Num(to)
    ));
    let st = rotor_sim::instability_regions(
        l.model.as_ref(),
        &l.params,
        from,
        to,
        &info.initial_guess,
        &opts,
    )
    .map_err(|e| anyhow!("{e}"))?;
    bar.finish_and_clear();
    check_failures(
        &st.failures,
        st.scan.len() + st.failures.len(),
        a.strict,
        false,
        |e| hint_for(&l, e),
    )?;
    let damping = if a.undamped {
        format!("off ({})", switched.join(", "))
    } else {
        "as set".to_string()
    };
    let report = InstabilityReport {
        model: info.name,
        damping,
        range_hz: (from, to),
        edge_tol_hz: opts.edge_tol_hz,
        stability: st,
    };
    emit(&report, Request::stdout(a.stdout.json))
}

/// The instability regions of a spin range.
pub struct InstabilityReport {
    /// The model's name.
    pub model: String,
    /// The damping, in words: `as set`, or `off (Q=inf, …)`.
    pub damping: String,
    /// The spin range searched (Hz).
    pub range_hz: (f64, f64),
    /// The bisection's tolerance on an edge (Hz).
    pub edge_tol_hz: f64,
    /// The search's regions, failures and method.
    pub stability: Stability,
}

impl Report for InstabilityReport {
    fn json(&self) -> Value {
        json_report(&self.model, &self.damping, &self.stability)
    }

    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        let (from, to) = self.range_hz;
        let st = &self.stability;
        writeln!(
            out,
            "{}: {} instability region(s) in {}..{} Hz, damping {}",
            self.model,
            st.regions.len(),
            Num(from),
            Num(to),
            self.damping
        )?;
        for r in &st.regions {
            writeln!(
                out,
                "  {} .. {} Hz  max Re s = {:.3e} 1/s at {:.6} Hz  ({}, {} whirl at {:.6} Hz)",
                self.edge(r.from_hz, r.from_err_hz),
                self.edge(r.to_hz, r.to_err_hz),
                r.max_growth,
                r.max_growth_at_hz,
                r.kind,
                r.whirl.as_str(),
                r.whirl_hz
            )?;
        }
        writeln!(out, "method: {}", st.method)
    }
}

impl InstabilityReport {
    /// An edge at `at` (Hz), with its uncertainty `err` where that is
    /// above the bisection's tolerance: an edge whose bisection stopped at
    /// failed points, or that reaches failed points at the end of the
    /// range, is as uncertain as its bracket.
    fn edge(&self, at: f64, err: f64) -> String {
        let at = if at.abs() < 1e9 {
            format!("{at:.9}")
        } else {
            Num(at).to_string()
        };
        if err > 10.0 * self.edge_tol_hz.max(1e-12) {
            format!("{at} (±{err:.1e})")
        } else {
            at
        }
    }
}

/// The `--json` object of a search.
fn json_report(model: &str, damping: &str, st: &Stability) -> Value {
    let regions: Vec<Value> = st
        .regions
        .iter()
        .map(|r| {
            json!({"from_hz": r.from_hz, "to_hz": r.to_hz, "max_growth": r.max_growth,
                   "max_growth_at_hz": r.max_growth_at_hz, "kind": r.kind.to_string(),
                   "freq_hz": r.freq_hz, "whirl": r.whirl.as_str(), "whirl_hz": r.whirl_hz,
                   "from_err_hz": r.from_err_hz, "to_err_hz": r.to_err_hz,
                   "from_is_range_limit": r.from_is_range_limit, "to_is_range_limit": r.to_is_range_limit})
        })
        .collect();
    let failures: Vec<Value> = st
        .failures
        .iter()
        .map(|f| json!({"spin_hz": f.spin_hz, "error": f.message}))
        .collect();
    let skipped: Vec<Value> = st
        .skipped
        .iter()
        .map(|f| json!({"spin_hz": f.spin_hz, "error": f.message}))
        .collect();
    let unresolved: Vec<Value> = st
        .unresolved
        .iter()
        .map(|(a, b)| json!({"from_hz": a, "to_hz": b}))
        .collect();
    json!({"model": model, "damping": damping, "regions": regions,
           "method": st.method, "refined_points": st.refined_points,
           "unresolved": unresolved, "failures": failures,
           "skipped": skipped})
}

/// `--undamped`: every parameter named `Q` or `Q_…` to inf and every one
/// named `Gamma…` to 0; returns what it set (`Q=inf`). Refused where `--set`
/// (in `args`) gives one of them too, and where a damping source still damps at the
/// start's coordinates at one of `spins` (Hz) afterwards (its damping is
/// set by parameters named otherwise), so that damping is never reported
/// off while it is on.
fn switch_damping_off(l: &mut Loaded, args: &ModelArgs, spins: [f64; 2]) -> Result<Vec<String>> {
    let info = l.model.info().clone();
    let mut switched = Vec::new();
    for (k, p) in info.params.iter().enumerate() {
        let off = if p.name == "Q" || p.name.starts_with("Q_") {
            f64::INFINITY
        } else if p.name.starts_with("Gamma") {
            0.0
        } else {
            continue;
        };
        if let Some(s) = args.set_of(&p.name) {
            bail!(
                "--undamped sets {}={}, and --set {s} sets it too: give one of them",
                p.name,
                Num(off)
            );
        }
        l.params[k] = off;
        switched.push(format!("{}={}", p.name, Num(off)));
    }
    let n = info.n();
    let mut terms = vec![0.0; info.damping.len() * n * n];
    let mut still = Vec::new();
    for spin in spins {
        let omega = rotor_sim::omega_of_hz(spin);
        l.model
            .damping_terms(&info.initial_guess, omega, &l.params, &mut terms);
        for (name, block) in info.damping.iter().zip(terms.chunks(n * n)) {
            if block.iter().any(|&v| v != 0.0) && !still.contains(name) {
                still.push(name.clone());
            }
        }
    }
    if !still.is_empty() {
        let set_by = if switched.is_empty() {
            "the model has no parameter named Q, Q_… or Gamma…".to_string()
        } else {
            format!("after {}", switched.join(", "))
        };
        bail!(
            "--undamped: the damping source(s) {} of {} still damp ({set_by}; --undamped switches \
             only those); give their parameters undamped values with --set (e.g. a damper's \
             coefficient 0) instead",
            still.join(", "),
            info.name
        );
    }
    Ok(switched)
}
