//! `rotor models`: the bundled models with their coordinates and parameters.

use std::fmt::Write as _;

use anyhow::{Result, anyhow};

pub fn run() -> Result<()> {
    let mut out = String::new();
    for name in rotor::bundled_names() {
        let m =
            rotor::bundled_model(name).ok_or_else(|| anyhow!("bundled model {name} vanished"))?;
        let i = m.info();
        let _ = writeln!(out, "{name}: {}", i.title);
        let _ = writeln!(out, "  coordinates: {}", i.coordinates.join(", "));
        let ps: Vec<String> = i
            .params
            .iter()
            .map(|p| format!("{}={}", p.name, p.default))
            .collect();
        let _ = writeln!(out, "  parameters:  {}", ps.join(" "));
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
