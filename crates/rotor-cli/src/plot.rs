//! Plots (PNG or SVG by the file extension), drawn with plotters and the
//! embedded DejaVu Sans font, so no system fonts are needed. Each plot is
//! rendered to bytes; writing them is the caller's (see `output`).

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use rotor_sim::{Campbell, Growth, Whirl};

use crate::growth;
use crate::output::{OutputId, Outputs};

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
            "{option} {}: unknown plot format; use a .png or .svg file name, or `none` for no plot",
            path.display()
        ),
    }
}

/// `--plot none`: no plot.
fn is_none(path: &Path) -> bool {
    path == Path::new("none")
}

/// Plan the `--plot` output at `path` with its format, or `None` for
/// `--plot none`.
pub fn plan(outputs: &mut Outputs, path: &Path) -> Result<Option<(OutputId, Format)>> {
    if is_none(path) {
        return Ok(None);
    }
    let format = format_of(path, "--plot")?;
    Ok(Some((outputs.plan(path, "--plot")?, format)))
}

/// A figure made of horizontal bands (one, or several panels), each drawn on
/// a drawing area of its own: a PNG's bands are rasterized in parallel
/// (each into its own rows), an SVG's one after the other.
trait Bands: Sync {
    /// The band heights in pixels, top to bottom.
    fn heights(&self) -> Vec<u32>;
    /// Draw band `k` on `area`.
    fn draw_band<DB: DrawingBackend>(&self, k: usize, area: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Render `fig`, `w` pixels wide, as PNG or SVG bytes.
fn render_bands(format: Format, w: u32, fig: &impl Bands) -> Result<Vec<u8>> {
    use rayon::prelude::*;
    register_font();
    let heights = fig.heights();
    let h = heights.iter().sum();
    match format {
        Format::Png => {
            let rows = heights
                .par_iter()
                .enumerate()
                .map(|(k, &bh)| {
                    // White already: filling through the backend goes pixel by pixel.
                    let mut rgb = vec![255u8; 3 * w as usize * bh as usize];
                    {
                        let area =
                            BitMapBackend::with_buffer(&mut rgb, (w, bh)).into_drawing_area();
                        fig.draw_band(k, &area)?;
                        area.present().map_err(|e| anyhow!("plot: {e}"))?;
                    }
                    Ok(rgb)
                })
                .collect::<Result<Vec<_>>>()?;
            encode_png(&rows, w, h)
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                root.fill(&WHITE).map_err(|e| anyhow!("plot: {e}"))?;
                let mut y = 0;
                let breaks: Vec<i32> = heights[..heights.len() - 1]
                    .iter()
                    .map(|&bh| {
                        y += bh as i32;
                        y
                    })
                    .collect();
                for (k, area) in root
                    .split_by_breakpoints::<i32, i32, _, _>([], breaks)
                    .iter()
                    .enumerate()
                {
                    fig.draw_band(k, area)?;
                }
                root.present().map_err(|e| anyhow!("plot: {e}"))?;
            }
            Ok(svg.into_bytes())
        }
    }
}

/// RGB rows, in bands top to bottom, as PNG: fdeflate's fast mode with the
/// Paeth filter, about a tenth of the time of the default level for files
/// about three times larger (a few hundred kB); the adaptive filter costs
/// 12 % more time and Up or Sub make the file 2.5–3 times larger.
fn encode_png(bands: &[Vec<u8>], w: u32, h: u32) -> Result<Vec<u8>> {
    use std::io::Write as _;
    let mut out = Vec::with_capacity(bands.iter().map(Vec::len).sum::<usize>() / 8);
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        enc.set_filter(png::Filter::Paeth);
        let mut wr = enc.write_header().map_err(|e| anyhow!("PNG: {e}"))?;
        let mut rows = wr.stream_writer().map_err(|e| anyhow!("PNG: {e}"))?;
        for band in bands {
            rows.write_all(band).map_err(|e| anyhow!("PNG: {e}"))?;
        }
        rows.finish().map_err(|e| anyhow!("PNG: {e}"))?;
    }
    Ok(out)
}

fn whirl_color(w: Option<Whirl>) -> RGBColor {
    match w {
        Some(Whirl::Forward) => RGBColor(31, 94, 200),
        Some(Whirl::Backward) => RGBColor(214, 50, 40),
        Some(Whirl::Image) => IMAGE,
        _ => RGBColor(120, 120, 120),
    }
}

/// Images (lines with no lab motion) when drawn faint: light grey, under
/// the modes.
const IMAGE: RGBColor = RGBColor(208, 208, 208);

/// How a plot draws the images of a Campbell diagram (lines of lab weight
/// below 1e-3: the rotating frame's view of a mode at the other frequency
/// of its pair, with no motion in the laboratory).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Images {
    /// Drawn as the modes are, coloured by the sign of their frequency.
    Show,
    /// Drawn faint (light grey, under the modes), named in the legend.
    #[default]
    Faint,
    /// Not drawn (nor counted for the frequency axis).
    Hide,
}

/// The halo under a mode's unstable stretches: orange (255, 150, 0) at 45 %
/// on white, drawn opaque (blending each pixel of a wide line costs as much
/// as drawing it).
const UNSTABLE: RGBColor = RGBColor(255, 208, 140);

