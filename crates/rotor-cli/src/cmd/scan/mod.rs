//! `rotor scan` and `rotor scan-merge`: an analysis over a cartesian grid of
//! parameter values (rotor-sim's `scan`), written in chunks so that an
//! interrupted scan keeps what it finished, in shards that any machine can
//! compute on its own and `scan-merge` joins.
//!
//! The scan's CSV starts with two comment lines: the scan's definition
//! (model and its fingerprint, analysis, grid, overrides, number of
//! points; names encoded so that any name keeps to its field), which
//! `--resume` and `scan-merge` check, and the shard's index range. Then a
//! header and one row per grid point: `index`, the grid parameters, the
//! analysis's values and `status` (`ok`, or why the point failed). Rows are
//! written to `FILE.part` as they complete; the file is renamed to `FILE`
//! when the shard is complete. A scan asked only for `--npz` keeps the
//! same rows in binary (`record`) in `NPZ.part`, which the `.npz` replaces.
//! Every row read back (by `--resume` and `scan-merge`) is checked against
//! the definition: its index, its grid values, what its values and status
//! can be.

mod analysis;
mod form;
mod grid;
mod heat;
mod merge;
mod npz;
pub use merge::merge;
mod partial;
mod record;
mod table;

use crate::args::{Ends, Range};
use crate::forced::{SignalArg, plain};
use crate::load::{ModelArgs, load};
use crate::output::{OutputId, Outputs};
use crate::plot::Format;
use crate::report::{Figure, Report, Request, Table, emit};
use analysis::{analysis_name, analysis_of};
use anyhow::{Result, anyhow, bail};
use clap::{Args, ValueEnum};
use form::{Cell, cells_of, check_names, definition, header, vet};
use grid::{check_cost, grid_of_specs, grid_points, parse_shard, specs_of_args};
use heat::{heat_map, heat_plan};
use rotor_sim::scan::{Analysis, Grid};
use rotor_sim::{Model, Num};
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use partial::{Form, Record, Resumed, Rows, open_partial};
use table::Points;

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
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: Option<f64>,
    #[command(flatten)]
    pub range: Range<ScanSpins>,
    /// Instability analysis: scan step (Hz) [default: 0.001].
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub step: Option<f64>,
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
    #[arg(long, value_enum)]
    pub signal: Option<SignalArg>,
    /// CSV output, the scan's record: rows go to FILE.part as they complete
    /// (what --resume continues and scan-merge joins). Default: scan.csv, unless --npz is
    /// given.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// NumPy output (.npz, for numpy.load) of the rows' columns: index, the grid parameters,
    /// the analysis's columns (nu_1…nu_k as one array nu, points × k; an empty cell as NaN)
    /// and status. Without --csv, the rows go to FILE.part in binary as they complete (what
    /// --resume continues) and no CSV is written.
    #[arg(long, value_name = "FILE")]
    pub npz: Option<PathBuf>,
    /// Compute only shard K of N (1 ≤ K ≤ N): a deterministic slice of the grid.
    #[arg(long, value_name = "K/N", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Complete an interrupted scan from its FILE.part (checked to be this
    /// scan's); without one, start from the first point (so a requeued job
    /// can always pass it).
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = crate::cli::count, allow_hyphen_values = true)]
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

/// The spin range of the instability analysis: only that analysis takes
/// one, so a range given to another is refused, and its defaults are the
/// analysis's (0.05 to 4 Hz, said in the help), not clap's.
#[derive(Debug)]
pub struct ScanSpins;

