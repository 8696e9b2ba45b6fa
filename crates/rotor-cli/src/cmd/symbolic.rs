//! `rotor symbolic`: a derived quantity (an energy, the residual, one of
//! the linearized matrices, B or C) as closed-form expressions, in the
//! model-file syntax or as LaTeX.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow, bail};
use clap::{Args, ValueEnum};
use rotor_gen::lower::SymModel;
use rotor_gen::symbolic::{What, quantity};
use serde_json::{Map, Value, json};
use symlag::{Form, Id, latex_symbol};

use crate::load::ModelArgs;
use crate::report::{Report, Request, emit};

/// The quantity to print.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WhatArg {
    /// The Lagrangian T − U (with the rates)
    #[value(name = "L")]
    L,
    /// The kinetic energy (with the rates)
    #[value(name = "T")]
    T,
    /// The potential energy
    #[value(name = "U")]
    U,
    /// The equilibrium residual ∂L/∂q + 𝓕 at q̇ = 0 (n × 1)
    #[value(name = "residual")]
    Residual,
    /// Mass matrix ∂²L/∂q̇∂q̇
    #[value(name = "M")]
    M,
    /// Stiffness part ∂²L/∂q∂q
    #[value(name = "A2")]
    A2,
    /// Gyroscopic part C − Cᵀ, C_jk = ∂²L/∂q_j∂q̇_k
    #[value(name = "C2")]
    C2,
    /// Circulatory part ∂𝓕/∂q
    #[value(name = "A1")]
    A1,
    /// Damping part ∂𝓕/∂q̇
    #[value(name = "B1")]
    B1,
    /// Input matrix ∂𝓕/∂u of the input parameters (n × inputs)
    #[value(name = "B")]
    B,
    /// Output matrix: the reports' Jacobian ∂(report)/∂q
    #[value(name = "C")]
    C,
}

impl WhatArg {
    fn what(self) -> What {
        match self {
            WhatArg::L => What::L,
            WhatArg::T => What::T,
            WhatArg::U => What::U,
            WhatArg::Residual => What::Residual,
            WhatArg::M => What::M,
            WhatArg::A2 => What::A2,
            WhatArg::C2 => What::C2,
            WhatArg::A1 => What::A1,
            WhatArg::B1 => What::B1,
            WhatArg::B => What::B,
            WhatArg::C => What::C,
        }
    }

    fn name(self) -> &'static str {
        match self {
            WhatArg::L => "L",
            WhatArg::T => "T",
            WhatArg::U => "U",
            WhatArg::Residual => "residual",
            WhatArg::M => "M",
            WhatArg::A2 => "A2",
            WhatArg::C2 => "C2",
            WhatArg::A1 => "A1",
            WhatArg::B1 => "B1",
            WhatArg::B => "B",
            WhatArg::C => "C",
        }
    }

    fn latex(self) -> &'static str {
        match self {
            WhatArg::Residual => "r",
            WhatArg::A2 => "A_{2}",
            WhatArg::C2 => "C_{2}",
            WhatArg::A1 => "A_{1}",
            WhatArg::B1 => "B_{1}",
            other => other.name(),
        }
    }
}

/// How the entries are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// The model-file expression syntax (entries paste back into the model file)
    Infix,
    /// LaTeX, a pmatrix for a matrix
    Latex,
}

