//! The derived quantities as expressions, for reading them (`rotor
//! symbolic`): the energies, the residual, the five matrices, the input
//! matrix and the report Jacobian, each defined exactly as [`crate::derive`]
//! builds its tapes (a test of the root package holds every printed entry
//! to the generated numbers).

use std::collections::HashMap;

use symlag::Id;

use crate::derive::{Derivation, jacobian, rest_state};
use crate::lower::SymModel;

/// Which quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum What {
    /// The Lagrangian T − U (with the rates).
    L,
    /// The kinetic energy (with the rates).
    T,
    /// The potential energy.
    U,
    /// The equilibrium residual r = ∂L/∂q + 𝓕 at q̇ = 0 (n × 1).
    Residual,
    /// M = ∂²L/∂q̇∂q̇ at q̇ = 0.
    M,
    /// A2 = ∂²L/∂q∂q at q̇ = 0.
    A2,
    /// C2 = C − Cᵀ with C_jk = ∂²L/∂q_j∂q̇_k at q̇ = 0.
    C2,
    /// A1 = ∂𝓕/∂q at q̇ = 0.
    A1,
    /// B1 = ∂𝓕/∂q̇ at q̇ = 0.
    B1,
    /// B = ∂𝓕/∂u for the input parameters u, at q̇ = 0 (n × inputs).
    B,
    /// C = ∂(reports)/∂q at q̇ = 0 (report components × n).
    C,
}

/// A quantity as a matrix of expressions.
#[derive(Debug, Clone)]
pub struct Quantity {
    /// Row labels (empty for a scalar).
    pub rows: Vec<String>,
    /// Column labels (empty for a scalar or a column).
    pub cols: Vec<String>,
    /// The entries, row-major (`max(rows, 1) × max(cols, 1)`).
    pub entries: Vec<Id>,
}

/// `∂e/∂p` through the named definitions of [`SymModel::named`] (a name's
/// value may depend on `p`).
fn total_diff(m: &SymModel, e: Id, p: Id, memo: &mut HashMap<Id, Id>) -> Id {
    let cx = &m.ctx;
    let mut d = cx.diff(e, p);
    for &(_, s, v) in &m.named {
        if cx.depends_on(e, s) {
            let dv = match memo.get(&s) {
                Some(&dv) => dv,
                None => {
                    let dv = total_diff(m, v, p, memo);
                    memo.insert(s, dv);
                    dv
                }
            };
            let de = cx.diff(e, s);
            d = cx.add(d, cx.mul(de, dv));
        }
    }
    d
}

/// The quantity `what` of `m`. `inputs` names the input parameters (for
/// [`What::B`]; see [`crate::derive::input_params`]).
pub fn quantity(m: &SymModel, what: What, inputs: &[String]) -> Quantity {
    let cx = &m.ctx;
    let rest = rest_state(m);
    let mut d = Derivation::new(m, &rest);
    let q = d.q.clone();
    let qn: Vec<String> = m.coords.iter().map(|c| c.0.clone()).collect();
    let n = q.len();
    let scalar = |e: Id| Quantity {
        rows: Vec::new(),
        cols: Vec::new(),
        entries: vec![e],
    };
    let square = |entries: Vec<Id>| Quantity {
        rows: qn.clone(),
        cols: qn.clone(),
        entries,
    };
    let pairs = || (0..n).flat_map(|j| (0..n).map(move |k| (j, k)));
    match what {
        What::L => scalar(d.lagrangian()),
        What::T => scalar(m.kinetic),
        What::U => scalar(m.potential),
        What::Residual => {
            let l0 = d.at_rest(d.lagrangian());
            let entries = (0..n)
                .map(|j| {
                    let f0 = d.at_rest(d.generalized_force(j));
                    let dl0 = d.lagrangian_gradient(l0, j);
                    d.residual(dl0, f0)
                })
                .collect();
            Quantity {
                rows: qn.clone(),
                cols: Vec::new(),
                entries,
            }
        }
        What::M => {
            let lag = d.lagrangian();
            let lu: Vec<Id> = (0..n).map(|k| d.momentum(lag, k)).collect();
            square(pairs().map(|(j, k)| d.mass(lu[j], k)).collect())
        }
        What::A2 => {
            let l0 = d.at_rest(d.lagrangian());
            let dl0: Vec<Id> = (0..n).map(|j| d.lagrangian_gradient(l0, j)).collect();
            square(pairs().map(|(j, k)| d.stiffness(dl0[j], k)).collect())
        }
        What::C2 => {
            let lag = d.lagrangian();
            let lu0: Vec<Id> = (0..n).map(|k| d.at_rest(d.momentum(lag, k))).collect();
            let c = |j: usize, k: usize| d.coriolis(lu0[k], j);
            square(
                pairs()
                    .map(|(j, k)| d.gyroscopic(c(j, k), c(k, j)))
                    .collect(),
            )
        }
        What::A1 => {
            let f0: Vec<Id> = (0..n).map(|j| d.at_rest(d.generalized_force(j))).collect();
            square(pairs().map(|(j, k)| d.force_stiffness(f0[j], k)).collect())
        }
        What::B1 => {
            let f: Vec<Id> = (0..n).map(|j| d.generalized_force(j)).collect();
            square(pairs().map(|(j, k)| d.damping(f[j], k)).collect())
        }
        What::B => {
            let f0: Vec<Id> = (0..n).map(|j| d.at_rest(d.generalized_force(j))).collect();
            let syms: Vec<Id> = inputs.iter().map(|p| cx.symbol(p)).collect();
            let mut entries = Vec::with_capacity(n * syms.len());
            for &fj in &f0 {
                for &p in &syms {
                    let mut dm = HashMap::new();
                    entries.push(total_diff(m, fj, p, &mut dm));
                }
            }
            Quantity {
                rows: qn.clone(),
                cols: inputs.to_vec(),
                entries,
            }
        }
        What::C => {
            let mut rows = Vec::new();
            let mut vals = Vec::new();
            for (name, v) in d.reports() {
                if v.len() == 1 {
                    rows.push(name.to_string());
                } else {
                    rows.extend(["x", "y", "z"].iter().map(|c| format!("{name}.{c}")));
                }
                vals.extend(v);
            }
            Quantity {
                rows,
                cols: qn.clone(),
                entries: jacobian(cx, &vals, &q),
            }
        }
    }
}
