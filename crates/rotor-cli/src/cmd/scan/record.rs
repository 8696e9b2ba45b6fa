//! The binary form of a scan's record, which a scan asked only for `--npz`
//! writes to `FILE.part` as it goes: the CSV's first lines (the
//! definition, the shard, the header) and a line that says how the rows
//! follow, then each row in binary, in the order the CSV would have them.
//!
//! A row is the point's index (u64), its grid values and the analysis's
//! values (f64, NaN where the CSV has an empty cell), its status (a byte 0
//! for `ok`, else a byte 1, the length of the reason (u32, at most
//! [`MAX_REASON`]) and the reason: UTF-8, as the CSV writes it unquoted),
//! and the CRC-32 of those bytes (u32), so that a damaged row is refused,
//! not read as other numbers.
//! Everything is little-endian. Its numbers are the computed ones bit for
//! bit, so the `.npz` made from it is the one made from the CSV.

use super::form::plain_reason;
use super::partial::{Rows, Status};
use super::table::Points;
use rotor_sim::scan::{Grid, Outcome};
use std::ops::Range;

/// The most bytes of a row's reason: a longer one is cut there (at a
/// character). A length beyond it is a damaged row, not a torn one.
pub(super) const MAX_REASON: usize = 1 << 16;

/// How the layout line starts.
pub(super) const LAYOUT: &str = "# rows in binary";

/// The line after the header: how the rows follow, with the number of
/// grid values and of the analysis's values (checked by `--resume`, as the
/// lines before it are).
pub(super) fn layout_line(grid: &Grid, columns: &[String]) -> String {
    format!(
        "{LAYOUT}, little-endian: the index (u64), the grid values ({}) and the \
         values ({}) as f64 (NaN for an empty cell), a status byte (0 ok, 1 a reason: its \
         length (u32) and UTF-8 text), the CRC-32 of the row (u32)",
        grid.axes.len(),
        columns.len()
    )
}

/// Append the row of the point `o` (vetted) to `out`.
pub(super) fn push(out: &mut Vec<u8>, grid: &Grid, ncols: usize, o: &Outcome) {
    let start = out.len();
    out.extend_from_slice(&(o.index as u64).to_le_bytes());
    for v in grid.point(o.index) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let reason = match &o.failure {
        None => {
            for v in &o.values {
                out.extend_from_slice(&v.to_le_bytes());
            }
            o.incomplete.as_deref()
        }
        Some(why) => {
            for _ in 0..ncols {
                out.extend_from_slice(&f64::NAN.to_le_bytes());
            }
            Some(why.as_str())
        }
    };
    match reason {
        None => out.push(0),
        Some(why) => {
            let why = plain_reason(why);
            let mut len = why.len().min(MAX_REASON);
            while !why.is_char_boundary(len) {
                len -= 1;
            }
            out.push(1);
            out.extend_from_slice(&(len as u32).to_le_bytes());
            out.extend_from_slice(&why.as_bytes()[..len]);
        }
    }
    let crc = crc32fast::hash(&out[start..]);
    out.extend_from_slice(&crc.to_le_bytes());
}

/// A row read back: its length in bytes, its index, its numbers (the grid
/// values, then the analysis's) and its status.
pub(super) struct Row {
    pub(super) len: usize,
    pub(super) index: usize,
    pub(super) values: Vec<f64>,
    pub(super) status: Status,
}

/// The bytes of a record after its first lines, row by row.
struct Reader<'b> {
    bytes: &'b [u8],
    at: usize,
}

impl<'b> Reader<'b> {
    /// The next `n` bytes; `None` if the record ends before them.
    fn take(&mut self, n: usize) -> Option<&'b [u8]> {
        let b = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(b)
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
}

/// The row at the start of `bytes`, checked: its CRC-32, then as
/// [`Rows::check`] checks a CSV row (the index is one of `shard`'s, the
/// grid values are that point's bit for bit, the values are what the
/// columns admit, a failed point's are NaN, and a NaN is the one NaN
/// `rotor scan` writes); `None` where `bytes` end before the row does (a
/// torn last row, or none).
pub(super) fn row_at(
    bytes: &[u8],
    rows: &Rows,
    shard: &Range<usize>,
) -> Option<Result<Row, String>> {
    let mut r = Reader { bytes, at: 0 };
    let raw = r.u64()?;
    let axes = rows.grid.axes.len();
    let mut values = Vec::with_capacity(axes + rows.columns.len());
    for _ in 0..axes + rows.columns.len() {
        values.push(r.f64()?);
    }
    let kind = r.take(1)?[0];
    let reason = match kind {
        1 => {
            let len = r.u32()? as usize;
            if len > MAX_REASON {
                return Some(Err(format!(
                    "the reason's length is {len} bytes, more than the {MAX_REASON} a row's \
                     reason has: the row is damaged"
                )));
            }
            Some(r.take(len)?)
        }
        _ => None,
    };
    let end = r.at;
    if r.u32()? != crc32fast::hash(&bytes[..end]) {
        return Some(Err(
            "the row's CRC-32 is not that of its bytes: the row is damaged".into(),
        ));
    }
    let status = match (kind, reason) {
        (0, _) => Status::Ok,
        (1, Some(text)) => match std::str::from_utf8(text) {
            Ok(why) if !why.contains(char::is_control) => Status::of_reason(why.to_string()),
            Ok(_) => {
                return Some(Err("the status's reason has a control character (a row \
                                     holds a space for one)"
                    .into()));
            }
            Err(_) => return Some(Err("the status's reason is not UTF-8 text".into())),
        },
        (b, _) => {
            return Some(Err(format!(
                "the status byte is {b} (0 for ok, 1 before a reason)"
            )));
        }
    };
    let index = match usize::try_from(raw).ok().filter(|i| shard.contains(i)) {
        Some(i) => i,
        None => {
            return Some(Err(format!(
                "grid index {raw} is not one of this shard's indices {}..{}",
                shard.start, shard.end
            )));
        }
    };
    let row = Row {
        len: r.at,
        index,
        values,
        status,
    };
    Some(check_values(&row, rows).map(|()| row))
}

