//! `rotor scan` and `rotor scan-merge`: an analysis over a cartesian grid of
//! parameter values (rotor-sim's `scan`), written in chunks so that an
//! interrupted scan keeps what it finished, in shards that any machine can
//! compute on its own and `scan-merge` joins.
//!
//! The scan's CSV starts with two comment lines: the scan's definition
//! (model, analysis, grid, overrides, number of points), which `--resume`
//! and `scan-merge` check, and the shard's index range. Then a header and
//! one row per grid point: `index`, the grid parameters, the analysis's
//! values and `status` (`ok`, or why the point failed). Rows are written to
//! `FILE.part` as they complete; the file is renamed to `FILE` when the
//! shard is complete.

use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use rotor_sim::Model;
use rotor_sim::scan::{Analysis, Axis, Grid, Outcome};

use crate::csv;
use crate::forced::{SignalArg, cmrr_setup, plain};
use crate::load::{Loaded, ModelArgs, load, param_index, parse_number, vector_reports};
use crate::output::Outputs;
use crate::plot;

/// The analyses a scan can run at each point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScanAnalysis {
    /// Modes at --spin: signed non-rotating frequencies (ascending) and growth rates.
    Modes,
    /// Modes at rest (ν_s = 0).
    ZeroSpin,
    /// Instability regions over --from..--to: count, widest region, largest growth.
    Instability,
    /// Common-mode rejection at --spin (--common, --differential, --output).
    Cmrr,
    /// Each vector report's distance from the spin axis at --spin.
    Selfcenter,
}

#[derive(Debug, Args)]
pub struct ScanArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// A grid axis (repeatable; the grid is their cartesian product, the last
    /// fastest): `NAME=FROM:TO:COUNT` (ends included) or `NAME=V1,V2,…`.
    #[arg(long = "grid", value_name = "NAME=SPEC", required = true)]
    pub grid: Vec<String>,
    /// Space the axis of NAME logarithmically (repeatable).
    #[arg(long = "log", value_name = "NAME")]
    pub log: Vec<String>,
    /// What to compute at each point.
    #[arg(long, value_enum, default_value_t = ScanAnalysis::Modes)]
    pub analysis: ScanAnalysis,
    /// Spin ν_s (Hz) of the modes, cmrr and selfcenter analyses.
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_negative_numbers = true)]
    pub spin: Option<f64>,
    /// Instability analysis: first spin (Hz).
    #[arg(
        value_parser = crate::cli::number,
        long,
        value_name = "HZ",
        default_value_t = 0.05,
        allow_negative_numbers = true
    )]
    pub from: f64,
    /// Instability analysis: last spin (Hz).
    #[arg(
        value_parser = crate::cli::number,
        long,
        value_name = "HZ",
        default_value_t = 4.0,
        allow_negative_numbers = true
    )]
    pub to: f64,
    /// Instability analysis: scan step (Hz).
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", default_value_t = 1e-3)]
    pub step: f64,
    /// Cmrr analysis: the common-mode input.
    #[arg(long, value_name = "NAME")]
    pub common: Option<String>,
    /// Cmrr analysis: the differential input.
    #[arg(long, value_name = "NAME")]
    pub differential: Option<String>,
    /// Cmrr analysis: the output (a vector report).
    #[arg(long, value_name = "REPORT")]
    pub output: Option<String>,
    /// Cmrr analysis: a signal fixed in the laboratory (static: each input
    /// with its Y' twin, at f = ν_s) or fixed in the rotor (the X' inputs
    /// alone, at f = ν_s).
    #[arg(long, value_enum, default_value_t = SignalArg::Lab)]
    pub signal: SignalArg,
    /// CSV output (rows go to FILE.part as they complete).
    #[arg(long, value_name = "FILE", default_value = "scan.csv")]
    pub csv: PathBuf,
    /// Compute only shard K of N (1 ≤ K ≤ N): a deterministic slice of the grid.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Complete an interrupted scan from its FILE.part (checked to be this
    /// scan's); without one, start from the first point (so a requeued job
    /// can always pass it).
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Heat map of a 2-D grid (.png or .svg), colored by --color.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// The column the heat map shows (e.g. nu_1).
    #[arg(long, value_name = "COLUMN")]
    pub color: Option<String>,
    /// Fail (exit nonzero) if any point fails; by default failed points are
    /// rows with their reason.
    #[arg(long)]
    pub strict: bool,
}

