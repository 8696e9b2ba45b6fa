//! One way for a command to report. A command's `run` checks its options,
//! plans its output files, computes a report value (a plain struct of the
//! results, no I/O: what a caller other than the command line, the Python
//! package, would want) and hands it to [`emit`], which writes what the
//! user asked for:
//!
//! 1. with `--json`, the report's one JSON object ([`Report::json`],
//!    through [`crate::capture::json`], which hands it to an in-process
//!    caller instead);
//! 2. each planned file, staged through [`Outputs`]: the tables
//!    ([`Report::table`]: CSV, `.npz`) written to their temporary files as
//!    they are produced, while the figures ([`Report::figure`]) are drawn;
//! 3. without `--json`, and when no file is written, the text on stdout
//!    ([`Report::text`]);
//! 4. the commit of every file, all or none;
//! 5. without `--json`, what is said after the commit
//!    ([`Report::closing`]), and, when files were written (and the run is
//!    not in-process), the note that names them ([`Report::written`]).
//!
//! Notes about the work itself (a spin that failed, an unstable rotor) are
//! said on stderr while it is done, before the report exists.
//!
//! The standard output is written through a buffer, and a failure to write
//! it is the error [`StreamFailed`], which `main` reports as before (a
//! closed pipe ends the run quietly with 141).

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow, bail};
use serde_json::Value;

use crate::output::{OutputId, Outputs, Staged, listed};
use crate::plot::Format;

/// A file that a report writes as it produces it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// `--csv`.
    Csv,
    /// `--npz`.
    Npz,
    /// `campbell --modes-csv`.
    ModesCsv,
}

/// A figure that a report draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// `--plot`.
    Plot,
    /// `simulate`'s time series beside its orbit (`FILE-time.png`).
    TimeSeries,
}

/// What a command computed, as each of its outputs shows it.
pub trait Report: Sync {
    /// The text on stdout (without `--json`, when no file is written).
    fn text(&self, _out: &mut dyn Write) -> io::Result<()> {
        Ok(())
    }

    /// The `--json` object.
    fn json(&self) -> Value {
        Value::Null
    }

    /// Write the table `which` to `file` (the staged output) as it is
    /// produced.
    fn table(&self, which: Table, _file: &mut Staged<'_>) -> io::Result<()> {
        Err(io::Error::other(format!(
            "no {which:?} table in this report"
        )))
    }

    /// The figure `which`, drawn in `format`.
    fn figure(&self, which: Figure, _format: Format) -> Result<Vec<u8>> {
        bail!("no {which:?} figure in this report")
    }

    /// What is said on stdout once the files are committed (without
    /// `--json`, whether files were written or not).
    fn closing(&self, _out: &mut dyn Write) -> io::Result<()> {
        Ok(())
    }

    /// What is said once the files `names` (in words: `a.csv and b.png`)
    /// are committed: by default `wrote NAMES` on stderr. (Stdout is
    /// `out`; stderr is written directly, after `out` is flushed.)
    fn written(&self, names: &str, out: &mut dyn Write) -> io::Result<()> {
        out.flush()?;
        eprintln!("wrote {names}");
        Ok(())
    }
}

/// How a planned file gets its contents.
enum Contents {
    Table(Table),
    Figure(Figure, Format),
    /// A complete file, staged as a second name of it and removed once the
    /// outputs are committed (`rotor scan`'s `FILE.part`).
    Moved(PathBuf),
}

struct PlannedFile {
    id: OutputId,
    contents: Contents,
    /// The path as given, for the note that names the files written.
    name: String,
}

/// What the user asked for: `--json` or text, and the planned output files
/// in the order the note names them (the order they are planned in, which
/// decides which refusal comes first, is the command's).
pub struct Request {
    json: bool,
    outputs: Outputs,
    files: Vec<PlannedFile>,
    /// The run's own files that the outputs replace, removed once they are
    /// committed.
    spent: Vec<PathBuf>,
}

impl Request {
    /// `--json` (or text) and the outputs planned so far.
    pub fn new(outputs: Outputs, json: bool) -> Request {
        Request {
            json,
            outputs,
            files: Vec::new(),
            spent: Vec::new(),
        }
    }

    /// Text (or `--json`) alone: no files.
    pub fn stdout(json: bool) -> Request {
        Request::new(Outputs::new(), json)
    }

    /// The table `which`, if it was planned (as `id`) for `path`.
    pub fn table(mut self, id: Option<OutputId>, which: Table, path: Option<&Path>) -> Request {
        if let (Some(id), Some(path)) = (id, path) {
            self.push(id, Contents::Table(which), path);
        }
        self
    }

    /// The figure `which`, if it was planned (as `plot`, with its format)
    /// for `path`.
    pub fn figure(
        mut self,
        plot: Option<(OutputId, Format)>,
        which: Figure,
        path: Option<&Path>,
    ) -> Request {
        if let (Some((id, format)), Some(path)) = (plot, path) {
            self.push(id, Contents::Figure(which, format), path);
        }
        self
    }