impl Ends for ScanSpins {
    const FROM_HELP: &'static str = "Instability analysis: first spin (Hz) [default: 0.05]";
    const TO_HELP: &'static str = "Instability analysis: last spin (Hz) [default: 4]";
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
const MAX_GRID: usize = 10_000_000;

/// The largest scan CSV in bytes (1 GiB): a shard, a partial file, the
/// parts of one `scan-merge` together. Such a file is read only up to it,
/// and a grid whose CSV could be larger is refused before anything is
/// computed.
const MAX_CSV: u64 = 1 << 30;

/// The most bytes a value of a row takes: a number at its longest
/// (`-2.2250738585072014e-308`) and its comma.
const CELL_BYTES: u64 = 25;

/// The most bytes of a row's index and line break.
const INDEX_BYTES: u64 = 21;

/// The bytes a grid's CSV is budgeted for a failed point's reason (in
/// place of its values).
const REASON_BYTES: u64 = 300;

/// The most worker threads `--jobs` takes.
const MAX_JOBS: usize = 1024;

/// Points per chunk written to the record (at least; more with many
/// threads).
const CHUNK: usize = 16 * rotor_sim::scan::BLOCK;

/// The first comment line's prefix.
const MAGIC: &str = "# rotor scan";

pub fn run(a: ScanArgs) -> Result<()> {
    let l = load(&a.model)?;
    let model: &dyn Model = l.model.as_ref();
    let specs = specs_of_args(&a, &l)?;
    let (analysis, what) = analysis_of(&a, &l)?;
    let name = analysis_name(a.analysis);
    let columns = analysis.columns(model.info().n());
    check_names(&specs, &columns, &name)?;
    // The grid's size, before any axis's values are made.
    let points = grid_points(&specs).ok_or_else(|| {
        let counts: Vec<String> = specs.iter().map(|s| s.count().to_string()).collect();
        anyhow!(
            "--grid: the grid has {} points, more than the {MAX_GRID} a scan takes; use fewer",
            counts.join("×")
        )
    })?;
    check_cost(points, specs.len() + columns.len()).map_err(|why| anyhow!("--grid: {why}"))?;
    let grid = grid_of_specs(&specs, &a.grid, &l)?;
    let (k, n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (1, 1),
    };
    let range = grid.shard(k, n).map_err(|e| anyhow!("--{}", plain(&e)))?;
    let plot = heat_plan(&grid, &columns, a.plot.as_deref(), a.color.as_deref(), n)?;
    let Files {
        record,
        outputs,
        csv_id,
        npz_id,
        plot_id,
    } = plan_files(&a, plot.as_ref())?;
    let part = record.part.clone();
    let jobs = jobs_of(a.jobs, points)?;
    let mut first_lines = vec![
        definition(&a, &l, &specs, &what, points),
        format!("# shard {k}/{n}: indices {}..{}", range.start, range.end),
        header(&grid, &columns),
    ];
    if record.form == Form::Binary {
        first_lines.push(record::layout_line(&grid, &columns));
    }
    let cells = cells_of(&name, &columns);
    let rows = Rows {
        grid: &grid,
        columns: &columns,
        cells: &cells,
    };
    let before = open_partial(&record, a.resume, a.strict, &first_lines, &rows, &range)?;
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
        columns: &columns,
        cells: &cells,
        jobs,
        strict: a.strict,
    };
    let bar = crate::sweep::progress(
        range.len() as u64,
        "points",
        &format!("{} scan of {}", what, l.model.info().name),
    );
    bar.set_position(done as u64);
    let tally = run.rows(&record, range.start + done..range.end, before, &bar);
    bar.finish_and_clear();
    let tally = tally?;
    refuse_all_failed(&tally, range.len(), &part)?;
    // The heat map's column and the npz are read from the complete record.
    let table = match (npz_id, &plot) {
        (Some(_), _) => Some(record.points(first_lines.len(), &rows, &range, None)?),
        (None, Some((_, _, c))) => {
            Some(record.points(first_lines.len(), &rows, &range, Some(*c))?)
        }
        (None, None) => None,
    };
    let request = Request::new(outputs, false);
    // The CSV is its record, moved into place; a binary record is replaced
    // by the npz.
    let request = match csv_id {
        Some(id) => request.moved(id, &part, &record.of),
        None => request.spent(&part),
    };
    let request = request.table(npz_id, Table::Npz, a.npz.as_deref()).figure(
        plot_id,
        Figure::Plot,
        plot.as_ref().map(|p| p.0.as_path()),
    );
    let report = ScanReport {
        model: l.model.info().name.clone(),
        grid,
        columns,
        color: plot.map(|p| p.2),
        table,
        shard: format!("{points} (shard {k}/{n})"),
        computed: range.len(),
        resumed: done,
        tally,
    };
    emit(&report, request)
}

/// A scan's files, planned before any work.
struct Files {
    /// The record: the CSV, or with --npz alone the npz's rows in binary.
    record: Record,
    outputs: Outputs,
    csv_id: Option<OutputId>,
    npz_id: Option<OutputId>,
    plot_id: Option<(OutputId, Format)>,
}

