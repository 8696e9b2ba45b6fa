//! Plots (PNG or SVG by the file extension), drawn with plotters and the
//! embedded DejaVu Sans font, so no system fonts are needed.

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use rotor_sim::{Campbell, Whirl};

use crate::output::{TempFile, write_atomic};

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Output format, from the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PNG raster.
    Png,
    /// SVG vector.
    Svg,
}

/// The format of a plot path, or an error naming the option.
pub fn format_of(path: &Path, option: &str) -> Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Ok(Format::Png),
        Some("svg") => Ok(Format::Svg),
        _ => bail!(
            "{option} {}: unknown plot format; use a .png or .svg file name",
            path.display()
        ),
    }
}

/// Render `$draw(&root)` onto a PNG or SVG of `$size` pixels, written
/// atomically to `$path` (one closure body, instantiated for both backends).
macro_rules! render {
    ($path:expr, $option:expr, $size:expr, |$root:ident| $draw:expr) => {{
        register_font();
        let (path, option): (&Path, &str) = ($path, $option);
        match format_of(path, option)? {
            Format::Png => {
                let tmp = TempFile::new(path, option)?;
                {
                    let $root = BitMapBackend::new(tmp.path(), $size).into_drawing_area();
                    $draw?;
                    $root
                        .present()
                        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
                }
                tmp.commit()
            }
            Format::Svg => {
                let mut svg = String::new();
                {
                    let $root = SVGBackend::with_string(&mut svg, $size).into_drawing_area();
                    $draw?;
                    $root
                        .present()
                        .map_err(|e| anyhow!("cannot render {}: {e}", path.display()))?;
                }
                write_atomic(path, option, svg.as_bytes())
            }
        }
    }};
}

fn whirl_color(w: Option<Whirl>) -> RGBColor {
    match w {
        Some(Whirl::Forward) => RGBColor(31, 94, 200),
        Some(Whirl::Backward) => RGBColor(214, 50, 40),
        _ => RGBColor(120, 120, 120),
    }
}

/// Spin intervals where the sweep is unstable (`max Re s` above
/// `rtol · max|s|` at consecutive points), as (from, to) in Hz, with the
/// region edges at midpoints between sweep points.
pub fn unstable_spans(c: &Campbell, rtol: f64) -> Vec<(f64, f64)> {
    let n = c.spins_hz.len();
    let unstable: Vec<bool> = (0..n)
        .map(|k| {
            let nu = c.spins_hz[k];
            let (mut max_re, mut rho) = (f64::NEG_INFINITY, 0.0f64);
            for m in &c.modes {
                let (re, f) = (m.re[k], m.freq_hz[k]);
                if re.is_finite() && f.is_finite() {
                    max_re = max_re.max(re);
                    let im = 2.0 * std::f64::consts::PI * (f - nu);
                    rho = rho.max(re.hypot(im));
                }
            }
            max_re > rtol * rho
        })
        .collect();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < n {
        if unstable[k] {
            let s = k;
            while k + 1 < n && unstable[k + 1] {
                k += 1;
            }
            let lo = if s == 0 {
                c.spins_hz[0]
            } else {
                0.5 * (c.spins_hz[s - 1] + c.spins_hz[s])
            };
            let hi = if k + 1 >= n {
                c.spins_hz[n - 1]
            } else {
                0.5 * (c.spins_hz[k] + c.spins_hz[k + 1])
            };
            spans.push((lo, hi));
        }
        k += 1;
    }
    spans
}

/// The Campbell diagram: |ν| against ν_s (forward whirl blue, backward red,
/// static grey), the lines ν = ν_s and ν = 2ν_s, unstable spans shaded; a
/// second panel with the growth rates Re s.
pub fn campbell_plot(path: &Path, option: &str, c: &Campbell, title: &str) -> Result<()> {
    let spans = unstable_spans(c, crate::growth::rtol());
    render!(path, option, (1200, 1100), |root| draw_campbell(
        &root, c, &spans, title
    ))
}

