//! Pass 3 of the lowering: the energies, dissipation, forces, derived
//! parameters and reports, in file order, each checked for what it may
//! depend on; a lossy potential's Hessian and viscous equivalent.

use symlag::Id;

use crate::diag::Diag;
use crate::syntax::{Expr, Stmt, StmtKind};

use super::messages::{
    describe_stmt, dissipation_without_rates, kinetic_without_rates, potential_with_rate,
    report_with_rate,
};
use super::{ForceDecl, Lower, Val};

/// What pass 3 finds: the model's terms, forces, derived parameters and
/// reports, each in file order.
#[derive(Default)]
pub(super) struct Terms {
    /// The `kinetic` statements: name, expression.
    pub(super) kinetic: Vec<(String, Id)>,
    /// The `potential` terms.
    pub(super) potential: Vec<Id>,
    /// The `dissipation` statements and the viscous equivalents of lossy
    /// potentials: name, expression.
    pub(super) dissipation: Vec<(String, Id)>,
    /// The lossy potentials: name, Hessian, loss factor.
    pub(super) lossy: Vec<(String, Vec<Id>, Id)>,
    pub(super) forces: Vec<ForceDecl>,
    /// Derived parameters: name, value, formula text.
    pub(super) derived: Vec<(String, Id, String)>,
    pub(super) reports: Vec<(String, Val)>,
    pub(super) warnings: Vec<Diag>,
}

impl Lower<'_> {
    /// Pass 3: everything, in file order; a definition is lowered where it
    /// is first used (this order fixes the arena's node order, and so the
    /// generated code). `forbidden_in_derived` are the symbols a derived
    /// parameter may not depend on, with their names.
    pub(super) fn terms(&mut self, forbidden_in_derived: &[(Id, String)]) -> Terms {
        let mut t = Terms::default();
        let stmts = self.stmts;
        for (i, s) in stmts.iter().enumerate() {
            match &s.kind {
                StmtKind::Derived(e) => self.derived(i, s, e, forbidden_in_derived, &mut t),
                StmtKind::Let(_) if self.stmt_value(i, None).is_none() => self.ensure_reported(s),
                StmtKind::Kinetic(e) | StmtKind::Potential(e, _) | StmtKind::Dissipation(e) => {
                    self.energy(i, s, e, &mut t);
                }
                StmtKind::Force { parts, active } => self.force(s, parts, *active, &mut t),
                StmtKind::Report(value) => self.report(i, s, value.as_ref(), &mut t),
                _ => {}
            }
        }
        t
    }

    /// `derived NAME = e`, statement `i`: a function of the parameters
    /// only, else E0109.
    fn derived(&mut self, i: usize, s: &Stmt, e: &Expr, forbidden: &[(Id, String)], t: &mut Terms) {
        let name = s.name.text.as_str();
        match self.stmt_value(i, None) {
            Some(Val::S(v)) => {
                if let Some((_, dep)) = forbidden
                    .iter()
                    .find(|(sym, _)| self.cx.depends_on_exact(v, *sym))
                {
                    self.diags.push(
                        Diag::error("E0109", format!("derived parameter `{name}` depends on `{dep}`"), e.span, "not a function of parameters only")
                            .with_help("derived parameters are computed from parameters; use `let` for expressions in the coordinates or the spin"),
                    );
                } else {
                    t.derived.push((
                        name.to_string(),
                        v,
                        self.src[e.span.start..e.span.end].to_string(),
                    ));
                }
            }
            _ => self.ensure_reported(s),
        }
    }

    /// A `kinetic`, `potential` or `dissipation` term, statement `i` of
    /// value `e`.
    fn energy(&mut self, i: usize, s: &Stmt, e: &Expr, t: &mut Terms) {
        let name = s.name.text.as_str();
        let Some(Val::S(v)) = self.stmt_value(i, None) else {
            self.ensure_reported(s);
            return;
        };
        let rate = self
            .rate_syms
            .iter()
            .find(|&&r| self.cx.depends_on_exact(v, r))
            .copied();
        match &s.kind {
            StmtKind::Kinetic(_) => {
                if rate.is_none() && !self.rate_syms.is_empty() {
                    t.warnings.push(kinetic_without_rates(name, e.span));
                }
                t.kinetic.push((name.to_string(), v))
            }
            StmtKind::Potential(_, loss) => match rate {
                Some(r) => {
                    let rn = self.cx.symbol_name(r).unwrap_or_default();
                    self.diags.push(potential_with_rate(name, &rn, e.span));
                }
                None => self.potential(name, v, loss.as_ref(), t),
            },
            _ if rate.is_none() => t.warnings.push(dissipation_without_rates(name, e.span)),
            _ => t.dissipation.push((name.to_string(), v)),
        }
    }

    /// The potential term `name` of value `v`, with its loss factor `loss`
    /// if it has one.
    fn potential(&mut self, name: &str, v: Id, loss: Option<&Expr>, t: &mut Terms) {
        t.potential.push(v);
        if let Some(l) = loss {
            if let Some(phi) = self.loss_factor(name, l) {
                // Its viscous equivalent at f = ν_s, a dissipation term of
                // its own name (docs/physics.md §3).
                let hess = self.hessian(v);
                let d = self.viscous_equivalent(&hess, phi);
                t.dissipation.push((name.to_string(), d));
                t.lossy.push((name.to_string(), hess, phi));
            }
        }
    }

    /// `force NAME at POINT = FORCE, …`: each point a position (E0110 if it
    /// depends on a rate); the force is kept only if every part lowered.
    fn force(&mut self, s: &Stmt, parts: &[(Expr, Expr)], active: bool, t: &mut Terms) {
        let name = s.name.text.as_str();
        let mut lowered = Vec::with_capacity(parts.len());
        for (at, value) in parts {
            let p = self.vector(at, &format!("the point of application of `{name}`"));
            let f = self.vector(value, &describe_stmt(s));
            let (Some(p), Some(f)) = (p, f) else {
                self.ensure_reported(s);
                continue;
            };
            if let Some(r) = self
                .rate_syms
                .iter()
                .find(|&&r| p.0.iter().any(|&c| self.cx.depends_on_exact(c, r)))
            {
                let rn = self.cx.symbol_name(*r).unwrap_or_default();
                self.diags.push(
                    Diag::error(
                        "E0110",
                        format!("the point of force `{name}` depends on the rate `{rn}`"),
                        at.span,
                        format!("depends on `{rn}`"),
                    )
                    .with_help(
                        "the point of application is a position: a function of the coordinates only",
                    ),
                );
                continue;
            }
            lowered.push((p, f));
        }
        if lowered.len() == parts.len() {
            t.forces.push(ForceDecl {
                name: name.to_string(),
                parts: lowered,
                active,
            });
        }
    }

    /// `report NAME [= value]`, statement `i`: a scalar or a vector of the
    /// coordinates (E0111 for a matrix, E0118 if it depends on a rate).
    fn report(&mut self, i: usize, s: &Stmt, value: Option<&Expr>, t: &mut Terms) {
        let name = s.name.text.as_str();
        let (v, span) = match value {
            Some(e) => (self.stmt_value(i, None), e.span),
            None => (self.name_value(name, s.name.span), s.name.span),
        };
        match v {
            Some(Val::M(_)) => self.diags.push(
                Diag::error(
                    "E0111",
                    format!("cannot report `{name}`: it is a matrix"),
                    span,
                    "this is a matrix",
                )
                .with_help("report scalars or vectors, e.g. a column of the matrix: M*[1, 0, 0]"),
            ),
            Some(v) => {
                let comps: Vec<Id> = match &v {
                    Val::S(x) => vec![*x],
                    Val::V(x) => x.0.to_vec(),
                    Val::M(_) => Vec::new(),
                };
                let rate = self
                    .rate_syms
                    .iter()
                    .find(|&&r| comps.iter().any(|&c| self.cx.depends_on_exact(c, r)))
                    .copied();
                match rate {
                    Some(r) => {
                        let rn = self.cx.symbol_name(r).unwrap_or_default();
                        self.diags.push(report_with_rate(name, &rn, span));
                    }
                    None => t.reports.push((name.to_string(), v)),
                }
            }
            None => self.ensure_reported(s),
        }
    }
}