/// Plan the files of `a` (and its heat map `plot`): the record (the CSV,
/// by default scan.csv, else with --npz alone the npz's rows in binary),
/// the CSV's and the npz's targets, the plot, and the record's partial
/// file beside its output. With `--resume` and `--csv`, the partial file
/// of an earlier run of `--npz` alone is refused, not left beside a fresh
/// start.
fn plan_files(a: &ScanArgs, plot: Option<&(PathBuf, Format, usize)>) -> Result<Files> {
    let record = match (&a.csv, &a.npz) {
        (None, Some(npz)) => Record::new(Form::Binary, "--npz", npz),
        (csv, _) => Record::new(
            Form::Csv,
            "--csv",
            csv.as_deref().unwrap_or(Path::new("scan.csv")),
        ),
    };
    let mut outputs = Outputs::new();
    let csv_id = match record.form {
        Form::Csv => Some(outputs.plan(&record.of, "--csv")?),
        Form::Binary => None,
    };
    let npz_id = a
        .npz
        .as_ref()
        .map(|p| outputs.plan(p, "--npz"))
        .transpose()?;
    let plot_id = match plot {
        Some((path, format, _)) => Some((outputs.plan(path, "--plot")?, *format)),
        None => None,
    };
    outputs.in_place(&record.part, record.option, &record.of, a.resume)?;
    if let (true, Form::Csv, Some(npz)) = (a.resume, record.form, &a.npz) {
        let binary = Record::new(Form::Binary, "--npz", npz);
        if binary.part.exists() {
            bail!(
                "--resume: {} is the partial scan of `--npz {}` alone; resume it without --csv \
                 (or remove it)",
                binary.part.display(),
                npz.display()
            );
        }
    }
    Ok(Files {
        record,
        outputs,
        csv_id,
        npz_id,
        plot_id,
    })
}

/// A scan's shard, done: its rows are in its record; the report has what the
/// files drawn from them need, and the tally.
pub struct ScanReport {
    /// The model's name.
    pub model: String,
    /// The grid.
    pub grid: Grid,
    /// The analysis's columns.
    pub columns: Vec<String>,
    /// The column the heat map shows.
    pub color: Option<usize>,
    /// The rows, read back from the complete record when the `.npz` or
    /// the heat map is made from them.
    table: Option<Points>,
    /// The grid's points and the shard, in words: `N (shard K/N)`.
    pub shard: String,
    /// The points of the shard.
    pub computed: usize,
    /// How many of them were kept from the partial file (`--resume`).
    pub resumed: usize,
    /// The failed and incomplete points.
    pub tally: Tally,
}

impl Report for ScanReport {
    fn table(&self, _: Table, file: &mut crate::output::Staged<'_>) -> io::Result<()> {
        let Some(table) = &self.table else {
            return Err(io::Error::other("--npz: the rows were not read"));
        };
        npz::write(table, &self.grid, &self.columns, file)
    }

    fn figure(&self, _: Figure, format: Format) -> Result<Vec<u8>> {
        let (Some(table), Some(c)) = (&self.table, self.color) else {
            bail!("--plot: no column to draw");
        };
        heat_map(&self.grid, &self.columns[c], table, c, format, &self.model)
    }

    /// What the run wrote, on stdout, and its incomplete and failed points,
    /// on stderr.
    fn written(&self, names: &str, out: &mut dyn Write) -> io::Result<()> {
        let (computed, done, tally) = (self.computed, self.resumed, &self.tally);
        writeln!(
            out,
            "scanned {} of {}{}: wrote {names}",
            plural(computed, "point"),
            self.shard,
            if done > 0 {
                format!(", {done} of them before --resume")
            } else {
                String::new()
            },
        )?;
        out.flush()?;
        if tally.incomplete > 0 {
            eprintln!(
                "{} {} computed from an incomplete spin range (status `incomplete: …`)",
                plural(tally.incomplete, "point"),
                if tally.incomplete == 1 { "was" } else { "were" }
            );
        }
        if tally.failed > 0 {
            eprintln!(
                "{} of {computed} points failed (rows with status ≠ ok; --strict fails the run); {}",
                tally.failed,
                tally.first_failure.clone().unwrap_or_default()
            );
        }
        Ok(())
    }
}

/// The threads for `points` points: `--jobs` (default: every core), no
/// more than there are blocks of points (more would only wait).
fn jobs_of(given: Option<usize>, points: usize) -> Result<usize> {
    let jobs = given.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !(1..=MAX_JOBS).contains(&jobs) {
        bail!("--jobs {jobs}: give 1 to {MAX_JOBS} threads");
    }
    Ok(jobs.min(points.div_ceil(rotor_sim::scan::BLOCK).max(1)))
}

