//! Calculus and rewriting on the shared graph: partial derivatives (memoized
//! per node and variable), Hessians, time derivatives, substitution and
//! evaluation.

use std::collections::HashMap;

use crate::expr::{Ctx, Id, Node, recip0};

impl Ctx {
    /// `∂e/∂x` for a symbol `x`. Memoized on (node, variable), so derivatives
    /// of shared subexpressions are built once and shared.
    pub fn diff(&self, e: Id, x: Id) -> Id {
        let Node::Sym(i) = self.node(x) else {
            panic!("symlag: diff with respect to a non-symbol");
        };
        if let Some(&d) = self.a.borrow().diff_memo.get(&(e, x)) {
            return d;
        }
        // The dependency mask is exact for the first 127 symbols; for a
        // later one the exact set of the nodes that depend on it keeps the
        // walk to them (a long sum of such symbols is then differentiated
        // in time proportional to its depth, not its length). The walk
        // below only visits `e` and its descendants, which all existed
        // before this call, so the set stays exact throughout.
        let exact = (i >= 127).then(|| self.dependents(x));
        self.diff_rec(e, x, exact.as_ref())
    }

    fn diff_rec(&self, e: Id, x: Id, exact: Option<&std::collections::HashSet<Id>>) -> Id {
        if e == x {
            return self.one();
        }
        if !self.depends_on(e, x) || exact.is_some_and(|d| !d.contains(&e)) {
            return self.zero();
        }
        if let Some(&d) = self.a.borrow().diff_memo.get(&(e, x)) {
            return d;
        }
        let d = self.chain_rule(e, |c| self.diff_rec(c, x, exact));
        self.a.borrow_mut().diff_memo.insert((e, x), d);
        d
    }

    /// The derivative of `e` from the derivatives of its children, `d(child)`
    /// (called in the order the rule needs them): the chain rule of every
    /// node kind, shared by [`Ctx::diff`] and [`Ctx::tangent`].
    fn chain_rule(&self, e: Id, mut d: impl FnMut(Id) -> Id) -> Id {
        match self.node(e) {
            Node::Const(_) | Node::Sym(_) => self.zero(),
            Node::Add(a, b) => {
                let (da, db) = (d(a), d(b));
                self.add(da, db)
            }
            Node::Mul(a, b) => {
                let (da, db) = (d(a), d(b));
                let (l, r) = (self.mul(da, b), self.mul(a, db));
                self.add(l, r)
            }
            Node::Neg(a) => {
                let da = d(a);
                self.neg(da)
            }
            Node::Inv(a) => {
                // d(1/a) = −a' / a²
                let da = d(a);
                let p = self.powi(a, -2);
                let m = self.mul(da, p);
                self.neg(m)
            }
            Node::Powi(a, k) => {
                let da = d(a);
                let p = self.powi(a, k - 1);
                let c = self.constant(f64::from(k));
                let cp = self.mul(c, p);
                self.mul(cp, da)
            }
            Node::Powf(a, b) => {
                // d(a^b) = a^b (b' ln a + b a'/a)
                let (da, db) = (d(a), d(b));
                let la = self.ln(a);
                let t1 = self.mul(db, la);
                let ba = self.div(b, a);
                let t2 = self.mul(ba, da);
                let s = self.add(t1, t2);
                self.mul(e, s)
            }
            Node::Sin(a) => {
                let da = d(a);
                let c = self.cos(a);
                self.mul(c, da)
            }
            Node::Cos(a) => {
                let da = d(a);
                let s = self.sin(a);
                let m = self.mul(s, da);
                self.neg(m)
            }
            Node::Sqrt(a) => {
                // d√a = a' / (2√a)
                let da = d(a);
                let two = self.constant(0.5);
                let i = self.inv(e);
                let h = self.mul(two, i);
                self.mul(h, da)
            }
            Node::Exp(a) => {
                let da = d(a);
                self.mul(e, da)
            }
            Node::Ln(a) => {
                let da = d(a);
                self.div(da, a)
            }
            Node::Recip0(a) => {
                // −a'/a² written as −recip0(a²/a'), which is 0 wherever
                // recip0(a) switches off (a zero, infinite or NaN) even where
                // a' is infinite or NaN, as −a'·recip0(a)² would not be.
                let da = d(a);
                if da == self.zero() {
                    da
                } else {
                    let a2 = self.powi(a, 2);
                    let q = self.div(a2, da);
                    let r = self.recip0(q);
                    self.neg(r)
                }
            }
        }
    }

