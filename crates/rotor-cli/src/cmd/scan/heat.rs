//! The scan's heat map (`--plot`): a column of a 2-D grid as colours.

use super::table::Points;
use crate::plot;
use anyhow::{Result, anyhow, bail};
use rotor_sim::scan::Grid;
use std::path::{Path, PathBuf};

/// The heat map's path, format and column, after checking that it can be
/// drawn: a 2-D grid (two axes of more than one value), one shard, and a
/// column of the analysis.
pub(super) fn heat_plan(
    grid: &Grid,
    columns: &[String],
    plot: Option<&Path>,
    color: Option<&str>,
    shards: usize,
) -> Result<Option<(PathBuf, plot::Format, usize)>> {
    let Some(path) = plot else {
        if color.is_some() {
            bail!("--color: give --plot FILE for the heat map it colors");
        }
        return Ok(None);
    };
    let format = plot::format_of(path, "--plot")?;
    if shards > 1 {
        bail!(
            "--plot with --shard: a shard has part of the grid; draw the heat map with `rotor scan-merge … --plot`"
        );
    }
    let wide = grid.axes.iter().filter(|a| a.values.len() > 1).count();
    if grid.axes.len() != 2 || wide != 2 {
        bail!(
            "--plot: a heat map needs a 2-D grid (exactly two --grid axes of more than one value)"
        );
    }
    for axis in &grid.axes {
        let v = &axis.values;
        let finite = v.iter().all(|x| x.is_finite());
        let up = v.windows(2).all(|w| w[0] < w[1]);
        let down = v.windows(2).all(|w| w[0] > w[1]);
        if !finite || !(up || down) {
            bail!(
                "--plot: the axis {} needs finite values in increasing or decreasing order to \
                 be drawn (the scan's CSV or .npz has every point); drop --plot, or list the values in order",
                axis.name
            );
        }
    }
    let color = color
        .ok_or_else(|| anyhow!("--plot: give --color COLUMN, one of {}", columns.join(", ")))?;
    let c = columns.iter().position(|c| c == color).ok_or_else(|| {
        anyhow!(
            "--color {color}: not a column of this analysis; valid: {}",
            columns.join(", ")
        )
    })?;
    Ok(Some((path.to_path_buf(), format, c)))
}

/// A line of a file as a message shows it: at most 300 characters.
pub(super) fn clipped(line: &str) -> String {
    const MAX: usize = 300;
    match line.char_indices().nth(MAX) {
        Some((at, _)) => format!("{}… ({} bytes in all)", &line[..at], line.len()),
        None => line.to_string(),
    }
}

/// The heat map of a 2-D grid, of the analysis's column `c` of `points`
/// (named `column`): the first axis across, the second up.
pub(super) fn heat_map(
    grid: &Grid,
    column: &str,
    points: &Points,
    c: usize,
    format: plot::Format,
    model: &str,
) -> Result<Vec<u8>> {
    let (x, y) = (&grid.axes[0], &grid.axes[1]);
    let mut z = vec![f64::NAN; x.values.len() * y.values.len()];
    for (i, v) in points.column(0).zip(points.values_of(c)) {
        if let Some(slot) = z.get_mut(i as usize) {
            *slot = v;
        }
    }
    plot::heat_map(
        format!("{model}: {column}"),
        (&x.name, &x.values),
        (&y.name, &y.values),
        &z,
        &column_label(column),
        format,
    )
}

/// A scan column with its unit, for the color bar: frequencies in Hz,
/// growth rates in 1/s; the CMRR is a ratio, a distance is in the model's
/// length unit.
pub(super) fn column_label(column: &str) -> String {
    let unit = if column.starts_with("nu_") || column.ends_with("_hz") {
        "Hz"
    } else if column.starts_with("re_") || column == "max_growth" {
        "1/s"
    } else if column == "cmrr" {
        "ratio"
    } else if column == "regions" {
        "count"
    } else if column.starts_with("dist_") {
        "the model's length unit"
    } else {
        return column.to_string();
    };
    format!("{column} ({unit})")
}
