//! The partial file `FILE.part` a scan writes as it goes (its record: the
//! CSV's text, or with `--npz` alone the same rows in binary), and
//! `--resume`: reading it back, checking each row, and continuing where it
//! stopped.

use super::form::{Cell, plain_usize, row};
use super::heat::clipped;
use super::table::Points;
use super::{MAX_CSV, record};
use crate::csv;
use anyhow::{Result, anyhow, bail};
use rotor_sim::scan::{Grid, Outcome};
use std::fs;
use std::io::{Read as _, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// What kind of file system object `t` is, unless it is a regular file.
pub(super) fn special_kind(t: fs::FileType) -> Option<&'static str> {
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

/// A scan file's bytes: a regular file (symbolic links followed; a FIFO,
/// a device or a directory is refused before it is opened) of at most
/// `limit` bytes, of which at most `limit + 1` are read whatever the file
/// system claims. `what` names it in messages (`part x.csv`), `limit_is`
/// says what the limit is.
pub(super) fn read_bounded(path: &Path, what: &str, limit: u64, limit_is: &str) -> Result<Vec<u8>> {
    let shown = format!("{what} {}", path.display());
    let valid = "it should be a regular file that `rotor scan` wrote";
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
    Ok(bytes)
}

/// A scan CSV as text: [`read_bounded`], and UTF-8.
pub(super) fn read_scan_csv(path: &Path, what: &str, limit: u64, limit_is: &str) -> Result<String> {
    let bytes = read_bounded(path, what, limit, limit_is)?;
    String::from_utf8(bytes).map_err(|e| {
        let binary = format!("\n{}", record::LAYOUT);
        let shown = path.display();
        if e.as_bytes()
            .windows(binary.len())
            .any(|w| w == binary.as_bytes())
        {
            anyhow!(
                "{what} {shown} is a scan's partial file in binary (the record of `rotor scan \
                 --npz` alone), not a scan CSV; `scan-merge` joins the CSVs of scans run with --csv"
            )
        } else {
            anyhow!(
                "{what} {shown} is not UTF-8 text; a scan CSV is a regular file that `rotor scan` \
                 wrote"
            )
        }
    })
}

/// A row's values (the text before its status) and its status: `ok`, or a
/// reason in balanced quotes (a quote in it doubled), unquoted; else why
/// the row does not end so.
pub(super) fn split_status(row: &str) -> std::result::Result<(&str, Status), String> {
    Ok(match row.find('"') {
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
            (values, Status::of_reason(reason))
        }
    })
}

/// How a row ends.
pub(super) enum Status {
    /// `ok`.
    Ok,
    /// `"incomplete: …"`: values computed from part of a spin range.
    Incomplete(String),
    /// A failed point's reason.
    Failed(String),
}

impl Status {
    /// The status of a row whose reason is `reason`: incomplete if it says
    /// so, else failed.
    pub(super) fn of_reason(reason: String) -> Status {
        if reason.starts_with("incomplete: ") {
            Status::Incomplete(reason)
        } else {
            Status::Failed(reason)
        }
    }
}

/// What the rows of one scan are checked against: its grid, and its value
/// columns with what each may hold.
pub(super) struct Rows<'a> {
    pub(super) grid: &'a Grid,
    pub(super) columns: &'a [String],
    pub(super) cells: &'a [Cell],
}

impl Rows<'_> {
    /// The index and status of `row`, a row as `rotor scan` writes it for a
    /// point of `shard`; else why it is not one. The index is a whole number
    /// of the shard, the grid values are those of that index (as the CSV
    /// writes them), a computed point's values are what its columns admit,
    /// a failed point's are empty, and a reason is in balanced quotes.
    pub(super) fn check(
        &self,
        row: &str,
        shard: &Range<usize>,
    ) -> std::result::Result<(usize, Status), String> {
        let (values, status) = split_status(row)?;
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

/// How a scan's record holds its rows: as the CSV's text (the record of
/// `--csv`), or in binary ([`super::record`], the record of `--npz` alone).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Form {
    Csv,
    Binary,
}

