//! The derived quantities as expressions, for reading them (`rotor
//! symbolic`): the energies, the residual, the five matrices, the input
//! matrix and the report Jacobian, each defined exactly as [`crate::derive`]
//! builds its tapes (a test of the root package holds every printed entry
//! to the generated numbers).

use std::collections::HashMap;

use symlag::Id;

use crate::lower::{SymModel, Val};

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
    let q: Vec<Id> = m.coords.iter().map(|c| c.1).collect();
    let u: Vec<Id> = m.rates.iter().map(|c| c.1).collect();
    let qn: Vec<String> = m.coords.iter().map(|c| c.0.clone()).collect();
    let n = q.len();
    let zero_rates: HashMap<Id, Id> = u.iter().map(|&r| (r, cx.zero())).collect();
    let mut rest = cx.substitution(&zero_rates);
    let mut at_rest = |e: Id| cx.apply(&mut rest, e);
    let lag = || cx.sub(m.kinetic, m.potential);
    // 𝓕_j = Σ F·∂P/∂q_j − ∂D/∂q̇_j
    let gen_force = |j: usize| {
        let mut terms: Vec<Id> = m.forces.iter().map(|f| f.generalized(cx, q[j])).collect();
        terms.push(cx.neg(cx.diff(m.dissipation, u[j])));
        cx.sum(terms)
    };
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
        What::L => scalar(lag()),
        What::T => scalar(m.kinetic),
        What::U => scalar(m.potential),
        What::Residual => {
            let l0 = at_rest(lag());
            let entries = (0..n)
                .map(|j| {
                    let f0 = at_rest(gen_force(j));
                    cx.add(cx.diff(l0, q[j]), f0)
                })
                .collect();
            Quantity {
                rows: qn.clone(),
                cols: Vec::new(),
                entries,
            }
        }
        What::M => {
            let lag = lag();
            let lu: Vec<Id> = u.iter().map(|&uk| cx.diff(lag, uk)).collect();
            square(
                pairs()
                    .map(|(j, k)| at_rest(cx.diff(lu[j], u[k])))
                    .collect(),
            )
        }
        What::A2 => {
            let l0 = at_rest(lag());
            let dl0: Vec<Id> = q.iter().map(|&qj| cx.diff(l0, qj)).collect();
            square(pairs().map(|(j, k)| cx.diff(dl0[j], q[k])).collect())
        }
        What::C2 => {
            let lag = lag();
            let lu0: Vec<Id> = u.iter().map(|&uk| at_rest(cx.diff(lag, uk))).collect();
            // C_jk = ∂²L/∂q_j∂q̇_k
            let c = |j: usize, k: usize| cx.diff(lu0[k], q[j]);
            square(pairs().map(|(j, k)| cx.sub(c(j, k), c(k, j))).collect())
        }
        What::A1 => {
            let f0: Vec<Id> = (0..n).map(|j| at_rest(gen_force(j))).collect();
            square(pairs().map(|(j, k)| cx.diff(f0[j], q[k])).collect())
        }
        What::B1 => {
            let f: Vec<Id> = (0..n).map(gen_force).collect();
            square(pairs().map(|(j, k)| at_rest(cx.diff(f[j], u[k]))).collect())
        }
        What::B => {
            let f0: Vec<Id> = (0..n).map(|j| at_rest(gen_force(j))).collect();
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
            for (name, v) in &m.reports {
                match v {
                    Val::S(s) => {
                        rows.push(name.clone());
                        vals.push(at_rest(*s));
                    }
                    Val::V(v) => {
                        for (c, &e) in ["x", "y", "z"].iter().zip(&v.0) {
                            rows.push(format!("{name}.{c}"));
                            vals.push(at_rest(e));
                        }
                    }
                    Val::M(_) => {}
                }
            }
            let entries = vals
                .iter()
                .flat_map(|&r| q.iter().map(move |&qk| (r, qk)))
                .map(|(r, qk)| cx.diff(r, qk))
                .collect();
            Quantity {
                rows,
                cols: qn.clone(),
                entries,
            }
        }
    }
}
