//! The simplifier: each expression's normal form as a polynomial in atoms,
//! `sin² + cos²`, and the polynomial written back as a [`Form`] with its
//! shared factors pulled out.

use std::collections::{BTreeMap, HashMap};

use super::Form;
use super::poly::{
    MAX_EXPAND_POW, MAX_TERMS, Mono, Poly, degree, mono_mul, mono_pow, split_content,
};
use crate::expr::{Ctx, Id, Node};

/// The simplifier's state: normal forms memoized per node, and each atom's
/// printed form.
struct Simplifier<'c> {
    cx: &'c Ctx,
    memo: HashMap<Id, Poly>,
    atoms: HashMap<Id, Form>,
    /// Each atom's printed size (nodes of its form), known before the
    /// form is built.
    sizes: HashMap<Id, usize>,
    /// The largest printed size an atom may have.
    budget: usize,
    /// An atom exceeded the budget (its form was not built).
    too_large: bool,
    collect: Vec<Id>,
}

impl Simplifier<'_> {
    fn poly(&mut self, e: Id) -> Poly {
        if let Some(p) = self.memo.get(&e) {
            return p.clone();
        }
        let cx = self.cx;
        let p = match cx.node(e) {
            Node::Const(b) => Poly::constant(f64::from_bits(b)),
            Node::Sym(_) => {
                let name = cx.symbol_name(e).unwrap_or_default();
                self.atoms.insert(e, Form::Sym(name));
                self.sizes.insert(e, 1);
                Poly::atom(e, 1)
            }
            Node::Add(a, b) => {
                let (pa, pb) = (self.poly(a), self.poly(b));
                pa.add(&pb)
            }
            Node::Mul(a, b) => {
                let (pa, pb) = (self.poly(a), self.poly(b));
                if pa.0.len() * pb.0.len() > MAX_TERMS {
                    let (ab, bb) = (self.atomize(&pa, 1), self.atomize(&pb, 1));
                    ab.mul(&bb)
                } else {
                    pa.mul(&pb)
                }
            }
            Node::Neg(a) => self.poly(a).scale(-1.0),
            Node::Inv(a) => {
                let pa = self.poly(a);
                self.power(&pa, -1)
            }
            Node::Powi(a, k) => {
                let pa = self.poly(a);
                self.power(&pa, k)
            }
            Node::Powf(a, b) => {
                let (pa, pb) = (self.poly(a), self.poly(b));
                let (ea, eb) = (self.expr_of(&pa), self.expr_of(&pb));
                let id = cx.pow(ea, eb);
                match cx.as_const(id) {
                    Some(c) => Poly::constant(c),
                    None => {
                        let size = 1 + self.poly_size(&pa).saturating_add(self.poly_size(&pb));
                        self.add_atom(id, size, |s| {
                            Form::Powf(Box::new(s.form_of(&pa)), Box::new(s.form_of(&pb)))
                        });
                        Poly::atom(id, 1)
                    }
                }
            }
            Node::Sin(a) => self.call(a, "sin", |cx, x| cx.sin(x)),
            Node::Cos(a) => self.call(a, "cos", |cx, x| cx.cos(x)),
            Node::Sqrt(a) => self.call(a, "sqrt", |cx, x| cx.sqrt(x)),
            Node::Exp(a) => self.call(a, "exp", |cx, x| cx.exp(x)),
            Node::Ln(a) => self.call(a, "ln", |cx, x| cx.ln(x)),
            Node::Recip0(a) => {
                let pa = self.poly(a);
                // recip0(c·x) with c infinite is 0 wherever x is finite:
                // c·x is infinite or NaN there, and recip0 of either is 0.
                if pa.single().is_some_and(|(_, c)| c.is_infinite()) {
                    Poly::default()
                } else {
                    self.call(a, "recip0", |cx, x| cx.recip0(x))
                }
            }
        };
        self.memo.insert(e, p.clone());
        p
    }

    /// `f(a)` with `a` in normal form: folded if the argument is constant,
    /// else an atom.
    fn call(&mut self, a: Id, name: &'static str, f: impl Fn(&Ctx, Id) -> Id) -> Poly {
        let mut pa = self.poly(a);
        pythagoras(self.cx, &mut pa);
        let ea = self.expr_of(&pa);
        let id = f(self.cx, ea);
        if let Some(c) = self.cx.as_const(id) {
            return Poly::constant(c);
        }
        // The constructor may have rewritten the call (sin(−x) → −sin(x),
        // exp(ln x) → x): take its result through the normal form again
        // unless it is still this call.
        match self.cx.node(id) {
            Node::Sin(x)
            | Node::Cos(x)
            | Node::Sqrt(x)
            | Node::Exp(x)
            | Node::Ln(x)
            | Node::Recip0(x)
                if x == ea =>
            {
                let size = 1 + self.poly_size(&pa);
                self.add_atom(id, size, |s| Form::Call(name, Box::new(s.form_of(&pa))));
                Poly::atom(id, 1)
            }
            _ if id == a => {
                // no progress possible: keep it as an atom of the original
                let size = 1 + self.poly_size(&pa);
                self.add_atom(id, size, |s| Form::Call(name, Box::new(s.form_of(&pa))));
                Poly::atom(id, 1)
            }
            _ => self.poly(id),
        }
    }

    /// `p^k`: a monomial's power directly, a small positive power of a sum
    /// expanded, anything else with its monomial content pulled out and the
    /// rest as an atom.
    fn power(&mut self, p: &Poly, k: i32) -> Poly {
        if let Some(c) = p.as_const() {
            return Poly::constant(c.powi(k));
        }
        if let Some((m, c)) = p.single() {
            if let Some(mk) = mono_pow(m, k) {
                let mut out = Poly::default();
                out.add_term(mk, c.powi(k));
                return out;
            }
        }
        if (2..=MAX_EXPAND_POW).contains(&k) && p.0.len().pow(k as u32) <= MAX_TERMS {
            let mut out = p.clone();
            for _ in 1..k {
                out = out.mul(p);
            }
            return out;
        }
        let (c, g, rest) = split_content(p);
        let Some(gk) = mono_pow(&g, k) else {
            return self.atomize(p, k);
        };
        let mut head = Poly::default();
        head.add_term(gk, c.powi(k));
        let tail = self.atomize(&rest, k);
        head.mul(&tail)
    }

    /// `p^k` as one atom (the factor `p` printed in normal form).
    fn atomize(&mut self, p: &Poly, k: i32) -> Poly {
        if let Some((m, c)) = p.single() {
            if c == 1.0 && m.len() == 1 && m[0].1 == 1 {
                return Poly::atom(m[0].0, k);
            }
        }
        let id = self.expr_of(p);
        if !self.atoms.contains_key(&id) {
            let size = self.poly_size(p);
            self.add_atom(id, size, |s| s.form_of(p));
        }
        Poly::atom(id, k)
    }

    /// Record the atom `id` of printed size `size`, its form built by
    /// `form` unless the size is over the budget (then a stand-in, and
    /// `too_large` is set: the result will be refused).
    fn add_atom(&mut self, id: Id, size: usize, form: impl FnOnce(&Self) -> Form) {
        let (f, size) = if size > self.budget {
            self.too_large = true;
            (Form::Sym("…".to_string()), 1)
        } else {
            (form(self), size)
        };
        self.atoms.insert(id, f);
        self.sizes.insert(id, size);
    }

    /// The printed size of a polynomial's form (nodes, about): each
    /// monomial, its coefficient and each factor's atom.
    fn poly_size(&self, p: &Poly) -> usize {
        p.0.keys().fold(1usize, |acc, m| {
            m.iter().fold(acc.saturating_add(2), |a, (x, _)| {
                a.saturating_add(1 + self.sizes.get(x).copied().unwrap_or(1))
            })
        })
    }

    /// The arena expression of a normal form (canonical: the same
    /// polynomial always gives the same id).
    fn expr_of(&self, p: &Poly) -> Id {
        let cx = self.cx;
        let terms: Vec<Id> =
            p.0.iter()
                .map(|(m, &c)| {
                    m.iter().fold(cx.constant(c), |acc, &(x, k)| {
                        let xk = cx.powi(x, k);
                        cx.mul(acc, xk)
                    })
                })
                .collect();
        cx.sum(terms)
    }

    /// The printed form of a polynomial: grouped by the powers of the
    /// collected symbols (if more than one power occurs), each group with
    /// its shared factors pulled out.
    fn form_of(&self, p: &Poly) -> Form {
        if p.0.is_empty() {
            return Form::Num(0.0);
        }
        for &s in &self.collect {
            let mut groups: BTreeMap<i32, Poly> = BTreeMap::new();
            for (m, &c) in &p.0 {
                let k = m.iter().find(|(x, _)| *x == s).map_or(0, |t| t.1);
                let rest: Mono = m.iter().copied().filter(|(x, _)| *x != s).collect();
                groups.entry(k).or_default().add_term(rest, c);
            }
            if groups.len() > 1 {
                let terms = groups
                    .iter()
                    .map(|(&k, g)| {
                        let extra = if k == 0 { Vec::new() } else { vec![(s, k)] };
                        self.factored(g, &extra)
                    })
                    .collect();
                return Form::Sum(lead_positive(terms));
            }
        }
        self.factored(p, &[])
    }

    /// `extra · p` with the shared factors of `p` pulled out.
    fn factored(&self, p: &Poly, extra: &[(Id, i32)]) -> Form {
        let extra: Mono = extra.to_vec();
        if let Some((m, c)) = p.single() {
            return self.mono_form(c, &mono_mul(m, &extra), None);
        }
        let (c, g, rest) = split_content(p);
        let mut terms: Vec<(&Mono, f64)> = rest.0.iter().map(|(m, &c)| (m, c)).collect();
        terms.sort_by(|a, b| degree(b.0).cmp(&degree(a.0)).then_with(|| a.0.cmp(b.0)));
        let sum = Form::Sum(lead_positive(
            terms
                .into_iter()
                .map(|(m, c)| self.mono_form(c, m, None))
                .collect(),
        ));
        let head = mono_mul(&g, &extra);
        if c == 1.0 && head.is_empty() {
            return sum;
        }
        self.mono_form(c, &head, Some(sum))
    }

    fn mono_form(&self, c: f64, m: &Mono, tail: Option<Form>) -> Form {
        let mut factors: Vec<(Form, i32)> = m
            .iter()
            .map(|&(x, k)| {
                let f = self.atoms.get(&x).cloned().unwrap_or(Form::Num(f64::NAN));
                (f, k)
            })
            .collect();
        // symbols first (in arena order), then calls and sums
        let order: Vec<usize> = {
            let mut idx: Vec<usize> = (0..m.len()).collect();
            idx.sort_by_key(|&i| (!matches!(factors[i].0, Form::Sym(_)), m[i].0));
            idx
        };
        factors = order.into_iter().map(|i| factors[i].clone()).collect();
        if let Some(t) = tail {
            factors.push((t, 1));
        }
        if factors.is_empty() {
            return Form::Num(c);
        }
        if c == 1.0 && factors.len() == 1 && factors[0].1 == 1 {
            return factors.remove(0).0;
        }
        Form::Prod { coef: c, factors }
    }
}

