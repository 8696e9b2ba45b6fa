//! The grid of a scan: its axes as given (`--grid`, `--log`), their values,
//! the shard of it a run computes, and the limits on its size.

use super::form::encode;
use super::{CELL_BYTES, INDEX_BYTES, MAX_CSV, MAX_GRID, REASON_BYTES, ScanArgs};
use crate::forced::plain;
use crate::load::{Loaded, param_index, parse_number};
use anyhow::{Result, anyhow, bail};
use rotor_sim::Num;
use rotor_sim::scan::{Axis, Grid};
use std::fmt::Write as _;

/// One grid axis before its values are made (a range is its ends and
/// count), so that the whole grid's size is checked before anything is
/// allocated.
#[derive(Debug, Clone)]
pub(super) struct AxisSpec {
    /// The parameter's index in the model (in a definition line read back:
    /// the axis's position).
    pub(super) param: usize,
    pub(super) name: String,
    pub(super) values: Values,
}

#[derive(Debug, Clone)]
pub(super) enum Values {
    /// `FROM:TO:COUNT`, ends included (`log`: equally spaced in log).
    Range {
        from: f64,
        to: f64,
        count: usize,
        log: bool,
    },
    /// `V1,V2,…`.
    List(Vec<f64>),
}

impl AxisSpec {
    pub(super) fn count(&self) -> usize {
        match &self.values {
            Values::Range { count, .. } => *count,
            Values::List(v) => v.len(),
        }
    }

    pub(super) fn is_log(&self) -> bool {
        matches!(self.values, Values::Range { log: true, .. })
    }

    /// The axis with its values.
    pub(super) fn axis(&self) -> Result<Axis> {
        match &self.values {
            &Values::Range {
                from,
                to,
                count,
                log,
            } => Axis::range(self.param, &self.name, from, to, count, log)
                .map_err(|e| anyhow!("{}", plain(&e))),
            Values::List(values) => Ok(Axis {
                param: self.param,
                name: self.name.clone(),
                values: values.clone(),
            }),
        }
    }

    /// As the definition line writes it: `NAME=FROM:TO:COUNT` or
    /// `NAME=V1,V2,…`, the name encoded and the numbers as the CSV writes
    /// them (the same `f64` read back).
    pub(super) fn canonical(&self) -> String {
        let mut s = encode(&self.name);
        s.push('=');
        match &self.values {
            Values::Range {
                from, to, count, ..
            } => {
                let _ = write!(s, "{}:{}:{count}", Num(*from), Num(*to));
            }
            Values::List(values) => {
                let values: Vec<String> = values.iter().map(|v| Num(*v).to_string()).collect();
                s.push_str(&values.join(","));
            }
        }
        s
    }
}

/// The number of points of the axes `specs` (the product of their
/// counts), if it is at most [`MAX_GRID`].
pub(super) fn grid_points(specs: &[AxisSpec]) -> Option<usize> {
    specs
        .iter()
        .try_fold(1usize, |n, s| n.checked_mul(s.count()))
        .filter(|&n| n <= MAX_GRID)
}

/// Why a grid of `points` points, each row with `fields` values (the
/// grid's and the analysis's), is refused: its CSV could be larger than
/// [`MAX_CSV`].
pub(super) fn check_cost(points: usize, fields: usize) -> std::result::Result<(), String> {
    // A computed point's values, or a failed point's empty cells and reason.
    let fields_u64 = fields as u64;
    let row = INDEX_BYTES + (CELL_BYTES * fields_u64 + 3).max(fields_u64 + 3 + REASON_BYTES);
    let bytes = (points as u64).saturating_mul(row);
    if bytes > MAX_CSV {
        return Err(format!(
            "the grid's {points} points make a CSV of up to {bytes} bytes ({fields} values a row, \
             up to {row} bytes), more than the {MAX_CSV} bytes (1 GiB) a scan's CSV can have; \
             use fewer points"
        ));
    }
    Ok(())
}