#[derive(Debug, Args)]
pub struct ScanMergeArgs {
    /// The shards' CSV files (from `rotor scan --shard K/N`).
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// The merged CSV.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
    /// Heat map of a 2-D grid (.png or .svg), colored by --color.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// The column the heat map shows (e.g. nu_1).
    #[arg(long, value_name = "COLUMN")]
    pub color: Option<String>,
}

/// The most grid points of one scan.
const MAX_GRID: usize = 1_000_000_000;

/// The most worker threads `--jobs` takes.
const MAX_JOBS: usize = 1024;

/// Points per chunk written to the CSV (at least; more with many threads).
const CHUNK: usize = 16 * rotor_sim::scan::BLOCK;

/// The first comment line's prefix.
const MAGIC: &str = "# rotor scan";

/// One axis from `NAME=FROM:TO:COUNT` or `NAME=V1,V2,…`.
fn parse_axis(l: &Loaded, spec: &str, log: &[String]) -> Result<Axis> {
    let info = l.model.info();
    let (name, values) = spec
        .split_once('=')
        .ok_or_else(|| anyhow!("--grid {spec}: expected NAME=FROM:TO:COUNT or NAME=V1,V2,…"))?;
    let name = name.trim();
    let param = param_index(info, name).map_err(|why| anyhow!("--grid {spec}: {why}"))?;
    let number = |s: &str| -> Result<f64> {
        parse_number(s.trim()).map_err(|why| anyhow!("--grid {spec}: {why}"))
    };
    let is_log = log.iter().any(|n| n == name);
    let axis = match values.split(':').collect::<Vec<_>>()[..] {
        [from, to, count] => {
            let count: usize = count.trim().parse().map_err(|_| {
                anyhow!(
                    "--grid {spec}: COUNT `{}` is not a whole number",
                    count.trim()
                )
            })?;
            if count > MAX_GRID {
                bail!(
                    "--grid {spec}: COUNT {count} is more than the {MAX_GRID} points a scan takes"
                );
            }
            Axis::range(param, name, number(from)?, number(to)?, count, is_log)
                .map_err(|e| anyhow!("--grid {}", plain(&e)))?
        }
        [_] => {
            if is_log {
                bail!(
                    "--log {name}: a list of values has no spacing; --log applies to FROM:TO:COUNT"
                );
            }
            let values = values.split(',').map(number).collect::<Result<Vec<_>>>()?;
            Axis {
                param,
                name: name.to_string(),
                values,
            }
        }
        _ => bail!("--grid {spec}: expected NAME=FROM:TO:COUNT or NAME=V1,V2,…"),
    };
    for &v in &axis.values {
        info.check_param(param, v)
            .map_err(|e| anyhow!("--grid {spec}: {e}"))?;
    }
    Ok(axis)
}

/// `K/N`.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || anyhow!("--shard {s}: expected K/N with 1 ≤ K ≤ N, e.g. --shard 3/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The analysis with its settings, and its definition for the CSV.
/// The name `--analysis` takes for `a`.
fn analysis_name(a: ScanAnalysis) -> String {
    a.to_possible_value()
        .map_or_else(|| format!("{a:?}"), |v| v.get_name().to_string())
}

fn analysis_of(a: &ScanArgs, l: &Loaded) -> Result<(Analysis, String)> {
    let info = l.model.info();
    let spin = || -> Result<f64> {
        let s = a
            .spin
            .ok_or_else(|| anyhow!("--analysis {} needs --spin HZ", analysis_name(a.analysis)))?;
        if !s.is_finite() {
            bail!("--spin {s}: the spin must be a finite number of Hz");
        }
        Ok(s)
    };
    Ok(match a.analysis {
        ScanAnalysis::Modes => {
            let spin_hz = spin()?;
            (
                Analysis::Modes { spin_hz },
                format!("modes spin_hz={spin_hz}"),
            )
        }
        ScanAnalysis::ZeroSpin => {
            if let Some(s) = a.spin {
                bail!(
                    "--spin {}: the zero-spin analysis is at ν_s = 0; drop --spin (or use --analysis modes)",
                    rotor_sim::Num(s)
                );
            }
            (Analysis::Modes { spin_hz: 0.0 }, "zero-spin".into())
        }
        ScanAnalysis::Instability => {
            crate::sweep::check_range(a.from, a.to)?;
            if !(a.step > 0.0 && a.step.is_finite()) {
                bail!(
                    "--step {}: the scan step must be a positive number of Hz",
                    a.step
                );
            }
            (
                Analysis::Instability {
                    from_hz: a.from,
                    to_hz: a.to,
                    step_hz: a.step,
                },
                format!(
                    "instability from_hz={} to_hz={} step_hz={}",
                    a.from, a.to, a.step
                ),
            )
        }
        ScanAnalysis::Cmrr => {
            let spin_hz = spin()?;
            let need = |v: &Option<String>, opt: &str, what: &str| {
                v.clone()
                    .ok_or_else(|| anyhow!("--analysis cmrr needs {opt} ({what})"))
            };
            let common = need(&a.common, "--common NAME", "the common-mode input")?;
            let differential = need(
                &a.differential,
                "--differential NAME",
                "the differential input",
            )?;
            let output = need(&a.output, "--output REPORT", "a vector report")?;
            let setup = cmrr_setup(info, &common, &differential, &output, a.signal, None)?;
            let signal = setup.signal.name();
            (
                Analysis::Cmrr { spin_hz, setup },
                format!(
                    "cmrr spin_hz={spin_hz} common={common} differential={differential} \
                     output={output} signal={signal}"
                ),
            )
        }
        ScanAnalysis::Selfcenter => {
            let spin_hz = spin()?;
            let vectors = vector_reports(info);
            if vectors.is_empty() {
                bail!(
                    "--analysis selfcenter: model {} reports no vector",
                    info.name
                );
            }
            (
                Analysis::Selfcenter { spin_hz, vectors },
                format!("selfcenter spin_hz={spin_hz}"),
            )
        }
    })
}

