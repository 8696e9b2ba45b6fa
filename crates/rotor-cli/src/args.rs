//! The options several commands share, declared once and flattened into
//! each: the ends of a range, `--from HZ --to HZ` ([`Range`]); `--json`
//! ([`JsonOption`]); the output files `--csv FILE`, `--npz FILE` and
//! `--plot FILE` ([`FileArgs`]).
//!
//! What differs between commands is a type parameter: what the options
//! mean to the command (their help lines) and their defaults, which differ
//! only where the command's meaning does (each kind says why).

use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use crate::output::{OutputId, Outputs};
use crate::plot;
use crate::report::{Figure, Request, Table};

/// What a command's `--from` and `--to` are: their help lines and their
/// defaults, as clap shows and parses them (`None`: no default; the
/// command decides what a missing end means).
pub trait Ends: Send + Sync + 'static {
    /// The help line of `--from`.
    const FROM_HELP: &'static str;
    /// The help line of `--to`.
    const TO_HELP: &'static str;
    /// `--from`'s default.
    const FROM: Option<&'static str> = None;
    /// `--to`'s default.
    const TO: Option<&'static str> = None;
}

/// `--from HZ --to HZ`: the ends of a range of spins or frequencies (Hz).
/// Negative and non-finite values are read as values (each command checks
/// its range).
#[derive(Debug, Args)]
pub struct Range<E: Ends> {
    #[arg(
        long,
        value_name = "HZ",
        value_parser = crate::cli::number,
        allow_hyphen_values = true,
        help = E::FROM_HELP,
        default_value = E::FROM
    )]
    pub from: Option<f64>,
    #[arg(
        long,
        value_name = "HZ",
        value_parser = crate::cli::number,
        allow_hyphen_values = true,
        help = E::TO_HELP,
        default_value = E::TO
    )]
    pub to: Option<f64>,
    #[arg(skip)]
    ends: PhantomData<E>,
}

impl<E: Ends> Range<E> {
    /// The range `from`..`to`, as the options would give it.
    pub fn new(from: Option<f64>, to: Option<f64>) -> Self {
        Range {
            from,
            to,
            ends: PhantomData,
        }
    }

    /// Both ends, where they are given or have defaults.
    pub fn both(&self) -> Option<(f64, f64)> {
        self.from.zip(self.to)
    }
}

/// `--json`: one JSON object on stdout instead of the text.
#[derive(Debug, Args)]
pub struct JsonOption {
    #[arg(long, help = crate::json::HELP)]
    pub json: bool,
}

/// What a command's output files are: the help lines of `--csv`, `--npz`
/// and `--plot` (which describe the command's columns and figure), their
/// default names (`None`: written only when named), and whether the
/// command has `--npz` at all ([`Npz`] or [`NoNpz`]).
pub trait Files: Send + Sync + 'static {
    /// The help line of `--csv`.
    const CSV_HELP: &'static str;
    /// The help line of `--npz`, for a command that has it.
    const NPZ_HELP: &'static str = "";
    /// The help line of `--plot`.
    const PLOT_HELP: &'static str;
    /// `--csv`'s default name.
    const CSV: Option<&'static str> = None;
    /// `--plot`'s default name.
    const PLOT: Option<&'static str> = None;
    /// `--npz`, or no such option.
    type Npz: Args + NpzPath + std::fmt::Debug;
}

/// `--csv FILE`, `--npz FILE` (for a command that writes one) and `--plot
/// FILE` (`none` for no plot where the command draws one by default).
#[derive(Debug, Args)]
pub struct FileArgs<F: Files> {
    #[arg(long, value_name = "FILE", help = F::CSV_HELP, default_value = F::CSV)]
    pub csv: Option<PathBuf>,
    #[command(flatten)]
    pub npz: F::Npz,
    #[arg(long, value_name = "FILE", help = F::PLOT_HELP, default_value = F::PLOT)]
    pub plot: Option<PathBuf>,
}

impl<F: Files> FileArgs<F> {
    /// `--csv`, if given (or by default).
    pub fn csv(&self) -> Option<&Path> {
        self.csv.as_deref()
    }

    /// `--npz`, if given.
    pub fn npz(&self) -> Option<&Path> {
        self.npz.path()
    }

    /// `--plot`, if given (or by default).
    pub fn plot(&self) -> Option<&Path> {
        self.plot.as_deref()
    }

    /// Check the files before any work, in `outputs`: the CSV `csv` (the
    /// command's choice of `--csv` and its default), `--npz` and `--plot`
    /// (no plot for `--plot none`), in that order.
    pub fn plan(&self, outputs: &mut Outputs, csv: Option<&Path>) -> Result<Planned> {
        Ok(Planned {
            csv: csv.map(|p| outputs.plan(p, "--csv")).transpose()?,
            npz: self.npz().map(|p| outputs.plan(p, "--npz")).transpose()?,
            plot: match self.plot() {
                Some(p) => plot::plan(outputs, p)?,
                None => None,
            },
        })
    }

    /// The request of a command whose files are these alone: `--json`
    /// (or text), and the files planned in `outputs` (the text is printed
    /// when none is named).
    pub fn request(&self, mut outputs: Outputs, json: bool) -> Result<Request> {
        let planned = self.plan(&mut outputs, self.csv())?;
        Ok(Request::new(outputs, json)
            .table(planned.csv, Table::Csv, self.csv())
            .table(planned.npz, Table::Npz, self.npz())
            .figure(planned.plot, Figure::Plot, self.plot()))
    }
}

/// The files of [`FileArgs`], planned: each one's id, if it is written
/// (and the plot's format).
pub struct Planned {
    /// The CSV.
    pub csv: Option<OutputId>,
    /// The `.npz`.
    pub npz: Option<OutputId>,
    /// The plot and its format.
    pub plot: Option<(OutputId, plot::Format)>,
}

/// The path of an `--npz` option, if there is one and it is given.
pub trait NpzPath {
    /// The path given.
    fn path(&self) -> Option<&Path>;
}

/// `--npz FILE`: the data as numpy arrays.
#[derive(Debug, Args)]
pub struct Npz<F: Files> {
    #[arg(long, value_name = "FILE", help = F::NPZ_HELP)]
    pub npz: Option<PathBuf>,
    #[arg(skip)]
    files: PhantomData<F>,
}

impl<F: Files> NpzPath for Npz<F> {
    fn path(&self) -> Option<&Path> {
        self.npz.as_deref()
    }
}

/// No `--npz` (the command writes none).
#[derive(Debug, Args)]
pub struct NoNpz {}

impl NpzPath for NoNpz {
    fn path(&self) -> Option<&Path> {
        None
    }
}