/// One axis from `NAME=FROM:TO:COUNT` or `NAME=V1,V2,…`.
pub(super) fn parse_axis(l: &Loaded, spec: &str, log: &[String]) -> Result<AxisSpec> {
    let info = l.model.info();
    let (name, values) = spec
        .split_once('=')
        .ok_or_else(|| anyhow!("--grid {spec}: expected NAME=FROM:TO:COUNT or NAME=V1,V2,…"))?;
    let name = name.trim();
    let param = param_index(info, name).map_err(|why| anyhow!("--grid {spec}: {why}"))?;
    let number = |s: &str| -> Result<f64> {
        parse_number(s.trim()).map_err(|why| anyhow!("--grid {spec}: {why}"))
    };
    let is_log = log.iter().any(|n| n == name);
    let values = match values.split(':').collect::<Vec<_>>()[..] {
        [from, to, count] => {
            let count: usize = count.trim().parse().map_err(|_| {
                anyhow!(
                    "--grid {spec}: COUNT `{}` is not a whole number",
                    count.trim()
                )
            })?;
            if count > MAX_GRID {
                bail!(
                    "--grid {spec}: COUNT {count} is more than the {MAX_GRID} points a scan takes"
                );
            }
            Values::Range {
                from: number(from)?,
                to: number(to)?,
                count,
                log: is_log,
            }
        }
        [_] => {
            if is_log {
                bail!(
                    "--log {name}: a list of values has no spacing; --log applies to FROM:TO:COUNT"
                );
            }
            if values.split(',').count() > MAX_GRID {
                bail!("--grid {name}=…: more than the {MAX_GRID} points a scan takes");
            }
            Values::List(values.split(',').map(number).collect::<Result<Vec<_>>>()?)
        }
        _ => bail!("--grid {spec}: expected NAME=FROM:TO:COUNT or NAME=V1,V2,…"),
    };
    Ok(AxisSpec {
        param,
        name: name.to_string(),
        values,
    })
}

/// `K/N`.
pub(super) fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || anyhow!("--shard {s}: expected K/N with 1 ≤ K ≤ N, e.g. --shard 3/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The `--grid` axes (with `--log`), each parameter on one axis, before
/// their values are made.
pub(super) fn specs_of_args(a: &ScanArgs, l: &Loaded) -> Result<Vec<AxisSpec>> {
    for (k, name) in a.log.iter().enumerate() {
        if a.log[..k].contains(name) {
            bail!("--log {name}: given twice; give each axis's --log once");
        }
        if !a
            .grid
            .iter()
            .any(|g| g.split('=').next().map(str::trim) == Some(name))
        {
            bail!("--log {name}: no --grid axis of that name");
        }
    }
    let specs = a
        .grid
        .iter()
        .map(|g| parse_axis(l, g, &a.log))
        .collect::<Result<Vec<_>>>()?;
    for (k, axis) in specs.iter().enumerate() {
        if specs[..k].iter().any(|b| b.param == axis.param) {
            bail!(
                "--grid {}: the parameter has two axes; give each parameter one --grid",
                axis.name
            );
        }
    }
    for axis in &specs {
        if let Some(s) = a.model.set_of(&axis.name) {
            bail!(
                "--grid {} and --set {s}: the grid gives {} its values; drop the --set",
                axis.name,
                axis.name
            );
        }
    }
    Ok(specs)
}

/// The grid of the axes `specs` (their size checked), each value checked
/// against its parameter's range; `given` are the `--grid` texts.
pub(super) fn grid_of_specs(specs: &[AxisSpec], given: &[String], l: &Loaded) -> Result<Grid> {
    let info = l.model.info();
    let mut axes = Vec::with_capacity(specs.len());
    for (s, given) in specs.iter().zip(given) {
        let axis = s.axis().map_err(|e| anyhow!("--grid {e}"))?;
        for &v in &axis.values {
            info.check_param(axis.param, v)
                .map_err(|e| anyhow!("--grid {given}: {e}"))?;
        }
        axes.push(axis);
    }
    Ok(Grid { axes })
}
