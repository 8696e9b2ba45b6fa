//! Plots (PNG or SVG by the file extension), drawn with plotters and the
//! embedded DejaVu Sans font, so no system fonts are needed. Each plot is
//! rendered to bytes; writing them is the caller's (see `output`).
//!
//! One job a file: `frame.rs` (the format, a figure as bands, the PNG and
//! SVG encoding), `axes.rs` (axis ranges and tick labels), `polyline.rs`
//! (clipping and simplifying curves to a chart), and one file per kind of
//! figure: `line.rs` (line plots, alone or stacked), `campbell.rs` (the
//! Campbell figure), `heat.rs` (the heat map of a scan).

mod axes;
mod campbell;
mod frame;
mod heat;
mod line;
mod polyline;

pub use campbell::{CampbellStyle, Images, campbell_plot};
pub use frame::{Format, format_of, plan};
pub use heat::heat_map;
pub use line::LinePlot;
