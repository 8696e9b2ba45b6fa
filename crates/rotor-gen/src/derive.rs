//! The derivation: from the symbolic model to the equilibrium residual, its
//! Jacobian, the five linearized matrices and the reported quantities, each
//! as a CSE tape (docs/physics.md §4).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use symlag::{Id, OpCounts, Tape};

use rotor_model::{ModelInfo, ParamInfo, ReportInfo};

use crate::lower::{SymModel, Val};

/// Time spent in each stage of a compilation.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    /// Parse, validate and lower to symlag.
    pub lower: Duration,
    /// Symbolic differentiation.
    pub derive: Duration,
    /// CSE into tapes.
    pub cse: Duration,
}

/// A model compiled to tapes: what the emitter writes as Rust and what the
/// interpreter runs.
///
/// Every tape takes the inputs `[q_1..q_n, ω_s, p_1..p_m]`.
#[derive(Debug, Clone)]
pub struct CompiledModel {
    /// Names and layout.
    pub meta: ModelInfo,
    /// Outputs: `r` (n), then `∂r/∂q` (n×n, row-major).
    pub residual: Tape,
    /// Outputs: `r` (n) alone (the nodes of `residual` that `r` needs, so
    /// the same values to the bit).
    pub residual_value: Tape,
    /// Outputs: M, A2, C2, A1, B1 (each n×n, row-major), in that order.
    pub matrices: Tape,
    /// Outputs: report values (flat), then their Jacobian (len × n).
    pub report: Tape,
    /// Inputs `[p]` only; outputs: the derived parameter values.
    pub derived: Tape,
    /// Outputs: `∂r/∂p` (n × params, row-major): the residual's sensitivity
    /// to each parameter (the input matrix of force amplitudes).
    pub residual_params: Tape,
    /// Outputs: each damping source's part of B1 (n×n, row-major), in the
    /// order of `meta.damping`; they add up to B1.
    pub damping: Tape,
    /// Outputs: each `kinetic` statement's part of M (n×n, row-major), in
    /// the order of `meta.kinetic`; they add up to M.
    pub kinetic: Tape,
    /// Outputs: each lossy potential's φ·K_el, its loss factor times its
    /// Hessian ∂²U/∂q∂q (n×n, row-major), in the order of `meta.loss`.
    pub loss: Tape,
    /// Inputs `[q, ω_s, p, δq, δp]`; outputs: the directional derivative of
    /// M, A2, C2, A1, B1 (as in `matrices`) along `(δq, δp)`: the first-order
    /// change of each matrix when the coordinates move by `δq` and the
    /// parameters by `δp` (forward mode, one pass over the matrix graph).
    pub matrices_tangent: Tape,
    /// Inputs `[q, q̇, ω_s, p]`; outputs: T, U, L = T − U, D, then the
    /// generalized forces 𝓕_1..𝓕_n (applied forces and −∂D/∂q̇). For checks
    /// (finite differences, energy) and time-domain work, not the hot path.
    pub lagrangian: Tape,
    /// Where the time went.
    pub timings: Timings,
    /// Warnings about the model file (it compiled): suspicious statements.
    pub warnings: Vec<crate::Diag>,
    /// The warnings rendered as a terminal shows them (empty if none).
    pub warnings_text: String,
}

impl CompiledModel {
    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.meta.coordinates.len()
    }

    /// Operation counts of the five-matrix tape.
    pub fn matrix_ops(&self) -> OpCounts {
        self.matrices.counts
    }
}

