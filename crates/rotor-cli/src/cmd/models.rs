//! `rotor models`: the bundled models with their coordinates, parameters
//! (default, valid range and unit), inputs, damping sources, outputs (reports) and derived
//! parameters.

use std::io::{self, Write};

use anyhow::{Result, anyhow};
use rotor_sim::{ModelInfo, Num};

use crate::report::{Report, Request, emit};

/// The bundled models' descriptions, in the registry's order.
pub struct ModelList {
    /// Each model's name and description.
    pub models: Vec<(&'static str, ModelInfo)>,
}

pub fn run() -> Result<()> {
    emit(&model_list()?, Request::stdout(false))
}

/// The bundled models.
pub fn model_list() -> Result<ModelList> {
    let models = crate::registry::names()
        .into_iter()
        .map(|name| {
            let m = crate::registry::model(name)
                .ok_or_else(|| anyhow!("bundled model {name} vanished"))?;
            Ok((name, m.info().clone()))
        })
        .collect::<Result<_>>()?;
    Ok(ModelList { models })
}

impl Report for ModelList {
    fn text(&self, out: &mut dyn Write) -> io::Result<()> {
        for (name, i) in &self.models {
            describe(out, name, i)?;
        }
        Ok(())
    }
}

/// One model's entry: its frame, coordinates, parameters (default, valid
/// range, unit, in aligned columns), inputs, damping, outputs and derived
/// parameters.
fn describe(out: &mut dyn Write, name: &str, i: &ModelInfo) -> io::Result<()> {
    writeln!(out, "{name}: {}", i.title)?;
    writeln!(out, "  frame:       {}", frame_and_units(i))?;
    writeln!(out, "  coordinates: {}", i.coordinates.join(", "))?;
    writeln!(out, "  parameters (default, valid range, unit):")?;
    let defaults: Vec<String> = i
        .params
        .iter()
        .map(|p| Num(p.default).to_string())
        .collect();
    let ranges: Vec<String> = i
        .params
        .iter()
        .map(|p| {
            p.range
                .as_ref()
                .map_or("any".to_string(), |r| r.to_string())
        })
        .collect();
    let wn = i.params.iter().map(|p| p.name.len()).max().unwrap_or(0);
    let wd = defaults.iter().map(String::len).max().unwrap_or(0);
    let wr = ranges.iter().map(String::len).max().unwrap_or(0);
    for ((p, d), r) in i.params.iter().zip(&defaults).zip(&ranges) {
        let unit = if p.unit.is_empty() {
            "-"
        } else {
            p.unit.as_str()
        };
        let line = format!("    {:<wn$} = {d:<wd$}  {r:<wr$}  {unit}", p.name);
        writeln!(out, "{}", line.trim_end())?;
    }
    writeln!(out, "  inputs:      {}", list_or_none(&i.inputs))?;
    writeln!(out, "  damping:     {}", damping_list(i))?;
    let reports: Vec<String> = i.reports.iter().map(|r| r.name.clone()).collect();
    writeln!(out, "  outputs:     {}", list_or_none(&reports))?;
    if !i.derived.is_empty() {
        let ds: Vec<String> = i
            .derived
            .iter()
            .map(|(n, f)| format!("{n} = {f}"))
            .collect();
        writeln!(out, "  derived:     {}", ds.join("; "))?;
    }
    Ok(())
}

/// The frame a model is written in and its unit system, as `rotor models`
/// and `rotor check` print them: `rotating; units cgs (k_B = 1.380649e-16 erg/K)`.
pub fn frame_and_units(i: &rotor_sim::ModelInfo) -> String {
    let units = match i.units {
        Some(u) => format!("units {u} (k_B = {} {}/K)", Num(u.boltzmann()), u.energy()),
        None => "no units declared (`rotor noise` needs a `units` line)".to_string(),
    };
    format!("{}; {units}", i.frame)
}

/// The damping sources, the active forces marked: `F_NR, F_ctl (active), D_R`.
pub fn damping_list(i: &rotor_sim::ModelInfo) -> String {
    let names: Vec<String> = i
        .damping
        .iter()
        .map(|d| {
            if i.is_active(d) {
                format!("{d} (active)")
            } else {
                d.clone()
            }
        })
        .collect();
    list_or_none(&names)
}

/// A comma-separated list, or `none`.
pub fn list_or_none(names: &[String]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}
