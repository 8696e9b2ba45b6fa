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
//! when the shard is complete. Every row read back (by `--resume` and
//! `scan-merge`) is checked against the definition: its index, its grid
//! values, what its values and status can be.

use std::fmt::Write as _;
use std::fs;
use std::io::{Read as _, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow, bail};
use clap::{Args, ValueEnum};
use rotor_sim::scan::{Analysis, Axis, Grid, Outcome};
use rotor_sim::{Model, Num};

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
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub spin: Option<f64>,
    /// Instability analysis: first spin (Hz) [default: 0.05].
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// Instability analysis: last spin (Hz) [default: 4].
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub to: Option<f64>,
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
    /// CSV output (rows go to FILE.part as they complete).
    #[arg(long, value_name = "FILE", default_value = "scan.csv")]
    pub csv: PathBuf,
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

/// Points per chunk written to the CSV (at least; more with many threads).
const CHUNK: usize = 16 * rotor_sim::scan::BLOCK;

/// The first comment line's prefix.
const MAGIC: &str = "# rotor scan";

/// A name as the definition line writes it: letters, digits and `_'.+-`
/// as they are, any other character as `%XX` per byte of its UTF-8, so
/// that no name holds a space, a line break or a separator of the line
/// (`=`, `;`, `,`, `:`).
fn encode(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_alphanumeric() || "_'.+-".contains(c) {
            out.push(c);
        } else {
            let mut buf = [0; 4];
            for b in c.encode_utf8(&mut buf).bytes() {
                let _ = write!(out, "%{b:02X}");
            }
        }
    }
    out
}

/// The name [`encode`] wrote as `text`; `None` if `text` is not what it
/// writes for any name.
fn decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k] == b'%' {
            let hex = bytes.get(k + 1..k + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            k += 3;
        } else {
            out.push(bytes[k]);
            k += 1;
        }
    }
    String::from_utf8(out)
        .ok()
        .filter(|name| encode(name) == text)
}

/// One grid axis before its values are made (a range is its ends and
/// count), so that the whole grid's size is checked before anything is
/// allocated.
#[derive(Debug, Clone)]
struct AxisSpec {
    /// The parameter's index in the model (in a definition line read back:
    /// the axis's position).
    param: usize,
    name: String,
    values: Values,
}

#[derive(Debug, Clone)]
enum Values {
    /// `FROM:TO:COUNT`, ends included (`log`: equally spaced in log).
    Range {
        from: f64,
        to: f64,
        count: usize,
        log: bool,
    },
    /// `V1,V2,…`.
    List(Vec<f64>),
}

impl AxisSpec {
    fn count(&self) -> usize {
        match &self.values {
            Values::Range { count, .. } => *count,
            Values::List(v) => v.len(),
        }
    }

    fn is_log(&self) -> bool {
        matches!(self.values, Values::Range { log: true, .. })
    }

    /// The axis with its values.
    fn axis(&self) -> Result<Axis> {
        match &self.values {
            &Values::Range {
                from,
                to,
                count,
                log,
            } => Axis::range(self.param, &self.name, from, to, count, log)
                .map_err(|e| anyhow!("{}", plain(&e))),
            Values::List(values) => Ok(Axis {
                param: self.param,
                name: self.name.clone(),
                values: values.clone(),
            }),
        }
    }

    /// As the definition line writes it: `NAME=FROM:TO:COUNT` or
    /// `NAME=V1,V2,…`, the name encoded and the numbers as the CSV writes
    /// them (the same `f64` read back).
    fn canonical(&self) -> String {
        let mut s = encode(&self.name);
        s.push('=');
        match &self.values {
            Values::Range {
                from, to, count, ..
            } => {
                let _ = write!(s, "{}:{}:{count}", Num(*from), Num(*to));
            }
            Values::List(values) => {
                let values: Vec<String> = values.iter().map(|v| Num(*v).to_string()).collect();
                s.push_str(&values.join(","));
            }
        }
        s
    }
}

/// The number of points of the axes `specs` (the product of their
/// counts), if it is at most [`MAX_GRID`].
fn grid_points(specs: &[AxisSpec]) -> Option<usize> {
    specs
        .iter()
        .try_fold(1usize, |n, s| n.checked_mul(s.count()))
        .filter(|&n| n <= MAX_GRID)
}

/// Why a grid of `points` points, each row with `fields` values (the
/// grid's and the analysis's), is refused: its CSV could be larger than
/// [`MAX_CSV`].
fn check_cost(points: usize, fields: usize) -> std::result::Result<(), String> {
    // A computed point's values, or a failed point's empty cells and reason.
    let fields_u64 = fields as u64;
    let row = INDEX_BYTES + (CELL_BYTES * fields_u64 + 3).max(fields_u64 + 3 + REASON_BYTES);
    let bytes = (points as u64).saturating_mul(row);
    if bytes > MAX_CSV {
        return Err(format!(
            "the grid's {points} points make a CSV of up to {bytes} bytes ({fields} values a row, \
             up to {row} bytes), more than the {MAX_CSV} bytes (1 GiB) a scan's CSV can have; \
             use fewer points"
        ));
    }
    Ok(())
}

