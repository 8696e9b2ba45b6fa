//! The partial file `FILE.part` a scan writes as it goes, and `--resume`:
//! reading it back, checking each row, and continuing where it stopped.

use super::form::{Cell, plain_usize};
use super::{MAX_CSV, ScanArgs};
use crate::csv;
use anyhow::{Result, anyhow, bail};
use rotor_sim::scan::Grid;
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

/// A scan CSV as text: a regular file (symbolic links followed; a FIFO, a
/// device or a directory is refused before it is opened) of at most `limit`
/// bytes, of which at most `limit + 1` are read whatever the file system
/// claims. `what` names it in messages (`part x.csv`), `limit_is` says what
/// the limit is.
pub(super) fn read_scan_csv(path: &Path, what: &str, limit: u64, limit_is: &str) -> Result<String> {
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
            if reason.starts_with("incomplete: ") {
                (values, Status::Incomplete(reason))
            } else {
                (values, Status::Failed(reason))
            }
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

/// `FILE.part`.
pub(super) fn part_path(csv: &Path) -> PathBuf {
    let mut s = csv.as_os_str().to_owned();
    s.push(".part");
    PathBuf::from(s)
}

/// The rows already in a partial file, after checking that it is this
/// scan's. Only whole continuation blocks are kept (the rows of a block
/// continue from each other, so a block is redone from its start), and a
/// torn last line is cut off.
pub(super) struct Resumed {
    /// Rows kept.
    pub(super) rows: usize,
    /// Of those, the failed ones (status not `ok`, values empty; with
    /// --strict also the incomplete ones).
    pub(super) failed: usize,
    /// The first failed row's index and reason.
    pub(super) first_failure: Option<String>,
}

/// The partial file `part` of the shard `shard`, checked: its first lines
/// are `first_lines` (this scan's), and each complete row is the shard's
/// next point, as `rows` checks rows.
pub(super) fn resume_from(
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

/// The partial file `part` made ready for appending rows: with `--resume`,
/// the rows it keeps (checked against `first_lines`, the scan's own, and
/// `rows`); else created with `first_lines` (refused if one is already
/// there).
pub(super) fn open_partial(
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