    /// The output `id` for `path` is the complete file `src`, moved into
    /// place with the others and then removed.
    pub fn moved(mut self, id: OutputId, src: &Path, path: &Path) -> Request {
        self.push(id, Contents::Moved(src.to_path_buf()), path);
        self.spent(src)
    }

    /// The run's own file `src` (`rotor scan`'s `FILE.part`), which the
    /// outputs replace: removed once they are committed.
    pub fn spent(mut self, src: &Path) -> Request {
        self.spent.push(src.to_path_buf());
        self
    }

    fn push(&mut self, id: OutputId, contents: Contents, path: &Path) {
        self.files.push(PlannedFile {
            id,
            contents,
            name: path.display().to_string(),
        });
    }

    /// Whether the figure `which` is drawn (what only it shows need not be
    /// computed otherwise).
    pub fn draws(&self, which: Figure) -> bool {
        self.files
            .iter()
            .any(|p| matches!(p.contents, Contents::Figure(w, _) if w == which))
    }
}

/// Write `report` as `request` asks (see the module's list of steps).
pub fn emit(report: &dyn Report, request: Request) -> Result<()> {
    let Request {
        json,
        mut outputs,
        files,
        spent,
    } = request;
    if json {
        crate::capture::json(report.json())?;
    }
    stage(report, &mut outputs, &files)?;
    if !json && files.is_empty() {
        print(|out| report.text(out))?;
    }
    outputs.commit()?;
    for src in &spent {
        std::fs::remove_file(src).map_err(|e| {
            anyhow!(
                "cannot remove {}: {}",
                src.display(),
                crate::output::io_words(&e)
            )
        })?;
    }
    if json {
        return Ok(());
    }
    print(|out| report.closing(out))?;
    if !files.is_empty() && !crate::capture::active() {
        let names: Vec<String> = files.iter().map(|p| p.name.clone()).collect();
        print(|out| report.written(&listed(&names), out))?;
    }
    Ok(())
}

/// Stage every planned file: the tables (and moved files) in order, while
/// the figures are drawn beside them, then the figures in order.
fn stage(report: &dyn Report, outputs: &mut Outputs, files: &[PlannedFile]) -> Result<()> {
    let figures: Vec<(OutputId, Figure, Format)> = files
        .iter()
        .filter_map(|p| match p.contents {
            Contents::Figure(which, format) => Some((p.id, which, format)),
            _ => None,
        })
        .collect();
    let draw = || -> Vec<Result<Vec<u8>>> {
        figures
            .iter()
            .map(|&(_, which, format)| report.figure(which, format))
            .collect()
    };
    let tables = |outputs: &mut Outputs| -> Result<()> {
        for p in files {
            match &p.contents {
                Contents::Table(which) => {
                    outputs.stage_with(p.id, |file| report.table(*which, file))?
                }
                Contents::Moved(src) => outputs.stage_file(p.id, src)?,
                Contents::Figure(..) => {}
            }
        }
        Ok(())
    };
    let drawn = if figures.is_empty() {
        tables(outputs)?;
        Vec::new()
    } else {
        let (drawn, staged) = rayon::join(draw, || tables(outputs));
        staged?;
        drawn
    };
    for ((id, _, _), bytes) in figures.iter().zip(drawn) {
        outputs.stage(*id, &bytes?)?;
    }
    Ok(())
}

/// A failure to write a standard stream (`stream`: "output" or "error").
#[derive(Debug)]
pub struct StreamFailed {
    /// Which stream: "output" or "error".
    pub stream: &'static str,
    /// Why.
    pub error: io::Error,
}

impl std::fmt::Display for StreamFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot write to the standard {}: {}",
            self.stream,
            io_error_words(&self.error.to_string())
        )
    }
}

impl std::error::Error for StreamFailed {}

impl StreamFailed {
    /// Whether the reader of stdout closed it (`rotor … | head`).
    pub fn is_closed_pipe(&self) -> bool {
        self.stream == "output" && self.error.kind() == io::ErrorKind::BrokenPipe
    }
}

/// An I/O error's message without its error number, in lower case
/// (`No space left on device (os error 28)` → `no space left on device`).
pub fn io_error_words(msg: &str) -> String {
    msg.split(" (os error").next().unwrap_or(msg).to_lowercase()
}

/// Write to stdout with `f`, through a buffer; a failure is [`StreamFailed`].
pub fn print(f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<()> {
    let stdout = io::stdout();
    let mut out = io::BufWriter::with_capacity(1 << 16, stdout.lock());
    f(&mut out).and_then(|()| out.flush()).map_err(|error| {
        anyhow::Error::new(StreamFailed {
            stream: "output",
            error,
        })
    })
}
