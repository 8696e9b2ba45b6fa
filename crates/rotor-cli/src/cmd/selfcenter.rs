//! `rotor selfcenter`: each reported centre of mass's distance from the
//! spin axis at equilibrium, over a spin sweep (with Appendix C's closed
//! form for the one-cylinder model).

use std::io::{self, Write};

use anyhow::{Result, bail};
use clap::Args;

use crate::args::{FileArgs, Files, NoNpz};
use crate::csv;
use crate::load::{Loaded, ModelArgs, hint_for, load, vector_reports};
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot;
use crate::report::{Figure, Report, Table, emit};
use crate::sweep::{SweepArgs, check_failures, leading_singular, note_singular_start, spinner};

#[derive(Debug, Args)]
pub struct SelfcenterArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub sweep: SweepArgs,
    #[command(flatten)]
    pub files: FileArgs<SelfcenterFiles>,
    /// Fail, writing nothing, if the equilibrium fails at any spin (by default such spins
    /// are reported and left out).
    #[arg(long)]
    pub strict: bool,
}

/// selfcenter's files: the distances as a table and their plot, both
/// written by default (they are what the command computes).
#[derive(Debug)]
pub struct SelfcenterFiles;

impl Files for SelfcenterFiles {
    const CSV_HELP: &'static str =
        "CSV output: nu_s and the distance (cm) of each vector report from the axis";
    const PLOT_HELP: &'static str =
        "Plot output (.png or .svg, or `none`), distances on a log scale";
    const CSV: Option<&'static str> = Some("selfcenter.csv");
    const PLOT: Option<&'static str> = Some("selfcenter.png");
    type Npz = NoNpz;
}

/// Appendix C's closed form for one cylinder (docs/physics.md §8, s_cor = +1):
/// ΔX = ε − ε / ((L'/L)² − (ω_n/ω_s)²) with L'² = L² + (I_ξ − 2 I_ζ)/m and
/// ω_n² = g/L + K l²/(m L²).
pub struct ClosedForm {
    eps: f64,
    ratio2: f64,
    wn2: f64,
    /// L' (cm).
    pub l_prime: f64,
    /// L̃ = L'²/L (cm): the point along the beam that self-centers perfectly.
    pub l_tilde: f64,
}

impl ClosedForm {
    fn of(l: &Loaded) -> Option<ClosedForm> {
        let info = l.model.info();
        let get = |n: &str| info.param_index(n).map(|k| l.params[k]);
        let (m, ri, re, rh, len) = (get("m")?, get("R_I")?, get("R_E")?, get("R_H")?, get("L")?);
        let (k, ll, eps, g) = (get("K")?, get("l")?, get("eps")?, get("g")?);
        let i_xi = m * (3.0 * ri * ri + 3.0 * re * re + rh * rh) / 12.0;
        let i_zeta = m * (ri * ri + re * re) / 2.0;
        let lp2 = len * len + (i_xi - 2.0 * i_zeta) / m;
        (lp2 > 0.0).then(|| ClosedForm {
            eps,
            ratio2: lp2 / (len * len),
            wn2: g / len + k * ll * ll / (m * len * len),
            l_prime: lp2.sqrt(),
            l_tilde: lp2 / len,
        })
    }

    /// ΔX at spin ν_s (Hz).
    pub fn dx(&self, nu: f64) -> f64 {
        let ws = 2.0 * std::f64::consts::PI * nu;
        self.eps - self.eps / (self.ratio2 - self.wn2 / (ws * ws))
    }
}

pub fn run(a: SelfcenterArgs) -> Result<()> {
    let l = load(&a.model)?;
    let l = &l;
    crate::load::rotating_frame_only(
        l.model.info(),
        "selfcenter",
        crate::load::SELFCENTER_NEEDS_ROTATING,
    )?;
    let spins = a.sweep.spins()?;
    let request = a.files.request(Outputs::new(), false)?;
    let info = l.model.info();
    let vectors = vector_reports(info);
    if vectors.is_empty() {
        bail!(
            "model {} reports no vector (e.g. `report R_i`): nothing to measure from the axis",
            info.name
        );
    }
    let bar = spinner(&format!(
        "equilibria of {} over {} spins",
        info.name,
        spins.len()
    ));
    let eqs =
        rotor_sim::solve_equilibrium_path(l.model.as_ref(), &l.params, &spins, &info.initial_guess);
    bar.finish_and_clear();
    let (mut dist, mut failures) = distances(l, &spins, &eqs, &vectors);
    let mut spins = spins;
    let skip = leading_singular(&spins, &failures);
    if skip > 0 && skip < spins.len() {
        note_singular_start(l, &spins, skip, &failures[0]);
        spins.drain(..skip);
        failures.drain(..skip);
        for d in &mut dist {
            d.drain(..skip);
        }
    }
    check_failures(&failures, spins.len(), a.strict, true, |e| hint_for(l, e))?;
    let closed = if info.name == "one-cylinder" {
        ClosedForm::of(l)
    } else {
        None
    };
    let report = SelfcenterReport {
        model: info.name.clone(),
        spins,
        vectors,
        distances: dist,
        closed,
    };
    emit(&report, request)
}