fn draw_campbell<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Campbell,
    spans: &[(f64, f64)],
    title: &str,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically(700);
    let (x0, x1) = match (c.spins_hz.first(), c.spins_hz.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a, a + 1.0),
        _ => bail!("empty sweep"),
    };
    let finite = |v: &f64| v.is_finite();
    let ymax = c
        .modes
        .iter()
        .flat_map(|m| m.freq_hz.iter())
        .filter(|v| finite(v))
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let ymax = if ymax > 0.0 { ymax * 1.05 } else { 1.0 };

    let mut ch = ChartBuilder::on(&top)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..ymax)
        .map_err(err)?;
    ch.configure_mesh()
        .x_desc("spin frequency ν_s (Hz)")
        .y_desc("|ν| non-rotating frame (Hz)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let shade = RGBColor(255, 190, 70).mix(0.22);
    for (k, &(a, b)) in spans.iter().enumerate() {
        let s = ch
            .draw_series(std::iter::once(Rectangle::new(
                [(a, 0.0), (b, ymax)],
                shade.filled(),
            )))
            .map_err(err)?;
        if k == 0 {
            s.label("unstable (max Re s > 0)").legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], shade.filled())
            });
        }
    }
    let grey = RGBColor(90, 90, 90);
    ch.draw_series(DashedLineSeries::new(
        [(x0, x0), (x1, x1)],
        8,
        6,
        grey.stroke_width(1),
    ))
    .map_err(err)?
    .label("ν = ν_s")
    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(1)));
    let dark = RGBColor(40, 40, 40);
    ch.draw_series(DashedLineSeries::new(
        [(x0, 2.0 * x0), (x1, 2.0 * x1)],
        3,
        4,
        dark.stroke_width(1),
    ))
    .map_err(err)?
    .label("ν = 2ν_s")
    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], dark.stroke_width(1)));
    let n = c.spins_hz.len();
    for m in &c.modes {
        let segs = (1..n).filter_map(|k| {
            let (a, b) = (m.freq_hz[k - 1], m.freq_hz[k]);
            (a.is_finite() && b.is_finite()).then(|| {
                PathElement::new(
                    [(c.spins_hz[k - 1], a.abs()), (c.spins_hz[k], b.abs())],
                    whirl_color(m.whirl[k]).stroke_width(2),
                )
            })
        });
        ch.draw_series(segs).map_err(err)?;
    }
    for (w, label) in [
        (Whirl::Forward, "forward whirl"),
        (Whirl::Backward, "backward whirl"),
        (Whirl::Static, "static / planar"),
    ] {
        let col = whirl_color(Some(w));
        ch.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3)));
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;

    // Growth rates.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in c
        .modes
        .iter()
        .flat_map(|m| m.re.iter())
        .filter(|v| finite(v))
    {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !(lo.is_finite() && hi.is_finite()) || hi - lo <= 0.0 {
        let a = if lo.is_finite() {
            lo.abs().max(1e-12)
        } else {
            1.0
        };
        lo = -a;
        hi = a;
    }
    let pad = 0.05 * (hi - lo);
    let mut ch2 = ChartBuilder::on(&bottom)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))
        .map_err(err)?;
    ch2.configure_mesh()
        .x_desc("spin frequency ν_s (Hz)")
        .y_desc("growth rate Re s (1/s)")
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for &(a, b) in spans {
        ch2.draw_series(std::iter::once(Rectangle::new(
            [(a, lo - pad), (b, hi + pad)],
            shade.filled(),
        )))
        .map_err(err)?;
    }
    ch2.draw_series(LineSeries::new(
        [(x0, 0.0), (x1, 0.0)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    for m in &c.modes {
        let segs = (1..n).filter_map(|k| {
            let (a, b) = (m.re[k - 1], m.re[k]);
            (a.is_finite() && b.is_finite()).then(|| {
                PathElement::new(
                    [(c.spins_hz[k - 1], a), (c.spins_hz[k], b)],
                    whirl_color(m.whirl[k]).stroke_width(2),
                )
            })
        });
        ch2.draw_series(segs).map_err(err)?;
    }
    Ok(())
}

/// A set of curves y(x) on one panel, for time series and self-centering.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
}

/// A line plot of several series with labelled axes: built with
/// [`LinePlot::new`] and [`LinePlot::series`], then written.
pub struct LinePlot {
    title: String,
    x_desc: String,
    y_desc: String,
    log_y: bool,
    series: Vec<Series>,
}

impl LinePlot {
    /// An empty plot with a title and axis descriptions.
    pub fn new(title: String, x_desc: &str, y_desc: &str) -> Self {
        LinePlot {
            title,
            x_desc: x_desc.to_string(),
            y_desc: y_desc.to_string(),
            log_y: false,
            series: Vec::new(),
        }
    }

    /// Plot |y| on a log scale.
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Add a curve.
    pub fn series(&mut self, label: String, points: Vec<(f64, f64)>) {
        self.series.push(Series { label, points });
    }

    /// Render to `path` (PNG or SVG by its extension), atomically.
    pub fn write(&self, path: &Path, option: &str) -> Result<()> {
        render!(path, option, (1100, 700), |root| draw_lines(
            &root,
            &self.title,
            &self.x_desc,
            &self.y_desc,
            &self.series,
            self.log_y
        ))
    }
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 94, 200),
    RGBColor(214, 50, 40),
    RGBColor(40, 150, 60),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 20),
    RGBColor(60, 60, 60),
];

fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    log_y: bool,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
    root.fill(&WHITE).map_err(err)?;
    let pts = || {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
    };
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts() {
        let y = if log_y { y.abs() } else { y };
        if log_y && y <= 0.0 {
            continue;
        }
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && y0.is_finite()) {
        bail!("nothing to plot: no finite points");
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        let d = if y0 == 0.0 { 1.0 } else { y0.abs() * 0.1 };
        y0 -= d;
        y1 += d;
    }
    let label_points = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|&(x, y)| (x, if log_y { y.abs() } else { y }))
            .collect()
    };
    macro_rules! body {
        ($ch:expr) => {{
            let mut ch = $ch;
            ch.configure_mesh()
                .x_desc(x_desc)
                .y_desc(y_desc)
                .y_label_formatter(&|v: &f64| format!("{v:.2e}"))
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for (k, s) in series.iter().enumerate() {
                let col = PALETTE[k % PALETTE.len()];
                let pts = label_points(s);
                let pts: Vec<(f64, f64)> = if log_y {
                    pts.into_iter().filter(|p| p.1 > 0.0).collect()
                } else {
                    pts
                };
                ch.draw_series(LineSeries::new(pts, col.stroke_width(2)))
                    .map_err(err)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3))
                    });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()
                .map_err(err)?;
        }};
    }
    let mut b = ChartBuilder::on(root);
    b.caption(title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80);
    if log_y {
        body!(
            b.build_cartesian_2d(x0..x1, (y0 * 0.8..y1 * 1.25).log_scale())
                .map_err(err)?
        );
    } else {
        let pad = 0.05 * (y1 - y0);
        body!(
            b.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
                .map_err(err)?
        );
    }
    Ok(())
}
