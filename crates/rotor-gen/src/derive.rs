//! The derivation: from the symbolic model to the equilibrium residual, its
//! Jacobian, the five linearized matrices and the reported quantities, each
//! as a CSE tape (docs/physics.md §4).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use symlag::{Id, OpCounts, Substitution, Tape};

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

/// The substitution q̇ = 0, the rest state at which the residual and the
/// matrices are taken: every rate to zero (see [`Derivation::new`]).
pub fn rest_state(m: &SymModel) -> HashMap<Id, Id> {
    let cx = &m.ctx;
    m.rates.iter().map(|c| (c.1, cx.zero())).collect()
}

/// The Jacobian `∂y_i/∂x_k` (rows of `ys`, columns of `xs`, row-major).
pub fn jacobian(cx: &symlag::Ctx, ys: &[Id], xs: &[Id]) -> Vec<Id> {
    ys.iter()
        .flat_map(|&y| xs.iter().map(move |&x| cx.diff(y, x)))
        .collect()
}

/// The quantities of the derivation (docs/physics.md §4), each defined
/// here once: the tapes ([`derive()`]) and `rotor symbolic`
/// ([`crate::symbolic`]) are built from them. An entry is a function of
/// the intermediate it is differentiated from, so that each caller builds
/// the entries in an order of its own: the order of construction fixes the
/// arena's node order, and with it the generated code and the printed
/// forms.
pub struct Derivation<'m> {
    m: &'m SymModel,
    /// The coordinates' symbols `q`.
    pub q: Vec<Id>,
    /// The rates' symbols `q̇`.
    pub u: Vec<Id>,
    rest: Substitution<'m>,
}

impl<'m> Derivation<'m> {
    /// The derivation of `m`, at the rest state `rest` ([`rest_state`]).
    pub fn new(m: &'m SymModel, rest: &'m HashMap<Id, Id>) -> Self {
        Derivation {
            m,
            q: m.coords.iter().map(|c| c.1).collect(),
            u: m.rates.iter().map(|c| c.1).collect(),
            rest: m.ctx.substitution(rest),
        }
    }

    /// `e` at rest (q̇ = 0).
    pub fn at_rest(&mut self, e: Id) -> Id {
        self.m.ctx.apply(&mut self.rest, e)
    }

    /// L = T − U.
    pub fn lagrangian(&self) -> Id {
        self.m.ctx.sub(self.m.kinetic, self.m.potential)
    }

    /// The generalized force `𝓕_j = Σ F·∂P/∂q_j − ∂D/∂q̇_j`: the applied
    /// forces through their lever arms, and the dissipation.
    pub fn generalized_force(&self, j: usize) -> Id {
        let (m, cx) = (self.m, &self.m.ctx);
        let mut terms: Vec<Id> = m
            .forces
            .iter()
            .map(|f| f.generalized(cx, self.q[j]))
            .collect();
        let dd = cx.diff(m.dissipation, self.u[j]);
        terms.push(cx.neg(dd));
        cx.sum(terms)
    }

    /// `∂L₀/∂q_j` of the Lagrangian at rest `l0`.
    pub fn lagrangian_gradient(&self, l0: Id, j: usize) -> Id {
        self.m.ctx.diff(l0, self.q[j])
    }

    /// The equilibrium residual `r_j = ∂L₀/∂q_j + 𝓕₀_j`, from `dl0_j`
    /// ([`Self::lagrangian_gradient`]) and the generalized force at rest.
    pub fn residual(&self, dl0_j: Id, f0_j: Id) -> Id {
        self.m.ctx.add(dl0_j, f0_j)
    }

    /// The momentum `∂L/∂q̇_j` of the Lagrangian `lag`.
    pub fn momentum(&self, lag: Id, j: usize) -> Id {
        self.m.ctx.diff(lag, self.u[j])
    }

    /// `M_jk = ∂²L/∂q̇_j∂q̇_k` at rest, from the momentum `lu_j`.
    pub fn mass(&mut self, lu_j: Id, k: usize) -> Id {
        let muu = self.m.ctx.diff(lu_j, self.u[k]);
        self.at_rest(muu)
    }

