//! The Campbell figure: frequencies over the spin sweep, a low-frequency
//! panel, the growth rates.

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use rotor_sim::{Campbell, Growth, Whirl};

use super::axes::{axis, nice_below, ticker};
use super::frame::{Bands, Format, render_bands};
use super::polyline::{clip_y, pixel_scale, simplify};
use crate::growth;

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

/// A line's colour by its whirl: forward blue, backward red, an image
/// light grey, static (or unknown) grey.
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

/// The halo under a mode's unstable stretches: orange (255, 150, 0) at 45 %
/// on white, drawn opaque (blending each pixel of a wide line costs as much
/// as drawing it).
const UNSTABLE: RGBColor = RGBColor(255, 208, 140);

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
}