/// One axis from `NAME=FROM:TO:COUNT` or `NAME=V1,V2,…`.
fn parse_axis(l: &Loaded, spec: &str, log: &[String]) -> Result<AxisSpec> {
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
    let values = match values.split(':').collect::<Vec<_>>()[..] {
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
            Values::Range {
                from: number(from)?,
                to: number(to)?,
                count,
                log: is_log,
            }
        }
        [_] => {
            if is_log {
                bail!(
                    "--log {name}: a list of values has no spacing; --log applies to FROM:TO:COUNT"
                );
            }
            if values.split(',').count() > MAX_GRID {
                bail!("--grid {name}=…: more than the {MAX_GRID} points a scan takes");
            }
            Values::List(values.split(',').map(number).collect::<Result<Vec<_>>>()?)
        }
        _ => bail!("--grid {spec}: expected NAME=FROM:TO:COUNT or NAME=V1,V2,…"),
    };
    Ok(AxisSpec {
        param,
        name: name.to_string(),
        values,
    })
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

/// The name `--analysis` takes for `a`.
fn analysis_name(a: ScanAnalysis) -> String {
    a.to_possible_value()
        .map_or_else(|| format!("{a:?}"), |v| v.get_name().to_string())
}

/// The analysis with its settings, and its definition for the CSV (its
/// name and settings, names encoded).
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
    refuse_unused(a)?;
    Ok(match a.analysis {
        ScanAnalysis::Modes => {
            let spin_hz = spin()?;
            (
                Analysis::Modes { spin_hz },
                format!("modes spin_hz={}", Num(spin_hz)),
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
            let (from, to) = (a.from.unwrap_or(0.05), a.to.unwrap_or(4.0));
            let step = a.step.unwrap_or(1e-3);
            crate::sweep::check_range(from, to)?;
            if !(step > 0.0 && step.is_finite()) {
                bail!(
                    "--step {}: the scan step must be a positive number of Hz",
                    Num(step)
                );
            }
            rotor_sim::stability::scan_steps(from, to, step, l.model.info().n())
                .map_err(|e| anyhow!("--step {}: {}", Num(step), crate::forced::plain(&e)))?;
            (
                Analysis::Instability {
                    from_hz: from,
                    to_hz: to,
                    step_hz: step,
                },
                format!(
                    "instability from_hz={} to_hz={} step_hz={}",
                    Num(from),
                    Num(to),
                    Num(step)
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
            let signal = a.signal.unwrap_or(SignalArg::Lab);
            let setup = cmrr_setup(info, &common, &differential, &output, signal, None)?;
            let signal = setup.signal.name();
            (
                Analysis::Cmrr { spin_hz, setup },
                format!(
                    "cmrr spin_hz={} common={} differential={} output={} signal={signal}",
                    Num(spin_hz),
                    encode(&common),
                    encode(&differential),
                    encode(&output)
                ),
            )
        }
        ScanAnalysis::Selfcenter => {
            crate::load::rotating_frame_only(
                info,
                "--analysis selfcenter",
                crate::load::SELFCENTER_NEEDS_ROTATING,
            )?;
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
                format!("selfcenter spin_hz={}", Num(spin_hz)),
            )
        }
    })
}

/// What a value column may hold in the row of a computed point (status
/// `ok` or `incomplete: …`); a failed point's values are all empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    /// A finite number.
    Finite,
    /// A finite number, or empty where the analysis has no value (an
    /// instability search that found no region has no widest region).
    FiniteOrEmpty,
    /// A finite number or `inf` (a rejection ratio of a point whose
    /// differential response is zero).
    FiniteOrInf,
}

impl Cell {
    /// Whether a computed value may be written in such a column (NaN as an
    /// empty cell).
    fn admits(self, v: f64) -> bool {
        v.is_finite()
            || match self {
                Cell::Finite => false,
                Cell::FiniteOrEmpty => v.is_nan(),
                Cell::FiniteOrInf => v == f64::INFINITY,
            }
    }

    fn valid(self) -> &'static str {
        match self {
            Cell::Finite => "a finite number",
            Cell::FiniteOrEmpty => "a finite number, or empty",
            Cell::FiniteOrInf => "a finite number or inf",
        }
    }
}

/// What each of the `columns` of `analysis` (as `--analysis` names it) may
/// hold.
fn cells_of(analysis: &str, columns: &[String]) -> Vec<Cell> {
    columns
        .iter()
        .map(|c| match (analysis, c.as_str()) {
            ("instability", "regions") => Cell::Finite,
            ("instability", _) => Cell::FiniteOrEmpty,
            ("cmrr", _) => Cell::FiniteOrInf,
            _ => Cell::Finite,
        })
        .collect()
}

/// Whether `columns` are the value columns that `analysis` gives (for a
/// model of some size).
fn columns_fit(analysis: &str, columns: &[String]) -> bool {
    match analysis {
        "modes" | "zero-spin" => {
            columns.len() % 4 == 0
                && !columns.is_empty()
                && columns == Analysis::Modes { spin_hz: 0.0 }.columns(columns.len() / 4)
        }
        "instability" => {
            let a = Analysis::Instability {
                from_hz: 0.0,
                to_hz: 0.0,
                step_hz: 0.0,
            };
            columns == a.columns(0)
        }
        "cmrr" => columns == ["cmrr"],
        "selfcenter" => !columns.is_empty() && columns.iter().all(|c| c.starts_with("dist_")),
        _ => false,
    }
}