/// Differentiate and build the tapes.
pub fn derive(m: &SymModel, name: &str, lower_time: Duration) -> CompiledModel {
    let t0 = Instant::now();
    let cx = &m.ctx;
    let q: Vec<Id> = m.coords.iter().map(|c| c.1).collect();
    let u: Vec<Id> = m.rates.iter().map(|c| c.1).collect();
    let n = q.len();
    let zero_rates: HashMap<Id, Id> = u.iter().map(|&r| (r, cx.zero())).collect();
    let mut rest = cx.substitution(&zero_rates);
    let mut at_rest = |e: Id| cx.apply(&mut rest, e);

    let lag = cx.sub(m.kinetic, m.potential);
    // Generalized forces 𝓕_j = Σ F·∂P/∂q_j − ∂D/∂q̇_j.
    let gen_force: Vec<Id> = (0..n)
        .map(|j| {
            let mut terms: Vec<Id> = m.forces.iter().map(|f| f.generalized(cx, q[j])).collect();
            let dd = cx.diff(m.dissipation, u[j]);
            terms.push(cx.neg(dd));
            cx.sum(terms)
        })
        .collect();

    let l0 = at_rest(lag);
    let f0: Vec<Id> = gen_force.iter().map(|&f| at_rest(f)).collect();
    let dl0: Vec<Id> = q.iter().map(|&qj| cx.diff(l0, qj)).collect();
    let resid: Vec<Id> = (0..n).map(|j| cx.add(dl0[j], f0[j])).collect();
    let mut res_out = resid.clone();
    for &rj in &resid {
        for &qk in &q {
            res_out.push(cx.diff(rj, qk));
        }
    }

    let lu: Vec<Id> = u.iter().map(|&uk| cx.diff(lag, uk)).collect();
    let lu0: Vec<Id> = lu.iter().map(|&e| at_rest(e)).collect();
    let mut mm = Vec::with_capacity(n * n);
    let mut a2 = Vec::with_capacity(n * n);
    let mut cmat = Vec::with_capacity(n * n);
    let mut a1 = Vec::with_capacity(n * n);
    let mut b1 = Vec::with_capacity(n * n);
    for j in 0..n {
        for k in 0..n {
            let muu = cx.diff(lu[j], u[k]);
            mm.push(at_rest(muu));
            a2.push(cx.diff(dl0[j], q[k]));
            // C_jk = ∂²L/∂q_j∂q̇_k
            cmat.push(cx.diff(lu0[k], q[j]));
            a1.push(cx.diff(f0[j], q[k]));
            let bf = cx.diff(gen_force[j], u[k]);
            b1.push(at_rest(bf));
        }
    }
    let c2: Vec<Id> = (0..n)
        .flat_map(|j| (0..n).map(move |k| (j, k)))
        .map(|(j, k)| cx.sub(cmat[j * n + k], cmat[k * n + j]))
        .collect();
    let mut mat_out = mm;
    mat_out.extend(a2);
    mat_out.extend(c2);
    mat_out.extend(a1);
    mat_out.extend(b1);

    let mut rep_vals = Vec::new();
    let mut rep_meta = Vec::new();
    for (name, v) in &m.reports {
        match v {
            Val::S(s) => {
                rep_vals.push(at_rest(*s));
                rep_meta.push(ReportInfo {
                    name: name.clone(),
                    dim: 1,
                });
            }
            Val::V(v) => {
                rep_vals.extend(v.0.iter().map(|&c| at_rest(c)));
                rep_meta.push(ReportInfo {
                    name: name.clone(),
                    dim: 3,
                });
            }
            Val::M(_) => {}
        }
    }
    let mut rep_out = rep_vals.clone();
    for &r in &rep_vals {
        for &qk in &q {
            rep_out.push(cx.diff(r, qk));
        }
    }
    let derive_time = t0.elapsed();

    let t1 = Instant::now();
    let mut inputs = q.clone();
    inputs.push(m.spin.1);
    inputs.extend(m.params.iter().map(|p| p.sym));
    let pinputs: Vec<Id> = m.params.iter().map(|p| p.sym).collect();
    let derived_out: Vec<Id> = m.derived.iter().map(|d| d.1).collect();
    // Lowering guarantees every symbol is a coordinate, rate, spin or
    // parameter, and rates are gone at rest, so tapes always build.
    let build = |ins: &[Id], outs: &[Id]| {
        Tape::build(cx, ins, outs).unwrap_or_else(|e| panic!("rotor-gen internal error: {e}"))
    };
    let residual = build(&inputs, &res_out);
    let residual_value = build(&inputs, &resid);
    let rp_out: Vec<Id> = resid
        .iter()
        .flat_map(|&rj| m.params.iter().map(move |p| (rj, p.sym)))
        .map(|(rj, ps)| cx.diff(rj, ps))
        .collect();
    let residual_params = build(&inputs, &rp_out);
    let matrices = build(&inputs, &mat_out);
    let report = build(&inputs, &rep_out);
    let derived = build(&pinputs, &derived_out);
    let mut full_inputs = q.clone();
    full_inputs.extend(&u);
    full_inputs.push(m.spin.1);
    full_inputs.extend(m.params.iter().map(|p| p.sym));
    let mut lag_out = vec![m.kinetic, m.potential, lag, m.dissipation];
    lag_out.extend(&gen_force);
    let lagrangian = build(&full_inputs, &lag_out);
    // Built last, so that the nodes above keep their order in the arena.
    let (damping_names, damping_out) = damping_parts(m, &mut at_rest);
    let damping = build(&inputs, &damping_out);
    let (kinetic_names, kinetic_out) = mass_parts(m, &mut at_rest);
    let kinetic = build(&inputs, &kinetic_out);
    let loss_out = loss_parts(m);
    let loss = build(&inputs, &loss_out);
    let (tangent_inputs, tangent_out) = matrices_tangent(m, &inputs, &mat_out);
    let matrices_tangent = build(&tangent_inputs, &tangent_out);
    let input_names = input_params(m);
    let cse_time = t1.elapsed();

    CompiledModel {
        meta: ModelInfo {
            name: name.to_string(),
            title: m.title.clone(),
            coordinates: m.coords.iter().map(|c| c.0.clone()).collect(),
            rates: m.rates.iter().map(|c| c.0.clone()).collect(),
            spin: m.spin.0.clone(),
            params: m
                .params
                .iter()
                .map(|p| ParamInfo {
                    name: p.name.clone(),
                    default: p.default,
                    unit: p.unit.clone(),
                    range: p.range,
                })
                .collect(),
            derived: m
                .derived
                .iter()
                .map(|d| (d.0.clone(), d.2.clone()))
                .collect(),
            initial_guess: m.start.clone(),
            coordinate_ranges: m.coord_ranges.clone(),
            reports: rep_meta,
            inputs: input_names,
            active: damping_names
                .iter()
                .filter(|d| m.forces.iter().any(|f| f.active && &f.name == *d))
                .cloned()
                .collect(),
            damping: damping_names,
            kinetic: kinetic_names,
            loss: m.loss_terms.iter().map(|l| l.0.clone()).collect(),
            frame: m.frame,
            units: m.units,
        },
        residual,
        residual_value,
        matrices,
        report,
        derived,
        residual_params,
        damping,
        kinetic,
        loss,
        matrices_tangent,
        lagrangian,
        timings: Timings {
            lower: lower_time,
            derive: derive_time,
            cse: cse_time,
        },
        warnings: m.warnings.clone(),
        warnings_text: String::new(),
    }
}