    /// Forward-mode directional derivative: for each expression `e`, the
    /// tangent `Σ_x ∂e/∂x · ẋ`, where `seeds` maps each symbol `x` that moves
    /// to its tangent expression `ẋ` (symbols not in `seeds` are held fixed).
    /// One pass over the graph, children before parents, so its cost is that
    /// of the expressions themselves, however many symbols move.
    pub fn tangent(&self, es: &[Id], seeds: &HashMap<Id, Id>) -> Vec<Id> {
        let mask = seeds.keys().fold(0u128, |m, &s| m | self.deps(s));
        // Only nodes that depend on a moving symbol have a tangent to build.
        let (nodes, need) = self.needed(es, |e| self.deps(e) & mask != 0);
        let zero = self.zero();
        let mut dot = vec![zero; nodes.len()];
        for i in 0..nodes.len() {
            let e = Id(i as u32);
            if !need[i] || self.deps(e) & mask == 0 {
                continue;
            }
            dot[i] = match nodes[i] {
                Node::Sym(_) => seeds.get(&e).copied().unwrap_or(zero),
                _ => self.chain_rule(e, |c| dot[c.index()]),
            };
        }
        es.iter().map(|e| dot[e.index()]).collect()
    }

    /// Gradient `[∂e/∂x_j]`.
    pub fn gradient(&self, e: Id, xs: &[Id]) -> Vec<Id> {
        xs.iter().map(|&x| self.diff(e, x)).collect()
    }

    /// Hessian block `H_jk = ∂²e/∂x_j∂y_k`, row-major `xs.len() × ys.len()`.
    pub fn hessian_block(&self, e: Id, xs: &[Id], ys: &[Id]) -> Vec<Id> {
        let mut out = Vec::with_capacity(xs.len() * ys.len());
        for &x in xs {
            let dx = self.diff(e, x);
            for &y in ys {
                out.push(self.diff(dx, y));
            }
        }
        out
    }

    /// Time derivative `de/dt = Σ_j ∂e/∂q_j · q̇_j` of an expression in the
    /// coordinates, given each coordinate with the symbol of its rate.
    pub fn time_derivative(&self, e: Id, coords: &[(Id, Id)]) -> Id {
        let terms: Vec<Id> = coords
            .iter()
            .map(|&(q, qd)| {
                let d = self.diff(e, q);
                self.mul(d, qd)
            })
            .collect();
        self.sum(terms)
    }

    /// Replace symbols by expressions (simultaneously), rebuilding through the
    /// normalising constructors.
    pub fn subs(&self, e: Id, map: &HashMap<Id, Id>) -> Id {
        let mut memo = HashMap::new();
        self.subs_many(&[e], map, &mut memo)[0]
    }

    /// [`Ctx::subs`] over many expressions sharing one memo table.
    pub fn subs_many(
        &self,
        es: &[Id],
        map: &HashMap<Id, Id>,
        memo: &mut HashMap<Id, Id>,
    ) -> Vec<Id> {
        let mask = map.keys().fold(0u128, |m, &s| m | self.deps(s));
        es.iter()
            .map(|&e| self.subs_rec(e, map, mask, memo))
            .collect()
    }

