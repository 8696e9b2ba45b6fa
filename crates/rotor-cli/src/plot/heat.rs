//! The heat map of a 2-D scan.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::ticker;
use super::frame::{Bands, Format, render_bands};
use super::line::LinePlot;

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
