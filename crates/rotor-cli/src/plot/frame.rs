//! The frame every figure shares: the output format, a figure as horizontal
//! bands drawn on areas of their own, and the encoding as PNG or SVG bytes.

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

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
pub(super) trait Bands: Sync {
    /// The band heights in pixels, top to bottom.
    fn heights(&self) -> Vec<u32>;
    /// Draw band `k` on `area`.
    fn draw_band<DB: DrawingBackend>(&self, k: usize, area: &DrawingArea<DB, Shift>) -> Result<()>;
}

/// Render `fig`, `w` pixels wide, as PNG or SVG bytes.
pub(super) fn render_bands(format: Format, w: u32, fig: &impl Bands) -> Result<Vec<u8>> {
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