/// Refuse grid parameters named as a column of the CSV (the index, the
/// status or a column of the analysis): the header would name two columns
/// so.
fn check_names(specs: &[AxisSpec], columns: &[String], analysis: &str) -> Result<()> {
    for s in specs {
        let what = match s.name.as_str() {
            "index" => "the grid index".to_string(),
            "status" => "each point's status".to_string(),
            n if columns.iter().any(|c| c == n) => format!("a column of the {analysis} analysis"),
            _ => continue,
        };
        bail!(
            "--grid {name}=…: the scan's CSV has a column `{name}` of its own ({what}), so a grid \
             parameter of that name would make two; scan a parameter of another name (rename it \
             in the model file)",
            name = s.name
        );
    }
    Ok(())
}

/// The whole scan's definition: the first comment line of every shard.
/// Every value is canonical (names encoded, numbers as the CSV writes
/// them), so that two scans of one grid, analysis and model have the same
/// line and any others differ.
fn definition(
    a: &ScanArgs,
    l: &Loaded,
    specs: &[AxisSpec],
    analysis: &str,
    points: usize,
) -> String {
    let info = l.model.info();
    let grid: Vec<String> = specs.iter().map(AxisSpec::canonical).collect();
    let log: Vec<String> = specs
        .iter()
        .filter(|s| s.is_log())
        .map(|s| encode(&s.name))
        .collect();
    // The --set parameters in the model's order, each at the value it has.
    let mut set: Vec<usize> = a
        .model
        .set
        .iter()
        .filter_map(|s| info.param_index(s.split_once('=')?.0.trim()))
        .collect();
    set.sort_unstable();
    set.dedup();
    let set: Vec<String> = set
        .iter()
        .map(|&k| format!("{}={}", encode(&info.params[k].name), Num(l.params[k])))
        .collect();
    format!(
        "{MAGIC}: model={} fingerprint={:016x} analysis={analysis} grid={} log={} set={} points={points}",
        encode(&info.name),
        fingerprint(l),
        grid.join(";"),
        log.join(","),
        set.join(",")
    )
}

/// A definition line read back: what `scan-merge` needs of it.
struct Definition {
    /// The model's name.
    model: String,
    /// The analysis, as `--analysis` names it.
    analysis: String,
    /// The grid's axes (each `param` its position).
    axes: Vec<AxisSpec>,
    points: usize,
}

/// A whole number as `rotor scan` writes it (digits, no sign, no leading
/// zero).
fn plain_usize(s: &str) -> Option<usize> {
    s.parse().ok().filter(|n: &usize| n.to_string() == s)
}