/// A finite, non-empty axis range, padded when it is a single value.
fn axis(lo: f64, hi: f64, what: &str) -> Result<(f64, f64)> {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    };
    if !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite() && hi > lo) {
        bail!("plot: the {what} axis range {lo}..{hi} is not finite");
    }
    Ok((lo, hi))
}

/// Tick labels for an axis spanning `lo..hi`: plain decimals when the
/// axis reaches 0.01 in magnitude, a short mantissa and exponent otherwise
/// (`-5e-4`, `1.5e-3`); `0` for a tick at zero up to round-off.
fn ticker(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let big = lo.abs().max(hi.abs());
    let zero = 1e-9 * (hi - lo).abs();
    move |&v: &f64| {
        if v.abs() <= zero {
            return "0".into();
        }
        if (1e-2..1e5).contains(&big) {
            let s = format!("{v:.4}");
            return s.trim_end_matches('0').trim_end_matches('.').to_string();
        }
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// Tick labels for a log axis: each value on its own, plain decimals from
/// 0.01 to 1e5, a short mantissa and exponent otherwise (`1e-8`).
fn log_ticker(v: &f64) -> String {
    let v = *v;
    if (1e-2..1e5).contains(&v.abs()) {
        let s = format!("{v:.4}");
        return s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    let s = format!("{v:.2e}");
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{e}")
}

/// Options of the Campbell plot.
#[derive(Debug, Clone, Copy, Default)]
pub struct CampbellStyle {
    /// Upper limit of the frequency axis (Hz); automatic when `None`.
    pub fmax: Option<f64>,
    /// Upper limit of the low-frequency panel (Hz); automatic when `None`,
    /// no such panel when 0.
    pub zoom: Option<f64>,
    /// How images are drawn.
    pub images: Images,
}

/// Per point: the spectral radius max|s| of the good modes.
fn spectral_radii(c: &Campbell) -> Vec<f64> {
    (0..c.spins_hz.len())
        .map(|k| {
            let nu = c.spins_hz[k];
            c.modes
                .iter()
                .filter(|m| m.re[k].is_finite() && m.freq_hz[k].is_finite())
                .map(|m| m.re[k].hypot(2.0 * std::f64::consts::PI * (m.freq_hz[k] - nu)))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The largest "nice" number (1, 2 or 5 × 10^k) not above `x`.
fn nice_below(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

/// One drawn curve: a polyline in one colour.
struct Run {
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

/// The curves y_k(x_k) of one tracked mode as polylines, split where a
/// point is missing (NaN) and where the colour changes (segment k−1 → k
/// takes the colour of point k); `keep` selects the segments to draw.
fn runs(
    x: &[f64],
    y: &[f64],
    color: impl Fn(usize) -> RGBColor,
    keep: impl Fn(usize) -> bool,
) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    let mut open = false;
    for k in 1..x.len() {
        let ok = y[k - 1].is_finite() && y[k].is_finite() && keep(k);
        if !ok {
            open = false;
            continue;
        }
        let col = color(k);
        match out.last_mut() {
            Some(r) if open && r.color == col => r.points.push((x[k], y[k])),
            _ => out.push(Run {
                color: col,
                points: vec![(x[k - 1], y[k - 1]), (x[k], y[k])],
            }),
        }
        open = true;
    }
    out
}

/// Pixels per data unit of a chart's plotting area along x and y.
fn pixel_scale(dim: (u32, u32), x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
    (
        f64::from(dim.0.max(1)) / (x.1 - x.0),
        f64::from(dim.1.max(1)) / (y.1 - y.0),
    )
}

/// The parts of a polyline inside `lo ≤ y ≤ hi`, cut where it crosses the
/// bounds (plotters would clamp the points outside onto the edge instead).
fn clip_y(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| (lo..=hi).contains(&p.1);
    let cut = |a: (f64, f64), b: (f64, f64), y: f64| {
        let t = (y - a.1) / (b.1 - a.1);
        (a.0 + t * (b.0 - a.0), y)
    };
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (k, &p) in points.iter().enumerate() {
        if k == 0 {
            if inside(&p) {
                cur.push(p);
            }
            continue;
        }
        let a = points[k - 1];
        match (inside(&a), inside(&p)) {
            (true, true) => cur.push(p),
            (true, false) => {
                cur.push(cut(a, p, if p.1 > hi { hi } else { lo }));
                out.push(std::mem::take(&mut cur));
            }
            (false, true) => {
                cur.push(cut(a, p, if a.1 > hi { hi } else { lo }));
                cur.push(p);
            }
            (false, false) => {
                // Through the whole band in one step.
                if (a.1 < lo && p.1 > hi) || (a.1 > hi && p.1 < lo) {
                    let (y0, y1) = if a.1 < lo { (lo, hi) } else { (hi, lo) };
                    out.push(vec![cut(a, p, y0), cut(a, p, y1)]);
                }
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out.retain(|r| r.len() > 1);
    out
}

/// A polyline with the points dropped that move it by less than a third
/// of a pixel (Ramer–Douglas–Peucker in pixel units, after merging points
/// that fall on one pixel): a sweep of a million spins draws as fast as one
/// of a thousand, and looks the same.
fn simplify(points: &[(f64, f64)], scale: (f64, f64)) -> Vec<(f64, f64)> {
    let px = |p: &(f64, f64)| (p.0 * scale.0, p.1 * scale.1);
    let mut pts: Vec<(f64, f64)> = Vec::with_capacity(points.len().min(4096));
    for p in points {
        let keep = match pts.last() {
            Some(q) => {
                let (a, b) = (px(q), px(p));
                (a.0 - b.0).abs() >= 0.5 || (a.1 - b.1).abs() >= 0.5
            }
            None => true,
        };
        if keep {
            pts.push(*p);
        }
    }
    if let (Some(&last), Some(&kept)) = (points.last(), pts.last()) {
        if kept != last {
            pts.push(last);
        }
    }
    let n = pts.len();
    if n <= 2 {
        return pts;
    }
    let q: Vec<(f64, f64)> = pts.iter().map(px).collect();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        let (ax, ay) = q[a];
        let (dx, dy) = (q[b].0 - ax, q[b].1 - ay);
        let len = dx.hypot(dy);
        let (mut worst, mut at) = (0.0, a);
        for (i, &(x, y)) in q.iter().enumerate().take(b).skip(a + 1) {
            let d = if len > 0.0 {
                ((x - ax) * dy - (y - ay) * dx).abs() / len
            } else {
                (x - ax).hypot(y - ay)
            };
            if d > worst {
                worst = d;
                at = i;
            }
        }
        if worst > 1.0 / 3.0 {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    pts.into_iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(p))
        .collect()
}

/// Draw polylines (clipped to the y range, simplified to the pixel grid)
/// in one style each.
fn draw_runs<DB: DrawingBackend>(
    ch: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    runs: Vec<Run>,
    y: (f64, f64),
    width: u32,
    alpha: f64,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
    let (xr, yr) = (ch.x_range(), ch.y_range());
    let scale = pixel_scale(
        ch.plotting_area().dim_in_pixel(),
        (xr.start, xr.end),
        (yr.start, yr.end),
    );
    for r in runs {
        let style = r.color.mix(alpha).stroke_width(width);
        for part in clip_y(&r.points, y.0, y.1) {
            ch.draw_series(std::iter::once(PathElement::new(
                simplify(&part, scale),
                style,
            )))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// The Campbell diagram: |ν| against ν_s (forward whirl blue, backward red,
/// static grey, images faint, shown or hidden as `style.images` says), the lines ν = ν_s and ν = 2ν_s, and each mode's unstable
/// stretches (Re s above rotor-sim's round-off threshold) underlaid in
/// orange; below it the same curves over low frequencies, then the growth
/// rates Re s (round-off values shown as 0).
pub fn campbell_plot(
    format: Format,
    c: &Campbell,
    title: &str,
    style: &CampbellStyle,
) -> Result<Vec<u8>> {
    render_bands(format, 1200, &CampbellFigure::new(c, title, style)?)
}

struct CampbellFigure<'a> {
    c: &'a Campbell,
    title: &'a str,
    x: (f64, f64),
    fmax: f64,
    zoom: Option<f64>,
    /// Re s per mode with round-off values set to 0.
    re: Vec<Vec<f64>>,
    /// |ν| per mode.
    abs_f: Vec<Vec<f64>>,
    /// Whether each mode is unstable at each point.
    unstable: Vec<Vec<bool>>,
    /// Whether each mode is an image at each point, and drawn as one
    /// (never with `--images show`).
    image: Vec<Vec<bool>>,
    /// How images are drawn.
    images: Images,
}

impl<'a> CampbellFigure<'a> {
    fn new(c: &'a Campbell, title: &'a str, style: &CampbellStyle) -> Result<Self> {
        let (Some(&a), Some(&b)) = (c.spins_hz.first(), c.spins_hz.last()) else {
            bail!("plot: empty sweep");
        };
        let x = axis(a, b, "spin")?;
        let rho = spectral_radii(c);
        let tol = growth::rtol();
        let re: Vec<Vec<f64>> = c
            .modes
            .iter()
            .map(|m| {
                m.re.iter()
                    .zip(&rho)
                    .map(|(&r, &p)| Growth::clamp(r, p, tol))
                    .collect()
            })
            .collect();
        let unstable = re
            .iter()
            .map(|r| r.iter().zip(&rho).map(|(&v, &p)| v > tol * p).collect())
            .collect();
        let image: Vec<Vec<bool>> = c
            .modes
            .iter()
            .map(|m| {
                m.whirl
                    .iter()
                    .map(|w| style.images != Images::Show && *w == Some(Whirl::Image))
                    .collect()
            })
            .collect();
        let abs_f: Vec<Vec<f64>> = c
            .modes
            .iter()
            .map(|m| m.freq_hz.iter().map(|v| v.abs()).collect())
            .collect();
        let hidden = |i: usize, k: usize| style.images == Images::Hide && image[i][k];
        let top = abs_f
            .iter()
            .enumerate()
            .flat_map(|(i, f)| f.iter().enumerate().map(move |(k, v)| (i, k, *v)))
            .filter(|&(i, k, v)| v.is_finite() && !hidden(i, k))
            .fold(0.0f64, |a, (_, _, v)| a.max(v));
        let fmax = match style.fmax {
            Some(f) => f,
            None if top > 0.0 => top * 1.05,
            None => 1.0,
        };
        let (_, fmax) = axis(0.0, fmax, "frequency")?;
        if let Some(z) = style.zoom.filter(|&z| z > 0.0 && z >= fmax) {
            bail!(
                "--zoom {}: the frequency axis reaches only {} Hz, so the low-frequency panel \
                 would show all of it; give a smaller --zoom (0 for none) or a larger --fmax",
                rotor_sim::Num(z),
                rotor_sim::Num(fmax)
            );
        }
        let zoom = match style.zoom {
            Some(z) if z <= 0.0 => None,
            Some(z) => Some(z),
            // A tenth of the frequency axis, where the low lines crowd.
            None => Some(nice_below(0.1 * fmax)),
        }
        .filter(|&z| z < fmax);
        Ok(CampbellFigure {
            c,
            title,
            x,
            fmax,
            zoom,
            re,
            abs_f,
            unstable,
            image,
            images: style.images,
        })
    }
}

/// Three bands: the title over the Campbell diagram, the low-frequency
/// panel (unless `--zoom 0`), the growth rates.
impl Bands for CampbellFigure<'_> {
    fn heights(&self) -> Vec<u32> {
        match self.zoom {
            Some(_) => vec![660, 300, 390],
            None => vec![660, 390],
        }
    }

    fn draw_band<DB: DrawingBackend>(&self, k: usize, area: &DrawingArea<DB, Shift>) -> Result<()> {
        match (k, self.zoom) {
            (0, _) => {
                let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
                let rest = area.titled(self.title, ("sans-serif", 26)).map_err(err)?;
                self.frequency_panel(&rest, self.fmax, true)
            }
            (1, Some(z)) => self.frequency_panel(area, z, false),
            _ => self.growth_panel(area),
        }
    }
}

impl CampbellFigure<'_> {
    fn frequency_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        fmax: f64,
        main: bool,
    ) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let c = self.c;
        let (x0, x1) = self.x;
        let mut b = ChartBuilder::on(area);
        b.margin(15).x_label_area_size(50).y_label_area_size(90);
        if !main {
            b.caption(
                format!("low frequencies: |ν| ≤ {} Hz", ticker(0.0, fmax)(&fmax)),
                ("sans-serif", 17),
            );
        }
        let mut ch = b.build_cartesian_2d(x0..x1, 0.0..fmax).map_err(err)?;
        ch.configure_mesh()
            .x_desc("spin frequency ν_s (Hz)")
            .y_desc("|ν| non-rotating frame (Hz)")
            .x_label_formatter(&ticker(x0, x1))
            .y_label_formatter(&ticker(0.0, fmax))
            .y_labels(if main { 10 } else { 5 })
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(err)?;
        // Unstable stretches, under the curves.
        let halo = UNSTABLE;
        let mut any = false;
        for ((f, u), img) in self.abs_f.iter().zip(&self.unstable).zip(&self.image) {
            let rs = runs(
                &c.spins_hz,
                f,
                |_| UNSTABLE,
                |k| u[k - 1] && u[k] && !img[k],
            );
            any |= !rs.is_empty();
            draw_runs(&mut ch, rs, (0.0, fmax), 6, 1.0)?;
        }
        let grey = RGBColor(90, 90, 90);
        let dark = RGBColor(40, 40, 40);
        let ref1 = ch
            .draw_series(DashedLineSeries::new(
                [(x0, x0), (x1, x1)],
                8,
                6,
                grey.stroke_width(1),
            ))
            .map_err(err)?;
        if main {
            ref1.label("ν = ν_s").legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(1))
            });
        }
        let ref2 = ch
            .draw_series(DashedLineSeries::new(
                [(x0, 2.0 * x0), (x1, 2.0 * x1)],
                3,
                4,
                dark.stroke_width(1),
            ))
            .map_err(err)?;
        if main {
            ref2.label("ν = 2ν_s").legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 20, y)], dark.stroke_width(1))
            });
        }
        self.draw_lines(&mut ch, &self.abs_f, (0.0, fmax))?;
        if !main {
            return Ok(());
        }
        let faint = self.images == Images::Faint && self.image.iter().flatten().any(|&i| i);
        let legend = [
            (Whirl::Forward, "forward whirl"),
            (Whirl::Backward, "backward whirl"),
            (Whirl::Static, "static"),
            (Whirl::Image, "image (no lab motion)"),
        ];
        for (w, label) in legend
            .into_iter()
            .filter(|(w, _)| *w != Whirl::Image || faint)
        {
            let col = whirl_color(Some(w));
            ch.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3)));
        }
        if any {
            ch.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(err)?
                .label("unstable mode (Re s > 0)")
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], halo.stroke_width(6))
                });
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(err)?;
        Ok(())
    }

    fn growth_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let c = self.c;
        let (x0, x1) = self.x;
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for &v in self.re.iter().flatten().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let (lo, hi) = if hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (-1.0, 1.0)
        };
        let (lo, hi) = axis(lo, hi, "growth rate")?;
        let mut ch = ChartBuilder::on(area)
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, lo..hi)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc("spin frequency ν_s (Hz)")
            .y_desc("growth rate Re s (1/s)")
            .x_label_formatter(&ticker(x0, x1))
            .y_label_formatter(&ticker(lo, hi))
            .y_labels(8)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(err)?;
        for ((r, u), img) in self.re.iter().zip(&self.unstable).zip(&self.image) {
            let rs = runs(
                &c.spins_hz,
                r,
                |_| UNSTABLE,
                |k| u[k - 1] && u[k] && !img[k],
            );
            draw_runs(&mut ch, rs, (lo, hi), 6, 1.0)?;
        }
        ch.draw_series(LineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
        self.draw_lines(&mut ch, &self.re, (lo, hi))?;
        Ok(())
    }

    /// Each tracked mode's values `ys` (one row per mode) as lines coloured
    /// by whirl: the images first, faint and thin (unless hidden), then the
    /// modes over them. A segment belongs to the kind of its right end.
    fn draw_lines<DB: DrawingBackend>(
        &self,
        ch: &mut ChartContext<
            '_,
            DB,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
        ys: &[Vec<f64>],
        range: (f64, f64),
    ) -> Result<()> {
        let c = self.c;
        if self.images == Images::Faint {
            for (y, img) in ys.iter().zip(&self.image) {
                let rs = runs(&c.spins_hz, y, |_| IMAGE, |k| img[k]);
                draw_runs(ch, rs, range, 1, 1.0)?;
            }
        }
        for ((m, y), img) in c.modes.iter().zip(ys).zip(&self.image) {
            let color = |k: usize| match m.whirl[k] {
                // Shown as modes: by the sign of the frequency.
                Some(Whirl::Image) if m.freq_hz[k] > 0.0 => whirl_color(Some(Whirl::Forward)),
                Some(Whirl::Image) => whirl_color(Some(Whirl::Backward)),
                w => whirl_color(w),
            };
            let rs = runs(&c.spins_hz, y, color, |k| !img[k]);
            draw_runs(ch, rs, range, 2, 1.0)?;
        }
        Ok(())
    }
}