/// The inputs `[q, ω_s, p, δq, δp]` and outputs of the `matrices_tangent`
/// tape: the tangent of every matrix entry when each coordinate `q_j` moves
/// by the new symbol `δq_j` and each parameter `p_k` by `δp_k`.
fn matrices_tangent(m: &SymModel, inputs: &[Id], mat_out: &[Id]) -> (Vec<Id>, Vec<Id>) {
    let cx = &m.ctx;
    // Names no model file can write (`#` is not an identifier character).
    let dq: Vec<Id> = m
        .coords
        .iter()
        .map(|c| cx.symbol(&format!("#d{}", c.0)))
        .collect();
    let dp: Vec<Id> = m
        .params
        .iter()
        .map(|p| cx.symbol(&format!("#d{}", p.name)))
        .collect();
    let seeds: HashMap<Id, Id> = m
        .coords
        .iter()
        .map(|c| c.1)
        .zip(dq.iter().copied())
        .chain(m.params.iter().map(|p| p.sym).zip(dp.iter().copied()))
        .collect();
    let mut ins = inputs.to_vec();
    ins.extend(&dq);
    ins.extend(&dp);
    (ins, cx.tangent(mat_out, &seeds))
}

/// Each damping source's part of B1 at rest: `∂𝓕_j/∂q̇_k` of the forces that
/// depend on the rates, and `−∂²D/∂q̇_j∂q̇_k` of each dissipation term. A source
/// whose part is identically zero is left out.
fn damping_parts(m: &SymModel, at_rest: &mut impl FnMut(Id) -> Id) -> (Vec<String>, Vec<Id>) {
    let cx = &m.ctx;
    let q: Vec<Id> = m.coords.iter().map(|c| c.1).collect();
    let u: Vec<Id> = m.rates.iter().map(|c| c.1).collect();
    let n = q.len();
    let mut names = Vec::new();
    let mut out = Vec::new();
    let mut keep = |name: &str, part: Vec<Id>, out: &mut Vec<Id>| {
        if part.iter().any(|&e| cx.as_const(e) != Some(0.0)) {
            names.push(name.to_string());
            out.extend(part);
        }
    };
    for f in &m.forces {
        let force_j: Vec<Id> = q.iter().map(|&qj| f.generalized(cx, qj)).collect();
        let part = (0..n * n)
            .map(|jk| at_rest(cx.diff(force_j[jk / n], u[jk % n])))
            .collect();
        keep(&f.name, part, &mut out);
    }
    for (name, d) in &m.dissipation_terms {
        let part = rate_hessian(cx, *d, &u)
            .into_iter()
            .map(|e| at_rest(cx.neg(e)))
            .collect();
        keep(name, part, &mut out);
    }
    (names, out)
}

