//! The scan's `--npz`: the columns of its finished CSV as arrays, read from
//! that CSV (the scan's own record, rows kept by `--resume` included).

use std::io;
use std::ops::Range;

use rotor_sim::scan::Grid;

use super::partial::{Status, split_status};
use crate::npz::Npz;

/// Write `text` (a complete scan CSV for `grid` and the analysis's
/// `columns`) to `file`: `index`, each grid parameter by its name, each
/// column of the analysis (`NAME_1…NAME_k` as one array `NAME` of points ×
/// k; an empty cell as NaN), and `status` (`ok` or the reason, as `--resume` reads it) as words.
pub(super) fn write(
    text: &str,
    grid: &Grid,
    columns: &[String],
    file: &mut crate::output::Staged<'_>,
) -> io::Result<()> {
    // Each row's numbers once, in one table (rows × width, row-major).
    let width = 1 + grid.axes.len() + columns.len();
    let mut table: Vec<f64> = Vec::new();
    let mut status = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let (values, s) = split_status(line).map_err(io::Error::other)?;
        let start = table.len();
        let cells = values.split(',').take(width);
        table.extend(cells.map(|v| v.parse().unwrap_or(f64::NAN)));
        table.resize(start + width, f64::NAN);
        status.push(match s {
            Status::Ok => "ok".to_string(),
            Status::Incomplete(why) | Status::Failed(why) => why,
        });
    }
    let n = status.len();
    let column = |c: usize| table.iter().skip(c).step_by(width).copied();
    let mut npz = Npz::new(file);
    npz.real("index", &[n], column(0))?;
    for (a, axis) in grid.axes.iter().enumerate() {
        npz.real(&axis.name, &[n], column(1 + a))?;
    }
    let first = 1 + grid.axes.len();
    for (name, cols) in numbered(columns) {
        let k = cols.len();
        let values = table
            .chunks_exact(width)
            .flat_map(|r| r[first + cols.start..first + cols.end].iter().copied());
        let shape = if k == 1 { vec![n] } else { vec![n, k] };
        npz.real(&name, &shape, values)?;
    }
    npz.words("status", &[n], status.iter().map(String::as_str))?;
    npz.finish().map(drop)
}

/// The columns as arrays: a run `NAME_1`, `NAME_2`, … `NAME_k` (k > 1) is
/// one array `NAME` of those positions; any other column is one of its own.
fn numbered(columns: &[String]) -> Vec<(String, Range<usize>)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < columns.len() {
        let stem = columns[i].strip_suffix("_1");
        let mut end = i + 1;
        if let Some(stem) = stem {
            while columns
                .get(end)
                .is_some_and(|c| *c == format!("{stem}_{}", end - i + 1))
            {
                end += 1;
            }
        }
        let name = match stem {
            Some(stem) if end - i > 1 => stem.to_string(),
            _ => columns[i].clone(),
        };
        out.push((name, i..end));
        i = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbered_columns_are_grouped() {
        let cols: Vec<String> = [
            "nu_1", "nu_2", "nu_3", "re_1", "re_2", "re_3", "cmrr", "dist_R_1",
        ]
        .map(String::from)
        .to_vec();
        let got = numbered(&cols);
        let want: Vec<(String, Range<usize>)> = vec![
            ("nu".into(), 0..3),
            ("re".into(), 3..6),
            ("cmrr".into(), 6..7),
            ("dist_R_1".into(), 7..8),
        ];
        assert_eq!(got, want);
    }
}
