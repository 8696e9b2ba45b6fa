//! A scan's rows as numbers, for the files drawn from them (the `.npz`, the
//! heat map): read from a complete CSV or from a binary record.

use super::partial::{Status, split_status};
use rotor_sim::scan::Grid;

/// The rows of a scan: each row's index, grid values and the analysis's
/// values (an empty cell as NaN) in one row-major table, and each row's
/// status in words (`ok` or the reason, as `--resume` reads it).
pub(super) struct Points {
    /// The numbers of a row: 1 (the index) + the grid's axes + the columns.
    width: usize,
    /// Where the analysis's values start in a row: 1 + the grid's axes.
    pub(super) first: usize,
    /// rows × width numbers.
    pub(super) values: Vec<f64>,
    /// Each row's status.
    pub(super) status: Vec<String>,
}

impl Points {
    /// An empty table of the rows of a scan of `grid` with `ncols`
    /// columns.
    pub(super) fn new(grid: &Grid, ncols: usize) -> Points {
        let first = 1 + grid.axes.len();
        Points {
            width: first + ncols,
            first,
            values: Vec::new(),
            status: Vec::new(),
        }
    }

    /// The rows of `text`, a complete scan CSV of `grid` with `ncols`
    /// columns (checked when it was written or read back); with `only`, of
    /// its numbers only the index and the analysis's column `only` (the
    /// others NaN: a heat map reads no more).
    pub(super) fn from_csv(
        text: &str,
        grid: &Grid,
        ncols: usize,
        only: Option<usize>,
    ) -> Result<Points, String> {
        let mut table = Points::new(grid, ncols);
        let (width, only) = (table.width, only.map(|c| table.first + c));
        let wanted = |c: usize| only.is_none_or(|o| c == 0 || c == o);
        let read = only.map_or(width, |o| (o + 1).min(width));
        for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
            let (values, s) = split_status(line)?;
            let start = table.values.len();
            let cells = values.split(',').take(read).enumerate();
            table.values.extend(cells.map(|(c, v)| {
                if wanted(c) {
                    v.parse().unwrap_or(f64::NAN)
                } else {
                    f64::NAN
                }
            }));
            table.values.resize(start + width, f64::NAN);
            table.push_status(s);
        }
        Ok(table)
    }

    /// A row: its index, its grid values and values, its status.
    pub(super) fn push(&mut self, index: f64, values: &[f64], s: Status) {
        self.values.push(index);
        self.values.extend_from_slice(values);
        self.push_status(s);
    }

    /// A row's status, in words.
    fn push_status(&mut self, s: Status) {
        self.status.push(match s {
            Status::Ok => "ok".to_string(),
            Status::Incomplete(why) | Status::Failed(why) => why,
        });
    }

    /// The number of rows.
    pub(super) fn len(&self) -> usize {
        self.status.len()
    }

    /// The numbers of column `c` of the rows (0: the index, then the grid
    /// values), row by row.
    pub(super) fn column(&self, c: usize) -> impl Iterator<Item = f64> + '_ {
        self.values.iter().skip(c).step_by(self.width).copied()
    }

    /// The analysis's column `c`, row by row.
    pub(super) fn values_of(&self, c: usize) -> impl Iterator<Item = f64> + '_ {
        self.column(self.first + c)
    }

    /// The rows, each its numbers.
    pub(super) fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.values.chunks_exact(self.width)
    }
}