    /// `A2_jk = ∂²L₀/∂q_j∂q_k`, from `dl0_j` ([`Self::lagrangian_gradient`]).
    pub fn stiffness(&self, dl0_j: Id, k: usize) -> Id {
        self.m.ctx.diff(dl0_j, self.q[k])
    }

    /// `C_jk = ∂²L/∂q_j∂q̇_k` at rest, from the momentum at rest `lu0_k`.
    pub fn coriolis(&self, lu0_k: Id, j: usize) -> Id {
        self.m.ctx.diff(lu0_k, self.q[j])
    }

    /// `C2_jk = C_jk − C_kj` ([`Self::coriolis`]).
    pub fn gyroscopic(&self, c_jk: Id, c_kj: Id) -> Id {
        self.m.ctx.sub(c_jk, c_kj)
    }

    /// `A1_jk = ∂𝓕₀_j/∂q_k`, from the generalized force at rest `f0_j`.
    pub fn force_stiffness(&self, f0_j: Id, k: usize) -> Id {
        self.m.ctx.diff(f0_j, self.q[k])
    }

    /// `B1_jk = ∂𝓕_j/∂q̇_k` at rest, from the generalized force `f_j`.
    pub fn damping(&mut self, f_j: Id, k: usize) -> Id {
        let bf = self.m.ctx.diff(f_j, self.u[k]);
        self.at_rest(bf)
    }

    /// Each scalar or vector report at rest: its name and its components
    /// (one, or three), in file order.
    pub fn reports(&mut self) -> Vec<(&'m str, Vec<Id>)> {
        let m = self.m;
        let mut out = Vec::new();
        for (name, v) in &m.reports {
            let vals = match v {
                Val::S(s) => vec![self.at_rest(*s)],
                Val::V(v) => v.0.iter().map(|&c| self.at_rest(c)).collect(),
                Val::M(_) => continue,
            };
            out.push((name.as_str(), vals));
        }
        out
    }

    /// Each damping source's part of B1 at rest: `∂𝓕_j/∂q̇_k` of the forces
    /// that depend on the rates, and `−∂²D/∂q̇_j∂q̇_k` of each dissipation
    /// term. A source whose part is identically zero is left out.
    fn damping_parts(&mut self) -> (Vec<String>, Vec<Id>) {
        let m = self.m;
        let cx = &m.ctx;
        let (q, u) = (self.q.clone(), self.u.clone());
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
                .map(|jk| self.at_rest(cx.diff(force_j[jk / n], u[jk % n])))
                .collect();
            keep(&f.name, part, &mut out);
        }
        for (name, d) in &m.dissipation_terms {
            let part = rate_hessian(cx, *d, &u)
                .into_iter()
                .map(|e| self.at_rest(cx.neg(e)))
                .collect();
            keep(name, part, &mut out);
        }
        (names, out)
    }

    /// Each `kinetic` statement's part of the mass matrix at rest,
    /// `∂²T_t/∂q̇_j∂q̇_k`. A statement without one (linear in the rates, as a
    /// Coriolis coupling) is left out.
    fn mass_parts(&mut self) -> (Vec<String>, Vec<Id>) {
        let m = self.m;
        let cx = &m.ctx;
        let u = self.u.clone();
        let mut names = Vec::new();
        let mut out = Vec::new();
        for (name, t) in &m.kinetic_terms {
            let part: Vec<Id> = rate_hessian(cx, *t, &u)
                .into_iter()
                .map(|e| self.at_rest(e))
                .collect();
            if part.iter().any(|&e| cx.as_const(e) != Some(0.0)) {
                names.push(name.clone());
                out.extend(part);
            }
        }
        (names, out)
    }
}