/// The terms with the first positive one moved to the front (`1 - x^2`
/// rather than `-x^2 + 1`).
fn lead_positive(mut terms: Vec<Form>) -> Vec<Form> {
    if let Some(i) = terms.iter().position(|t| !t.negative()) {
        let t = terms.remove(i);
        terms.insert(0, t);
    }
    terms
}

/// `c·r·sin(a)^2 + c·r·cos(a)^2 → c·r`, repeated while it applies.
fn pythagoras(cx: &Ctx, p: &mut Poly) {
    loop {
        let mut hit = None;
        'search: for (m, &c) in &p.0 {
            for (i, &(s, k)) in m.iter().enumerate() {
                let Node::Sin(a) = cx.node(s) else { continue };
                if k < 2 {
                    continue;
                }
                let cos = cx.cos(a);
                let mut rest = m.clone();
                if k == 2 {
                    rest.remove(i);
                } else {
                    rest[i].1 = k - 2;
                }
                let partner = mono_mul(&rest, &vec![(cos, 2)]);
                if let Some(&cp) = p.0.get(&partner) {
                    if (cp - c).abs() <= 4.0 * f64::EPSILON * c.abs() {
                        hit = Some((m.clone(), partner, rest, c));
                        break 'search;
                    }
                }
            }
        }
        let Some((m, partner, rest, c)) = hit else {
            return;
        };
        p.0.remove(&m);
        p.0.remove(&partner);
        p.add_term(rest, c);
    }
}

