//! `rotor scan-merge`: joining the shards of one scan into one file.

use super::form::{cells_of, columns_of_header, parse_definition, plain_usize};
use super::grid::{AxisSpec, check_cost};
use super::heat::{clipped, heat_map, heat_plan};
use super::partial::{Rows, read_scan_csv};
use super::table::Points;
use super::{MAGIC, MAX_CSV, ScanMergeArgs};
use crate::forced::plain;
use crate::output::Outputs;
use crate::plot::Format;
use crate::report::{Figure, Report, Request, Table, emit};
use anyhow::{Result, anyhow, bail};
use rotor_sim::scan::Grid;
use std::io::{self, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A shard file's lines: the definition, the shard line's `K/N` and
/// indices, the header, and the rows with their line numbers.
pub(super) struct Shard<'t> {
    pub(super) definition: &'t str,
    pub(super) k: usize,
    pub(super) n: usize,
    pub(super) range: Range<usize>,
    pub(super) header: &'t str,
    pub(super) rows: Vec<(usize, &'t str)>,
}

/// `# shard K/N: indices A..B`, as `rotor scan` writes it.
pub(super) fn parse_shard_line(line: &str) -> Option<(usize, usize, Range<usize>)> {
    let (kn, range) = line.strip_prefix("# shard ")?.split_once(": indices ")?;
    let (k, n) = kn.split_once('/')?;
    let (a, b) = range.split_once("..")?;
    Some((
        plain_usize(k)?,
        plain_usize(n)?,
        plain_usize(a)?..plain_usize(b)?,
    ))
}

pub(super) fn split_shard<'t>(path: &Path, text: &'t str) -> Result<Shard<'t>> {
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
    let texts = read_parts(&a.parts)?;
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
    let rows = grid_rows(&shards, &a.parts, &grid, &check, points)?;
    let mut text = format!(
        "{}\n# shard 1/1: indices 0..{points}\n{}\n",
        first.definition, first.header
    );
    for (_, _, line) in rows {
        text.push_str(line);
        text.push('\n');
    }
    let plot = match (&a.plot, plot_id) {
        (Some(path), Some(id)) => {
            let (_, format, c) = heat_plan(&grid, &columns, Some(path), a.color.as_deref(), 1)?
                .ok_or_else(|| anyhow!("--plot {}: nothing to draw", path.display()))?;
            Some((id, format, c))
        }
        _ => None,
    };
    let request = Request::new(outputs, false)
        .table(Some(out_id), Table::Csv, Some(&a.output))
        .figure(plot.map(|p| (p.0, p.1)), Figure::Plot, a.plot.as_deref());
    let report = Merged {
        model: def.model,
        parts: a.parts.len(),
        points,
        output: a.output.display().to_string(),
        grid,
        columns,
        color: plot.map(|p| p.2),
        text,
    };
    emit(&report, request)
}

/// The shards of a scan, joined: the merged CSV's text, and what its heat
/// map needs.
pub struct Merged {
    /// The model's name.
    pub model: String,
    /// How many parts were joined.
    pub parts: usize,
    /// The grid's points.
    pub points: usize,
    /// The merged CSV's path, as given.
    pub output: String,
    /// The grid.
    pub grid: Grid,
    /// The analysis's columns.
    pub columns: Vec<String>,
    /// The column the heat map shows.
    pub color: Option<usize>,
    /// The merged CSV.
    pub text: String,
}

impl Report for Merged {
    fn table(&self, _: Table, file: &mut crate::output::Staged<'_>) -> io::Result<()> {
        file.write_all(self.text.as_bytes())
    }

    fn figure(&self, _: Figure, format: Format) -> Result<Vec<u8>> {
        let Some(c) = self.color else {
            bail!("--plot: no column to draw");
        };
        let points = Points::from_csv(&self.text, &self.grid, self.columns.len(), Some(c))
            .map_err(|why| anyhow!("--plot: {why}"))?;
        heat_map(
            &self.grid,
            &self.columns[c],
            &points,
            c,
            format,
            &self.model,
        )
    }

    fn closing(&self, out: &mut dyn Write) -> io::Result<()> {
        writeln!(
            out,
            "merged {} parts: {} grid points, each once: wrote {}",
            self.parts, self.points, self.output
        )
    }

    /// (What was written is said by [`Report::closing`], in any run.)
    fn written(&self, _: &str, _: &mut dyn Write) -> io::Result<()> {
        Ok(())
    }
}

/// The parts' texts, read within the limit of one scan's CSV.
fn read_parts(parts: &[PathBuf]) -> Result<Vec<String>> {
    let mut texts = Vec::with_capacity(parts.len());
    let mut left = MAX_CSV;
    for p in parts {
        let text = read_scan_csv(
            p,
            "part",
            left,
            "the parts of a scan have at most 1 GiB together",
        )?;
        left -= text.len() as u64;
        texts.push(text);
    }
    Ok(texts)
}

/// Every row of the shards, each checked, with its part's position, in
/// grid order; an error for a shard that is not the grid's, a grid point
/// given twice or one missing.
fn grid_rows<'t>(
    shards: &[Shard<'t>],
    parts: &[PathBuf],
    grid: &Grid,
    check: &Rows,
    points: usize,
) -> Result<Vec<(usize, usize, &'t str)>> {
    // Every row with its part, in grid order: then a duplicate is two
    // neighbours with one index, and a gap a missing point.
    let mut rows: Vec<(usize, usize, &str)> = Vec::new();
    for (p, (s, path)) in shards.iter().zip(parts).enumerate() {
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
            parts[w[0].1].display(),
            parts[w[1].1].display()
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
    Ok(rows)
}