    /// A [`Substitution`] of `map`, to apply to expressions one at a time.
    pub fn substitution<'m>(&self, map: &'m HashMap<Id, Id>) -> Substitution<'m> {
        Substitution {
            map,
            mask: map.keys().fold(0u128, |m, &s| m | self.deps(s)),
            memo: HashMap::new(),
        }
    }

    /// `e` with the symbols of `s` replaced, as [`Ctx::subs_many`] replaces
    /// them (the same nodes).
    pub fn apply(&self, s: &mut Substitution<'_>, e: Id) -> Id {
        self.subs_rec(e, s.map, s.mask, &mut s.memo)
    }

    fn subs_rec(&self, e: Id, map: &HashMap<Id, Id>, mask: u128, memo: &mut HashMap<Id, Id>) -> Id {
        if self.deps(e) & mask == 0 {
            return e;
        }
        if let Some(&r) = map.get(&e) {
            return r;
        }
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let mut s = |c: Id| self.subs_rec(c, map, mask, memo);
        let r = match self.node(e) {
            Node::Const(_) | Node::Sym(_) => e,
            Node::Add(a, b) => {
                let (a, b) = (s(a), s(b));
                self.add(a, b)
            }
            Node::Mul(a, b) => {
                let (a, b) = (s(a), s(b));
                self.mul(a, b)
            }
            Node::Powf(a, b) => {
                let (a, b) = (s(a), s(b));
                self.pow(a, b)
            }
            Node::Neg(a) => self.neg(s(a)),
            Node::Inv(a) => self.inv(s(a)),
            Node::Powi(a, k) => self.powi(s(a), k),
            Node::Sin(a) => self.sin(s(a)),
            Node::Cos(a) => self.cos(s(a)),
            Node::Sqrt(a) => self.sqrt(s(a)),
            Node::Exp(a) => self.exp(s(a)),
            Node::Ln(a) => self.ln(s(a)),
            Node::Recip0(a) => self.recip0(s(a)),
        };
        memo.insert(e, r);
        r
    }

    /// The nodes up to the largest of `es`, and which of them a pass over
    /// `es` needs: `es` themselves and, below each needed node for which
    /// `descend` holds, its children (children have smaller ids, so one
    /// sweep down the arena marks them all).
    fn needed(&self, es: &[Id], descend: impl Fn(Id) -> bool) -> (Vec<Node>, Vec<bool>) {
        let n = es.iter().max().map_or(0, |top| top.index() + 1);
        let mut need = vec![false; n];
        for e in es {
            need[e.index()] = true;
        }
        let nodes: Vec<Node> = self.a.borrow().nodes[..n].to_vec();
        for i in (0..n).rev() {
            if need[i] && descend(Id(i as u32)) {
                for c in nodes[i].children() {
                    need[c.index()] = true;
                }
            }
        }
        (nodes, need)
    }

    /// Evaluate `e` with symbol values given by `value(symbol id)`.
    /// Nodes are visited once each (children before parents).
    pub fn eval(&self, e: Id, value: &dyn Fn(Id) -> f64) -> f64 {
        self.eval_many(&[e], value)[0]
    }

    /// Evaluate several expressions at once, sharing common subexpressions.
    pub fn eval_many(&self, es: &[Id], value: &dyn Fn(Id) -> f64) -> Vec<f64> {
        let (nodes, need) = self.needed(es, |_| true);
        let mut v = vec![0.0; nodes.len()];
        for i in 0..nodes.len() {
            if need[i] {
                v[i] = eval_node(&nodes[i], &v, || value(Id(i as u32)));
            }
        }
        es.iter().map(|e| v[e.index()]).collect()
    }

    /// Number of operations if every output were written out as a tree (no
    /// sharing): what a naive expansion would cost. Saturates at `u64::MAX`.
    pub fn tree_op_count(&self, es: &[Id]) -> u64 {
        let Some(top) = es.iter().max() else {
            return 0;
        };
        let nodes: Vec<Node> = self.a.borrow().nodes[..=top.index()].to_vec();
        let mut size = vec![0u64; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            let own = u64::from(!matches!(n, Node::Const(_) | Node::Sym(_)));
            size[i] = n
                .children()
                .fold(own, |s, c| s.saturating_add(size[c.index()]));
        }
        es.iter()
            .fold(0u64, |s, e| s.saturating_add(size[e.index()]))
    }
}

/// Value of one node given the values of its children.
pub(crate) fn eval_node(n: &Node, v: &[f64], sym: impl FnOnce() -> f64) -> f64 {
    match *n {
        Node::Const(b) => f64::from_bits(b),
        Node::Sym(_) => sym(),
        Node::Add(a, b) => v[a.index()] + v[b.index()],
        Node::Mul(a, b) => v[a.index()] * v[b.index()],
        Node::Neg(a) => -v[a.index()],
        Node::Inv(a) => 1.0 / v[a.index()],
        Node::Powi(a, k) => v[a.index()].powi(k),
        Node::Powf(a, b) => v[a.index()].powf(v[b.index()]),
        Node::Sin(a) => v[a.index()].sin(),
        Node::Cos(a) => v[a.index()].cos(),
        Node::Sqrt(a) => v[a.index()].sqrt(),
        Node::Exp(a) => v[a.index()].exp(),
        Node::Ln(a) => v[a.index()].ln(),
        Node::Recip0(a) => recip0(v[a.index()]),
    }
}

/// A substitution applied to many expressions one at a time ([`Ctx::apply`]):
/// the dependency mask of its symbols is found once and the memo table is
/// shared, so each expression costs only its own new nodes (a map of a
/// thousand rates is not walked per expression).
pub struct Substitution<'m> {
    map: &'m HashMap<Id, Id>,
    mask: u128,
    memo: HashMap<Id, Id>,
}
