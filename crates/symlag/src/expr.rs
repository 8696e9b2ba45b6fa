//! The expression arena: hash-consed nodes addressed by small copyable ids.
//!
//! Every node is stored once; children always have smaller ids than their
//! parents. Constructors normalise (fold constants, order commutative
//! operands, merge like factors and terms), so structurally equal
//! expressions built in any order get the same [`Id`]. All rewriting is local
//! to one constructor call: simplification is bounded and predictable.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;

/// Index of a node in a [`Ctx`]. Copyable, 4 bytes; children precede parents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub(crate) u32);

impl Id {
    /// The position of this node in the arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One node of the expression DAG.
///
/// Subtraction is `Add(a, Neg(b))` and division `Mul(a, Inv(b))`; the tape
/// turns these back into single instructions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// A real constant, stored as its bit pattern (never `-0.0`, never NaN).
    Const(u64),
    /// A symbol, by its index in the symbol table.
    Sym(u32),
    /// `a + b`, with `a ≤ b` (constants first).
    Add(Id, Id),
    /// `a · b`, with `a ≤ b` (constants first).
    Mul(Id, Id),
    /// `−a`.
    Neg(Id),
    /// `1 / a`.
    Inv(Id),
    /// `a^k` for an integer `k ∉ {0, 1}`.
    Powi(Id, i32),
    /// `a^b` for a real exponent expression.
    Powf(Id, Id),
    /// `sin a`.
    Sin(Id),
    /// `cos a`.
    Cos(Id),
    /// `√a`.
    Sqrt(Id),
    /// `exp a`.
    Exp(Id),
    /// `ln a`.
    Ln(Id),
    /// `1/a` where `a` is finite and non-zero, else `0` (a switch that turns a
    /// term off when its coefficient is infinite or the rate is zero).
    Recip0(Id),
}

impl Node {
    /// The children of this node, in order.
    pub fn children(&self) -> impl Iterator<Item = Id> {
        let (a, b) = match *self {
            Node::Const(_) | Node::Sym(_) => (None, None),
            Node::Add(a, b) | Node::Mul(a, b) | Node::Powf(a, b) => (Some(a), Some(b)),
            Node::Neg(a)
            | Node::Inv(a)
            | Node::Powi(a, _)
            | Node::Sin(a)
            | Node::Cos(a)
            | Node::Sqrt(a)
            | Node::Exp(a)
            | Node::Ln(a)
            | Node::Recip0(a) => (Some(a), None),
        };
        a.into_iter().chain(b)
    }
}

/// Bit mask of the symbols (first 127 by index; bit 127 means "some later one").
pub(crate) type DepMask = u128;

fn sym_mask(i: u32) -> DepMask {
    1u128 << i.min(127)
}

/// The bit shared by every symbol from index 127 on.
pub(crate) const HIGH_SYMBOLS: DepMask = 1u128 << 127;

#[derive(Default)]
pub(crate) struct Arena {
    pub(crate) nodes: Vec<Node>,
    pub(crate) deps: Vec<DepMask>,
    pub(crate) lookup: HashMap<Node, Id>,
    pub(crate) sym_names: Vec<String>,
    pub(crate) sym_lookup: HashMap<String, Id>,
    pub(crate) diff_memo: HashMap<(Id, Id), Id>,
    /// For each node that depends on a symbol past the mask's exact range
    /// ([`HIGH_SYMBOLS`]), the nodes built on it that do too: the upward
    /// links that make dependence on such a symbol exact (see
    /// [`Ctx::dependents`]). Empty for expressions in fewer than 127 symbols.
    pub(crate) high_parents: HashMap<Id, Vec<Id>>,
}

/// An expression arena. All methods take `&self` (interior mutability), so
/// [`Ex`] handles can be combined with ordinary operators.
#[derive(Default)]
pub struct Ctx {
    pub(crate) a: RefCell<Arena>,
}

impl fmt::Debug for Ctx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Ctx({} nodes)", self.len())
    }
}

fn canon(c: f64) -> u64 {
    if c == 0.0 {
        0.0f64.to_bits()
    } else {
        c.to_bits()
    }
}

impl Ctx {
    /// An empty arena.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes stored.
    pub fn len(&self) -> usize {
        self.a.borrow().nodes.len()
    }

