//! `rotor campbell`: modes tracked over a spin sweep, as CSV and a plot.

use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use rotor_sim::{Campbell, CampbellOptions, ModelInfo, Num, TrackedMode};

use crate::args::{FileArgs, Files, Npz};
use crate::csv;
use crate::load::{ModelArgs, hint_for, load};
use crate::npz::Npz as NpzFile;
use crate::output::Outputs;
use crate::output::Staged;
use crate::plot;
use crate::report::{Figure, Report, Request, Table, emit};
use crate::sweep::{SweepArgs, check_failures, leading_singular, note_singular_start, progress};

#[derive(Debug, Args)]
pub struct CampbellArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub sweep: SweepArgs,
    #[command(flatten)]
    pub files: FileArgs<CampbellFiles>,
    /// Also write the whirl and the label (differential or common, for models that
    /// report R_i and R_o) of each tracked mode at each spin, the columns in the
    /// order of the CSV's modes: nu_s, whirl_1…, label_1….
    #[arg(long, value_name = "FILE")]
    pub modes_csv: Option<PathBuf>,
    /// Upper limit of the plot's frequency axis (Hz); default: the highest line.
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub fmax: Option<f64>,
    /// Upper limit of the plot's low-frequency panel (Hz), 0 for none; default: a tenth of
    /// the frequency axis.
    #[arg(value_parser = crate::cli::number, long, value_name = "HZ", allow_hyphen_values = true)]
    pub zoom: Option<f64>,
    /// How the plot draws images, the lines of lab weight below 1e-3 (a rotating-frame
    /// model lists each motion at two frequencies; an image is the one the laboratory does
    /// not see). Default: faint.
    #[arg(long, value_enum, value_name = "HOW")]
    pub images: Option<plot::Images>,
    /// Fail, writing nothing, if the analysis fails at any spin (by default such spins are
    /// reported and left out).
    #[arg(long, alias = "fail-fast")]
    pub strict: bool,
}

/// campbell's files: the tracked sweep as a table and as arrays, and its
/// plot, drawn by default. Its CSV's default (`campbell.csv`) is
/// conditional: an `--npz` alone replaces it.
#[derive(Debug)]
pub struct CampbellFiles;

impl Files for CampbellFiles {
    const CSV_HELP: &'static str = "CSV output: nu_s, then of each tracked mode the signed \
        non-rotating frequency (nu_k), Re s (re_k) and the lab weight (w_k: the share of the \
        pair's motion the laboratory sees at nu_k; below 1e-3 the line is an image). Default: \
        campbell.csv, unless --npz is given";
    const NPZ_HELP: &'static str = "NumPy output (.npz, for numpy.load): nu_s (spins), and nu, \
        re, w, whirl and label as arrays of spins × tracked modes, the columns of the CSV and \
        of --modes-csv";
    const PLOT_HELP: &'static str = "Plot output (.png or .svg, or `none`): |ν| against ν_s, a \
        low-frequency panel, and the growth rates; unstable stretches of the curves are \
        underlaid in orange";
    const PLOT: Option<&'static str> = Some("campbell.png");
    type Npz = Npz<Self>;
}