/// Each lossy potential's loss factor times its Hessian, `φ ∂²U/∂q_j∂q_k`
/// (n×n each, row-major), in file order.
fn loss_parts(m: &SymModel) -> Vec<Id> {
    let cx = &m.ctx;
    m.loss_terms
        .iter()
        .flat_map(|(_, hess, phi)| hess.iter().map(move |&h| cx.mul(*phi, h)))
        .collect()
}

/// `∂²e/∂q̇_j∂q̇_k` (n×n, row-major) for the rates `u`, differentiated only
/// by the rates that `e` contains (the others give zeros without a walk):
/// a statement about one body of a large model costs its own size, not
/// the model's squared.
fn rate_hessian(cx: &symlag::Ctx, e: Id, u: &[Id]) -> Vec<Id> {
    let n = u.len();
    let symbols = cx.symbols_in(e);
    let present: Vec<usize> = (0..n).filter(|&j| symbols.contains(&u[j])).collect();
    let mut out = vec![cx.zero(); n * n];
    for &j in &present {
        let ej = cx.diff(e, u[j]);
        for &k in &present {
            out[j * n + k] = cx.diff(ej, u[k]);
        }
    }
    out
}

/// The parameters that are force amplitudes: each appears in some `force`
/// value, linearly with a coefficient free of the rates, and in nothing else
/// (energies, dissipation, points of application, reports). The linearized
/// system then has them as inputs with B = ∂𝓕/∂p and no feedthrough.
pub fn input_params(m: &SymModel) -> Vec<String> {
    let cx = &m.ctx;
    let rates: Vec<Id> = m.rates.iter().map(|c| c.1).collect();
    let mut elsewhere = vec![m.kinetic, m.potential, m.dissipation];
    elsewhere.extend(m.forces.iter().flat_map(|f| f.points()));
    for (_, v) in &m.reports {
        match v {
            Val::S(s) => elsewhere.push(*s),
            Val::V(v) => elsewhere.extend(v.0),
            Val::M(_) => {}
        }
    }
    // The symbols of the energies, points and reports, and of the force
    // values, each found once (a model may have thousands of parameters).
    let symbols = |es: &mut dyn Iterator<Item = Id>| -> std::collections::HashSet<Id> {
        es.flat_map(|e| cx.symbols_in(e)).collect()
    };
    let in_elsewhere = symbols(&mut elsewhere.iter().copied());
    let in_values = symbols(&mut m.forces.iter().flat_map(|f| f.values()));
    m.params
        .iter()
        .filter(|p| {
            let values = || m.forces.iter().flat_map(|f| f.values());
            !in_elsewhere.contains(&p.sym)
                && in_values.contains(&p.sym)
                && values().all(|c| {
                    let dc = cx.diff(c, p.sym);
                    cx.as_const(cx.diff(dc, p.sym)) == Some(0.0)
                        && !rates.iter().any(|&r| cx.depends_on_exact(dc, r))
                })
        })
        .map(|p| p.name.clone())
        .collect()
}

/// Each `kinetic` statement's part of the mass matrix at rest,
/// `∂²T_t/∂q̇_j∂q̇_k`. A statement without one (linear in the rates, as a
/// Coriolis coupling) is left out.
fn mass_parts(m: &SymModel, at_rest: &mut impl FnMut(Id) -> Id) -> (Vec<String>, Vec<Id>) {
    let cx = &m.ctx;
    let u: Vec<Id> = m.rates.iter().map(|c| c.1).collect();
    let mut names = Vec::new();
    let mut out = Vec::new();
    for (name, t) in &m.kinetic_terms {
        let part: Vec<Id> = rate_hessian(cx, *t, &u)
            .into_iter()
            .map(&mut *at_rest)
            .collect();
        if part.iter().any(|&e| cx.as_const(e) != Some(0.0)) {
            names.push(name.clone());
            out.extend(part);
        }
    }
    (names, out)
}