/// The whole scan's definition: the first comment line of every shard.
fn definition(a: &ScanArgs, l: &Loaded, analysis: &str, points: usize) -> String {
    let grid: Vec<String> = a
        .grid
        .iter()
        .map(|g| g.split_whitespace().collect())
        .collect();
    let set: Vec<String> = a
        .model
        .set
        .iter()
        .map(|g| g.split_whitespace().collect())
        .collect();
    format!(
        "{MAGIC}: model={} fingerprint={:016x} analysis={analysis} grid={} log={} set={} points={points}",
        l.model.info().name,
        fingerprint(l),
        grid.join(";"),
        a.log.join(","),
        set.join(",")
    )
}

/// A fingerprint of the model: FNV-1a over its description (names,
/// defaults, ranges) and its residual, Jacobian and matrices at the start,
/// so that shards of an edited model file do not merge with the old ones.
fn fingerprint(l: &Loaded) -> u64 {
    let model = l.model.as_ref();
    let info = model.info();
    let n = info.n();
    let (mut r, mut jac, mut m) = (
        vec![0.0; n],
        vec![0.0; n * n],
        rotor_sim::Matrices::zeros(n),
    );
    let q = &info.initial_guess;
    let p = info.default_params();
    model.residual(q, 1.0, &p, &mut r, &mut jac);
    model.matrices(q, 1.0, &p, &mut m);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(format!("{info:?}").as_bytes());
    for v in r
        .iter()
        .chain(&jac)
        .chain(&m.m)
        .chain(&m.a2)
        .chain(&m.c2)
        .chain(&m.a1)
        .chain(&m.b1)
    {
        eat(&v.to_bits().to_le_bytes());
    }
    h
}

/// The header row.
fn header(grid: &Grid, columns: &[String]) -> String {
    let mut h = String::from("index");
    for axis in &grid.axes {
        h.push(',');
        h.push_str(&axis.name);
    }
    for c in columns {
        h.push(',');
        h.push_str(c);
    }
    h.push_str(",status");
    h
}

/// One row, with a newline. A failure's values are empty cells and its
/// status the reason; an incomplete point has its values and says what is
/// missing (quoted as CSV quotes: commas and quotes escaped).
fn row(out: &mut String, grid: &Grid, ncols: usize, o: &Outcome) {
    out.push_str(&o.index.to_string());
    csv::push_fields(out, grid.point(o.index));
    let status = match &o.failure {
        None => {
            for &v in &o.values {
                out.push(',');
                // An undefined value (no instability region: no widest one)
                // is an empty cell.
                if !v.is_nan() {
                    csv::push(out, v);
                }
            }
            o.incomplete.as_deref()
        }
        Some(why) => {
            out.push_str(&",".repeat(ncols));
            Some(why.as_str())
        }
    };
    match status {
        None => out.push_str(",ok\n"),
        Some(why) => {
            out.push_str(",\"");
            out.push_str(&why.replace('"', "\"\"").replace('\n', " "));
            out.push_str("\"\n");
        }
    }
}

/// `FILE.part`.
fn part_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".part");
    PathBuf::from(s)
}