    /// True when no node is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> Node {
        self.a.borrow().nodes[id.index()]
    }

    pub(crate) fn deps(&self, id: Id) -> DepMask {
        self.a.borrow().deps[id.index()]
    }

    fn intern(&self, n: Node) -> Id {
        let mut a = self.a.borrow_mut();
        if let Some(&id) = a.lookup.get(&n) {
            return id;
        }
        let mask = match n {
            Node::Sym(i) => sym_mask(i),
            _ => n.children().fold(0, |m, c| m | a.deps[c.index()]),
        };
        let id = Id(u32::try_from(a.nodes.len()).expect("expression arena overflow (2^32 nodes)"));
        a.nodes.push(n);
        a.deps.push(mask);
        a.lookup.insert(n, id);
        if mask & HIGH_SYMBOLS != 0 {
            for c in n.children() {
                if a.deps[c.index()] & HIGH_SYMBOLS != 0 {
                    let ps = a.high_parents.entry(c).or_default();
                    if ps.last() != Some(&id) {
                        ps.push(id);
                    }
                }
            }
        }
        id
    }

    /// A real constant. NaN is not representable: it panics, since it can only
    /// come from a bug in the caller (user input is validated before). The
    /// constructors never fold to NaN: they keep the operation instead.
    pub fn constant(&self, c: f64) -> Id {
        assert!(!c.is_nan(), "symlag: NaN constant");
        self.intern(Node::Const(canon(c)))
    }

    /// The folded constant `c`, unless `c` is NaN (say `0·∞` or `sin ∞`):
    /// NaN has no node, so the caller keeps the operation unfolded and it
    /// evaluates to NaN, as the unsimplified expression would.
    fn fold(&self, c: f64) -> Option<Id> {
        (!c.is_nan()).then(|| self.constant(c))
    }

    /// The value of a constant node, if it is one.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// Zero.
    pub fn zero(&self) -> Id {
        self.constant(0.0)
    }

    /// One.
    pub fn one(&self) -> Id {
        self.constant(1.0)
    }

    /// The symbol of this name, created on first use.
    pub fn symbol(&self, name: &str) -> Id {
        if let Some(&id) = self.a.borrow().sym_lookup.get(name) {
            return id;
        }
        let idx = {
            let mut a = self.a.borrow_mut();
            a.sym_names.push(name.to_string());
            (a.sym_names.len() - 1) as u32
        };
        let id = self.intern(Node::Sym(idx));
        self.a.borrow_mut().sym_lookup.insert(name.to_string(), id);
        id
    }

    /// The name of a symbol node.
    pub fn symbol_name(&self, id: Id) -> Option<String> {
        match self.node(id) {
            Node::Sym(i) => Some(self.a.borrow().sym_names[i as usize].clone()),
            _ => None,
        }
    }

    /// Whether `e` may depend on symbol `s`, by the dependency masks: exact
    /// for the first 127 symbols, conservative after (they share one bit);
    /// [`Ctx::depends_on_exact`] is exact for all.
    pub fn depends_on(&self, e: Id, s: Id) -> bool {
        let Node::Sym(i) = self.node(s) else {
            return false;
        };
        self.deps(e) & sym_mask(i) != 0
    }

    /// Whether `e` depends on symbol `s`, exactly: [`Ctx::depends_on`], and
    /// for a symbol past the first 127 a search of `e`'s nodes that hold
    /// one of them. (To test many symbols against one expression,
    /// [`Ctx::symbols_in`].)
    pub fn depends_on_exact(&self, e: Id, s: Id) -> bool {
        let Node::Sym(i) = self.node(s) else {
            return false;
        };
        if !self.depends_on(e, s) {
            return false;
        }
        if sym_mask(i) != HIGH_SYMBOLS {
            return true;
        }
        let mut seen = std::collections::HashSet::from([e]);
        let mut todo = vec![e];
        while let Some(id) = todo.pop() {
            if id == s {
                return true;
            }
            for c in self.node(id).children() {
                if self.deps(c) & HIGH_SYMBOLS != 0 && seen.insert(c) {
                    todo.push(c);
                }
            }
        }
        false
    }

    /// The symbols `e` depends on, exactly (one walk of `e`).
    pub fn symbols_in(&self, e: Id) -> std::collections::HashSet<Id> {
        let mut seen = std::collections::HashSet::from([e]);
        let (mut todo, mut out) = (vec![e], std::collections::HashSet::new());
        while let Some(id) = todo.pop() {
            let node = self.node(id);
            if matches!(node, Node::Sym(_)) {
                out.insert(id);
            }
            for c in node.children() {
                if self.deps(c) != 0 && seen.insert(c) {
                    todo.push(c);
                }
            }
        }
        out
    }

    /// Every node that depends on the symbol `s`, `s` included, as a set
    /// (exact; the walk visits only those nodes). For a symbol past the
    /// first 127 the dependency mask cannot tell it from the others, and
    /// this is what keeps derivatives with respect to it from visiting every
    /// node that depends on any of them.
    pub(crate) fn dependents(&self, s: Id) -> std::collections::HashSet<Id> {
        let a = self.a.borrow();
        let mut seen = std::collections::HashSet::from([s]);
        let mut todo = vec![s];
        while let Some(id) = todo.pop() {
            for &p in a.high_parents.get(&id).into_iter().flatten() {
                if seen.insert(p) {
                    todo.push(p);
                }
            }
        }
        seen
    }

    /// Canonical operand order of a commutative node: constants first, then by id.
    fn order(&self, a: Id, b: Id) -> (Id, Id) {
        let key = |x: Id| (self.as_const(x).is_none(), x);
        if key(a) <= key(b) { (a, b) } else { (b, a) }
    }

    /// Split `e` into `(c, x)` with `e = c·x` and `c` a constant.
    fn split_coef(&self, e: Id) -> (f64, Option<Id>) {
        match self.node(e) {
            Node::Const(b) => (f64::from_bits(b), None),
            Node::Mul(a, b) => match self.as_const(a) {
                Some(c) => (c, Some(b)),
                None => (1.0, Some(e)),
            },
            Node::Neg(x) => {
                let (c, r) = self.split_coef(x);
                (-c, r)
            }
            _ => (1.0, Some(e)),
        }
    }

    fn scale(&self, c: f64, x: Option<Id>) -> Id {
        match x {
            None => self.constant(c),
            Some(x) => self.mul(self.constant(c), x),
        }
    }

    /// `a + b`.
    pub fn add(&self, a: Id, b: Id) -> Id {
        let (a, b) = self.order(a, b);
        if let (Some(x), Some(y)) = (self.as_const(a), self.as_const(b)) {
            return self
                .fold(x + y)
                .unwrap_or_else(|| self.intern(Node::Add(a, b)));
        }
        if self.as_const(a) == Some(0.0) {
            return b;
        }
        if self.as_const(b) == Some(0.0) {
            return a;
        }
        // c1 + (c2 + y) -> (c1 + c2) + y
        if let Some(c1) = self.as_const(a) {
            if let Node::Add(p, q) = self.node(b) {
                if let Some(c) = self.as_const(p).and_then(|c2| self.fold(c1 + c2)) {
                    return self.add(c, q);
                }
            }
        }
        // like terms: c1·x + c2·x -> (c1 + c2)·x
        let (c1, x1) = self.split_coef(a);
        let (c2, x2) = self.split_coef(b);
        if x1.is_some() && x1 == x2 && !(c1 + c2).is_nan() {
            return self.scale(c1 + c2, x1);
        }
        self.intern(Node::Add(a, b))
    }

    /// `a − b`.
    pub fn sub(&self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add(a, nb)
    }

    /// `−a`.
    pub fn neg(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) => self.constant(-f64::from_bits(x)),
            Node::Neg(x) => x,
            Node::Mul(p, q) if self.as_const(p).is_some() => {
                self.mul(self.constant(-self.as_const(p).unwrap_or(1.0)), q)
            }
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// Split `e` into base and integer exponent: `x^k -> (x, k)`, else `(e, 1)`.
    fn split_pow(&self, e: Id) -> (Id, i32) {
        match self.node(e) {
            Node::Powi(x, k) => (x, k),
            Node::Inv(x) => (x, -1),
            _ => (e, 1),
        }
    }

    /// `a · b`.
    pub fn mul(&self, a: Id, b: Id) -> Id {
        let (a, b) = self.order(a, b);
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ca, cb) {
            return self
                .fold(x * y)
                .unwrap_or_else(|| self.intern(Node::Mul(a, b)));
        }
        if let Some(c) = ca {
            if c == 0.0 {
                return self.zero();
            }
            if c == 1.0 {
                return b;
            }
            match self.node(b) {
                // c1·(c2·y) -> (c1 c2)·y
                // (unless c1 c2 overflows, underflows or is NaN: see `inv`)
                Node::Mul(p, q) if self.as_const(p).is_some_and(|c2| (c * c2).is_normal()) => {
                    let c2 = self.as_const(p).unwrap_or(1.0);
                    return self.mul(self.constant(c * c2), q);
                }
                Node::Neg(y) => return self.mul(self.constant(-c), y),
                _ => {}
            }
            if c == -1.0 {
                return self.neg(b);
            }
            return self.intern(Node::Mul(a, b));
        }
        // pull negations and constants out: (−x)·y -> −(x·y), (c·x)·y -> c·(x·y)
        if let Node::Neg(x) = self.node(a) {
            let m = self.mul(x, b);
            return self.neg(m);
        }
        if let Node::Neg(y) = self.node(b) {
            let m = self.mul(a, y);
            return self.neg(m);
        }
        for (u, v) in [(a, b), (b, a)] {
            if let Node::Mul(p, q) = self.node(u) {
                if let Some(c) = self.as_const(p) {
                    let m = self.mul(q, v);
                    return self.mul(self.constant(c), m);
                }
            }
        }
        // like factors: x^j · x^k -> x^(j+k)
        let (xa, ka) = self.split_pow(a);
        let (xb, kb) = self.split_pow(b);
        if xa == xb {
            if let Some(k) = ka.checked_add(kb) {
                return self.powi(xa, k);
            }
        }
        self.intern(Node::Mul(a, b))
    }

    /// `1 / a`.
    pub fn inv(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) => self.constant(1.0 / f64::from_bits(x)),
            Node::Inv(x) => x,
            Node::Powi(x, k) if k != i32::MIN => self.powi(x, -k),
            Node::Neg(x) => {
                let i = self.inv(x);
                self.neg(i)
            }
            // 1/(c·q) -> (1/c)·(1/q), as (c·q)^(−1) does (see `powi`), unless
            // 1/c overflows or underflows, which would change the value
            // where q is small or large
            Node::Mul(p, q) if self.as_const(p).is_some_and(|c| (1.0 / c).is_normal()) => {
                let c = self.as_const(p).unwrap_or(1.0);
                let i = self.inv(q);
                self.mul(self.constant(1.0 / c), i)
            }
            _ => self.intern(Node::Inv(a)),
        }
    }

    /// `a / b`.
    pub fn div(&self, a: Id, b: Id) -> Id {
        let ib = self.inv(b);
        self.mul(a, ib)
    }

    /// `a^k` for an integer `k`.
    pub fn powi(&self, a: Id, k: i32) -> Id {
        if k == 0 {
            return self.one();
        }
        if k == 1 {
            return a;
        }
        if k == -1 {
            return self.inv(a);
        }
        match self.node(a) {
            Node::Const(x) => self.constant(f64::from_bits(x).powi(k)),
            Node::Powi(x, j) => match j.checked_mul(k) {
                Some(jk) => self.powi(x, jk),
                None => self.intern(Node::Powi(a, k)),
            },
            Node::Inv(x) if k != i32::MIN => self.powi(x, -k),
            // (c·y)^k -> c^k · y^k, as c·y · c·y multiplies out
            Node::Mul(p, y) if self.as_const(p).is_some_and(|c| c.powi(k).is_normal()) => {
                let ck = self.constant(self.as_const(p).unwrap_or(1.0).powi(k));
                let yk = self.powi(y, k);
                self.mul(ck, yk)
            }
            Node::Neg(x) if k % 2 == 0 => self.powi(x, k),
            Node::Neg(x) => {
                let p = self.powi(x, k);
                self.neg(p)
            }
            _ => self.intern(Node::Powi(a, k)),
        }
    }

    /// `a^b` for a real exponent; integer constant exponents become [`Ctx::powi`]
    /// and `1/2` becomes [`Ctx::sqrt`].
    pub fn pow(&self, a: Id, b: Id) -> Id {
        if let Some(e) = self.as_const(b) {
            if e.fract() == 0.0 && e.abs() <= i32::MAX as f64 {
                return self.powi(a, e as i32);
            }
            if e == 0.5 {
                return self.sqrt(a);
            }
            if e == -0.5 {
                let s = self.sqrt(a);
                return self.inv(s);
            }
            if let Some(c) = self.as_const(a).and_then(|x| self.fold(x.powf(e))) {
                return c;
            }
        }
        self.intern(Node::Powf(a, b))
    }

    /// `sin a`.
    pub fn sin(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) if !f64::from_bits(x).is_infinite() => {
                self.constant(f64::from_bits(x).sin())
            }
            Node::Neg(x) => {
                let s = self.sin(x);
                self.neg(s)
            }
            _ => self.intern(Node::Sin(a)),
        }
    }

    /// `cos a`.
    pub fn cos(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) if !f64::from_bits(x).is_infinite() => {
                self.constant(f64::from_bits(x).cos())
            }
            Node::Neg(x) => self.cos(x),
            _ => self.intern(Node::Cos(a)),
        }
    }

    /// `tan a`, as `sin a / cos a`.
    pub fn tan(&self, a: Id) -> Id {
        let (s, c) = (self.sin(a), self.cos(a));
        self.div(s, c)
    }

    /// `√a`.
    pub fn sqrt(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) if f64::from_bits(x) >= 0.0 => self.constant(f64::from_bits(x).sqrt()),
            _ => self.intern(Node::Sqrt(a)),
        }
    }

    /// `exp a`.
    pub fn exp(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) => self.constant(f64::from_bits(x).exp()),
            Node::Ln(x) => x,
            _ => self.intern(Node::Exp(a)),
        }
    }

    /// `ln a`.
    pub fn ln(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) if f64::from_bits(x) > 0.0 => self.constant(f64::from_bits(x).ln()),
            Node::Exp(x) => x,
            _ => self.intern(Node::Ln(a)),
        }
    }

    /// `1/a` if `a` is finite and non-zero, else `0`.
    pub fn recip0(&self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(x) => self.constant(recip0(f64::from_bits(x))),
            _ => self.intern(Node::Recip0(a)),
        }
    }

    /// Sum of many terms (0 for none).
    pub fn sum<I: IntoIterator<Item = Id>>(&self, terms: I) -> Id {
        terms.into_iter().fold(self.zero(), |s, t| self.add(s, t))
    }

    /// A handle for operator syntax.
    pub fn ex(&self, id: Id) -> Ex<'_> {
        Ex { ctx: self, id }
    }
}