/// The line [`definition`] writes, read back; else why it is not one.
fn parse_definition(line: &str) -> std::result::Result<Definition, String> {
    let body = line
        .strip_prefix(MAGIC)
        .and_then(|r| r.strip_prefix(": "))
        .ok_or_else(|| format!("the definition line should start with `{MAGIC}: `"))?;
    let fields = body
        .split(' ')
        .map(|t| {
            t.split_once('=')
                .ok_or_else(|| format!("the definition line's `{t}` is not KEY=VALUE"))
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let keys: Vec<&str> = fields.iter().map(|f| f.0).collect();
    let n = keys.len();
    if n < 7
        || keys[..3] != ["model", "fingerprint", "analysis"]
        || keys[n - 4..] != ["grid", "log", "set", "points"]
    {
        return Err(
            "the definition line should have model=, fingerprint=, analysis= (and its settings), \
             grid=, log=, set= and points=, in that order"
                .into(),
        );
    }
    let model = decode(fields[0].1).ok_or_else(|| {
        format!(
            "model={}: not a name as `rotor scan` writes it",
            fields[0].1
        )
    })?;
    let analysis = fields[2].1.to_string();
    let known: Vec<String> = ScanAnalysis::value_variants()
        .iter()
        .map(|a| analysis_name(*a))
        .collect();
    if !known.contains(&analysis) {
        return Err(format!(
            "analysis={analysis}: not an analysis of `rotor scan`; valid: {}",
            known.join(", ")
        ));
    }
    let log_text = fields[n - 3].1;
    let log = log_text
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|s| decode(s).ok_or_else(|| format!("log={log_text}: `{s}` is not a name")))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let axes = parse_grid(fields[n - 4].1, &log)?;
    for name in &log {
        if !axes.iter().any(|a| a.is_log() && &a.name == name) {
            return Err(format!(
                "log={log_text}: {name} is not a FROM:TO:COUNT axis of the grid"
            ));
        }
    }
    let points_text = fields[n - 1].1;
    let points = plain_usize(points_text)
        .ok_or_else(|| format!("points={points_text}: not a number of points"))?;
    let counts: Vec<String> = axes.iter().map(|a| a.count().to_string()).collect();
    match grid_points(&axes) {
        Some(p) if p == points => {}
        Some(p) => {
            return Err(format!(
                "points={points}, but the grid's axes make {p} points ({})",
                counts.join("×")
            ));
        }
        None => {
            return Err(format!(
                "the grid's axes make {} points, more than the {MAX_GRID} a scan takes",
                counts.join("×")
            ));
        }
    }
    Ok(Definition {
        model,
        analysis,
        axes,
        points,
    })
}

/// The `grid=` of a definition line: axes `NAME=FROM:TO:COUNT` or
/// `NAME=V1,V2,…` separated by `;` (names encoded), `log` naming the
/// logarithmic ones. No axis's values are made.
fn parse_grid(text: &str, log: &[String]) -> std::result::Result<Vec<AxisSpec>, String> {
    let mut axes: Vec<AxisSpec> = Vec::new();
    for spec in text.split(';') {
        let bad = || format!("grid={text}: `{spec}` is not NAME=FROM:TO:COUNT or NAME=V1,V2,…");
        let (name, values) = spec.split_once('=').ok_or_else(bad)?;
        let name = decode(name).ok_or_else(bad)?;
        if axes.iter().any(|a| a.name == name) {
            return Err(format!("grid={text}: two axes of {name}"));
        }
        let number = |s: &str| parse_number(s).map_err(|_| bad());
        let values = match values.split(':').collect::<Vec<_>>()[..] {
            [from, to, count] => {
                let count = plain_usize(count).ok_or_else(bad)?;
                if count > MAX_GRID {
                    return Err(format!(
                        "grid={text}: the axis {name} has {count} points, more than the \
                         {MAX_GRID} a scan takes"
                    ));
                }
                Values::Range {
                    from: number(from)?,
                    to: number(to)?,
                    count,
                    log: log.contains(&name),
                }
            }
            [_] => {
                if values.split(',').count() > MAX_GRID {
                    return Err(format!(
                        "grid={text}: the axis {name} has more than the {MAX_GRID} points a scan \
                         takes"
                    ));
                }
                Values::List(
                    values
                        .split(',')
                        .map(number)
                        .collect::<std::result::Result<_, _>>()?,
                )
            }
            _ => return Err(bad()),
        };
        axes.push(AxisSpec {
            param: axes.len(),
            name,
            values,
        });
    }
    Ok(axes)
}

/// FNV-1a, 64 bits: a hash that is the same on every run and machine.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn eat(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// A fingerprint of the model, so that shards of an edited model do not
/// merge with the old ones: FNV-1a over its description (names, defaults,
/// ranges, inputs), for a model file what it compiled to (every
/// expression), and for any model its residual, Jacobian, matrices, input
/// matrix (∂r/∂p), reports, damping and kinetic terms and derived
/// parameters at its start and at a second point (other coordinates, spin
/// and parameters, every input nonzero).
fn fingerprint(l: &Loaded) -> u64 {
    let model = l.model.as_ref();
    let info = model.info();
    let mut h = Fnv::new();
    h.eat(b"rotor scan fingerprint 2\n");
    h.eat(format!("{info:?}").as_bytes());
    if let Some(d) = l.digest {
        h.eat(&d.to_le_bytes());
    }
    let (q0, p0) = (info.initial_guess.clone(), info.default_params());
    let q1: Vec<f64> = q0
        .iter()
        .enumerate()
        .map(|(i, q)| q + 0.0123 * (i + 1) as f64)
        .collect();
    let p1: Vec<f64> = p0
        .iter()
        .enumerate()
        .map(|(j, p)| p * (1.0 + 0.0071 * (j + 1) as f64) + 0.0037 * (j + 1) as f64)
        .collect();
    for (q, omega, p) in [(&q0, 1.0, &p0), (&q1, 2.3, &p1)] {
        for v in samples(model, q, omega, p) {
            h.eat(&v.to_bits().to_le_bytes());
        }
    }
    h.0
}

/// Everything the model computes at `(q, omega, p)`, flat.
fn samples(model: &dyn Model, q: &[f64], omega: f64, p: &[f64]) -> Vec<f64> {
    let info = model.info();
    let (n, np, nr) = (info.n(), info.params.len(), info.report_len());
    let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
    model.residual(q, omega, p, &mut r, &mut jac);
    let mut m = rotor_sim::Matrices::zeros(n);
    model.matrices(q, omega, p, &mut m);
    let mut inputs = vec![0.0; n * np];
    model.residual_params(q, omega, p, &mut inputs);
    let (mut report, mut report_jac) = (vec![0.0; nr], vec![0.0; nr * n]);
    model.report(q, omega, p, &mut report, &mut report_jac);
    let mut damping = vec![0.0; info.damping.len() * n * n];
    model.damping_terms(q, omega, p, &mut damping);
    let mut kinetic = vec![0.0; info.kinetic.len() * n * n];
    model.kinetic_terms(q, omega, p, &mut kinetic);
    let mut derived = vec![0.0; info.derived.len()];
    model.derived(p, &mut derived);
    let mut all = r;
    for part in [
        &jac,
        &inputs,
        &report,
        &report_jac,
        &damping,
        &kinetic,
        &derived,
    ] {
        all.extend_from_slice(part);
    }
    for part in m.parts() {
        all.extend_from_slice(part);
    }
    all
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

/// A computed point whose values its row could not hold (one its column
/// does not admit, or a number of values other than the columns') made a
/// failed point that says so.
fn vet(o: &mut Outcome, cells: &[Cell], columns: &[String]) {
    if o.failure.is_some() {
        return;
    }
    let why = if o.values.len() != columns.len() {
        Some(format!(
            "the analysis gave {} values for {} columns",
            o.values.len(),
            columns.len()
        ))
    } else {
        o.values
            .iter()
            .zip(cells)
            .zip(columns)
            .find(|((v, c), _)| !c.admits(**v))
            .map(|((v, _), name)| format!("the analysis gave {} for {name}", Num(*v)))
    };
    if let Some(why) = why {
        o.failure = Some(why);
        o.values.clear();
        o.incomplete = None;
    }
}

/// One row, with a newline. A failure's values are empty cells and its
/// status the reason; an incomplete point has its values and says what is
/// missing (quoted as CSV quotes: commas and quotes escaped, line breaks
/// and other control characters as spaces).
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
            for c in why.chars() {
                match c {
                    '"' => out.push_str("\"\""),
                    c if c.is_control() => out.push(' '),
                    c => out.push(c),
                }
            }
            out.push_str("\"\n");
        }
    }
}