/// The rows already in a partial file, after checking that it is this
/// scan's. Only whole continuation blocks are kept (the rows of a block
/// continue from each other, so a block is redone from its start), and a
/// torn last line is cut off.
struct Resumed {
    /// Rows kept.
    rows: usize,
    /// Of those, the failed ones (status not `ok`, values empty; with
    /// --strict also the incomplete ones).
    failed: usize,
    /// The first failed row's index and reason.
    first_failure: Option<String>,
}

fn resume_from(
    part: &Path,
    first_lines: &[String; 3],
    start: usize,
    strict: bool,
) -> Result<Resumed> {
    let shown = part.display();
    if !part.is_file() {
        bail!("--resume: {shown} is not a regular file, so not a partial scan; remove it");
    }
    let file = fs::File::open(part).with_context(|| format!("--resume: cannot open {shown}"))?;
    let mut reader = BufReader::new(file);
    let mut line = String::new();
    let mut offset = 0u64;
    for expected in first_lines {
        line.clear();
        offset += reader
            .read_line(&mut line)
            .with_context(|| format!("--resume: cannot read {shown}"))? as u64;
        if line.trim_end_matches('\n') != expected {
            bail!(
                "--resume: {shown} is not this scan's partial file:\n  it has: {}\n  this scan: {expected}",
                line.trim_end()
            );
        }
    }
    // The offset after each complete row, and which rows failed.
    let mut ends = vec![offset];
    let mut failures: Vec<(usize, String)> = Vec::new();
    loop {
        line.clear();
        let got = reader
            .read_line(&mut line)
            .with_context(|| format!("--resume: cannot read {shown}"))?;
        if got == 0 || !line.ends_with('\n') {
            break;
        }
        offset += got as u64;
        let row = line.trim_end();
        // An incomplete point is a failure only with --strict.
        if !row.ends_with(",ok") && (strict || !row.contains(",\"incomplete: ")) {
            let why = row
                .split_once(",\"")
                .map_or("", |(_, w)| w.trim_end_matches('"'));
            failures.push((ends.len() - 1, why.to_string()));
        }
        ends.push(offset);
    }
    let complete = ends.len() - 1;
    let block = rotor_sim::scan::BLOCK;
    let keep = ((start + complete) / block * block)
        .saturating_sub(start)
        .min(complete);
    fs::OpenOptions::new()
        .write(true)
        .open(part)
        .and_then(|f| f.set_len(ends[keep]))
        .with_context(|| format!("--resume: cannot cut {shown} to its whole blocks"))?;
    let kept: Vec<&(usize, String)> = failures.iter().filter(|f| f.0 < keep).collect();
    Ok(Resumed {
        rows: keep,
        failed: kept.len(),
        first_failure: kept
            .first()
            .map(|(k, why)| format!("point {}: {why}", start + k)),
    })
}