impl Lower<'_> {
    /// The loss factor `l` of the potential `name` (`loss EXPR`): a scalar
    /// of the parameters only; anything else is error E0121.
    pub(super) fn loss_factor(&mut self, name: &str, l: &Expr) -> Option<Id> {
        let phi = self.scalar(l, &format!("the loss factor of `{name}`"))?;
        let moving = self
            .coords
            .iter()
            .flat_map(|&(q, u)| [q, u])
            .chain(self.spin_sym)
            .find(|&x| self.cx.depends_on_exact(phi, x));
        if let Some(x) = moving {
            let xn = self.cx.symbol_name(x).unwrap_or_default();
            self.diags.push(
                Diag::error(
                    "E0121",
                    format!("the loss factor of `{name}` depends on `{xn}`"),
                    l.span,
                    format!("depends on `{xn}`"),
                )
                .with_help(
                    "a loss factor is a material constant: an expression of parameters only \
                     (e.g. `loss 1/Q`)",
                ),
            );
            return None;
        }
        Some(phi)
    }

    /// `∂²u/∂q_j∂q_k` over the coordinates (n×n, row-major).
    pub(super) fn hessian(&self, u: Id) -> Vec<Id> {
        let cx = &self.cx;
        let q: Vec<Id> = self.coords.iter().map(|c| c.0).collect();
        let grad: Vec<Id> = q.iter().map(|&qj| cx.diff(u, qj)).collect();
        grad.iter()
            .flat_map(|&g| q.iter().map(move |&qk| cx.diff(g, qk)))
            .collect()
    }

    /// The viscous equivalent at f = ν_s of a loss factor `phi` on a
    /// potential of Hessian `hess` (`Lower::hessian`):
    /// `D = ½ φ/|ω_s| q̇ᵀ (∂²u/∂q∂q) q̇` (0 at rest).
    pub(super) fn viscous_equivalent(&self, hess: &[Id], phi: Id) -> Id {
        let cx = &self.cx;
        let n = self.coords.len();
        let mut terms = Vec::new();
        for (jk, &h) in hess.iter().enumerate() {
            if cx.as_const(h) != Some(0.0) {
                let (uj, uk) = (self.coords[jk / n].1, self.coords[jk % n].1);
                terms.push(cx.mul(h, cx.mul(uj, uk)));
            }
        }
        let quad = cx.sum(terms);
        let w = self.spin_sym.unwrap_or_else(|| cx.constant(0.0));
        let inv = cx.recip0(cx.sqrt(cx.mul(w, w)));
        cx.mul(cx.mul(cx.constant(0.5), cx.mul(inv, phi)), quad)
    }
}