/// Fail when every point of the run failed: nothing was computed, so the
/// partial file goes too (no file is left that a rerun would have to be
/// told about).
fn refuse_all_failed(tally: &Tally, computed: usize, part: &Path) -> Result<()> {
    if computed == 0 || tally.failed < computed {
        return Ok(());
    }
    let kept = match fs::remove_file(part) {
        Ok(()) => "nothing was written".to_string(),
        Err(e) => format!(
            "its rows are in {} ({})",
            part.display(),
            crate::output::path_words(part, &e)
        ),
    };
    bail!(
        "every point failed ({computed} points; the first: {}); {kept}",
        tally.first_failure.clone().unwrap_or_default(),
    );
}

/// `1 point`, `2 points`: a count and its noun.
fn plural(count: usize, noun: &str) -> String {
    if count == 1 {
        format!("1 {noun}")
    } else {
        format!("{count} {noun}s")
    }
}

/// What a scan computes its rows with.
struct Run<'a> {
    model: &'a dyn Model,
    params: &'a [f64],
    grid: &'a Grid,
    analysis: &'a Analysis,
    columns: &'a [String],
    cells: &'a [Cell],
    jobs: usize,
    strict: bool,
}

/// The rows of a scan that failed, the first failure, and the rows computed
/// from an incomplete spin range.
pub struct Tally {
    /// The failed points.
    pub failed: usize,
    /// The first failure (or incomplete point, with `--strict`), in words.
    pub first_failure: Option<String>,
    /// The points computed from an incomplete spin range.
    pub incomplete: usize,
}

impl Run<'_> {
    /// Compute the points `todo` and append their rows to `part`, one chunk
    /// at a time (each chunk gives every thread several blocks), counting
    /// from the rows kept `before`; with `strict`, stop at the first
    /// failure.
    fn rows(
        &self,
        record: &Record,
        todo: std::ops::Range<usize>,
        before: Resumed,
        bar: &indicatif::ProgressBar,
    ) -> Result<Tally> {
        let part = &record.part;
        let mut file = fs::OpenOptions::new()
            .append(true)
            .open(part)
            .map_err(|e| {
                anyhow!(
                    "cannot append to {}: {}",
                    part.display(),
                    crate::output::io_words(&e)
                )
            })?;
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
            let mut outcomes = rotor_sim::scan::scan(
                self.model,
                self.params,
                self.grid,
                self.analysis,
                start..end,
                self.jobs,
                &|d| bar.set_position(base + d as u64),
            );
            for o in &mut outcomes {
                vet(o, self.cells, self.columns);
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
            let bytes = record.rows(self.grid, self.columns.len(), &outcomes);
            file.write_all(&bytes).map_err(|e| {
                anyhow!(
                    "cannot write to {}: {}",
                    part.display(),
                    crate::output::io_words(&e)
                )
            })?;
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

/// Refuse the options that the chosen analysis would ignore: the
/// instability range of another analysis, a spin of the instability or
/// zero-spin analysis (which say so themselves), the cmrr options of
/// another.
fn refuse_unused(a: &ScanArgs) -> Result<()> {
    let name = analysis_name(a.analysis);
    if !matches!(a.analysis, ScanAnalysis::Instability) {
        let range = [
            ("--from", a.range.from),
            ("--to", a.range.to),
            ("--step", a.step),
        ];
        if let Some((opt, Some(v))) = range.iter().find(|(_, v)| v.is_some()) {
            bail!(
                "{opt} {}: only the instability analysis takes a spin range; --analysis {name} \
                 does not use it",
                Num(*v)
            );
        }
    }
    if matches!(a.analysis, ScanAnalysis::Instability) {
        if let Some(s) = a.spin {
            bail!(
                "--spin {}: the instability analysis scans --from … --to; drop --spin",
                Num(s)
            );
        }
    }
    if !matches!(a.analysis, ScanAnalysis::Cmrr) {
        let cmrr = [
            ("--common", a.common.is_some()),
            ("--differential", a.differential.is_some()),
            ("--output", a.output.is_some()),
            ("--signal", a.signal.is_some()),
        ];
        if let Some((opt, _)) = cmrr.iter().find(|(_, given)| *given) {
            bail!("{opt}: only --analysis cmrr takes it; --analysis {name} does not use it");
        }
    }
    Ok(())
}