pub fn run(a: ScanArgs) -> Result<()> {
    let l = load(&a.model)?;
    let model: &dyn Model = l.model.as_ref();
    let grid = grid_of_args(&a, &l)?;
    let points = grid.len().filter(|&n| n <= MAX_GRID).ok_or_else(|| {
        anyhow!("--grid: the grid has more than {MAX_GRID} points; scan it in parts")
    })?;
    let (analysis, what) = analysis_of(&a, &l)?;
    let columns = analysis.columns(model.info().n());
    let (k, n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (1, 1),
    };
    let range = grid.shard(k, n).map_err(|e| anyhow!("--{}", plain(&e)))?;
    let plot = heat_plan(&grid, &columns, a.plot.as_deref(), a.color.as_deref(), n)?;
    // Check the outputs before any work: the CSV's target, the partial file
    // beside it, the plot.
    let mut outputs = Outputs::new();
    let csv_id = outputs.plan(&a.csv, "--csv")?;
    let plot_id = match &plot {
        Some((path, format, _)) => Some((outputs.plan(path, "--plot")?, *format)),
        None => None,
    };
    let part = part_path(&a.csv);
    outputs.in_place(&part, "--csv", &a.csv, a.resume)?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !(1..=MAX_JOBS).contains(&jobs) {
        bail!("--jobs {jobs}: give 1 to {MAX_JOBS} threads");
    }
    // More threads than blocks of points would only wait.
    let jobs = jobs.min(points.div_ceil(rotor_sim::scan::BLOCK).max(1));
    let first_lines = [
        definition(&a, &l, &what, points),
        format!("# shard {k}/{n}: indices {}..{}", range.start, range.end),
        header(&grid, &columns),
    ];
    let before = open_partial(&a, &part, &first_lines, range.start)?;
    let done = before.rows;
    if a.strict && before.failed > 0 {
        bail!(
            "--strict: {} (in the rows kept from {})",
            before.first_failure.unwrap_or_default(),
            part.display()
        );
    }
    let run = Run {
        model,
        params: &l.params,
        grid: &grid,
        analysis: &analysis,
        columns: columns.len(),
        jobs,
        strict: a.strict,
    };
    let bar = crate::sweep::progress(
        range.len() as u64,
        "points",
        &format!("{} scan of {}", what, l.model.info().name),
    );
    bar.set_position(done as u64);
    let tally = run.rows(&part, range.start + done..range.end, before, &bar);
    bar.finish_and_clear();
    let tally = tally?;
    let computed = range.len();
    if computed > 0 && tally.failed == computed {
        bail!(
            "every point failed ({computed} points; the first: {}); the rows are in {}",
            tally.first_failure.unwrap_or_default(),
            part.display()
        );
    }
    // The complete partial file, read once: the heat map's column, and the
    // CSV's target replaced by it.
    let text =
        fs::read_to_string(&part).with_context(|| format!("cannot read {}", part.display()))?;
    if let (Some((id, format)), Some((_, _, c))) = (plot_id, &plot) {
        let values = column_of(&text, grid.axes.len() + 1 + c);
        let png = heat_map(&grid, &columns[*c], &values, format, &l.model.info().name)?;
        outputs.stage(id, &png)?;
    }
    outputs.stage(csv_id, text.as_bytes())?;
    outputs.commit()?;
    fs::remove_file(&part).with_context(|| format!("cannot remove {}", part.display()))?;
    println!(
        "scanned {} points of {points} (shard {k}/{n}){}: wrote {}{}",
        range.len(),
        if done > 0 {
            format!(", {done} of them before --resume")
        } else {
            String::new()
        },
        a.csv.display(),
        plot.as_ref()
            .map_or(String::new(), |p| format!(" and {}", p.0.display()))
    );
    if tally.incomplete > 0 {
        eprintln!(
            "{} points were computed from an incomplete spin range (status \
             `incomplete: …`)",
            tally.incomplete
        );
    }
    if tally.failed > 0 {
        eprintln!(
            "{} of {computed} points failed (rows with status ≠ ok; --strict fails the run); {}",
            tally.failed,
            tally.first_failure.unwrap_or_default()
        );
    }
    Ok(())
}

/// The grid of the `--grid` axes (with `--log`), each parameter on one axis.
fn grid_of_args(a: &ScanArgs, l: &Loaded) -> Result<Grid> {
    for name in &a.log {
        if !a
            .grid
            .iter()
            .any(|g| g.split('=').next().map(str::trim) == Some(name))
        {
            bail!("--log {name}: no --grid axis of that name");
        }
    }
    let axes = a
        .grid
        .iter()
        .map(|g| parse_axis(l, g, &a.log))
        .collect::<Result<Vec<_>>>()?;
    for (k, axis) in axes.iter().enumerate() {
        if axes[..k].iter().any(|b| b.param == axis.param) {
            bail!(
                "--grid {}: the parameter has two axes; give each parameter one --grid",
                axis.name
            );
        }
    }
    for axis in &axes {
        if let Some(s) = a.model.set_of(&axis.name) {
            bail!(
                "--grid {} and --set {s}: the grid gives {} its values; drop the --set",
                axis.name,
                axis.name
            );
        }
    }
    Ok(Grid { axes })
}

/// The partial file `part` made ready for appending rows: with `--resume`,
/// the rows it keeps (checked against `first_lines`, the scan's own); else
/// created with `first_lines` (refused if one is already there).
fn open_partial(
    a: &ScanArgs,
    part: &Path,
    first_lines: &[String; 3],
    start: usize,
) -> Result<Resumed> {
    if a.resume && part.exists() {
        return resume_from(part, first_lines, start, a.strict);
    }
    if a.resume {
        eprintln!(
            "--resume: no partial scan {} yet; starting from the first point",
            part.display()
        );
    } else if part.exists() {
        bail!(
            "--csv {}: a partial scan {} is there; add --resume to complete it, or remove it",
            a.csv.display(),
            part.display()
        );
    }
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(part)
        .map_err(|e| {
            anyhow!(
                "--csv {}: cannot create {}: {}",
                a.csv.display(),
                part.display(),
                crate::output::io_words(&e)
            )
        })?;
    writeln!(f, "{}", first_lines.join("\n"))
        .with_context(|| format!("cannot write to {}", part.display()))?;
    Ok(Resumed {
        rows: 0,
        failed: 0,
        first_failure: None,
    })
}