/// A curve y(x) of a line plot.
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    dashed: bool,
    /// Drawn as separate dots, not joined.
    dots: bool,
}

/// A line plot of several series with labelled axes: built with
/// [`LinePlot::new`] and [`LinePlot::series`], then rendered.
pub struct LinePlot {
    title: String,
    x_desc: String,
    y_desc: String,
    log_x: bool,
    log_y: bool,
    series: Vec<Series>,
    /// Vertical marker lines (x values) with their legend label.
    markers: Option<(String, Vec<f64>)>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 94, 200),
    RGBColor(214, 50, 40),
    RGBColor(40, 150, 60),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 20),
    RGBColor(60, 60, 60),
];

impl LinePlot {
    /// An empty plot with a title and axis descriptions.
    pub fn new(title: String, x_desc: &str, y_desc: &str) -> Self {
        LinePlot {
            title,
            x_desc: x_desc.to_string(),
            y_desc: y_desc.to_string(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            markers: None,
        }
    }

    /// Plot |y| on a log scale (whole decades).
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// Plot x on a log scale (whole decades; points at x ≤ 0 are left out).
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }

    /// Mark the abscissas `xs` with thin vertical lines, labelled `label`
    /// once in the legend (those outside the data's x range are left out).
    pub fn markers(&mut self, label: String, xs: Vec<f64>) {
        self.markers = Some((label, xs));
    }