/// `1/x` if `x` is finite and non-zero, else `0` (see [`Node::Recip0`]).
pub fn recip0(x: f64) -> f64 {
    if x.is_finite() && x != 0.0 {
        1.0 / x
    } else {
        0.0
    }
}

/// An expression handle that supports `+ - * /` and unary `-`.
#[derive(Clone, Copy)]
pub struct Ex<'c> {
    /// The arena.
    pub ctx: &'c Ctx,
    /// The node.
    pub id: Id,
}

impl fmt::Debug for Ex<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.ctx.display(self.id))
    }
}

impl<'c> Ex<'c> {
    /// `sin self`.
    pub fn sin(self) -> Self {
        self.ctx.ex(self.ctx.sin(self.id))
    }
    /// `cos self`.
    pub fn cos(self) -> Self {
        self.ctx.ex(self.ctx.cos(self.id))
    }
    /// `√self`.
    pub fn sqrt(self) -> Self {
        self.ctx.ex(self.ctx.sqrt(self.id))
    }
    /// `self^k`.
    pub fn powi(self, k: i32) -> Self {
        self.ctx.ex(self.ctx.powi(self.id, k))
    }
}

macro_rules! binop {
    ($tr:ident, $m:ident, $f:ident) => {
        impl<'c> std::ops::$tr for Ex<'c> {
            type Output = Ex<'c>;
            fn $m(self, o: Ex<'c>) -> Ex<'c> {
                self.ctx.ex(self.ctx.$f(self.id, o.id))
            }
        }
        impl<'c> std::ops::$tr<f64> for Ex<'c> {
            type Output = Ex<'c>;
            fn $m(self, o: f64) -> Ex<'c> {
                let c = self.ctx.constant(o);
                self.ctx.ex(self.ctx.$f(self.id, c))
            }
        }
        impl<'c> std::ops::$tr<Ex<'c>> for f64 {
            type Output = Ex<'c>;
            fn $m(self, o: Ex<'c>) -> Ex<'c> {
                let c = o.ctx.constant(self);
                o.ctx.ex(o.ctx.$f(c, o.id))
            }
        }
    };
}
binop!(Add, add, add);
binop!(Sub, sub, sub);
binop!(Mul, mul, mul);
binop!(Div, div, div);

impl<'c> std::ops::Neg for Ex<'c> {
    type Output = Ex<'c>;
    fn neg(self) -> Ex<'c> {
        self.ctx.ex(self.ctx.neg(self.id))
    }
}