/// What a scan computes its rows with.
struct Run<'a> {
    model: &'a dyn Model,
    params: &'a [f64],
    grid: &'a Grid,
    analysis: &'a Analysis,
    columns: usize,
    jobs: usize,
    strict: bool,
}

/// The rows of a scan that failed, the first failure, and the rows computed
/// from an incomplete spin range.
struct Tally {
    failed: usize,
    first_failure: Option<String>,
    incomplete: usize,
}

impl Run<'_> {
    /// Compute the points `todo` and append their rows to `part`, one chunk
    /// at a time (each chunk gives every thread several blocks), counting
    /// from the rows kept `before`; with `strict`, stop at the first
    /// failure.
    fn rows(
        &self,
        part: &Path,
        todo: std::ops::Range<usize>,
        before: Resumed,
        bar: &indicatif::ProgressBar,
    ) -> Result<Tally> {
        let mut file = fs::OpenOptions::new()
            .append(true)
            .open(part)
            .with_context(|| format!("cannot append to {}", part.display()))?;
        let mut tally = Tally {
            failed: before.failed,
            first_failure: before.first_failure,
            incomplete: 0,
        };
        let chunk = CHUNK.max(4 * self.jobs * rotor_sim::scan::BLOCK);
        let mut start = todo.start;
        while start < todo.end {
            let end = (start + chunk).min(todo.end);
            let base = bar.position();
            let outcomes = rotor_sim::scan::scan(
                self.model,
                self.params,
                self.grid,
                self.analysis,
                start..end,
                self.jobs,
                &|d| bar.set_position(base + d as u64),
            );
            let mut text = String::new();
            for o in &outcomes {
                row(&mut text, self.grid, self.columns, o);
                if let Some(why) = &o.failure {
                    tally.failed += 1;
                    tally
                        .first_failure
                        .get_or_insert_with(|| format!("point {}: {why}", o.index));
                }
                if let Some(why) = o.incomplete.as_ref().filter(|_| self.strict) {
                    tally
                        .first_failure
                        .get_or_insert_with(|| format!("point {}: {why}", o.index));
                }
                tally.incomplete += usize::from(o.incomplete.is_some());
            }
            file.write_all(text.as_bytes())
                .with_context(|| format!("cannot write to {}", part.display()))?;
            if self.strict && (tally.failed > 0 || tally.incomplete > 0) {
                bail!(
                    "--strict: {} (the rows so far are in {}; --resume continues)",
                    tally.first_failure.unwrap_or_default(),
                    part.display()
                );
            }
            start = end;
        }
        file.sync_all()?;
        Ok(tally)
    }
}

/// The heat map's path, format and column, after checking that it can be
/// drawn: a 2-D grid (two axes of more than one value), one shard, and a
/// column of the analysis.
fn heat_plan(
    grid: &Grid,
    columns: &[String],
    plot: Option<&Path>,
    color: Option<&str>,
    shards: usize,
) -> Result<Option<(PathBuf, plot::Format, usize)>> {
    let Some(path) = plot else {
        if color.is_some() {
            bail!("--color: give --plot FILE for the heat map it colors");
        }
        return Ok(None);
    };
    let format = plot::format_of(path, "--plot")?;
    if shards > 1 {
        bail!(
            "--plot with --shard: a shard has part of the grid; draw the heat map with `rotor scan-merge … --plot`"
        );
    }
    let wide = grid.axes.iter().filter(|a| a.values.len() > 1).count();
    if grid.axes.len() != 2 || wide != 2 {
        bail!(
            "--plot: a heat map needs a 2-D grid (exactly two --grid axes of more than one value)"
        );
    }
    for axis in &grid.axes {
        let v = &axis.values;
        let finite = v.iter().all(|x| x.is_finite());
        let up = v.windows(2).all(|w| w[0] < w[1]);
        let down = v.windows(2).all(|w| w[0] > w[1]);
        if !finite || !(up || down) {
            bail!(
                "--plot: the axis {} needs finite values in increasing or decreasing order to \
                 be drawn (the CSV has every point); drop --plot, or list the values in order",
                axis.name
            );
        }
    }
    let color = color
        .ok_or_else(|| anyhow!("--plot: give --color COLUMN, one of {}", columns.join(", ")))?;
    let c = columns.iter().position(|c| c == color).ok_or_else(|| {
        anyhow!(
            "--color {color}: not a column of this analysis; valid: {}",
            columns.join(", ")
        )
    })?;
    Ok(Some((path.to_path_buf(), format, c)))
}