    /// Several plots stacked vertically in one picture (e.g. a Bode plot's
    /// magnitude over its phase).
    pub fn render_stack(plots: &[LinePlot], format: Format) -> Result<Vec<u8>> {
        render_bands(format, 1100, &Stack(plots))
    }

    /// Add a curve.
    pub fn series(&mut self, label: String, points: Vec<(f64, f64)>) {
        self.series.push(Series {
            label,
            points,
            dashed: false,
            dots: false,
        });
    }

    /// Add points drawn as dots (e.g. refined extrema).
    pub fn dots(&mut self, label: String, points: Vec<(f64, f64)>) {
        self.series.push(Series {
            label,
            points,
            dashed: false,
            dots: true,
        });
    }

    /// Add a dashed curve (drawn over the solid ones, e.g. a reference).
    pub fn series_dashed(&mut self, label: String, points: Vec<(f64, f64)>) {
        self.series.push(Series {
            label,
            points,
            dashed: true,
            dots: false,
        });
    }

    /// The plot as a PNG or SVG file's bytes.
    pub fn render(&self, format: Format) -> Result<Vec<u8>> {
        render_bands(format, 1100, self)
    }

    /// The points drawn of a series, in runs: finite, and positive on a log
    /// axis; a point that is not (a NaN the caller put in, say at a phase
    /// wrap) ends a run, so the line breaks there.
    fn drawn(&self, s: &Series) -> Vec<Vec<(f64, f64)>> {
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for &(x, y) in &s.points {
            let y = if self.log_y { y.abs() } else { y };
            let ok = x.is_finite() && y.is_finite();
            if ok && (!self.log_y || y > 0.0) && (!self.log_x || x > 0.0) {
                if let Some(r) = runs.last_mut() {
                    r.push((x, y));
                }
            } else if !ok && runs.last().is_some_and(|r| !r.is_empty()) {
                runs.push(Vec::new());
            }
        }
        runs.retain(|r| !r.is_empty());
        runs
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let drawn: Vec<Vec<Vec<(f64, f64)>>> = self.series.iter().map(|s| self.drawn(s)).collect();
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in drawn.iter().flatten().flatten() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !(x0.is_finite() && y0.is_finite()) {
            // The data are still written (the CSV); the figure says why it
            // is empty instead of failing the run.
            let why = if self.log_y || self.log_x {
                "nothing to draw: no value is finite and nonzero (a log scale shows only those)"
            } else {
                "nothing to draw: no value is finite"
            };
            let (w, h) = root.dim_in_pixel();
            let (w, h) = (w as i32, h as i32);
            root.draw(&Text::new(
                self.title.clone(),
                (15, 15),
                ("sans-serif", 24).into_font(),
            ))
            .map_err(err)?;
            root.draw(&Text::new(
                why,
                (w / 2 - 330, h / 2),
                ("sans-serif", 22).into_font(),
            ))
            .map_err(err)?;
            return Ok(());
        }
        let (x0, x1) = if self.log_x {
            decades(x0, x1, "x")?
        } else {
            axis(x0, x1, "x")?
        };
        let (y0, y1) = if self.log_y {
            decades(y0, y1, "y")?
        } else {
            let (y0, y1) = axis(y0, y1, "y")?;
            let pad = 0.05 * (y1 - y0);
            axis(y0 - pad, y1 + pad, "y")?
        };
        let markers: Vec<f64> = self.markers.as_ref().map_or_else(Vec::new, |(_, xs)| {
            xs.iter()
                .copied()
                .filter(|x| x.is_finite() && (x0..=x1).contains(x))
                .collect()
        });
        let mut b = ChartBuilder::on(root);
        b.caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(95);
        let ticks = |log: bool, lo: f64, hi: f64| -> Box<dyn Fn(&f64) -> String> {
            if log {
                Box::new(log_ticker)
            } else {
                Box::new(ticker(lo, hi))
            }
        };
        let (x_ticks, y_ticks) = (ticks(self.log_x, x0, x1), ticks(self.log_y, y0, y1));
        macro_rules! body {
            ($ch:expr) => {{
                let mut ch = $ch;
                ch.configure_mesh()
                    .x_desc(self.x_desc.as_str())
                    .y_desc(self.y_desc.as_str())
                    .x_label_formatter(&*x_ticks)
                    .y_label_formatter(&*y_ticks)
                    .label_style(("sans-serif", 16))
                    .axis_desc_style(("sans-serif", 18))
                    .light_line_style(RGBColor(238, 238, 238))
                    .draw()
                    .map_err(err)?;
                let (xr, yr) = (ch.x_range(), ch.y_range());
                let scale = pixel_scale(
                    ch.plotting_area().dim_in_pixel(),
                    (xr.start, xr.end),
                    (yr.start, yr.end),
                );
                if let (Some((label, _)), false) = (&self.markers, markers.is_empty()) {
                    let grey = RGBColor(150, 150, 150);
                    for (k, &x) in markers.iter().enumerate() {
                        let line =
                            DashedLineSeries::new([(x, y0), (x, y1)], 4, 4, grey.stroke_width(1));
                        let drawn = ch.draw_series(line).map_err(err)?;
                        if k == 0 {
                            drawn
                                .label(label.clone())
                                .legend(move |(x, y): (i32, i32)| {
                                    PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(1))
                                });
                        }
                    }
                }
                for (k, (s, runs)) in self.series.iter().zip(drawn).enumerate() {
                    let col = PALETTE[k % PALETTE.len()];
                    let legend = move |(x, y): (i32, i32)| {
                        PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3))
                    };
                    if s.dots {
                        let dots = runs
                            .iter()
                            .flatten()
                            .map(|&p| Circle::new(p, 5, col.filled()));
                        ch.draw_series(dots)
                            .map_err(err)?
                            .label(s.label.clone())
                            .legend(move |(x, y): (i32, i32)| {
                                Circle::new((x + 10, y), 5, col.filled())
                            });
                        continue;
                    }
                    let mut labelled = false;
                    for pts in runs {
                        let pts = if self.log_y || self.log_x {
                            pts
                        } else {
                            simplify(&pts, scale)
                        };
                        // Clipped to the axes: plotters does not clip lines.
                        for piece in clip_y(&pts, y0, y1) {
                            let drawn = if s.dashed {
                                ch.draw_series(DashedLineSeries::new(
                                    piece,
                                    10,
                                    6,
                                    col.stroke_width(2),
                                ))
                                .map_err(err)?
                            } else {
                                ch.draw_series(LineSeries::new(piece, col.stroke_width(3)))
                                    .map_err(err)?
                            };
                            if !labelled {
                                drawn.label(s.label.clone()).legend(legend);
                                labelled = true;
                            }
                        }
                    }
                }
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 15))
                    .draw()
                    .map_err(err)?;
            }};
        }
        match (self.log_x, self.log_y) {
            (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
            (false, true) => body!(
                b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(err)?
            ),
            (true, false) => body!(
                b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(err)?
            ),
            (true, true) => body!(
                b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                    .map_err(err)?
            ),
        }
        Ok(())
    }
}