/// The file a scan writes in place as it goes, `FILE.part`, for the output
/// `option FILE` whose record it is, and its form.
pub(super) struct Record {
    pub(super) form: Form,
    /// `FILE.part`.
    pub(super) part: PathBuf,
    /// The option of the output it is the record of (`--csv` or `--npz`).
    pub(super) option: &'static str,
    /// That output's path.
    pub(super) of: PathBuf,
}

impl Record {
    /// The record of the output `option of`, in `form`.
    pub(super) fn new(form: Form, option: &'static str, of: &Path) -> Record {
        let mut s = of.as_os_str().to_owned();
        s.push(".part");
        Record {
            form,
            part: PathBuf::from(s),
            option,
            of: of.to_path_buf(),
        }
    }

    /// The rows of `outcomes` (vetted) as this record holds them.
    pub(super) fn rows(&self, grid: &Grid, ncols: usize, outcomes: &[Outcome]) -> Vec<u8> {
        match self.form {
            Form::Csv => {
                let mut text = String::new();
                for o in outcomes {
                    row(&mut text, grid, ncols, o);
                }
                text.into_bytes()
            }
            Form::Binary => {
                let mut bytes = Vec::new();
                for o in outcomes {
                    record::push(&mut bytes, grid, ncols, o);
                }
                bytes
            }
        }
    }

    /// The row at the start of `rest`: its length, index and status,
    /// checked by `rows`; `None` where `rest` ends before it does.
    fn next_row(
        &self,
        rest: &[u8],
        rows: &Rows,
        shard: &Range<usize>,
    ) -> Option<std::result::Result<(usize, usize, Status), String>> {
        match self.form {
            Form::Csv => {
                let end = rest.iter().position(|&b| b == b'\n')?;
                let Ok(line) = std::str::from_utf8(&rest[..end]) else {
                    return Some(Err("the line is not UTF-8 text".into()));
                };
                Some(
                    rows.check(line, shard)
                        .map(|(index, s)| (end + 1, index, s)),
                )
            }
            Form::Binary => {
                Some(record::row_at(rest, rows, shard)?.map(|r| (r.len, r.index, r.status)))
            }
        }
    }

    /// The rows of the complete record (after its `first_lines` lines),
    /// checked when they were written or read back, as numbers (with
    /// `only`, of a CSV's numbers the index and the analysis's column
    /// `only`: see [`Points::from_csv`]).
    pub(super) fn points(
        &self,
        first_lines: usize,
        rows: &Rows,
        shard: &Range<usize>,
        only: Option<usize>,
    ) -> Result<Points> {
        let (what, limit_is) = (self.option, "the 1 GiB a scan's record can have");
        let points = match self.form {
            Form::Csv => {
                let text = read_scan_csv(&self.part, what, MAX_CSV, limit_is)?;
                Points::from_csv(&text, rows.grid, rows.columns.len(), only)
            }
            Form::Binary => {
                let bytes = read_bounded(&self.part, what, MAX_CSV, limit_is)?;
                let body = bytes
                    .split_inclusive(|&b| b == b'\n')
                    .take(first_lines)
                    .map(<[u8]>::len)
                    .sum::<usize>();
                record::points(&bytes[body..], rows, shard)
            }
        };
        points.map_err(|why| anyhow!("{}: {why}", self.part.display()))
    }

    /// Where the row `k` (0 for the first), at byte `offset`, is, for a
    /// message: the line of a CSV, the row and byte of a binary record;
    /// and what to cut to keep the rows before it.
    fn place(&self, first_lines: usize, k: usize, offset: usize) -> (String, String) {
        match self.form {
            Form::Csv => {
                let line = first_lines + 1 + k;
                (line.to_string(), format!("its lines from {line} on"))
            }
            Form::Binary => (
                format!("row {} (byte {offset})", k + 1),
                format!("its bytes from {offset} on"),
            ),
        }
    }
}