/// `(index, value)` of one column of a scan CSV's rows (a failed point or
/// an empty cell: NaN).
fn column_of(text: &str, col: usize) -> Vec<(usize, f64)> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|l| {
            let index = l.split(',').next()?.parse().ok()?;
            let v = l
                .split(',')
                .nth(col)
                .and_then(|c| c.parse().ok())
                .unwrap_or(f64::NAN);
            Some((index, v))
        })
        .collect()
}

/// The heat map of a 2-D grid: the first axis across, the second up.
fn heat_map(
    grid: &Grid,
    column: &str,
    values: &[(usize, f64)],
    format: plot::Format,
    model: &str,
) -> Result<Vec<u8>> {
    let (x, y) = (&grid.axes[0], &grid.axes[1]);
    let mut z = vec![f64::NAN; x.values.len() * y.values.len()];
    for &(i, v) in values {
        if let Some(slot) = z.get_mut(i) {
            *slot = v;
        }
    }
    plot::heat_map(
        format!("{model}: {column}"),
        (&x.name, &x.values),
        (&y.name, &y.values),
        &z,
        &column_label(column),
        format,
    )
}

/// A scan column with its unit, for the color bar: frequencies in Hz,
/// growth rates in 1/s; the CMRR is a ratio, a distance is in the model's
/// length unit.
fn column_label(column: &str) -> String {
    let unit = if column.starts_with("nu_") || column.ends_with("_hz") {
        "Hz"
    } else if column.starts_with("re_") || column == "max_growth" {
        "1/s"
    } else if column == "cmrr" {
        "ratio"
    } else if column == "regions" {
        "count"
    } else if column.starts_with("dist_") {
        "the model's length unit"
    } else {
        return column.to_string();
    };
    format!("{column} ({unit})")
}

/// A shard file: its definition line, header and rows by index.
struct Shard {
    definition: String,
    header: String,
    rows: Vec<(usize, String)>,
}