/// What kind of file system object `t` is, unless it is a regular file.
fn special_kind(t: fs::FileType) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    Some(if t.is_file() {
        return None;
    } else if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "another kind of file"
    })
}

/// A scan CSV as text: a regular file (symbolic links followed; a FIFO, a
/// device or a directory is refused before it is opened) of at most `limit`
/// bytes, of which at most `limit + 1` are read whatever the file system
/// claims. `what` names it in messages (`part x.csv`), `limit_is` says what
/// the limit is.
fn read_scan_csv(path: &Path, what: &str, limit: u64, limit_is: &str) -> Result<String> {
    let shown = format!("{what} {}", path.display());
    let valid = "a scan CSV is a regular file that `rotor scan` wrote";
    let meta = fs::metadata(path).map_err(|e| {
        anyhow!(
            "{shown}: cannot read it: {}",
            crate::output::path_words(path, &e)
        )
    })?;
    if let Some(kind) = special_kind(meta.file_type()) {
        bail!("{shown} is not a regular file but {kind}; {valid}");
    }
    let file = fs::File::open(path).map_err(|e| {
        anyhow!(
            "{shown}: cannot open it: {}",
            crate::output::path_words(path, &e)
        )
    })?;
    let meta = file
        .metadata()
        .map_err(|e| anyhow!("{shown}: cannot read it: {}", crate::output::io_words(&e)))?;
    if let Some(kind) = special_kind(meta.file_type()) {
        bail!("{shown} is not a regular file but {kind}; {valid}");
    }
    let too_large = || anyhow!("{shown} is larger than {limit} bytes ({limit_is})");
    if meta.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| anyhow!("{shown}: cannot read it: {}", crate::output::io_words(&e)))?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    String::from_utf8(bytes).map_err(|_| anyhow!("{shown} is not UTF-8 text; {valid}"))
}

/// How a row ends.
enum Status {
    /// `ok`.
    Ok,
    /// `"incomplete: …"`: values computed from part of a spin range.
    Incomplete(String),
    /// A failed point's reason.
    Failed(String),
}

/// What the rows of one scan are checked against: its grid, and its value
/// columns with what each may hold.
struct Rows<'a> {
    grid: &'a Grid,
    columns: &'a [String],
    cells: &'a [Cell],
}