/// The grid values of `row` are its point's, and its values are what its
/// status and columns admit.
fn check_values(row: &Row, rows: &Rows) -> Result<(), String> {
    let axes = rows.grid.axes.len();
    let point = rows.grid.point(row.index);
    for ((axis, have), want) in rows.grid.axes.iter().zip(&row.values).zip(point) {
        if have.to_bits() != want.to_bits() {
            return Err(format!(
                "{name} is {have:?} where grid point {index} has {name} = {want:?}",
                name = axis.name,
                index = row.index
            ));
        }
    }
    if let Some(v) = row
        .values
        .iter()
        .find(|v| v.is_nan() && v.to_bits() != f64::NAN.to_bits())
    {
        return Err(format!(
            "a NaN of bits {:#018x}, where `rotor scan` writes only {:#018x}",
            v.to_bits(),
            f64::NAN.to_bits()
        ));
    }
    let values = &row.values[axes..];
    match &row.status {
        Status::Failed(_) => {
            if let Some((c, v)) = rows.columns.iter().zip(values).find(|(_, v)| !v.is_nan()) {
                return Err(format!("a failed point's values are NaN, but {c} is {v:?}"));
            }
        }
        Status::Ok | Status::Incomplete(_) => {
            for ((c, cell), v) in rows.columns.iter().zip(rows.cells).zip(values) {
                if !cell.admits(*v) {
                    return Err(format!(
                        "{c} is {v:?} in a computed row, where a computed {c} is {}",
                        cell.valid()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The rows of a complete record's `bytes` after its first lines (checked
/// when they were written or read back), as a table.
pub(super) fn points(bytes: &[u8], rows: &Rows, shard: &Range<usize>) -> Result<Points, String> {
    let mut table = Points::new(rows.grid, rows.columns.len());
    let mut at = 0;
    while at < bytes.len() {
        let row = row_at(&bytes[at..], rows, shard).ok_or("the record ends inside a row")??;
        at += row.len;
        table.push(row.index as f64, &row.values, row.status);
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cmd::scan::form::Cell;
    use rotor_sim::scan::Axis;

    /// Rows written by `push` read back as they were: numbers bit for bit,
    /// the status and its reason as the CSV's reader gives it (control
    /// characters as spaces); a torn row is `None`, a row of another shard
    /// refused.
    #[test]
    fn rows_read_back_as_written() {
        let grid = Grid {
            axes: vec![Axis {
                name: "k".into(),
                param: 0,
                values: vec![1.0, -0.0, 3.5],
            }],
        };
        let columns = vec!["a".to_string(), "b".to_string()];
        let cells = [Cell::Finite, Cell::FiniteOrEmpty];
        let rows = Rows {
            grid: &grid,
            columns: &columns,
            cells: &cells,
        };
        let outcome =
            |index, values: Vec<f64>, failure: Option<&str>, incomplete: Option<&str>| Outcome {
                index,
                values,
                failure: failure.map(String::from),
                incomplete: incomplete.map(String::from),
            };
        let outcomes = [
            outcome(0, vec![0.1, f64::NAN], None, None),
            outcome(1, vec![], Some("singular,\n\"here\""), None),
            outcome(
                2,
                vec![-2e-300, 4.0],
                None,
                Some("incomplete: 1 of 2 spins failed"),
            ),
        ];
        let mut bytes = Vec::new();
        for o in &outcomes {
            push(&mut bytes, &grid, 2, o);
        }
        let points = points(&bytes, &rows, &(0..3)).expect("read back");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let nan = f64::NAN;
        let want = [
            0.0, 1.0, 0.1, nan, 1.0, -0.0, nan, nan, 2.0, 3.5, -2e-300, 4.0,
        ];
        assert_eq!(bits(&points.values), bits(&want));
        assert_eq!(
            points.status,
            [
                "ok",
                "singular, \"here\"",
                "incomplete: 1 of 2 spins failed"
            ]
        );
        // Torn inside the second row: the first alone is whole.
        let first = row_at(&bytes, &rows, &(0..3)).unwrap().unwrap().len;
        assert!(row_at(&bytes[first..first + 30], &rows, &(0..3)).is_none());
        // Of another shard.
        let refused = row_at(&bytes, &rows, &(1..3)).unwrap();
        assert!(refused.is_err_and(|why| why.contains("grid index 0 is not one")));
        // Damaged: the CRC-32 refuses it; a NaN of other bits than rotor's
        // (with its CRC-32 mended) is refused too.
        let mut damaged = bytes[..first].to_vec();
        damaged[24] ^= 1;
        let refused = row_at(&damaged, &rows, &(0..3)).unwrap();
        assert!(refused.is_err_and(|why| why.contains("CRC-32")));
        damaged[24..32].copy_from_slice(&0xfff8_0000_0000_0000u64.to_le_bytes());
        let crc = crc32fast::hash(&damaged[..first - 4]);
        damaged[first - 4..].copy_from_slice(&crc.to_le_bytes());
        let refused = row_at(&damaged, &rows, &(0..3)).unwrap();
        assert!(refused.is_err_and(|why| why.contains("a NaN of bits 0xfff8000000000000")));
    }
}
