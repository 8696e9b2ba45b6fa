//! Line plots: curves, dots and markers over linear or log axes, alone or
//! stacked.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;

use super::axes::{axis, decades, log_ticker, ticker};
use super::frame::{Bands, Format, render_bands};
use super::polyline::{clip_y, pixel_scale, simplify};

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

/// The axis ranges of a line plot that has points to draw, and the
/// markers inside its x range.
struct Bounds {
    x: (f64, f64),
    y: (f64, f64),
    markers: Vec<f64>,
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

    /// The axis ranges of the points `drawn` (whole decades on a log axis,
    /// 5 % more on a linear y) and the markers inside them; `None` when
    /// there is no point to draw.
    fn bounds(&self, drawn: &[Vec<Vec<(f64, f64)>>]) -> Result<Option<Bounds>> {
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
            return Ok(None);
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
        Ok(Some(Bounds {
            x: (x0, x1),
            y: (y0, y1),
            markers,
        }))
    }

    /// A plot with no point to draw: the data are still written (the CSV);
    /// the figure says why it is empty instead of failing the run.
    fn draw_empty<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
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
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let drawn: Vec<Vec<Vec<(f64, f64)>>> = self.series.iter().map(|s| self.drawn(s)).collect();
        let Some(bounds) = self.bounds(&drawn)? else {
            return self.draw_empty(root);
        };
        let ((x0, x1), (y0, y1)) = (bounds.x, bounds.y);
        let mut b = ChartBuilder::on(root);
        b.caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(95);
        // The chart's type depends on the kinds of its axes; one generic
        // function draws on each.
        match (self.log_x, self.log_y) {
            (false, false) => {
                let ch = b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
                self.draw_chart(ch, &bounds, drawn)
            }
            (false, true) => {
                let ch = b
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(err)?;
                self.draw_chart(ch, &bounds, drawn)
            }
            (true, false) => {
                let ch = b
                    .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                    .map_err(err)?;
                self.draw_chart(ch, &bounds, drawn)
            }
            (true, true) => {
                let ch = b
                    .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                    .map_err(err)?;
                self.draw_chart(ch, &bounds, drawn)
            }
        }
    }

    /// The plot on the chart `ch`, linear or log along each axis: the mesh
    /// and its tick labels, the markers, each series' points `drawn`, the
    /// legend.
    fn draw_chart<'a, DB, X, Y>(
        &self,
        mut ch: ChartContext<'a, DB, Cartesian2d<X, Y>>,
        bounds: &Bounds,
        drawn: Vec<Vec<Vec<(f64, f64)>>>,
    ) -> Result<()>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let ((x0, x1), (y0, y1)) = (bounds.x, bounds.y);
        let ticks = |log: bool, lo: f64, hi: f64| -> Box<dyn Fn(&f64) -> String> {
            if log {
                Box::new(log_ticker)
            } else {
                Box::new(ticker(lo, hi))
            }
        };
        let (x_ticks, y_ticks) = (ticks(self.log_x, x0, x1), ticks(self.log_y, y0, y1));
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
        self.draw_markers(&mut ch, bounds)?;
        for (k, (s, runs)) in self.series.iter().zip(drawn).enumerate() {
            let col = PALETTE[k % PALETTE.len()];
            self.draw_series(&mut ch, s, runs, col, scale, bounds.y)?;
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        Ok(())
    }

    /// The markers inside the x range as thin dashed grey lines across the
    /// y range, named once in the legend.
    fn draw_markers<'a, DB, X, Y>(
        &self,
        ch: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
        bounds: &Bounds,
    ) -> Result<()>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let (y0, y1) = bounds.y;
        let (Some((label, _)), false) = (&self.markers, bounds.markers.is_empty()) else {
            return Ok(());
        };
        let grey = RGBColor(150, 150, 150);
        for (k, &x) in bounds.markers.iter().enumerate() {
            let line = DashedLineSeries::new([(x, y0), (x, y1)], 4, 4, grey.stroke_width(1));
            let drawn = ch.draw_series(line).map_err(err)?;
            if k == 0 {
                drawn
                    .label(label.clone())
                    .legend(move |(x, y): (i32, i32)| {
                        PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(1))
                    });
            }
        }
        Ok(())
    }

    /// The series `s` in the colour `col`: its points `runs` as dots, or as
    /// lines (simplified to the pixel grid at `scale` on linear axes) clipped
    /// to the y range `y`; named once in the legend.
    fn draw_series<'a, DB, X, Y>(
        &self,
        ch: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
        s: &Series,
        runs: Vec<Vec<(f64, f64)>>,
        col: RGBColor,
        scale: (f64, f64),
        (y0, y1): (f64, f64),
    ) -> Result<()>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e}");
        let legend =
            move |(x, y): (i32, i32)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(3));
        if s.dots {
            let dots = runs
                .iter()
                .flatten()
                .map(|&p| Circle::new(p, 5, col.filled()));
            ch.draw_series(dots)
                .map_err(err)?
                .label(s.label.clone())
                .legend(move |(x, y): (i32, i32)| Circle::new((x + 10, y), 5, col.filled()));
            return Ok(());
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
                    ch.draw_series(DashedLineSeries::new(piece, 10, 6, col.stroke_width(2)))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Ranges whose width overflows, or values near the largest float, give
    /// an error, not a panic inside plotters.
    #[test]
    fn non_finite_ranges_are_errors_not_panics() {
        let mut p = LinePlot::new("t".into(), "x", "y");
        p.series("s".into(), vec![(-1e308, 1.0), (1e308, 2.0)]);
        assert!(p.render(Format::Svg).is_err());
        let mut p = LinePlot::new("t".into(), "x", "y").log_y();
        p.series("s".into(), vec![(0.0, 1e-320), (1.0, 1.7e308)]);
        let _ = p.render(Format::Svg);
    }
}