impl Rows<'_> {
    /// The index and status of `row`, a row as `rotor scan` writes it for a
    /// point of `shard`; else why it is not one. The index is a whole number
    /// of the shard, the grid values are those of that index (as the CSV
    /// writes them), a computed point's values are what its columns admit,
    /// a failed point's are empty, and a reason is in balanced quotes.
    fn check(
        &self,
        row: &str,
        shard: &Range<usize>,
    ) -> std::result::Result<(usize, Status), String> {
        let (values, status) = match row.find('"') {
            None => match row.strip_suffix(",ok") {
                Some(v) => (v, Status::Ok),
                None => {
                    return Err("the row does not end with a status (ok or a quoted reason)".into());
                }
            },
            Some(q) => {
                let values = row[..q]
                    .strip_suffix(',')
                    .ok_or("a quote before the status (the last field, `ok` or a quoted reason)")?;
                let reason = row[q + 1..]
                    .strip_suffix('"')
                    .filter(|r| !r.replace("\"\"", "").contains('"'))
                    .ok_or(
                        "the status's quotes are unbalanced (a reason is in double quotes, a \
                         quote in it doubled)",
                    )?
                    .replace("\"\"", "\"");
                if reason.starts_with("incomplete: ") {
                    (values, Status::Incomplete(reason))
                } else {
                    (values, Status::Failed(reason))
                }
            }
        };
        let cells: Vec<&str> = values.split(',').collect();
        let axes = self.grid.axes.len();
        let fields = 2 + axes + self.columns.len();
        if cells.len() + 1 != fields {
            return Err(format!(
                "the row has {} fields where the header names {fields}",
                cells.len() + 1
            ));
        }
        let index = plain_usize(cells[0]).ok_or_else(|| {
            format!(
                "`{}` is not a grid index (a whole number as `rotor scan` writes it: 0, 1, 2, …)",
                cells[0]
            )
        })?;
        if !shard.contains(&index) {
            return Err(format!(
                "grid index {index} is not one of this shard's indices {}..{}",
                shard.start, shard.end
            ));
        }
        for ((axis, cell), v) in self
            .grid
            .axes
            .iter()
            .zip(&cells[1..])
            .zip(self.grid.point(index))
        {
            let mut want = String::new();
            csv::push(&mut want, v);
            if *cell != want {
                return Err(format!(
                    "{name} is `{cell}` where grid point {index} has {name} = {want}",
                    name = axis.name
                ));
            }
        }
        let values = &cells[1 + axes..];
        match &status {
            Status::Failed(_) => {
                if let Some((c, v)) = self.columns.iter().zip(values).find(|(_, v)| !v.is_empty()) {
                    return Err(format!(
                        "a failed point's values are empty, but {c} is `{v}`"
                    ));
                }
            }
            Status::Ok | Status::Incomplete(_) => {
                let said = if matches!(status, Status::Ok) {
                    "ok"
                } else {
                    "incomplete"
                };
                for ((c, cell), v) in self.columns.iter().zip(self.cells).zip(values) {
                    let admitted = if v.is_empty() {
                        *cell == Cell::FiniteOrEmpty
                    } else {
                        let x: f64 = v.parse().map_err(|_| format!("`{v}` is not a number"))?;
                        !x.is_nan() && cell.admits(x)
                    };
                    if !admitted {
                        return Err(format!(
                            "{c} is `{v}` in a row of status {said}, where a computed {c} is {}",
                            cell.valid()
                        ));
                    }
                }
            }
        }
        Ok((index, status))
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

/// The partial file `part` of the shard `shard`, checked: its first lines
/// are `first_lines` (this scan's), and each complete row is the shard's
/// next point, as `rows` checks rows.
fn resume_from(
    part: &Path,
    first_lines: &[String; 3],
    rows: &Rows,
    shard: &Range<usize>,
    strict: bool,
) -> Result<Resumed> {
    let shown = part.display();
    let text = read_scan_csv(
        part,
        "--resume:",
        MAX_CSV,
        "the 1 GiB a scan's CSV can have",
    )?;
    let mut lines = text.split_inclusive('\n');
    let mut offset = 0;
    for expected in first_lines {
        let line = lines.next().unwrap_or("");
        offset += line.len();
        if line.strip_suffix('\n') != Some(expected.as_str()) {
            bail!(
                "--resume: {shown} is not this scan's partial file:\n  it has: {}\n  this scan: {expected}",
                line.trim_end()
            );
        }
    }
    // The offset after each complete row, and which rows failed.
    let mut ends = vec![offset];
    let mut failures: Vec<(usize, String)> = Vec::new();
    for (k, line) in lines.enumerate() {
        // A torn last line is cut off.
        let Some(row) = line.strip_suffix('\n') else {
            break;
        };
        let at = 4 + k;
        let refuse = |why: String| {
            anyhow!(
                "--resume: {shown}:{at}: {why}; the file is not a partial scan as `rotor scan` \
                 writes it: remove it (or its lines from {at} on, which are then redone)"
            )
        };
        let (index, status) = rows.check(row, shard).map_err(refuse)?;
        let expected = shard.start + k;
        if index != expected {
            return Err(refuse(format!(
                "the row is grid point {index}, but the shard's rows are its indices {}..{} in \
                 order, so this one is {expected}",
                shard.start, shard.end
            )));
        }
        offset += line.len();
        match status {
            Status::Failed(why) => failures.push((k, why)),
            // An incomplete point is a failure only with --strict.
            Status::Incomplete(why) if strict => failures.push((k, why)),
            _ => {}
        }
        ends.push(offset);
    }
    let complete = ends.len() - 1;
    let block = rotor_sim::scan::BLOCK;
    let start = shard.start;
    let keep = ((start + complete) / block * block)
        .saturating_sub(start)
        .min(complete);
    fs::OpenOptions::new()
        .write(true)
        .open(part)
        .and_then(|f| f.set_len(ends[keep] as u64))
        .map_err(|e| {
            anyhow!(
                "--resume: cannot cut {shown} to its whole blocks: {}",
                crate::output::io_words(&e)
            )
        })?;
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
        definition(&a, &l, &specs, &what, points),
        format!("# shard {k}/{n}: indices {}..{}", range.start, range.end),
        header(&grid, &columns),
    ];
    let cells = cells_of(&name, &columns);
    let rows = Rows {
        grid: &grid,
        columns: &columns,
        cells: &cells,
    };
    let before = open_partial(&a, &part, &first_lines, &rows, &range)?;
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
    let tally = run.rows(&part, range.start + done..range.end, before, &bar);
    bar.finish_and_clear();
    let tally = tally?;
    let computed = range.len();
    if computed > 0 && tally.failed == computed {
        // Nothing was computed: the partial file goes too, so that no file
        // is left that a rerun would have to be told about.
        let kept = match fs::remove_file(&part) {
            Ok(()) => "nothing was written".to_string(),
            Err(e) => format!(
                "its rows are in {} ({})",
                part.display(),
                crate::output::path_words(&part, &e)
            ),
        };
        bail!(
            "every point failed ({computed} points; the first: {}); {kept}",
            tally.first_failure.unwrap_or_default(),
        );
    }
    // The complete partial file, read once: the heat map's column, and the
    // CSV's target replaced by it.
    let text = read_scan_csv(&part, "--csv", MAX_CSV, "the 1 GiB a scan's CSV can have")?;
    if let (Some((id, format)), Some((_, _, c))) = (plot_id, &plot) {
        let values = column_of(&text, grid.axes.len() + 1 + c);
        let png = heat_map(&grid, &columns[*c], &values, format, &l.model.info().name)?;
        outputs.stage(id, &png)?;
    }
    outputs.stage(csv_id, text.as_bytes())?;
    outputs.commit()?;
    fs::remove_file(&part).map_err(|e| {
        anyhow!(
            "cannot remove {}: {}",
            part.display(),
            crate::output::io_words(&e)
        )
    })?;
    if crate::capture::active() {
        return Ok(());
    }
    println!(
        "scanned {} of {points} (shard {k}/{n}){}: wrote {}{}",
        plural(range.len(), "point"),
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
            "{} {} computed from an incomplete spin range (status `incomplete: …`)",
            plural(tally.incomplete, "point"),
            if tally.incomplete == 1 { "was" } else { "were" }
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

/// `1 point`, `2 points`: a count and its noun.
fn plural(count: usize, noun: &str) -> String {
    if count == 1 {
        format!("1 {noun}")
    } else {
        format!("{count} {noun}s")
    }
}

/// The `--grid` axes (with `--log`), each parameter on one axis, before
/// their values are made.
fn specs_of_args(a: &ScanArgs, l: &Loaded) -> Result<Vec<AxisSpec>> {
    for (k, name) in a.log.iter().enumerate() {
        if a.log[..k].contains(name) {
            bail!("--log {name}: given twice; give each axis's --log once");
        }
        if !a
            .grid
            .iter()
            .any(|g| g.split('=').next().map(str::trim) == Some(name))
        {
            bail!("--log {name}: no --grid axis of that name");
        }
    }
    let specs = a
        .grid
        .iter()
        .map(|g| parse_axis(l, g, &a.log))
        .collect::<Result<Vec<_>>>()?;
    for (k, axis) in specs.iter().enumerate() {
        if specs[..k].iter().any(|b| b.param == axis.param) {
            bail!(
                "--grid {}: the parameter has two axes; give each parameter one --grid",
                axis.name
            );
        }
    }
    for axis in &specs {
        if let Some(s) = a.model.set_of(&axis.name) {
            bail!(
                "--grid {} and --set {s}: the grid gives {} its values; drop the --set",
                axis.name,
                axis.name
            );
        }
    }
    Ok(specs)
}

/// The grid of the axes `specs` (their size checked), each value checked
/// against its parameter's range; `given` are the `--grid` texts.
fn grid_of_specs(specs: &[AxisSpec], given: &[String], l: &Loaded) -> Result<Grid> {
    let info = l.model.info();
    let mut axes = Vec::with_capacity(specs.len());
    for (s, given) in specs.iter().zip(given) {
        let axis = s.axis().map_err(|e| anyhow!("--grid {e}"))?;
        for &v in &axis.values {
            info.check_param(axis.param, v)
                .map_err(|e| anyhow!("--grid {given}: {e}"))?;
        }
        axes.push(axis);
    }
    Ok(Grid { axes })
}

/// The partial file `part` made ready for appending rows: with `--resume`,
/// the rows it keeps (checked against `first_lines`, the scan's own, and
/// `rows`); else created with `first_lines` (refused if one is already
/// there).
fn open_partial(
    a: &ScanArgs,
    part: &Path,
    first_lines: &[String; 3],
    rows: &Rows,
    shard: &Range<usize>,
) -> Result<Resumed> {
    if a.resume && part.exists() {
        return resume_from(part, first_lines, rows, shard, a.strict);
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
    writeln!(f, "{}", first_lines.join("\n")).map_err(|e| {
        anyhow!(
            "cannot write to {}: {}",
            part.display(),
            crate::output::io_words(&e)
        )
    })?;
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
    columns: &'a [String],
    cells: &'a [Cell],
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
            let mut text = String::new();
            for o in &mut outcomes {
                vet(o, self.cells, self.columns);
                row(&mut text, self.grid, self.columns.len(), o);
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
            file.write_all(text.as_bytes()).map_err(|e| {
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

/// Refuse the options that the chosen analysis would ignore: the
/// instability range of another analysis, a spin of the instability or
/// zero-spin analysis (which say so themselves), the cmrr options of
/// another.
fn refuse_unused(a: &ScanArgs) -> Result<()> {
    let name = analysis_name(a.analysis);
    if !matches!(a.analysis, ScanAnalysis::Instability) {
        let range = [("--from", a.from), ("--to", a.to), ("--step", a.step)];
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

/// A line of a file as a message shows it: at most 300 characters.
fn clipped(line: &str) -> String {
    const MAX: usize = 300;
    match line.char_indices().nth(MAX) {
        Some((at, _)) => format!("{}… ({} bytes in all)", &line[..at], line.len()),
        None => line.to_string(),
    }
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

/// A shard file's lines: the definition, the shard line's `K/N` and
/// indices, the header, and the rows with their line numbers.
struct Shard<'t> {
    definition: &'t str,
    k: usize,
    n: usize,
    range: Range<usize>,
    header: &'t str,
    rows: Vec<(usize, &'t str)>,
}

/// `# shard K/N: indices A..B`, as `rotor scan` writes it.
fn parse_shard_line(line: &str) -> Option<(usize, usize, Range<usize>)> {
    let (kn, range) = line.strip_prefix("# shard ")?.split_once(": indices ")?;
    let (k, n) = kn.split_once('/')?;
    let (a, b) = range.split_once("..")?;
    Some((
        plain_usize(k)?,
        plain_usize(n)?,
        plain_usize(a)?..plain_usize(b)?,
    ))
}

fn split_shard<'t>(path: &Path, text: &'t str) -> Result<Shard<'t>> {
    let shown = path.display();
    if !text.is_empty() && !text.ends_with('\n') {
        bail!(
            "{shown}:{}: the last line is cut off (the file does not end with a newline): a shard \
             still being written? complete it with `rotor scan … --resume`",
            text.lines().count()
        );
    }
    let mut lines = text.lines();
    let definition = lines
        .next()
        .filter(|l| l.starts_with(MAGIC))
        .ok_or_else(|| {
            anyhow!("{shown}: not a `rotor scan` CSV (its first line should start with `{MAGIC}`)")
        })?;
    let (k, n, range) = lines.next().and_then(parse_shard_line).ok_or_else(|| {
        anyhow!("{shown}:2: the line should be the shard's `# shard K/N: indices A..B`")
    })?;
    let header = lines
        .next()
        .ok_or_else(|| anyhow!("{shown}: no header line"))?;
    Ok(Shard {
        definition,
        k,
        n,
        range,
        header,
        rows: lines.enumerate().map(|(k, l)| (k + 4, l)).collect(),
    })
}

/// The value columns of a header that should be `index`, the grid's
/// parameters, the columns of `def`'s analysis and `status`, each named
/// once; else why it is not.
fn columns_of_header(header: &str, def: &Definition) -> std::result::Result<Vec<String>, String> {
    let fields: Vec<&str> = header.split(',').collect();
    let axes = def.axes.len();
    let names = def.axes.iter().map(|a| a.name.as_str());
    if fields.len() < axes + 3
        || fields[0] != "index"
        || fields.last() != Some(&"status")
        || !fields[1..=axes].iter().copied().eq(names)
    {
        return Err(
            "the header should be `index`, the grid's parameters in their order, the analysis's \
             columns and `status`"
                .into(),
        );
    }
    if let Some((k, f)) = fields
        .iter()
        .enumerate()
        .find(|(k, f)| fields[..*k].contains(f))
    {
        return Err(format!("the header names `{f}` twice (field {})", k + 1));
    }
    let columns: Vec<String> = fields[axes + 1..fields.len() - 1]
        .iter()
        .map(|c| c.to_string())
        .collect();
    if !columns_fit(&def.analysis, &columns) {
        return Err(format!(
            "`{}` are not the columns of the {} analysis",
            columns.join(","),
            def.analysis
        ));
    }
    Ok(columns)
}

pub fn merge(a: ScanMergeArgs) -> Result<()> {
    if let (None, Some(c)) = (&a.plot, &a.color) {
        bail!("--color {c}: give --plot FILE for the heat map it colors");
    }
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
    // The parts of one scan make one CSV: they are read within its limit.
    let mut texts = Vec::with_capacity(a.parts.len());
    let mut left = MAX_CSV;
    for p in &a.parts {
        let text = read_scan_csv(
            p,
            "part",
            left,
            "the parts of a scan have at most 1 GiB together",
        )?;
        left -= text.len() as u64;
        texts.push(text);
    }
    let shards = texts
        .iter()
        .zip(&a.parts)
        .map(|(t, p)| split_shard(p, t))
        .collect::<Result<Vec<_>>>()?;
    let first = &shards[0];
    let p0 = a.parts[0].display();
    for (s, path) in shards.iter().zip(&a.parts).skip(1) {
        if s.definition != first.definition || s.header != first.header {
            bail!(
                "{} is from another scan than {}:\n  {}\n  {}",
                path.display(),
                p0,
                clipped(s.definition),
                clipped(first.definition)
            );
        }
    }
    let def = parse_definition(first.definition).map_err(|why| anyhow!("{p0}:1: {why}"))?;
    let columns = columns_of_header(first.header, &def).map_err(|why| anyhow!("{p0}:3: {why}"))?;
    let points = def.points;
    check_cost(points, def.axes.len() + columns.len()).map_err(|why| anyhow!("{p0}:1: {why}"))?;
    let axes = def
        .axes
        .iter()
        .map(AxisSpec::axis)
        .collect::<Result<Vec<_>>>()
        .map_err(|e| anyhow!("{p0}:1: grid: {e}"))?;
    let grid = Grid { axes };
    let cells = cells_of(&def.analysis, &columns);
    let check = Rows {
        grid: &grid,
        columns: &columns,
        cells: &cells,
    };
    // Every row with its part, in grid order: then a duplicate is two
    // neighbours with one index, and a gap a missing point.
    let mut rows: Vec<(usize, usize, &str)> = Vec::new();
    for (p, (s, path)) in shards.iter().zip(&a.parts).enumerate() {
        let shown = path.display();
        let want = grid
            .shard(s.k, s.n)
            .map_err(|e| anyhow!("{shown}:2: {}", plain(&e)))?;
        if want != s.range {
            bail!(
                "{shown}:2: indices {}..{} are not shard {}/{} of the grid's {points} points \
                 (that is indices {}..{})",
                s.range.start,
                s.range.end,
                s.k,
                s.n,
                want.start,
                want.end
            );
        }
        for &(at, line) in &s.rows {
            let (index, _) = check
                .check(line, &s.range)
                .map_err(|why| anyhow!("{shown}:{at}: {why}"))?;
            rows.push((index, p, line));
        }
    }
    rows.sort_by_key(|r| (r.0, r.1));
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
        let (_, format, c) = heat_plan(&grid, &columns, Some(path), a.color.as_deref(), 1)?
            .ok_or_else(|| anyhow!("--plot {}: nothing to draw", path.display()))?;
        let values = column_of(&text, grid.axes.len() + 1 + c);
        let bytes = heat_map(&grid, &columns[c], &values, format, &def.model)?;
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