#[derive(Debug, Args)]
pub struct SymbolicArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The quantity. The matrices, the residual, B and C are taken at
    /// q̇ = 0, as the linearization does; L, T and U keep the rates.
    #[arg(long, value_enum, value_name = "WHAT")]
    pub what: WhatArg,
    /// Substitute a number for a coordinate, a rate, the spin or a
    /// parameter (repeatable), e.g. `--at x=0 --at w=10`; `--set`
    /// substitutes parameters the same way. Parameter values are checked
    /// against their declared ranges; every name not given stays a symbol.
    #[arg(long, value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub at: Vec<String>,
    /// Set every coordinate to 0 (the rest state; meaningful for
    /// coordinates that are regular there, as the tilt models' x, y).
    #[arg(long)]
    pub at_rest: bool,
    /// Write the model's named definitions (scalar `let`s and `derived`
    /// parameters of the parameters alone, e.g. I_xi) out in the
    /// parameters instead of by name.
    #[arg(long)]
    pub expand: bool,
    /// How entries are written.
    #[arg(long, value_enum, default_value = "infix")]
    pub format: Format,
    /// Print one JSON object {"model", "what", "at", "rows", "columns",
    /// "entries", "definitions"}; entries (rows of strings) and definitions
    /// are in the model-file syntax (with --format latex, "latex" has the
    /// entries as LaTeX). A failed run prints {"error": MESSAGE} and exits
    /// nonzero
    #[arg(long)]
    pub json: bool,
}

/// The model's source file and name.
fn source_of(m: &ModelArgs) -> Result<(PathBuf, String)> {
    match &m.model_file {
        Some(p) => {
            let name = p
                .file_stem()
                .map_or_else(|| "model".to_string(), |s| s.to_string_lossy().into_owned());
            Ok((p.clone(), name))
        }
        None => {
            let names = crate::registry::names();
            if !names.contains(&m.model.as_str()) {
                bail!(
                    "--model {}: no such bundled model; valid: {} (or --model-file PATH for any model file)",
                    m.model,
                    names.join(", ")
                );
            }
            let p = Path::new(crate::registry::sources()).join(format!("{}.rotor", m.model));
            Ok((p, m.model.clone()))
        }
    }
}

