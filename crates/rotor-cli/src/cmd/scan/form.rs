//! The scan's CSV form: the definition line and its fingerprint of the
//! model, the header and the columns of each analysis, one row per point,
//! and the checks of each of them when they are read back.

use super::analysis::analysis_name;
use super::grid::{AxisSpec, Values, grid_points};
use super::{MAGIC, MAX_GRID, ScanAnalysis, ScanArgs};
use crate::csv;
use crate::load::{Loaded, parse_number};
use anyhow::{Result, bail};
use clap::ValueEnum;
use rotor_sim::scan::{Analysis, Grid, Outcome};
use rotor_sim::{Model, Num};
use std::fmt::Write as _;

/// A name as the definition line writes it: letters, digits and `_'.+-`
/// as they are, any other character as `%XX` per byte of its UTF-8, so
/// that no name holds a space, a line break or a separator of the line
/// (`=`, `;`, `,`, `:`).
pub(super) fn encode(name: &str) -> String {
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
pub(super) fn decode(text: &str) -> Option<String> {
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

/// What a value column may hold in the row of a computed point (status
/// `ok` or `incomplete: …`); a failed point's values are all empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Cell {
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
    pub(super) fn admits(self, v: f64) -> bool {
        v.is_finite()
            || match self {
                Cell::Finite => false,
                Cell::FiniteOrEmpty => v.is_nan(),
                Cell::FiniteOrInf => v == f64::INFINITY,
            }
    }

    pub(super) fn valid(self) -> &'static str {
        match self {
            Cell::Finite => "a finite number",
            Cell::FiniteOrEmpty => "a finite number, or empty",
            Cell::FiniteOrInf => "a finite number or inf",
        }
    }
}

/// What each of the `columns` of `analysis` (as `--analysis` names it) may
/// hold.
pub(super) fn cells_of(analysis: &str, columns: &[String]) -> Vec<Cell> {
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
pub(super) fn columns_fit(analysis: &str, columns: &[String]) -> bool {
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
pub(super) fn check_names(specs: &[AxisSpec], columns: &[String], analysis: &str) -> Result<()> {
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
pub(super) fn definition(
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
pub(super) struct Definition {
    /// The model's name.
    pub(super) model: String,
    /// The analysis, as `--analysis` names it.
    pub(super) analysis: String,
    /// The grid's axes (each `param` its position).
    pub(super) axes: Vec<AxisSpec>,
    pub(super) points: usize,
}

/// A whole number as `rotor scan` writes it (digits, no sign, no leading
/// zero).
pub(super) fn plain_usize(s: &str) -> Option<usize> {
    s.parse().ok().filter(|n: &usize| n.to_string() == s)
}

/// The line [`definition`] writes, read back; else why it is not one.
pub(super) fn parse_definition(line: &str) -> std::result::Result<Definition, String> {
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
pub(super) fn parse_grid(text: &str, log: &[String]) -> std::result::Result<Vec<AxisSpec>, String> {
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
pub(super) struct Fnv(u64);

impl Fnv {
    pub(super) fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    pub(super) fn eat(&mut self, bytes: &[u8]) {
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
pub(super) fn fingerprint(l: &Loaded) -> u64 {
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
pub(super) fn samples(model: &dyn Model, q: &[f64], omega: f64, p: &[f64]) -> Vec<f64> {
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
pub(super) fn header(grid: &Grid, columns: &[String]) -> String {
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
pub(super) fn vet(o: &mut Outcome, cells: &[Cell], columns: &[String]) {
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
/// and other control characters as spaces: [`plain_reason`]).
pub(super) fn row(out: &mut String, grid: &Grid, ncols: usize, o: &Outcome) {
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
            out.push_str(&plain_reason(why).replace('"', "\"\""));
            out.push_str("\"\n");
        }
    }
}

/// A reason as a row holds it: line breaks and other control characters
/// as spaces.
pub(super) fn plain_reason(why: &str) -> String {
    why.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// The value columns of a header that should be `index`, the grid's
/// parameters, the columns of `def`'s analysis and `status`, each named
/// once; else why it is not.
pub(super) fn columns_of_header(
    header: &str,
    def: &Definition,
) -> std::result::Result<Vec<String>, String> {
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