/// A plot alone is one band.
impl Bands for LinePlot {
    fn heights(&self) -> Vec<u32> {
        vec![700]
    }

    fn draw_band<DB: DrawingBackend>(&self, _: usize, area: &DrawingArea<DB, Shift>) -> Result<()> {
        self.draw(area)
    }
}

/// Plots stacked vertically, 420 pixels each and 40 more shared out, as
/// plotters' `split_evenly` divides a picture.
struct Stack<'a>(&'a [LinePlot]);

impl Bands for Stack<'_> {
    fn heights(&self) -> Vec<u32> {
        let k = self.0.len().max(1) as u32;
        let h = 420 * k + 40;
        (0..k).map(|i| h / k + u32::from(i < h % k)).collect()
    }

    fn draw_band<DB: DrawingBackend>(&self, k: usize, area: &DrawingArea<DB, Shift>) -> Result<()> {
        self.0.get(k).map_or(Ok(()), |p| p.draw(area))
    }
}

/// A log axis over whole decades covering `lo..hi` (both > 0), so that the
/// ticks are the decades and never repeat.
fn decades(lo: f64, hi: f64, what: &str) -> Result<(f64, f64)> {
    let a = 10f64.powf(lo.log10().floor());
    let b = 10f64.powf(hi.log10().ceil());
    let b = if b > a { b } else { a * 10.0 };
    if !(a > 0.0 && b.is_finite()) {
        bail!("plot: the {what} axis range {lo}..{hi} cannot be drawn on a log scale");
    }
    Ok((a, b))
}