pub fn run(a: CampbellArgs) -> Result<()> {
    let l = load(&a.model)?;
    let spins = a.sweep.spins()?;
    for (opt, v) in [("--fmax", a.fmax), ("--zoom", a.zoom)] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) || (opt == "--fmax" && v == 0.0) {
                let valid = if opt == "--zoom" {
                    "≥ 0 Hz (0 for none)"
                } else {
                    "a positive number of Hz"
                };
                bail!("{opt} {}: must be {valid}", Num(v));
            }
        }
    }
    if let (Some(z), Some(f)) = (a.zoom, a.fmax) {
        if z >= f {
            bail!(
                "--zoom {} --fmax {}: the low-frequency panel shows |ν| ≤ --zoom, which must be \
                 below --fmax (or 0 for no panel)",
                Num(z),
                Num(f)
            );
        }
    }
    let mut outputs = Outputs::new();
    let csv_path = match (a.files.csv(), a.files.npz()) {
        (None, None) => Some(PathBuf::from("campbell.csv")),
        (csv, _) => csv.map(PathBuf::from),
    };
    let planned = a.files.plan(&mut outputs, csv_path.as_deref())?;
    if planned.plot.is_none() {
        let given = [("--fmax", a.fmax), ("--zoom", a.zoom)];
        if let Some((opt, Some(v))) = given.iter().find(|(_, v)| v.is_some()) {
            bail!(
                "{opt} {}: it shapes the plot, and --plot none draws none",
                Num(*v)
            );
        }
        if let Some(how) = a.images {
            let how = clap::ValueEnum::to_possible_value(&how).map(|v| v.get_name().to_string());
            bail!(
                "--images {}: it shapes the plot, and --plot none draws none",
                how.unwrap_or_default()
            );
        }
    }
    let modes_out = a
        .modes_csv
        .as_ref()
        .map(|p| outputs.plan(p, "--modes-csv"))
        .transpose()?;
    let request = Request::new(outputs, false)
        .table(planned.csv, Table::Csv, csv_path.as_deref())
        .table(planned.npz, Table::Npz, a.files.npz())
        .table(modes_out, Table::ModesCsv, a.modes_csv.as_deref())
        .figure(planned.plot, Figure::Plot, a.files.plot());
    let report = CampbellReport {
        info: l.model.info(),
        campbell: tracked_sweep(&l, &spins, a.strict)?,
        style: plot::CampbellStyle {
            fmax: a.fmax,
            zoom: a.zoom,
            images: a.images.unwrap_or_default(),
        },
    };
    emit(&report, request)
}

/// A Campbell diagram: the modes tracked over a sweep of spins, and how
/// its plot draws them.
pub struct CampbellReport<'a> {
    /// The model's description.
    pub info: &'a ModelInfo,
    /// The tracked sweep.
    pub campbell: Campbell,
    /// The plot's axes and images.
    pub style: plot::CampbellStyle,
}

impl Report for CampbellReport<'_> {
    fn table(&self, which: Table, file: &mut Staged<'_>) -> io::Result<()> {
        match which {
            Table::Csv => write_table(&self.campbell, file),
            Table::Npz => npz(&self.campbell, file),
            Table::ModesCsv => write_mode_table(&self.campbell, file),
        }
    }

    fn figure(&self, _: Figure, format: plot::Format) -> Result<Vec<u8>> {
        plot::campbell_plot(format, &self.campbell, &title(self.info), &self.style)
    }

    fn written(&self, names: &str, _out: &mut dyn Write) -> io::Result<()> {
        let c = &self.campbell;
        eprintln!(
            "wrote {names} ({} spins, {} tracked modes, {} failed points)",
            c.spins_hz.len(),
            c.modes.len(),
            c.failures.len()
        );
        Ok(())
    }
}

/// The plot's title.
fn title(info: &ModelInfo) -> String {
    format!("Campbell diagram: {} ({})", info.name, info.title)
}

/// The modes of `l` tracked over `spins`, as `rotor campbell` sweeps them:
/// with a progress bar (and the in-process run's checkpoint), the leading
/// spins where the model's chart is singular dropped with a note, and the
/// failed spins reported (or, with `strict`, an error). For the command and
/// for callers that want the sweep itself (the Python package).
pub fn tracked_sweep(l: &crate::load::Loaded, spins: &[f64], strict: bool) -> Result<Campbell> {
    let info = l.model.info();
    let bar = progress(
        spins.len() as u64,
        "spins",
        &format!("Campbell sweep of {}", info.name),
    );
    let mut c = rotor_sim::campbell_with_progress(
        l.model.as_ref(),
        &l.params,
        spins,
        &info.initial_guess,
        &CampbellOptions::default(),
        &|| {
            bar.inc(1);
            crate::capture::checkpoint();
        },
    );
    bar.finish_and_clear();
    let skip = leading_singular(&c.spins_hz, &c.failures);
    if skip > 0 && skip < spins.len() {
        note_singular_start(l, spins, skip, &c.failures[0]);
        drop_leading(&mut c, skip);
    }
    check_failures(&c.failures, c.spins_hz.len(), strict, true, |e| {
        hint_for(l, e)
    })?;
    Ok(c)
}

