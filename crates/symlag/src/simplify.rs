//! A readable normal form for printing: every expression becomes a
//! polynomial (with integer, possibly negative, exponents) in *atoms* —
//! symbols and calls such as `sin(x)` or `sqrt(1 - x^2)` whose arguments are
//! themselves in normal form — and is then written back with its shared
//! factors pulled out.
//!
//! * Constants are folded and like terms collected (products are expanded;
//!   a product or power too large to expand stays a factor).
//! * `sin(a)^2 + cos(a)^2` with equal coefficients becomes `1`.
//! * The shared factors of a sum (the common atoms at their lowest power and
//!   the rational content of the coefficients) are pulled out, and terms
//!   can be collected by the powers of chosen symbols (e.g. a spin rate).
//!
//! The result is a [`Form`], a small tree that prints as infix in the
//! model-file syntax ([`Form::to_infix`]) or as LaTeX ([`Form::to_latex`]).
//! Everything is deterministic: terms are ordered by degree and then by the
//! arena order of their atoms (symbols in the order they were created).

use std::collections::{BTreeMap, HashMap};

use crate::expr::{Ctx, Id, Node};

/// A monomial: atoms with non-zero integer exponents, sorted by atom id.
type Mono = Vec<(Id, i32)>;

/// A sum of monomials with real coefficients (never a zero coefficient).
#[derive(Clone, Debug, Default, PartialEq)]
struct Poly(BTreeMap<Mono, f64>);

/// Products larger than this many terms are not expanded.
const MAX_TERMS: usize = 4096;
/// Positive integer powers of sums are expanded up to this exponent.
const MAX_EXPAND_POW: i32 = 4;

/// An expression in readable normal form (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum Form {
    /// A real constant.
    Num(f64),
    /// A symbol, by name.
    Sym(String),
    /// A function of one argument: `sin`, `cos`, `sqrt`, `exp`, `ln`, `recip0`.
    Call(&'static str, Box<Form>),
    /// A real power `base^exponent`.
    Powf(Box<Form>, Box<Form>),
    /// A sum of terms (each a product, a number or an atom), in print order.
    Sum(Vec<Form>),
    /// `coef · Π factor^k` with non-zero integer `k`, in print order.
    Prod {
        /// The numeric coefficient.
        coef: f64,
        /// The factors and their exponents.
        factors: Vec<(Form, i32)>,
    },
}

fn mono_mul(a: &Mono, b: &Mono) -> Mono {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if j == b.len() || (i < a.len() && a[i].0 < b[j].0) {
            out.push(a[i]);
            i += 1;
        } else if i == a.len() || b[j].0 < a[i].0 {
            out.push(b[j]);
            j += 1;
        } else {
            let k = a[i].1 + b[j].1;
            if k != 0 {
                out.push((a[i].0, k));
            }
            i += 1;
            j += 1;
        }
    }
    out
}

fn mono_pow(a: &Mono, k: i32) -> Option<Mono> {
    a.iter()
        .map(|&(x, e)| e.checked_mul(k).map(|ek| (x, ek)))
        .collect()
}

impl Poly {
    fn constant(c: f64) -> Poly {
        let mut p = Poly::default();
        if c != 0.0 {
            p.0.insert(Vec::new(), c);
        }
        p
    }

    fn atom(id: Id, k: i32) -> Poly {
        let mut p = Poly::default();
        p.0.insert(vec![(id, k)], 1.0);
        p
    }

    fn as_const(&self) -> Option<f64> {
        match self.0.len() {
            0 => Some(0.0),
            1 => self.0.get(&Vec::new()).copied(),
            _ => None,
        }
    }

    /// Add `c·m`. A sum that cancels to within rounding of its parts is
    /// zero: the coefficients come from exact model numbers, so a tiny
    /// remainder is the rounding of an exact cancellation.
    fn add_term(&mut self, m: Mono, c: f64) {
        use std::collections::btree_map::Entry;
        match self.0.entry(m) {
            Entry::Vacant(v) => {
                if c != 0.0 {
                    v.insert(c);
                }
            }
            Entry::Occupied(mut o) => {
                let old = *o.get();
                let s = old + c;
                if s.abs() <= 8.0 * f64::EPSILON * (old.abs() + c.abs()) {
                    o.remove();
                } else {
                    *o.get_mut() = s;
                }
            }
        }
    }