/// A heat map of `z` over a 2-D grid: `x` across, `y` up, `z` row-major
/// with `y` fastest (`z[i·ny + j]` at `(x_i, y_j)`), each value a cell
/// reaching halfway to its neighbours, colored on the viridis scale with
/// a color bar; NaN (a failed point, an undefined value) is grey.
pub fn heat_map(
    title: String,
    (x_name, xs): (&str, &[f64]),
    (y_name, ys): (&str, &[f64]),
    z: &[f64],
    z_name: &str,
    format: Format,
) -> Result<Vec<u8>> {
    let finite = z.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        // The data are still written; the figure says why it is empty.
        return LinePlot::new(title, x_name, y_name).render(format);
    }
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
    // Cell edges: halfway between neighbours, the end cells as wide as
    // their inner half.
    let edges = |v: &[f64]| -> Vec<f64> {
        let n = v.len();
        let mut e = Vec::with_capacity(n + 1);
        e.push(v[0] - (v[1] - v[0]) / 2.0);
        for k in 1..n {
            e.push((v[k - 1] + v[k]) / 2.0);
        }
        e.push(v[n - 1] + (v[n - 1] - v[n - 2]) / 2.0);
        e
    };
    let (ex, ey) = (edges(xs), edges(ys));
    let (x0, x1) = (ex[0].min(ex[xs.len()]), ex[0].max(ex[xs.len()]));
    let (y0, y1) = (ey[0].min(ey[ys.len()]), ey[0].max(ey[ys.len()]));
    let heat = Heat {
        title,
        x_name,
        y_name,
        z_name,
        ex,
        ey,
        z,
        lo,
        hi,
        nx: xs.len(),
        ny: ys.len(),
        ranges: (x0, x1, y0, y1),
    };
    render_bands(format, 1200, &heat)
}