impl Ctx {
    /// The readable normal form of `e` (see the [`simplify`](crate::Form)
    /// module docs); terms are collected by the powers of `collect`'s
    /// symbols, in that order of preference.
    pub fn simplify(&self, e: Id, collect: &[Id]) -> Form {
        self.simplify_many(&[e], collect).remove(0)
    }

    /// [`Ctx::simplify`] of many expressions, sharing the work on common
    /// subexpressions.
    pub fn simplify_many(&self, es: &[Id], collect: &[Id]) -> Vec<Form> {
        self.simplify_many_within(es, collect, usize::MAX)
            .expect("an unbounded simplification fits")
    }

    /// [`Ctx::simplify_many`], or `None` when the forms together would print
    /// more than about `max_nodes` nodes (numbers, symbols, operations):
    /// measured as they are built, so that a form that grows exponentially
    /// (nested calls of calls) is refused before it takes the memory.
    pub fn simplify_many_within(
        &self,
        es: &[Id],
        collect: &[Id],
        max_nodes: usize,
    ) -> Option<Vec<Form>> {
        let mut s = Simplifier {
            cx: self,
            memo: HashMap::new(),
            atoms: HashMap::new(),
            sizes: HashMap::new(),
            budget: max_nodes,
            too_large: false,
            collect: collect.to_vec(),
        };
        let mut total = 0usize;
        let mut out = Vec::with_capacity(es.len());
        for &e in es {
            let mut p = s.poly(e);
            pythagoras(self, &mut p);
            total = total.saturating_add(s.poly_size(&p));
            if s.too_large || total > max_nodes {
                return None;
            }
            out.push(s.form_of(&p));
        }
        Some(out)
    }
}