/// Differentiate and build the tapes.
pub fn derive(m: &SymModel, name: &str, lower_time: Duration) -> CompiledModel {
    let t0 = Instant::now();
    let cx = &m.ctx;
    let rest = rest_state(m);
    let mut d = Derivation::new(m, &rest);
    let (q, u) = (d.q.clone(), d.u.clone());
    let n = q.len();

    let lag = d.lagrangian();
    let gen_force: Vec<Id> = (0..n).map(|j| d.generalized_force(j)).collect();
    let l0 = d.at_rest(lag);
    let f0: Vec<Id> = gen_force.iter().map(|&f| d.at_rest(f)).collect();
    let dl0: Vec<Id> = (0..n).map(|j| d.lagrangian_gradient(l0, j)).collect();
    let resid: Vec<Id> = (0..n).map(|j| d.residual(dl0[j], f0[j])).collect();
    let mut res_out = resid.clone();
    res_out.extend(jacobian(cx, &resid, &q));

    let mat_out = linearized(&mut d, lag, &dl0, &f0, &gen_force);

    let mut rep_vals = Vec::new();
    let mut rep_meta = Vec::new();
    for (name, vals) in d.reports() {
        rep_meta.push(ReportInfo {
            name: name.to_string(),
            dim: vals.len(),
        });
        rep_vals.extend(vals);
    }
    let mut rep_out = rep_vals.clone();
    rep_out.extend(jacobian(cx, &rep_vals, &q));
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
    let residual_params = build(&inputs, &jacobian(cx, &resid, &pinputs));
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
    let (damping_names, damping_out) = d.damping_parts();
    let damping = build(&inputs, &damping_out);
    let (kinetic_names, kinetic_out) = d.mass_parts();
    let kinetic = build(&inputs, &kinetic_out);
    let loss_out = loss_parts(m);
    let loss = build(&inputs, &loss_out);
    let (tangent_inputs, tangent_out) = matrices_tangent(m, &inputs, &mat_out);
    let matrices_tangent = build(&tangent_inputs, &tangent_out);
    let input_names = input_params(m);
    let cse_time = t1.elapsed();

    let parts = Parts {
        reports: rep_meta,
        inputs: input_names,
        damping: damping_names,
        kinetic: kinetic_names,
    };
    CompiledModel {
        meta: model_info(m, name, parts),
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

/// The five matrices M, A2, C2, A1, B1 (each n×n, row-major, in that
/// order), from the Lagrangian `lag`, its gradient at rest `dl0` and the
/// generalized forces `gen_force`, at rest `f0`. Every entry of all five
/// is built in one sweep over (j, k): the arena's order, which the
/// generated code follows.
fn linearized(d: &mut Derivation, lag: Id, dl0: &[Id], f0: &[Id], gen_force: &[Id]) -> Vec<Id> {
    let n = d.q.len();
    let lu: Vec<Id> = (0..n).map(|j| d.momentum(lag, j)).collect();
    let lu0: Vec<Id> = lu.iter().map(|&e| d.at_rest(e)).collect();
    let mut mm = Vec::with_capacity(n * n);
    let mut a2 = Vec::with_capacity(n * n);
    let mut cmat = Vec::with_capacity(n * n);
    let mut a1 = Vec::with_capacity(n * n);
    let mut b1 = Vec::with_capacity(n * n);
    for j in 0..n {
        for (k, &lu0_k) in lu0.iter().enumerate() {
            mm.push(d.mass(lu[j], k));
            a2.push(d.stiffness(dl0[j], k));
            cmat.push(d.coriolis(lu0_k, j));
            a1.push(d.force_stiffness(f0[j], k));
            b1.push(d.damping(gen_force[j], k));
        }
    }
    let c2: Vec<Id> = (0..n)
        .flat_map(|j| (0..n).map(move |k| (j, k)))
        .map(|(j, k)| d.gyroscopic(cmat[j * n + k], cmat[k * n + j]))
        .collect();
    let mut mat_out = mm;
    mat_out.extend(a2);
    mat_out.extend(c2);
    mat_out.extend(a1);
    mat_out.extend(b1);
    mat_out
}

/// What the derivation finds out about a model's layout: its reports, its
/// input parameters, and the damping sources and kinetic statements that
/// have a part.
struct Parts {
    reports: Vec<ReportInfo>,
    inputs: Vec<String>,
    damping: Vec<String>,
    kinetic: Vec<String>,
}

/// The names and layout of the model `m`, called `name`.
fn model_info(m: &SymModel, name: &str, parts: Parts) -> ModelInfo {
    ModelInfo {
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
        reports: parts.reports,
        inputs: parts.inputs,
        active: parts
            .damping
            .iter()
            .filter(|d| m.forces.iter().any(|f| f.active && &f.name == *d))
            .cloned()
            .collect(),
        damping: parts.damping,
        kinetic: parts.kinetic,
        loss: m.loss_terms.iter().map(|l| l.0.clone()).collect(),
        frame: m.frame,
        units: m.units,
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