fn read_shard(path: &Path) -> Result<Shard> {
    let shown = path.display();
    let text = fs::read_to_string(path).with_context(|| format!("{shown}: cannot read it"))?;
    let mut lines = text.lines();
    let definition = lines
        .next()
        .filter(|l| l.starts_with(MAGIC))
        .ok_or_else(|| {
            anyhow!("{shown}: not a `rotor scan` CSV (its first line should start with `{MAGIC}`)")
        })?
        .to_string();
    let _shard = lines
        .next()
        .filter(|l| l.starts_with("# shard "))
        .ok_or_else(|| anyhow!("{shown}: line 2 should be the `# shard K/N` line"))?;
    let header = lines
        .next()
        .ok_or_else(|| anyhow!("{shown}: no header line"))?
        .to_string();
    let columns = header.split(',').count();
    let rows = lines
        .enumerate()
        .map(|(k, l)| {
            let at = format!("{shown}:{}", k + 4);
            let index = l
                .split(',')
                .next()
                .and_then(|i| i.parse().ok())
                .ok_or_else(|| anyhow!("{at}: the row does not start with a grid index"))?;
            check_row(l, columns).map_err(|why| anyhow!("{at}: {why}"))?;
            Ok((index, l.to_string()))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Shard {
        definition,
        header,
        rows,
    })
}

/// Whether `row` is a row as `scan` writes them under a header of
/// `columns` names: numbers (or empty cells) and a last status, `ok` or a
/// quoted reason; else why not.
fn check_row(row: &str, columns: usize) -> std::result::Result<(), String> {
    let values = match row.strip_suffix(",ok") {
        Some(v) => v,
        None => match row.split_once(",\"") {
            Some((v, status)) if status.ends_with('"') => v,
            _ => return Err("the row does not end with a status (ok or a quoted reason)".into()),
        },
    };
    let cells: Vec<&str> = values.split(',').collect();
    if cells.len() + 1 != columns {
        return Err(format!(
            "the row has {} fields where the header names {columns}",
            cells.len() + 1
        ));
    }
    match cells
        .iter()
        .find(|c| !c.is_empty() && c.parse::<f64>().is_err())
    {
        Some(c) => Err(format!("`{c}` is not a number")),
        None => Ok(()),
    }
}

/// `points=N` of a definition line.
fn points_of(definition: &str) -> Option<usize> {
    definition.rsplit(" points=").next()?.trim().parse().ok()
}

pub fn merge(a: ScanMergeArgs) -> Result<()> {
    let mut outputs = Outputs::new();
    let out_id = outputs.plan(&a.output, "-o")?;
    let plot_id = a
        .plot
        .as_ref()
        .map(|p| outputs.plan(p, "--plot"))
        .transpose()?;
    for p in &a.parts {
        outputs.input(p, "part")?;
    }
    let shards = a
        .parts
        .iter()
        .map(|p| read_shard(p))
        .collect::<Result<Vec<_>>>()?;
    let first = &shards[0];
    for (s, path) in shards.iter().zip(&a.parts).skip(1) {
        if s.definition != first.definition || s.header != first.header {
            bail!(
                "{} is from another scan than {}:\n  {}\n  {}",
                path.display(),
                a.parts[0].display(),
                s.definition,
                first.definition
            );
        }
    }
    let points = points_of(&first.definition).ok_or_else(|| {
        anyhow!(
            "{}: the definition line has no points=N",
            a.parts[0].display()
        )
    })?;
    // Every row with its part, in grid order: then a duplicate is two
    // neighbours with one index, and a gap a missing point.
    let mut rows: Vec<(usize, usize, &str)> = shards
        .iter()
        .enumerate()
        .flat_map(|(p, s)| s.rows.iter().map(move |(i, l)| (*i, p, l.as_str())))
        .collect();
    rows.sort_by_key(|r| (r.0, r.1));
    if let Some(r) = rows.iter().find(|r| r.0 >= points) {
        bail!(
            "{}: grid index {} is beyond the grid's {points} points",
            a.parts[r.1].display(),
            r.0
        );
    }
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        bail!(
            "grid point {} is in both {} and {}: give each shard once",
            w[0].0,
            a.parts[w[0].1].display(),
            a.parts[w[1].1].display()
        );
    }
    if rows.len() < points {
        let first = rows
            .iter()
            .enumerate()
            .find(|(k, r)| r.0 != *k)
            .map_or(rows.len(), |(k, _)| k);
        bail!(
            "{} of the {points} grid points are in no part (the first: index {first}); \
             add the missing shards, or complete them with `rotor scan --shard K/N --resume`",
            points - rows.len()
        );
    }
    let mut text = format!(
        "{}\n# shard 1/1: indices 0..{points}\n{}\n",
        first.definition, first.header
    );
    for (_, _, line) in rows {
        text.push_str(line);
        text.push('\n');
    }
    if let (Some(path), Some(plot_id)) = (&a.plot, plot_id) {
        let (grid, columns) = grid_of(&first.definition, &first.header)?;
        let (_, format, c) = heat_plan(&grid, &columns, Some(path), a.color.as_deref(), 1)?
            .ok_or_else(|| anyhow!("--plot {}: nothing to draw", path.display()))?;
        let values = column_of(&text, grid.axes.len() + 1 + c);
        let name = first
            .definition
            .split(" model=")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .unwrap_or("scan");
        let bytes = heat_map(&grid, &columns[c], &values, format, name)?;
        outputs.stage(plot_id, &bytes)?;
    }
    outputs.stage(out_id, text.as_bytes())?;
    outputs.commit()?;
    println!(
        "merged {} parts: {points} grid points, each once: wrote {}",
        a.parts.len(),
        a.output.display()
    );
    Ok(())
}

/// The grid (axis names and values) and the value columns of a merged
/// scan, from its definition line and header, for the heat map.
fn grid_of(definition: &str, header: &str) -> Result<(Grid, Vec<String>)> {
    let field = |key: &str| {
        definition
            .split(' ')
            .find_map(|f| f.strip_prefix(key))
            .unwrap_or("")
            .to_string()
    };
    let (grid, log) = (field("grid="), field("log="));
    let log: Vec<String> = log
        .split(',')
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
    let mut axes = Vec::new();
    for spec in grid.split(';') {
        let (name, values) = spec
            .split_once('=')
            .ok_or_else(|| anyhow!("bad grid in the definition line"))?;
        let values: Vec<f64> = match values.split(':').collect::<Vec<_>>()[..] {
            [f, t, c] => {
                let (f, t): (f64, f64) = (f.parse()?, t.parse()?);
                Axis::range(0, name, f, t, c.parse()?, log.iter().any(|n| n == name))
                    .map_err(|e| anyhow!("{}", plain(&e)))?
                    .values
            }
            _ => values
                .split(',')
                .map(|v| v.trim().parse())
                .collect::<Result<_, _>>()?,
        };
        axes.push(Axis {
            param: axes.len(),
            name: name.to_string(),
            values,
        });
    }
    let skip = 1 + axes.len();
    let cols: Vec<String> = header.split(',').skip(skip).map(String::from).collect();
    let columns = cols[..cols.len().saturating_sub(1)].to_vec();
    Ok((Grid { axes }, columns))
}