fn read_source(path: &Path) -> Result<String> {
    let bytes = rotor_gen::read_model_file(path)
        .map_err(|e| anyhow!("cannot read {}: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|_| anyhow!("{} is not UTF-8 text", path.display()))
}

/// A value of `--at`/`--set`: a decimal number, or `inf`/`-inf`.
fn number(opt: &str, s: &str, value: &str) -> Result<f64> {
    crate::load::parse_number(value).map_err(|why| anyhow!("{opt} {s}: {why}"))
}

/// The substituted values by symbol, and by name in the order given.
type Substitutions = (HashMap<Id, f64>, Vec<(String, f64)>);

/// The substitutions of `--at-rest`, `--at` and `--set`, by symbol, with
/// their names and values in the order given.
fn substitutions(a: &SymbolicArgs, m: &SymModel) -> Result<Substitutions> {
    let mut subs = HashMap::new();
    let mut shown = Vec::new();
    if a.at_rest {
        for (name, s) in &m.coords {
            subs.insert(*s, 0.0);
            shown.push((name.clone(), 0.0));
        }
    }
    let params: Vec<&str> = m.params.iter().map(|p| p.name.as_str()).collect();
    let mut symbols: Vec<&str> = m.coords.iter().map(|c| c.0.as_str()).collect();
    symbols.extend(m.rates.iter().map(|c| c.0.as_str()));
    symbols.push(m.spin.0.as_str());
    symbols.extend(&params);
    let given =
        a.at.iter()
            .map(|s| ("--at", s))
            .chain(a.model.set.iter().map(|s| ("--set", s)));
    let mut seen: HashMap<String, String> = HashMap::new();
    for (opt, s) in given {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| anyhow!("{opt} {s}: expected NAME=VALUE, e.g. {opt} eps=0"))?;
        let (name, value) = (name.trim(), value.trim());
        let valid = if opt == "--set" { &params } else { &symbols };
        if !valid.contains(&name) {
            if let Some(d) = m.named.iter().find(|d| d.0 == name) {
                let formula = m.ctx.simplify(d.2, &[]).to_infix();
                bail!(
                    "{opt} {s}: `{name}` is defined by the model ({name} = {formula}); set the parameters it is computed from"
                );
            }
            let what = if opt == "--set" {
                "a parameter"
            } else {
                "a coordinate, rate, spin or parameter"
            };
            bail!(
                "{opt} {s}: `{name}` is not {what} of {}; valid: {}",
                a.model
                    .model_file
                    .as_ref()
                    .map_or_else(|| a.model.model.clone(), |p| p.display().to_string()),
                valid.join(", ")
            );
        }
        if let Some(prev) = seen.get(name) {
            bail!("{opt} {s}: `{name}` is already given ({prev})");
        }
        if a.at_rest && m.coords.iter().any(|c| c.0 == name) {
            bail!("{opt} {s}: --at-rest sets every coordinate to 0 already; drop one of them");
        }
        let v = number(opt, s, value)?;
        if let Some(p) = m.params.iter().find(|p| p.name == name) {
            if let Some(r) = p.range.filter(|r| !r.contains(v)) {
                bail!("{opt} {s}: {name} = {v} is outside its valid range {r}");
            }
        }
        seen.insert(name.to_string(), format!("{opt} {s}"));
        subs.insert(m.ctx.symbol(name), v);
        shown.push((name.to_string(), v));
    }
    Ok((subs, shown))
}

/// The simplified closed form of a quantity.
pub struct Printed {
    /// The rows' names (coordinates, reports' components; none for a scalar).
    pub rows: Vec<String>,
    /// The columns' names (none for a vector or a scalar).
    pub cols: Vec<String>,
    /// The entries, row by row.
    pub entries: Vec<Form>,
    /// The named definitions the entries use (dependencies first).
    pub definitions: Vec<(String, Form)>,
}

/// A quantity of a model in closed form, at the values substituted.
pub struct SymbolicReport {
    /// The model's name.
    pub model: String,
    /// The quantity.
    pub what: WhatArg,
    /// How the entries are written.
    pub format: Format,
    /// The values substituted, by name, in the order given.
    pub shown: Vec<(String, f64)>,
    /// The closed form.
    pub printed: Printed,
}

/// The most a printed closed form may hold (numbers, symbols and
/// operations, entries and definitions each): a few megabytes of text.
const MAX_FORM_NODES: usize = 500_000;

/// The most operations the entries may have written out as trees before
/// they are simplified (the GGG models' A2 has about 14 000).
const MAX_TREE_OPS: u64 = 20_000_000;

fn compute(
    a: &SymbolicArgs,
    m: &SymModel,
    source: &str,
    file: &str,
) -> Result<(Printed, Vec<(String, f64)>)> {
    let cx = &m.ctx;
    let inputs = if a.what == WhatArg::B {
        // The inputs as the compiled model has them (the plain lowering,
        // where definitions are written out).
        let plain = rotor_gen::lower_str(file, source, false)
            .map_err(|e| anyhow!("{}", e.render().trim_end()))?;
        rotor_gen::derive::input_params(&plain)
    } else {
        Vec::new()
    };
    let (subs, shown) = substitutions(a, m)?;
    let q = quantity(m, a.what.what(), &inputs);
    // The substitution: the numbers, and every named definition whose value
    // they change (or all of them, with --expand) by its value.
    let mut map: HashMap<Id, Id> = subs.iter().map(|(&s, &v)| (s, cx.constant(v))).collect();
    let mut memo = HashMap::new();
    for &(_, s, v) in &m.named {
        let nv = cx.subs_many(&[v], &map, &mut memo)[0];
        if a.expand || nv != v {
            map.insert(s, nv);
            memo.clear();
        }
    }
    let entries = cx.subs_many(&q.entries, &map, &mut memo);
    // Collect terms by the powers of the spin, as the physics is read.
    let collect = [m.spin.1];
    let too_large = || {
        anyhow!(
            "--what {}: the closed form is too large to print (more than {MAX_FORM_NODES} \
             numbers, symbols and operations); substitute values to make it smaller: --at-rest \
             or --at COORD=VALUE for the coordinates, --set NAME=VALUE for parameters",
            a.what.name()
        )
    };
    // Written out as trees the entries are what the printed form expands
    // from: far past the budget, the simplifier would work long to no end.
    if cx.tree_op_count(&entries) > MAX_TREE_OPS {
        return Err(too_large());
    }
    let forms = cx
        .simplify_many_within(&entries, &collect, MAX_FORM_NODES)
        .ok_or_else(too_large)?;
    // The definitions used, directly or through another one.
    let mut used: Vec<bool> = m
        .named
        .iter()
        .map(|d| !map.contains_key(&d.1) && entries.iter().any(|&e| cx.depends_on(e, d.1)))
        .collect();
    for i in (0..m.named.len()).rev() {
        if used[i] {
            let value = m.named[i].2;
            for (j, u) in used.iter_mut().enumerate().take(i) {
                if !map.contains_key(&m.named[j].1) && cx.depends_on(value, m.named[j].1) {
                    *u = true;
                }
            }
        }
    }
    let kept: Vec<&(String, Id, Id)> = m
        .named
        .iter()
        .zip(&used)
        .filter(|(_, u)| **u)
        .map(|(d, _)| d)
        .collect();
    let values: Vec<Id> = kept.iter().map(|d| d.2).collect();
    let definitions = cx
        .simplify_many_within(&values, &collect, MAX_FORM_NODES)
        .ok_or_else(too_large)?
        .into_iter()
        .zip(&kept)
        .map(|(f, d)| (d.0.clone(), f))
        .collect();
    Ok((
        Printed {
            rows: q.rows,
            cols: q.cols,
            entries: forms,
            definitions,
        },
        shown,
    ))
}

pub fn run(a: SymbolicArgs) -> Result<()> {
    emit(&symbolic(&a)?, Request::stdout(a.json))
}

/// What `run` prints, as text (the JSON object with `--json`).
pub fn render(a: &SymbolicArgs) -> Result<String> {
    let r = symbolic(a)?;
    if a.json {
        return Ok(format!("{}\n", serde_json::to_string_pretty(&r.json())?));
    }
    let mut out = Vec::new();
    r.text(&mut out)?;
    Ok(String::from_utf8(out)?)
}

/// The quantity `--what` of the model, simplified, or why it cannot be
/// printed.
pub fn symbolic(a: &SymbolicArgs) -> Result<SymbolicReport> {
    let (path, name) = source_of(&a.model)?;
    let source = read_source(&path)?;
    let file = path.display().to_string();
    let m = rotor_gen::lower_str(&file, &source, true)
        .map_err(|e| anyhow!("{}", e.render().trim_end()))?;
    let (p, shown) = compute(a, &m, &source, &file)?;
    let r = SymbolicReport {
        model: name,
        what: a.what,
        format: a.format,
        shown,
        printed: p,
    };
    let (p, name) = (&r.printed, &r.model);
    if p.entries.is_empty() {
        let why = match a.what {
            WhatArg::B => {
                "has no inputs (parameters that enter only `force` values, linearly), so B has no columns"
            }
            WhatArg::C => "reports nothing, so C has no rows",
            _ => "gives no entries for it",
        };
        bail!("--what {}: model {name} {why}", a.what.name());
    }
    // An infinite constant prints as 1e999, which no model file reads.
    let infinite = p
        .entries
        .iter()
        .position(|f| !f.constants_finite())
        .map(|i| r.label(i))
        .or_else(|| {
            p.definitions
                .iter()
                .any(|(_, f)| !f.constants_finite())
                .then(|| "a definition".to_string())
        });
    if let Some(what) = infinite {
        bail!(
            "--what {}: {what} of model {name} holds an infinite or undefined constant at the \
             values given ({}); a closed form needs finite values there",
            a.what.name(),
            shown_values(&r.shown)
        );
    }
    Ok(r)
}

impl SymbolicReport {
    /// The entry `i`'s name: `A2[x, y]`, `residual[x]` or the quantity's.
    fn label(&self, i: usize) -> String {
        let p = &self.printed;
        let ncols = p.cols.len().max(1);
        let w = self.what.name();
        match (p.rows.get(i / ncols), p.cols.get(i % ncols)) {
            (Some(r), Some(c)) => format!("{w}[{r}, {c}]"),
            (Some(r), None) => format!("{w}[{r}]"),
            _ => w.to_string(),
        }
    }

    /// The entries written by `f`, row by row.
    fn rows_of(&self, f: &dyn Fn(&Form) -> String) -> Vec<Vec<String>> {
        let p = &self.printed;
        p.entries
            .chunks(p.cols.len().max(1))
            .map(|r| r.iter().map(f).collect())
            .collect()
    }
}

impl Report for SymbolicReport {
    fn json(&self) -> Value {
        let p = &self.printed;
        let mut at = Map::new();
        let mut nonfinite = Map::new();
        for (k, v) in &self.shown {
            if v.is_finite() {
                at.insert(k.clone(), json!(v));
            } else {
                at.insert(k.clone(), Value::Null);
                nonfinite.insert(k.clone(), json!(if *v > 0.0 { "inf" } else { "-inf" }));
            }
        }
        let defs: Map<String, Value> = p
            .definitions
            .iter()
            .map(|(n, f)| (n.clone(), json!(f.to_infix())))
            .collect();
        let mut obj = json!({
            "model": self.model, "what": self.what.name(), "at": at, "nonfinite": nonfinite,
            "rows": p.rows, "columns": p.cols,
            "entries": self.rows_of(&|f| f.to_infix()), "definitions": defs,
        });
        if self.format == Format::Latex {
            obj["latex"] = json!(self.rows_of(&|f| f.to_latex()));
        }
        obj
    }

    fn text(&self, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        let p = &self.printed;
        let at = if self.shown.is_empty() {
            String::new()
        } else {
            format!(" at {}", shown_values(&self.shown))
        };
        let name = &self.model;
        match self.format {
            Format::Infix => {
                writeln!(out, "{} of {name}{at}:", self.what.name())?;
                for (i, f) in p.entries.iter().enumerate() {
                    writeln!(out, "  {} = {}", self.label(i), f.to_infix())?;
                }
                if !p.definitions.is_empty() {
                    writeln!(out, "where")?;
                    for (n, f) in &p.definitions {
                        writeln!(out, "  {n} = {}", f.to_infix())?;
                    }
                }
                Ok(())
            }
            Format::Latex => write_latex(out, self.what, p, &format!("{name}{at}")),
        }
    }
}

/// The LaTeX form of `p`, the quantity `what` of `of` (the model and the
/// values substituted), into `out`.
fn write_latex(
    out: &mut dyn std::io::Write,
    what: WhatArg,
    p: &Printed,
    of: &str,
) -> std::io::Result<()> {
    writeln!(out, "% {} of {of}", what.name())?;
    let body: Vec<Vec<String>> = p
        .entries
        .chunks(p.cols.len().max(1))
        .map(|r| r.iter().map(Form::to_latex).collect())
        .collect();
    if p.rows.is_empty() {
        writeln!(out, "{} = {}", what.latex(), body[0][0])?;
    } else {
        if !p.cols.is_empty() {
            let cols: Vec<String> = p.cols.iter().map(|c| latex_symbol(c)).collect();
            writeln!(out, "% columns: {}", cols.join(", "))?;
        }
        let rows: Vec<String> = p.rows.iter().map(|c| latex_symbol(c)).collect();
        writeln!(out, "% rows: {}", rows.join(", "))?;
        writeln!(out, "{} = \\begin{{pmatrix}}", what.latex())?;
        let lines: Vec<String> = body
            .iter()
            .map(|r| format!("  {}", r.join(" & ")))
            .collect();
        writeln!(out, "{}", lines.join(" \\\\\n"))?;
        writeln!(out, "\\end{{pmatrix}}")?;
    }
    if !p.definitions.is_empty() {
        writeln!(out, "% where")?;
        for (n, f) in &p.definitions {
            writeln!(out, "{} = {}", latex_symbol(n), f.to_latex())?;
        }
    }
    Ok(())
}

/// `name = value, …` of the substituted values, or `none`.
fn shown_values(shown: &[(String, f64)]) -> String {
    if shown.is_empty() {
        return "none substituted".to_string();
    }
    let v: Vec<String> = shown
        .iter()
        .map(|(k, v)| format!("{k} = {}", rotor_sim::Num(*v)))
        .collect();
    v.join(", ")
}