/// The rows already in a partial file, after checking that it is this
/// scan's. Only whole continuation blocks are kept (the rows of a block
/// continue from each other, so a block is redone from its start), and a
/// torn last row is cut off.
pub(super) struct Resumed {
    /// Rows kept.
    pub(super) rows: usize,
    /// Of those, the failed ones (status not `ok`, values empty; with
    /// --strict also the incomplete ones).
    pub(super) failed: usize,
    /// The first failed row's index and reason.
    pub(super) first_failure: Option<String>,
}

/// The record's partial file of the shard `shard`, checked: its first
/// lines are `first_lines` (this scan's), and each complete row is the
/// shard's next point, as `rows` checks rows.
fn resume_from(
    record: &Record,
    first_lines: &[String],
    rows: &Rows,
    shard: &Range<usize>,
    strict: bool,
) -> Result<Resumed> {
    let part = &record.part;
    let shown = part.display();
    let bytes = read_bounded(
        part,
        "--resume:",
        MAX_CSV,
        "the 1 GiB a scan's record can have",
    )?;
    let mut offset = 0;
    for (i, expected) in first_lines.iter().enumerate() {
        let rest = &bytes[offset..];
        let end = rest.iter().position(|&b| b == b'\n');
        let line = &rest[..end.unwrap_or(rest.len())];
        offset += end.map_or(rest.len(), |e| e + 1);
        if end.is_none() || line != expected.as_bytes() {
            // This scan's record in the other form (the same FILE given to
            // --csv in one run, to --npz alone in another).
            if i == 3 && !line.starts_with(record::LAYOUT.as_bytes()) {
                bail!(
                    "--resume: {shown} is this scan's partial file as CSV text, from `--csv {of}`: \
                     resume it with --csv {of}, or remove it",
                    of = record.of.display()
                );
            }
            bail!(
                "--resume: {shown} is not this scan's partial file:\n  it has: {}\n  this scan: {expected}",
                clipped(String::from_utf8_lossy(line).trim_end())
            );
        }
    }
    if record.form == Form::Csv && bytes[offset..].starts_with(record::LAYOUT.as_bytes()) {
        bail!(
            "--resume: {shown} is this scan's partial file in binary, from `--npz {of}` alone: \
             resume it with --npz {of} and no --csv, or remove it",
            of = record.of.display()
        );
    }
    // The offset after each complete row, and which rows failed.
    let mut ends = vec![offset];
    let mut failures: Vec<(usize, String)> = Vec::new();
    for k in 0.. {
        // A torn last row is cut off.
        let Some(next) = record.next_row(&bytes[offset..], rows, shard) else {
            break;
        };
        let refuse = |why: String| {
            let (at, cut) = record.place(first_lines.len(), k, offset);
            anyhow!(
                "--resume: {shown}:{at}: {why}; the file is not a partial scan as `rotor scan` \
                 writes it: remove it (or {cut}, which are then redone)"
            )
        };
        let (len, index, status) = next.map_err(refuse)?;
        let expected = shard.start + k;
        if index != expected {
            return Err(refuse(format!(
                "the row is grid point {index}, but the shard's rows are its indices {}..{} in \
                 order, so this one is {expected}",
                shard.start, shard.end
            )));
        }
        offset += len;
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

/// The record's partial file made ready for appending rows: with
/// `resume`, the rows it keeps (checked against `first_lines`, the scan's
/// own, and `rows`); else created with `first_lines` (refused if one is
/// already there).
pub(super) fn open_partial(
    record: &Record,
    resume: bool,
    strict: bool,
    first_lines: &[String],
    rows: &Rows,
    shard: &Range<usize>,
) -> Result<Resumed> {
    let part = &record.part;
    if resume && part.exists() {
        return resume_from(record, first_lines, rows, shard, strict);
    }
    let given = format!("{} {}", record.option, record.of.display());
    if resume {
        eprintln!(
            "--resume: no partial scan {} yet; starting from the first point",
            part.display()
        );
    } else if part.exists() {
        bail!(
            "{given}: a partial scan {} is there; add --resume to complete it, or remove it",
            part.display()
        );
    }
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(part)
        .map_err(|e| {
            anyhow!(
                "{given}: cannot create {}: {}",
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