/// The heat map is one band.
impl Bands for Heat<'_> {
    fn heights(&self) -> Vec<u32> {
        vec![800]
    }

    fn draw_band<DB: DrawingBackend>(&self, _: usize, area: &DrawingArea<DB, Shift>) -> Result<()> {
        self.draw(area)
    }
}

/// What [`heat_map`] draws.
struct Heat<'a> {
    title: String,
    x_name: &'a str,
    y_name: &'a str,
    z_name: &'a str,
    ex: Vec<f64>,
    ey: Vec<f64>,
    z: &'a [f64],
    lo: f64,
    hi: f64,
    nx: usize,
    ny: usize,
    ranges: (f64, f64, f64, f64),
}

impl Heat<'_> {
    fn color(&self, v: f64) -> RGBColor {
        if v.is_finite() {
            ViridisRGB::get_color_normalized(v, self.lo, self.hi)
        } else {
            RGBColor(200, 200, 200)
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let Heat {
            title,
            x_name,
            y_name,
            z_name,
            ex,
            ey,
            z,
            lo,
            hi,
            nx,
            ny,
            ..
        } = self;
        let (x0, x1, y0, y1) = self.ranges;
        let (lo, hi, nx, ny) = (*lo, *hi, *nx, *ny);
        let color = |v: f64| self.color(v);
        let (main, bar) = root.split_horizontally(960);
        let mut ch = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        ch.configure_mesh()
            .disable_mesh()
            .x_desc(*x_name)
            .y_desc(*y_name)
            .x_label_formatter(&ticker(x0, x1))
            .y_label_formatter(&ticker(y0, y1))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(err)?;
        ch.draw_series((0..nx).flat_map(|i| {
            (0..ny).map(move |j| {
                Rectangle::new(
                    [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
                    color(z[i * ny + j]).filled(),
                )
            })
        }))
        .map_err(err)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(46)
            .margin_bottom(62)
            .margin_right(10)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(*z_name)
            .y_label_formatter(&ticker(lo, hi))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(err)?;
        let steps = 200;
        cb.draw_series((0..steps).map(|k| {
            let (a, b) = (
                lo + (hi - lo) * k as f64 / steps as f64,
                lo + (hi - lo) * (k + 1) as f64 / steps as f64,
            );
            Rectangle::new([(0.0, a), (1.0, b)], color((a + b) / 2.0).filled())
        }))
        .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campbell(spins: Vec<f64>, f: f64, re: f64) -> Campbell {
        let n = spins.len();
        Campbell {
            spins_hz: spins,
            modes: vec![rotor_sim::campbell::TrackedMode {
                freq_hz: vec![f; n],
                re: vec![re; n],
                whirl: vec![Some(Whirl::Forward); n],
                weight: vec![1.0; n],
                label: vec![None; n],
                mac: vec![1.0; n],
            }],
            equilibria: vec![None; n],
            failures: Vec::new(),
        }
    }

    /// Ranges whose width overflows, or values near the largest float, give
    /// an error, not a panic inside plotters.
    #[test]
    fn non_finite_ranges_are_errors_not_panics() {
        for c in [
            campbell(vec![-1e308, 1e308], 1.0, 0.0),
            campbell(vec![0.0, 1.0], 1.7e308, 0.0),
            campbell(vec![0.0, 1.0], 1.0, 1.7e308),
            campbell(vec![0.0, 1.0], 1.0, -1.7e308),
            campbell(vec![f64::NAN, 1.0], 1.0, 0.0),
        ] {
            for format in [Format::Png, Format::Svg] {
                let r = campbell_plot(format, &c, "t", &CampbellStyle::default());
                if let Err(e) = r {
                    assert!(e.to_string().contains("not finite"), "{e}");
                }
            }
        }
        let mut p = LinePlot::new("t".into(), "x", "y");
        p.series("s".into(), vec![(-1e308, 1.0), (1e308, 2.0)]);
        assert!(p.render(Format::Svg).is_err());
        let mut p = LinePlot::new("t".into(), "x", "y").log_y();
        p.series("s".into(), vec![(0.0, 1e-320), (1.0, 1.7e308)]);
        let _ = p.render(Format::Svg);
    }

    #[test]
    fn ticks_are_short() {
        let t = ticker(-0.02, 0.02);
        assert_eq!(t(&3.47e-18), "0");
        assert_eq!(t(&-0.009999999999999998), "-0.01");
        assert_eq!(t(&0.02), "0.02");
        let t = ticker(-3e-3, 2e-4);
        assert_eq!(t(&-0.0005), "-5e-4");
        assert_eq!(t(&1.5e-3), "1.5e-3");
        let t = ticker(0.0, 21.0);
        assert_eq!(t(&2.5), "2.5");
        assert_eq!(t(&20.0), "20");
    }

    /// Growth rates below rotor-sim's round-off threshold are drawn as 0,
    /// and only the modes above it are marked unstable.
    #[test]
    fn round_off_growth_is_zero_and_not_unstable() {
        let mut c = campbell(vec![0.0, 1.0, 2.0], 1.0, 0.0);
        let mut other = c.modes[0].clone();
        c.modes[0].re = vec![1e-13, -1e-13, 1e-13];
        other.freq_hz = vec![-1.0, -0.0, 1.0];
        other.re = vec![1e-3, 1e-3, -1e-3];
        c.modes.push(other);
        let fig = CampbellFigure::new(&c, "title", &CampbellStyle::default()).expect("figure");
        assert_eq!(fig.re[0], [0.0, 0.0, 0.0]);
        assert_eq!(fig.re[1], [1e-3, 1e-3, -1e-3]);
        assert_eq!(fig.unstable[0], [false, false, false]);
        assert_eq!(fig.unstable[1], [true, true, false]);
    }

    #[test]
    fn clipping_cuts_at_the_bounds_and_simplifying_keeps_the_shape() {
        let parts = clip_y(
            &[(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, -2.0), (4.0, 5.0)],
            -1.0,
            1.0,
        );
        assert_eq!(
            parts,
            vec![
                vec![(0.0, 0.0), (0.5, 1.0)],
                vec![(1.5, 1.0), (2.0, 0.0), (2.5, -1.0)],
                vec![(3.0 + 1.0 / 7.0, -1.0), (3.0 + 3.0 / 7.0, 1.0)],
            ]
        );
        // A straight line of many points becomes its two ends; a corner stays.
        let line: Vec<(f64, f64)> = (0..1000).map(|k| (k as f64, 2.0 * k as f64)).collect();
        assert_eq!(
            simplify(&line, (1.0, 1.0)),
            vec![(0.0, 0.0), (999.0, 1998.0)]
        );
        let mut vee: Vec<(f64, f64)> = (0..=100).map(|k| (k as f64, -(k as f64))).collect();
        vee.extend((101..=200).map(|k| (k as f64, k as f64 - 200.0)));
        assert_eq!(
            simplify(&vee, (1.0, 1.0)),
            vec![(0.0, 0.0), (100.0, -100.0), (200.0, 0.0)]
        );
    }
}