    fn add(&self, o: &Poly) -> Poly {
        let mut out = self.clone();
        for (m, &c) in &o.0 {
            out.add_term(m.clone(), c);
        }
        out
    }

    fn scale(&self, s: f64) -> Poly {
        let mut out = Poly::default();
        for (m, &c) in &self.0 {
            out.add_term(m.clone(), c * s);
        }
        out
    }

    fn mul(&self, o: &Poly) -> Poly {
        let mut out = Poly::default();
        for (ma, &ca) in &self.0 {
            for (mb, &cb) in &o.0 {
                out.add_term(mono_mul(ma, mb), ca * cb);
            }
        }
        out
    }

    fn single(&self) -> Option<(&Mono, f64)> {
        (self.0.len() == 1).then(|| self.0.iter().next().map(|(m, &c)| (m, c)))?
    }
}

/// The rational `p/q` that `c` is to within rounding, for small `q`.
fn rational(c: f64) -> Option<(i64, i64)> {
    if !c.is_finite() {
        return None;
    }
    let tol = 4.0 * f64::EPSILON * c.abs();
    // Convergents of the continued fraction of |c|.
    let x0 = c.abs();
    let (mut h0, mut h1, mut k0, mut k1) = (0f64, 1f64, 1f64, 0f64);
    let mut x = x0;
    for _ in 0..40 {
        let a = x.floor();
        let (h2, k2) = (a * h1 + h0, a * k1 + k0);
        if k2 > 100_000.0 || h2 > 1e12 {
            return None;
        }
        if (h2 / k2 - x0).abs() <= tol {
            let s = if c < 0.0 { -1 } else { 1 };
            return Some((s * h2 as i64, k2 as i64));
        }
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        let f = x - a;
        if f <= 0.0 {
            return None;
        }
        x = 1.0 / f;
    }
    None
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// The rational content of coefficients: gcd of numerators over lcm of
/// denominators, negative when every coefficient is; 1 if any coefficient
/// is not a small rational.
fn content(cs: &[f64]) -> f64 {
    let mut num = 0i64;
    let mut den = 1i64;
    for &c in cs {
        let Some((p, q)) = rational(c) else {
            return if cs.iter().all(|&c| c < 0.0) {
                -1.0
            } else {
                1.0
            };
        };
        num = gcd(num, p);
        let Some(l) = (den / gcd(den, q)).checked_mul(q) else {
            return 1.0;
        };
        if l > 1_000_000 {
            return 1.0;
        }
        den = l;
    }
    if num == 0 {
        return 1.0;
    }
    let sign = if cs.iter().all(|&c| c < 0.0) {
        -1.0
    } else {
        1.0
    };
    sign * num as f64 / den as f64
}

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

/// Total degree of a monomial (for term order: higher first).
fn degree(m: &Mono) -> i32 {
    m.iter().map(|t| t.1.max(0)).sum()
}

/// Split `p = c · g · rest` with `c` the rational content, `g` the atoms
/// common to every term at their lowest power.
fn split_content(p: &Poly) -> (f64, Mono, Poly) {
    let mut iter = p.0.keys();
    let mut g: Mono = iter.next().cloned().unwrap_or_default();
    for m in iter {
        g.retain_mut(|(x, k)| match m.iter().find(|t| t.0 == *x) {
            Some(&(_, j)) if (j > 0) == (*k > 0) => {
                if j.abs() < k.abs() {
                    *k = j;
                }
                true
            }
            _ => false,
        });
    }
    let cs: Vec<f64> = p.0.values().copied().collect();
    let c = content(&cs);
    let inv_g: Mono = g.iter().map(|&(x, k)| (x, -k)).collect();
    let mut rest = Poly::default();
    for (m, &v) in &p.0 {
        rest.add_term(mono_mul(m, &inv_g), v / c);
    }
    (c, g, rest)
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

/// A number as the model files write it: a small rational as `p/q`, else
/// the shortest decimal that reads back to the same value.
fn number(c: f64) -> String {
    if c.is_infinite() {
        return if c > 0.0 { "1e999" } else { "-1e999" }.to_string();
    }
    match rational(c) {
        Some((p, 1)) => format!("{p}"),
        Some((p, q)) => format!("{p}/{q}"),
        None => {
            let (plain, sci) = (format!("{c}"), format!("{c:e}"));
            if plain.len() <= sci.len() { plain } else { sci }
        }
    }
}

impl Form {
    /// Whether every constant in it is finite (an infinite one prints as
    /// `1e999`, which no model file reads).
    pub fn constants_finite(&self) -> bool {
        match self {
            Form::Num(c) => c.is_finite(),
            Form::Sym(_) => true,
            Form::Call(_, a) => a.constants_finite(),
            Form::Powf(a, b) => a.constants_finite() && b.constants_finite(),
            Form::Sum(ts) => ts.iter().all(Form::constants_finite),
            Form::Prod { coef, factors } => {
                coef.is_finite() && factors.iter().all(|(f, _)| f.constants_finite())
            }
        }
    }

    /// Whether this is the number 0.
    pub fn is_zero(&self) -> bool {
        matches!(self, Form::Num(c) if *c == 0.0)
    }

    /// The value, with each symbol's value from `value(name)`.
    pub fn eval(&self, value: &dyn Fn(&str) -> f64) -> f64 {
        match self {
            Form::Num(c) => *c,
            Form::Sym(s) => value(s),
            Form::Call(f, a) => {
                let x = a.eval(value);
                match *f {
                    "sin" => x.sin(),
                    "cos" => x.cos(),
                    "sqrt" => x.sqrt(),
                    "exp" => x.exp(),
                    "ln" => x.ln(),
                    _ => crate::recip0(x),
                }
            }
            Form::Powf(a, b) => a.eval(value).powf(b.eval(value)),
            Form::Sum(ts) => ts.iter().map(|t| t.eval(value)).sum(),
            Form::Prod { coef, factors } => factors
                .iter()
                .fold(*coef, |acc, (f, k)| acc * f.eval(value).powi(*k)),
        }
    }

    /// Whether the printed form starts with a minus sign.
    fn negative(&self) -> bool {
        match self {
            Form::Num(c) => *c < 0.0,
            Form::Prod { coef, .. } => *coef < 0.0,
            _ => false,
        }
    }

    fn negated(&self) -> Form {
        match self {
            Form::Num(c) => Form::Num(-c),
            Form::Prod { coef, factors } => Form::Prod {
                coef: -coef,
                factors: factors.clone(),
            },
            other => Form::Prod {
                coef: -1.0,
                factors: vec![(other.clone(), 1)],
            },
        }
    }

    /// Infix in the model-file expression syntax, e.g.
    /// `2*w*(m*L^2 + I_xi)` or `m*(3*R_I^2 + R_H^2)/12`: it parses back to
    /// the same value.
    pub fn to_infix(&self) -> String {
        let mut s = String::new();
        self.infix(&mut s);
        s
    }

    fn infix(&self, s: &mut String) {
        match self {
            Form::Num(c) => s.push_str(&number(*c)),
            Form::Sym(n) => s.push_str(n),
            Form::Call(f, a) => {
                s.push_str(f);
                s.push('(');
                a.infix(s);
                s.push(')');
            }
            Form::Powf(a, b) => {
                a.infix_atom(s);
                s.push('^');
                b.infix_atom(s);
            }
            Form::Sum(ts) => {
                for (i, t) in ts.iter().enumerate() {
                    if i == 0 {
                        t.infix(s);
                    } else if t.negative() {
                        s.push_str(" - ");
                        t.negated().infix(s);
                    } else {
                        s.push_str(" + ");
                        t.infix(s);
                    }
                }
            }
            Form::Prod { coef, factors } => {
                let (mut p, mut q, exact) = match rational(*coef) {
                    Some((p, q)) => (p, q, true),
                    None => (0, 1, false),
                };
                if !exact {
                    if *coef < 0.0 {
                        s.push('-');
                    }
                } else if p < 0 {
                    s.push('-');
                    p = -p;
                }
                let num: Vec<&(Form, i32)> = factors.iter().filter(|f| f.1 > 0).collect();
                let den: Vec<&(Form, i32)> = factors.iter().filter(|f| f.1 < 0).collect();
                let mut first = true;
                let mut sep = |s: &mut String| {
                    if !first {
                        s.push('*');
                    }
                    first = false;
                };
                if !exact {
                    sep(s);
                    s.push_str(&number(coef.abs()));
                } else if p != 1 || num.is_empty() {
                    sep(s);
                    s.push_str(&p.to_string());
                }
                for (f, k) in &num {
                    sep(s);
                    f.infix_power(s, *k);
                }
                if !exact {
                    q = 1;
                }
                let nden = den.len() + usize::from(q != 1);
                if nden > 0 {
                    s.push('/');
                    let single = nden == 1 && (q != 1 || den[0].1 == -1 || den[0].0.is_atom());
                    if !single {
                        s.push('(');
                    }
                    let mut first = true;
                    if q != 1 {
                        s.push_str(&q.to_string());
                        first = false;
                    }
                    for (f, k) in &den {
                        if !first {
                            s.push('*');
                        }
                        first = false;
                        f.infix_power(s, -k);
                    }
                    if !single {
                        s.push(')');
                    }
                }
            }
        }
    }

    fn is_atom(&self) -> bool {
        matches!(self, Form::Sym(_) | Form::Call(..))
            || matches!(self, Form::Num(c) if *c >= 0.0 && rational(*c).is_some_and(|r| r.1 == 1))
    }

    fn infix_atom(&self, s: &mut String) {
        if self.is_atom() {
            self.infix(s);
        } else {
            s.push('(');
            self.infix(s);
            s.push(')');
        }
    }

    /// `f^k` (k > 0) as a factor of a product.
    fn infix_power(&self, s: &mut String, k: i32) {
        if k == 1 {
            if matches!(self, Form::Sum(_)) || self.negative() {
                s.push('(');
                self.infix(s);
                s.push(')');
            } else {
                self.infix(s);
            }
        } else {
            self.infix_atom(s);
            s.push_str(&format!("^{k}"));
        }
    }

    /// LaTeX for a paper, e.g. `2 w \left(m L^{2} + I_{\xi}\right)`; symbol
    /// names become [`latex_symbol`]s.
    pub fn to_latex(&self) -> String {
        let mut s = String::new();
        self.latex(&mut s);
        s
    }

    fn latex(&self, s: &mut String) {
        match self {
            Form::Num(c) => s.push_str(&latex_number(*c)),
            Form::Sym(n) => s.push_str(&latex_symbol(n)),
            Form::Call(f, a) => {
                match *f {
                    "sqrt" => {
                        s.push_str("\\sqrt{");
                        a.latex(s);
                        s.push('}');
                        return;
                    }
                    "sin" | "cos" | "exp" | "ln" => {
                        s.push('\\');
                        s.push_str(f);
                    }
                    _ => s.push_str(&format!("\\operatorname{{{f}}}")),
                }
                s.push_str("\\left(");
                a.latex(s);
                s.push_str("\\right)");
            }
            Form::Powf(a, b) => {
                a.latex_base(s);
                s.push_str("^{");
                b.latex(s);
                s.push('}');
            }
            Form::Sum(ts) => {
                for (i, t) in ts.iter().enumerate() {
                    if i == 0 {
                        t.latex(s);
                    } else if t.negative() {
                        s.push_str(" - ");
                        t.negated().latex(s);
                    } else {
                        s.push_str(" + ");
                        t.latex(s);
                    }
                }
            }
            Form::Prod { coef, factors } => {
                let (p, q) = rational(*coef).unwrap_or((0, 1));
                let exact = rational(*coef).is_some();
                if *coef < 0.0 {
                    s.push('-');
                }
                let p = p.abs();
                let mut num = String::new();
                if !exact {
                    num.push_str(&latex_number(coef.abs()));
                } else if p != 1 {
                    num.push_str(&p.to_string());
                }
                let mut den = String::new();
                if exact && q != 1 {
                    den.push_str(&q.to_string());
                }
                for (f, k) in factors {
                    let out = if *k > 0 { &mut num } else { &mut den };
                    if !out.is_empty() {
                        out.push(' ');
                    }
                    f.latex_power(out, k.abs());
                }
                if den.is_empty() {
                    if num.is_empty() {
                        num.push('1');
                    }
                    s.push_str(&num);
                } else {
                    if num.is_empty() {
                        num.push('1');
                    }
                    s.push_str(&format!("\\frac{{{num}}}{{{den}}}"));
                }
            }
        }
    }

    fn latex_base(&self, s: &mut String) {
        if self.is_atom() && !matches!(self, Form::Call(..)) {
            self.latex(s);
        } else {
            s.push_str("\\left(");
            self.latex(s);
            s.push_str("\\right)");
        }
    }

    fn latex_power(&self, s: &mut String, k: i32) {
        if k == 1 {
            if matches!(self, Form::Sum(_)) || self.negative() {
                s.push_str("\\left(");
                self.latex(s);
                s.push_str("\\right)");
            } else {
                self.latex(s);
            }
        } else {
            self.latex_base(s);
            s.push_str(&format!("^{{{k}}}"));
        }
    }
}

fn latex_number(c: f64) -> String {
    if c.is_infinite() {
        return if c > 0.0 { "\\infty" } else { "-\\infty" }.to_string();
    }
    match rational(c) {
        Some((p, 1)) => p.to_string(),
        Some((p, q)) if p < 0 => format!("-\\frac{{{}}}{{{q}}}", -p),
        Some((p, q)) => format!("\\frac{{{p}}}{{{q}}}"),
        None => {
            let e = format!("{c:e}");
            match e.split_once('e') {
                Some((m, x)) if x != "0" => format!("{m} \\times 10^{{{x}}}"),
                _ => format!("{c}"),
            }
        }
    }
}

const GREEK: &[&str] = &[
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi",
    "Omega",
];

fn latex_word(w: &str) -> String {
    if w == "eps" {
        return "\\varepsilon".to_string();
    }
    if GREEK.contains(&w) {
        return format!("\\{w}");
    }
    if w.chars().count() == 1 {
        return w.to_string();
    }
    format!("\\mathrm{{{w}}}")
}

/// A model-file name in LaTeX: `I_xi` → `I_{\xi}`, `eps` → `\varepsilon`,
/// `Gamma_NR` → `\Gamma_{\mathrm{NR}}`, `dL` → `\mathrm{dL}`.
pub fn latex_symbol(name: &str) -> String {
    match name.split_once('_') {
        Some((base, sub)) if !base.is_empty() && !sub.is_empty() => {
            let sub: Vec<String> = sub.split('_').map(latex_word).collect();
            format!("{}_{{{}}}", latex_word(base), sub.join(","))
        }
        _ => latex_word(name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vals(name: &str) -> f64 {
        match name {
            "x" => 0.3,
            "y" => -1.7,
            "z" => 2.2,
            "w" => 0.9,
            _ => 1.3,
        }
    }

    fn check_value(cx: &Ctx, e: Id, f: &Form) {
        let want = cx.eval(e, &|s| vals(&cx.symbol_name(s).unwrap_or_default()));
        let got = f.eval(&vals);
        assert!(
            (want - got).abs() <= 1e-13 * want.abs().max(1.0),
            "{} = {want}, form {} = {got}",
            cx.to_infix(e),
            f.to_infix()
        );
    }

    #[test]
    fn products_expand_and_like_terms_collect() {
        let cx = Ctx::new();
        let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
        // (x + y)^2 − (x − y)^2 = 4xy
        let e = (x + y) * (x + y) - (x - y) * (x - y);
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "4*x*y");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn shared_factors_and_rational_content_are_pulled_out() {
        let cx = Ctx::new();
        let (m, a, b) = (
            cx.ex(cx.symbol("m")),
            cx.ex(cx.symbol("a")),
            cx.ex(cx.symbol("b")),
        );
        let e = m * (3.0 * a * a + b * b) / 12.0;
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "m*(3*a^2 + b^2)/12");
        check_value(&cx, e.id, &f);
        let e2 = 2.0 * m * a + 2.0 * m * b * b;
        assert_eq!(cx.simplify(e2.id, &[]).to_infix(), "2*m*(b^2 + a)");
    }

    #[test]
    fn sin_squared_plus_cos_squared_is_one() {
        let cx = Ctx::new();
        let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
        let e = y * x.sin().powi(2) + y * x.cos().powi(2) + x;
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "x + y");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn constants_fold_through_calls() {
        let cx = Ctx::new();
        let x = cx.ex(cx.symbol("x"));
        let zero = cx.ex(cx.zero());
        // √(1 − 0²)·x + cos(0)·x = 2x
        let e = (1.0 - zero * zero).sqrt() * x + zero.cos() * x;
        assert_eq!(cx.simplify(e.id, &[]).to_infix(), "2*x");
        let s = (1.0 - x * x).sqrt();
        let f = cx.simplify(s.id, &[]);
        assert_eq!(f.to_infix(), "sqrt(1 - x^2)");
    }

    #[test]
    fn terms_collect_by_the_powers_of_a_chosen_symbol() {
        let cx = Ctx::new();
        let (a, b, w) = (
            cx.ex(cx.symbol("a")),
            cx.ex(cx.symbol("b")),
            cx.ex(cx.symbol("w")),
        );
        let e = -a - b + a * w * w - b * w * w * 3.0;
        let f = cx.simplify(e.id, &[w.id]);
        assert_eq!(f.to_infix(), "w^2*(a - 3*b) - (a + b)");
        check_value(&cx, e.id, &f);
    }

    #[test]
    fn quotients_print_with_one_slash() {
        let cx = Ctx::new();
        let (x, y, z) = (
            cx.ex(cx.symbol("x")),
            cx.ex(cx.symbol("y")),
            cx.ex(cx.symbol("z")),
        );
        let e = 3.0 * x / (4.0 * y * z * z);
        let f = cx.simplify(e.id, &[]);
        assert_eq!(f.to_infix(), "3*x/(4*y*z^2)");
        check_value(&cx, e.id, &f);
        let g = cx.ex(cx.inv((x + y).id));
        let fg = cx.simplify(g.id, &[]);
        assert_eq!(fg.to_infix(), "1/(x + y)");
        check_value(&cx, g.id, &fg);
        assert_eq!(fg.to_latex(), "\\frac{1}{\\left(x + y\\right)}");
    }

    #[test]
    fn latex_names() {
        assert_eq!(latex_symbol("I_xi"), "I_{\\xi}");
        assert_eq!(latex_symbol("eps"), "\\varepsilon");
        assert_eq!(latex_symbol("Gamma_NR"), "\\Gamma_{\\mathrm{NR}}");
        assert_eq!(latex_symbol("R_I"), "R_{I}");
        let cx = Ctx::new();
        let (m, l) = (cx.ex(cx.symbol("m")), cx.ex(cx.symbol("L")));
        let xi = cx.ex(cx.symbol("I_xi"));
        let e = m * l * l + xi;
        assert_eq!(cx.simplify(e.id, &[]).to_latex(), "m L^{2} + I_{\\xi}");
    }

    #[test]
    fn simplification_is_deterministic() {
        let build = || {
            let cx = Ctx::new();
            let (x, y) = (cx.ex(cx.symbol("x")), cx.ex(cx.symbol("y")));
            let e = (x + 2.0 * y).powi(3) * x.sin() - y / (x + 1.0);
            cx.simplify(e.id, &[]).to_infix()
        };
        assert_eq!(build(), build());
    }
}