/// Each vector report's distance from the spin axis over a sweep of
/// spins, with Appendix C's closed form for the one-cylinder model.
pub struct SelfcenterReport {
    /// The model's name.
    pub model: String,
    /// The spins (Hz).
    pub spins: Vec<f64>,
    /// The vector reports (name and offset among the reports).
    pub vectors: Vec<(String, usize)>,
    /// Each vector report's distance (cm) at each spin (NaN where it failed).
    pub distances: Vec<Vec<f64>>,
    /// The closed form, for the one-cylinder model.
    pub closed: Option<ClosedForm>,
}

impl Report for SelfcenterReport {
    fn table(&self, _: Table, file: &mut Staged<'_>) -> io::Result<()> {
        let text = table(
            &self.spins,
            &self.vectors,
            &self.distances,
            self.closed.as_ref(),
        );
        file.write_all(text.as_bytes())
    }

    fn figure(&self, _: Figure, format: plot::Format) -> Result<Vec<u8>> {
        figure(
            &self.model,
            &self.spins,
            &self.vectors,
            &self.distances,
            self.closed.as_ref(),
        )
        .render(format)
    }

    fn closing(&self, out: &mut dyn Write) -> io::Result<()> {
        if let Some(cf) = &self.closed {
            writeln!(
                out,
                "one cylinder: L' = {:.9} cm; the point L~ = L'^2/L = {:.9} cm along the beam self-centers perfectly",
                cf.l_prime, cf.l_tilde
            )?;
        }
        Ok(())
    }
}

/// The distance of each vector report from the spin axis at each
/// equilibrium (NaN where it failed), and the failures.
fn distances(
    l: &Loaded,
    spins: &[f64],
    eqs: &[Result<rotor_sim::Equilibrium, rotor_sim::SimError>],
    vectors: &[(String, usize)],
) -> (Vec<Vec<f64>>, Vec<rotor_sim::PointFailure>) {
    let info = l.model.info();
    let (n, len) = (info.n(), info.report_len());
    let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * n]);
    let mut dist: Vec<Vec<f64>> = vec![Vec::with_capacity(spins.len()); vectors.len()];
    let mut failures = Vec::new();
    for (k, eq) in eqs.iter().enumerate() {
        match eq {
            Ok(eq) => {
                l.model.report(
                    &eq.q,
                    rotor_sim::omega_of_hz(spins[k]),
                    &l.params,
                    &mut val,
                    &mut jac,
                );
                for (j, (_, o)) in vectors.iter().enumerate() {
                    dist[j].push(val[*o].hypot(val[o + 1]));
                }
            }
            Err(e) => {
                failures.push(rotor_sim::PointFailure {
                    spin_hz: spins[k],
                    message: e.to_string(),
                    error: e.clone(),
                });
                for d in &mut dist {
                    d.push(f64::NAN);
                }
            }
        }
    }
    (dist, failures)
}

/// The CSV: `nu_s`, each vector report's distance from the axis, and the
/// closed form's where there is one.
fn table(
    spins: &[f64],
    vectors: &[(String, usize)],
    dist: &[Vec<f64>],
    closed: Option<&ClosedForm>,
) -> String {
    let mut out = String::from("nu_s");
    for (name, _) in vectors {
        out.push_str(&format!(",{name}_r"));
    }
    if closed.is_some() {
        out.push_str(",closed_form_r");
    }
    out.push('\n');
    for (k, &nu) in spins.iter().enumerate() {
        csv::push(&mut out, nu);
        csv::push_fields(&mut out, dist.iter().map(|d| d[k]));
        if let Some(cf) = closed {
            csv::push_fields(&mut out, [cf.dx(nu).abs()]);
        }
        out.push('\n');
    }
    out
}

/// The distances against spin (log scale), the closed form dashed.
fn figure(
    model: &str,
    spins: &[f64],
    vectors: &[(String, usize)],
    dist: &[Vec<f64>],
    closed: Option<&ClosedForm>,
) -> plot::LinePlot {
    let mut fig = plot::LinePlot::new(
        format!("Self-centering: {model}"),
        "spin frequency ν_s (Hz)",
        "distance from the spin axis (cm)",
    )
    .log_y();
    for ((name, _), d) in vectors.iter().zip(dist) {
        fig.series(
            format!("|{name}| from the axis"),
            spins.iter().copied().zip(d.iter().copied()).collect(),
        );
    }
    if let Some(cf) = closed {
        fig.series_dashed(
            "Appendix C closed form".into(),
            spins.iter().map(|&nu| (nu, cf.dx(nu).abs())).collect(),
        );
    }
    fig
}
