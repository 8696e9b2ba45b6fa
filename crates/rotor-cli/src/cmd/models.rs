//! `rotor models`: the bundled models with their coordinates, parameters
//! (default, valid range and unit), inputs, damping sources, outputs (reports) and derived
//! parameters.

use std::fmt::Write as _;

use anyhow::{Result, anyhow};
use rotor_sim::Num;

pub fn run() -> Result<()> {
    let mut out = String::new();
    for name in crate::registry::names() {
        let m =
            crate::registry::model(name).ok_or_else(|| anyhow!("bundled model {name} vanished"))?;
        let i = m.info();
        let _ = writeln!(out, "{name}: {}", i.title);
        let _ = writeln!(out, "  frame:       {}", frame_and_units(i));
        let _ = writeln!(out, "  coordinates: {}", i.coordinates.join(", "));
        let _ = writeln!(out, "  parameters (default, valid range, unit):");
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
            let _ = writeln!(out, "{}", line.trim_end());
        }
        let _ = writeln!(out, "  inputs:      {}", list_or_none(&i.inputs));
        let _ = writeln!(out, "  damping:     {}", damping_list(i));
        let reports: Vec<String> = i.reports.iter().map(|r| r.name.clone()).collect();
        let _ = writeln!(out, "  outputs:     {}", list_or_none(&reports));
        if !i.derived.is_empty() {
            let ds: Vec<String> = i
                .derived
                .iter()
                .map(|(n, f)| format!("{n} = {f}"))
                .collect();
            let _ = writeln!(out, "  derived:     {}", ds.join("; "));
        }
    }
    print!("{out}");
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