/// The CSV text (if `csv`) and, for a format, the plot's bytes: the CSV is
/// formatted while the plot is drawn (as the command writes them).
pub fn render(
    c: &Campbell,
    info: &ModelInfo,
    csv: bool,
    format: Option<plot::Format>,
    style: &plot::CampbellStyle,
) -> (Option<String>, Result<Option<Vec<u8>>>) {
    let text = || {
        let mut out = Vec::new();
        write_table(c, &mut out).map(|()| String::from_utf8_lossy(&out).into_owned())
    };
    rayon::join(
        || csv.then(text).and_then(Result::ok),
        || {
            format
                .map(|f| plot::campbell_plot(f, c, &title(info), style))
                .transpose()
        },
    )
}

/// Remove the first `k` points of a sweep (and their failures, which
/// come first).
fn drop_leading(c: &mut Campbell, k: usize) {
    c.spins_hz.drain(..k);
    c.equilibria.drain(..k);
    c.failures.drain(..k);
    for m in &mut c.modes {
        m.drain_front(k);
    }
}

/// The CSV: `nu_s`, then `nu_k`, `re_k` and `w_k` (the lab weight) of each
/// tracked mode, written to `out` a chunk at a time.
fn write_table(c: &Campbell, out: impl Write) -> io::Result<()> {
    let m = c.modes.len();
    let mut out = csv::Chunked::new(out);
    let text = out.text();
    text.push_str("nu_s");
    for col in ["nu", "re", "w"] {
        for k in 1..=m {
            text.push_str(&format!(",{col}_{k}"));
        }
    }
    out.end_row()?;
    for (i, &nu) in c.spins_hz.iter().enumerate() {
        let text = out.text();
        csv::push(text, nu);
        csv::push_fields(text, c.modes.iter().map(|md| md.freq_hz[i]));
        csv::push_fields(text, c.modes.iter().map(|md| md.re[i]));
        csv::push_fields(text, c.modes.iter().map(|md| md.weight[i]));
        out.end_row()?;
    }
    out.finish()
}

/// The `--npz` arrays: `nu_s`, then `nu`, `re`, `w`, `whirl` and `label`,
/// spins × tracked modes (words empty where the point failed or no label
/// applies).
fn npz(c: &Campbell, file: &mut Staged<'_>) -> io::Result<()> {
    let shape = [c.spins_hz.len(), c.modes.len()];
    let mut out = NpzFile::new(file);
    out.real("nu_s", &shape[..1], c.spins_hz.iter().copied())?;
    out.real("nu", &shape, by_spin(c, |md, i| md.freq_hz[i]))?;
    out.real("re", &shape, by_spin(c, |md, i| md.re[i]))?;
    out.real("w", &shape, by_spin(c, |md, i| md.weight[i]))?;
    let whirl = by_spin(c, |md, i| md.whirl[i].map_or("", rotor_sim::Whirl::as_str));
    out.words("whirl", &shape, whirl)?;
    out.words(
        "label",
        &shape,
        by_spin(c, |md, i| md.label[i].map_or("", |l| l.as_str())),
    )?;
    out.finish().map(drop)
}

/// `f(mode, spin index)` of every tracked mode at every spin, spin by spin.
fn by_spin<'a, T>(
    c: &'a Campbell,
    f: impl Fn(&TrackedMode, usize) -> T + Copy + 'a,
) -> impl Iterator<Item = T> + Clone + 'a {
    (0..c.spins_hz.len()).flat_map(move |i| c.modes.iter().map(move |md| f(md, i)))
}

/// The `--modes-csv` table: `nu_s`, then `whirl_k` and `label_k` of each
/// tracked mode (empty where the point failed or no label applies).
fn write_mode_table(c: &Campbell, out: impl Write) -> io::Result<()> {
    let m = c.modes.len();
    let mut out = csv::Chunked::new(out);
    let text = out.text();
    text.push_str("nu_s");
    for k in 1..=m {
        text.push_str(&format!(",whirl_{k}"));
    }
    for k in 1..=m {
        text.push_str(&format!(",label_{k}"));
    }
    out.end_row()?;
    for (i, &nu) in c.spins_hz.iter().enumerate() {
        let text = out.text();
        csv::push(text, nu);
        for md in &c.modes {
            text.push(',');
            text.push_str(md.whirl[i].map_or("", rotor_sim::Whirl::as_str));
        }
        for md in &c.modes {
            text.push(',');
            text.push_str(md.label[i].map_or("", |l| l.as_str()));
        }
        out.end_row()?;
    }
    out.finish()
}
