//! The scan's `--npz`: the columns of its rows as arrays.

use std::io;
use std::ops::Range;

use rotor_sim::scan::Grid;

use super::table::Points;
use crate::npz::Npz;

/// Write `table` (a complete scan's rows, for `grid` and the analysis's
/// `columns`) to `file`: `index`, each grid parameter by its name, each
/// column of the analysis (`NAME_1…NAME_k` as one array `NAME` of points ×
/// k; an empty cell as NaN), and `status` (`ok` or the reason, as `--resume` reads it) as words.
pub(super) fn write(
    table: &Points,
    grid: &Grid,
    columns: &[String],
    file: &mut crate::output::Staged<'_>,
) -> io::Result<()> {
    let n = table.len();
    let mut npz = Npz::new(file);
    npz.real("index", &[n], table.column(0))?;
    for (a, axis) in grid.axes.iter().enumerate() {
        npz.real(&axis.name, &[n], table.column(1 + a))?;
    }
    let first = table.first;
    for (name, cols) in numbered(columns) {
        let k = cols.len();
        let values = table
            .rows()
            .flat_map(|r| r[first + cols.start..first + cols.end].iter().copied());
        let shape = if k == 1 { vec![n] } else { vec![n, k] };
        npz.real(&name, &shape, values)?;
    }
    npz.words("status", &[n], table.status.iter().map(String::as_str))?;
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
