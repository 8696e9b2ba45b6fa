//! An independent expression tree for property tests.
//!
//! [`T`] is a plain, unsimplified tree. It is built into a [`Ctx`] (which
//! normalises as it goes) and it is also evaluated directly, two ways:
//!
//! * [`T::eval_err`]: plain `f64` recursion with a running first-order
//!   rounding-error bound, the reference for simplification and CSE;
//! * [`T::eval_hd`]: hyper-dual numbers, giving exact (to rounding) first and
//!   mixed second partial derivatives, the reference for `Ctx::diff`, with a
//!   running rounding-error bound of each part that scales the tolerance.
//!
//! The proptest [`strategy`] only builds `sqrt`, `ln` and `powf` over
//! arguments that are positive by construction (`c + a²` with `c > 0`, or
//! `exp a`).

use std::collections::HashMap;

use proptest::prelude::*;
use symlag::{Ctx, Id};

/// Number of symbols the trees range over.
pub const NSYM: usize = 4;
/// Their names.
pub const NAMES: [&str; NSYM] = ["x", "y", "z", "w"];

/// Machine epsilon.
pub const EPS: f64 = f64::EPSILON;

/// An unsimplified expression tree.
#[derive(Clone, Debug, PartialEq)]
pub enum T {
    Sym(usize),
    Const(f64),
    Add(Box<T>, Box<T>),
    Sub(Box<T>, Box<T>),
    Mul(Box<T>, Box<T>),
    Div(Box<T>, Box<T>),
    Neg(Box<T>),
    Powi(Box<T>, i32),
    /// Base positive by construction.
    Powf(Box<T>, Box<T>),
    Sin(Box<T>),
    Cos(Box<T>),
    /// Argument positive by construction.
    Sqrt(Box<T>),
    Exp(Box<T>),
    /// Argument positive by construction.
    Ln(Box<T>),
    Recip0(Box<T>),
}

fn b(t: T) -> Box<T> {
    Box::new(t)
}

impl T {
    /// Build into `cx` with the operand order as written.
    pub fn build(&self, cx: &Ctx, syms: &[Id]) -> Id {
        self.build_with(cx, syms, false)
    }

    /// Build into `cx` with every commutative operation's operands swapped
    /// (`a − b` as `(−b) + a`, `a / b` as `(1/b)·a`).
    pub fn build_commuted(&self, cx: &Ctx, syms: &[Id]) -> Id {
        self.build_with(cx, syms, true)
    }

    fn build_with(&self, cx: &Ctx, syms: &[Id], sw: bool) -> Id {
        let r = |t: &T| t.build_with(cx, syms, sw);
        match self {
            T::Sym(i) => syms[*i],
            T::Const(c) => cx.constant(*c),
            T::Add(a, b) if sw => cx.add(r(b), r(a)),
            T::Add(a, b) => cx.add(r(a), r(b)),
            T::Sub(a, b) if sw => {
                let nb = cx.neg(r(b));
                cx.add(nb, r(a))
            }
            T::Sub(a, b) => cx.sub(r(a), r(b)),
            T::Mul(a, b) if sw => cx.mul(r(b), r(a)),
            T::Mul(a, b) => cx.mul(r(a), r(b)),
            T::Div(a, b) if sw => {
                let ib = cx.inv(r(b));
                cx.mul(ib, r(a))
            }
            T::Div(a, b) => cx.div(r(a), r(b)),
            T::Neg(a) => cx.neg(r(a)),
            T::Powi(a, k) => cx.powi(r(a), *k),
            T::Powf(a, b) => cx.pow(r(a), r(b)),
            T::Sin(a) => cx.sin(r(a)),
            T::Cos(a) => cx.cos(r(a)),
            T::Sqrt(a) => cx.sqrt(r(a)),
            T::Exp(a) => cx.exp(r(a)),
            T::Ln(a) => cx.ln(r(a)),
            T::Recip0(a) => cx.recip0(r(a)),
        }
    }

    /// Replace symbol `k` by the tree `by`.
    pub fn substitute(&self, k: usize, by: &T) -> T {
        let s = |t: &T| b(t.substitute(k, by));
        match self {
            T::Sym(i) if *i == k => by.clone(),
            T::Sym(_) | T::Const(_) => self.clone(),
            T::Add(x, y) => T::Add(s(x), s(y)),
            T::Sub(x, y) => T::Sub(s(x), s(y)),
            T::Mul(x, y) => T::Mul(s(x), s(y)),
            T::Div(x, y) => T::Div(s(x), s(y)),
            T::Neg(x) => T::Neg(s(x)),
            T::Powi(x, n) => T::Powi(s(x), *n),
            T::Powf(x, y) => T::Powf(s(x), s(y)),
            T::Sin(x) => T::Sin(s(x)),
            T::Cos(x) => T::Cos(s(x)),
            T::Sqrt(x) => T::Sqrt(s(x)),
            T::Exp(x) => T::Exp(s(x)),
            T::Ln(x) => T::Ln(s(x)),
            T::Recip0(x) => T::Recip0(s(x)),
        }
    }

    /// Whether symbol `k` occurs.
    pub fn uses(&self, k: usize) -> bool {
        match self {
            T::Sym(i) => *i == k,
            T::Const(_) => false,
            T::Add(x, y) | T::Sub(x, y) | T::Mul(x, y) | T::Div(x, y) | T::Powf(x, y) => {
                x.uses(k) || y.uses(k)
            }
            T::Neg(x)
            | T::Powi(x, _)
            | T::Sin(x)
            | T::Cos(x)
            | T::Sqrt(x)
            | T::Exp(x)
            | T::Ln(x)
            | T::Recip0(x) => x.uses(k),
        }
    }

    /// Plain recursive value.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.eval_err(x).0
    }

    /// Value and a running first-order bound on its rounding error, in units
    /// of [`EPS`] (each elementary operation and libm call is taken to round
    /// within one unit, the propagated errors of the operands are added). A
    /// sum is bounded by its operands' magnitudes, not its own: normalisation
    /// reorders sums and folds their constants together, and a reordered sum
    /// rounds at the scale of its terms (`(w + 0.7) + 0.0025` is evaluated as
    /// `w + 0.7025`, which is 1e-16 off however much `w + 0.7` cancels).
    /// Every operation adds `f64::MIN_POSITIVE` units (the spacing of
    /// subnormals) for gradual underflow. A division by, or `recip0` of, a
    /// value within its error bound of zero gives a NaN bound: the result
    /// there is rounding noise (say `0/(ln(exp y) − y)`), not comparable.
    pub fn eval_err(&self, x: &[f64]) -> (f64, f64) {
        match self {
            T::Sym(_) | T::Const(_) => self.eval_err_node(x),
            _ => {
                let (v, e) = self.eval_err_node(x);
                (v, e + f64::MIN_POSITIVE)
            }
        }
    }

    fn eval_err_node(&self, x: &[f64]) -> (f64, f64) {
        match self {
            T::Sym(i) => (x[*i], 0.0),
            T::Const(c) => (*c, 0.0),
            T::Add(a, b) | T::Sub(a, b) => {
                let ((u, eu), (v, ev)) = (a.eval_err(x), b.eval_err(x));
                let r = if matches!(self, T::Add(..)) {
                    u + v
                } else {
                    u - v
                };
                (r, eu + ev + u.abs() + v.abs())
            }
            T::Mul(a, b) => {
                let ((u, eu), (v, ev)) = (a.eval_err(x), b.eval_err(x));
                let r = u * v;
                (r, eu * v.abs() + u.abs() * ev + r.abs() + EPS * eu * ev)
            }
            T::Div(a, b) => {
                let ((u, eu), (v, ev)) = (a.eval_err(x), b.eval_err(x));
                let r = u / v;
                if near_zero(v, ev) {
                    return (r, f64::NAN);
                }
                // |r|·(ev/|v|), not |r/v|·ev: r/v underflows to 0 when r is tiny and v huge
                (r, eu / v.abs() + r.abs() * (ev / v.abs()) + 2.0 * r.abs())
            }
            T::Neg(a) => {
                let (u, e) = a.eval_err(x);
                (-u, e)
            }
            T::Powi(a, k) => {
                let (u, e) = a.eval_err(x);
                let r = u.powi(*k);
                if *k < 0 && near_zero(u, e) {
                    return (r, f64::NAN);
                }
                let steps = 2.0 * (32 - k.unsigned_abs().leading_zeros()) as f64 + 1.0;
                (r, powi_propagated(u, e, *k) + steps * r.abs())
            }
            T::Powf(a, b) => {
                // a^b = exp(b ln a)
                let ((u, eu), (v, ev)) = (a.eval_err(x), b.eval_err(x));
                let r = u.powf(v);
                let dlog = (v / u).abs() * eu + u.ln().abs() * ev;
                (r, r.abs() * (dlog + 2.0))
            }
            T::Sin(a) => {
                let (u, e) = a.eval_err(x);
                (u.sin(), u.cos().abs() * e + u.sin().abs() + 1.0)
            }
            T::Cos(a) => {
                let (u, e) = a.eval_err(x);
                (u.cos(), u.sin().abs() * e + u.cos().abs() + 1.0)
            }
            T::Sqrt(a) => {
                let (u, e) = a.eval_err(x);
                let r = u.sqrt();
                (r, 0.5 * e / r + r)
            }
            T::Exp(a) => {
                let (u, e) = a.eval_err(x);
                let r = u.exp();
                (r, r * (e + 1.0))
            }
            T::Ln(a) => {
                let (u, e) = a.eval_err(x);
                let r = u.ln();
                (r, e / u + r.abs() + 1.0)
            }
            T::Recip0(a) => {
                let (u, e) = a.eval_err(x);
                let r = symlag::recip0(u);
                if u.is_finite() && !near_zero(u, e) {
                    (r, (r * e) * r + r.abs()) // (r·e)·r: r² alone may underflow
                } else {
                    (r, f64::NAN) // switched off by an overflow: not comparable
                }
            }
        }
    }

    /// Hyper-dual value along directions `i` and `j` (seeded `ε₁` on symbol `i`,
    /// `ε₂` on symbol `j`): `(f, ∂f/∂x_i, ∂f/∂x_j, ∂²f/∂x_i∂x_j)`, with a
    /// running first-order bound on the rounding error of each part, in units
    /// of [`EPS`].
    /// Points with an intermediate part above [`HD_LIMIT`] (or NaN) get a NaN
    /// error bound (to be skipped): there the hyper-dual parts overflow or
    /// underflow where the symbolic form may not. So do points with a
    /// non-zero part below `1/HD_LIMIT`, the mirror case: there the
    /// symbolic form may overflow where the hyper-dual parts do not (the
    /// derivative of `recip0(a)` is `−recip0(a²/a')`, whose `a²/a'` is
    /// 1e170 for `a' = 1e-170`, and its square overflows).
    pub fn eval_hd(&self, x: &[f64], i: usize, j: usize) -> (Hd, Hd) {
        let (h, e) = self.eval_hd_node(x, i, j);
        if !(h.max_abs() <= HD_LIMIT && e.max_abs() <= HD_LIMIT)
            || h.min_nonzero_abs() < 1.0 / HD_LIMIT
        {
            (h, Hd::cst(f64::NAN))
        } else {
            let u = match self {
                T::Sym(_) | T::Const(_) => 0.0,
                _ => f64::MIN_POSITIVE, // gradual underflow
            };
            (
                h,
                e.add(Hd {
                    v: u,
                    a: u,
                    b: u,
                    ab: u,
                }),
            )
        }
    }

    fn eval_hd_node(&self, x: &[f64], i: usize, j: usize) -> (Hd, Hd) {
        let r = |t: &T| t.eval_hd(x, i, j);
        match self {
            T::Sym(k) => {
                let h = Hd {
                    v: x[*k],
                    a: f64::from(u8::from(*k == i)),
                    b: f64::from(u8::from(*k == j)),
                    ab: 0.0,
                };
                (h, Hd::cst(0.0))
            }
            T::Const(c) => (Hd::cst(*c), Hd::cst(0.0)),
            // A sum's rounding at its operands' scale, as in `eval_err`:
            // normalisation reorders sums and folds their constants.
            T::Add(a, b) => {
                let ((u, eu), (v, ev)) = (r(a), r(b));
                let h = u.add(v);
                (h, eu.add(ev).add(u.abs()).add(v.abs()))
            }
            T::Sub(a, b) => {
                let ((u, eu), (v, ev)) = (r(a), r(b));
                let h = u.add(v.neg());
                (h, eu.add(ev).add(u.abs()).add(v.abs()))
            }
            T::Mul(a, b) => {
                let ((u, eu), (v, ev)) = (r(a), r(b));
                (u.mul(v), mul_err(u, eu, v, ev))
            }
            T::Div(a, b) => {
                let ((u, eu), (v, ev)) = (r(a), r(b));
                let (iv, eiv) = recip(v, ev);
                (u.mul(iv), mul_err(u, eu, iv, eiv))
            }
            T::Neg(a) => {
                let (u, e) = r(a);
                (u.neg(), e)
            }
            T::Powi(a, k) => {
                let (u, e) = r(a);
                if *k < 0 && near_zero(u.v, e.v) {
                    return (u, Hd::cst(f64::NAN));
                }
                let kf = f64::from(*k);
                let f = [
                    u.v.powi(*k),
                    kf * u.v.powi(*k - 1),
                    kf * (kf - 1.0) * u.v.powi(*k - 2),
                    kf * (kf - 1.0) * (kf - 2.0) * u.v.powi(*k - 3),
                ];
                // repeated squaring rounds about 2 log2 |k| times
                let steps = 2.0 * f64::from(32 - k.unsigned_abs().leading_zeros());
                let (h, mut eh) = chain(u, e, f, steps);
                // Each part's error from those of u and of its derivatives,
                // to all orders in u's (the chain's bound is of second
                // order, 0 for a cube at u = 0). The parts are k u^(k−1) u'
                // and k(k−1) u^(k−2) u'u' + k u^(k−1) u''; each derivative
                // of u is taken with its own error, as both may be 0.
                let p = |c: f64, j: i32| {
                    if c == 0.0 {
                        0.0
                    } else {
                        c.abs() * powi_propagated(u.v, e.v, j)
                    }
                };
                let (ua, ub, uab) = (
                    u.a.abs() + EPS * e.a,
                    u.b.abs() + EPS * e.b,
                    u.ab.abs() + EPS * e.ab,
                );
                eh.v += p(1.0, *k);
                eh.a += p(kf, *k - 1) * ua;
                eh.b += p(kf, *k - 1) * ub;
                eh.ab += p(kf * (kf - 1.0), *k - 2) * ua * ub + p(kf, *k - 1) * uab;
                (h, eh)
            }
            T::Powf(a, b) => {
                // a^b = exp(b ln a)
                let ((u, eu), (v, ev)) = (r(a), r(b));
                let (l, el) = ln(u, eu);
                let (p, ep) = (v.mul(l), mul_err(v, ev, l, el));
                let e = p.v.exp();
                chain(p, ep, [e; 4], 1.0)
            }
            T::Sin(a) => {
                let (u, e) = r(a);
                let (s, c) = u.v.sin_cos();
                chain(u, e, [s, c, -s, -c], 1.0)
            }
            T::Cos(a) => {
                let (u, e) = r(a);
                let (s, c) = u.v.sin_cos();
                chain(u, e, [c, -s, -c, s], 1.0)
            }
            T::Sqrt(a) => {
                let (u, e) = r(a);
                let s = u.v.sqrt();
                let f = [s, 0.5 / s, -0.25 / (s * u.v), 0.375 / (s * u.v * u.v)];
                chain(u, e, f, 1.0)
            }
            T::Exp(a) => {
                let (u, e) = r(a);
                let ex = u.v.exp();
                chain(u, e, [ex; 4], 1.0)
            }
            T::Ln(a) => {
                let (u, e) = r(a);
                ln(u, e)
            }
            T::Recip0(a) => {
                let (u, e) = r(a);
                if u.v.is_finite() && u.v != 0.0 {
                    recip(u, e)
                } else {
                    // switched off; an argument that overflowed, or is zero
                    // only by rounding, is flagged
                    let flag = !e.is_finite() || near_zero(u.v, e.v);
                    let e = if flag { f64::NAN } else { 0.0 };
                    (Hd::cst(0.0), Hd::cst(e))
                }
            }
        }
    }

    /// Number of nodes.
    pub fn size(&self) -> usize {
        match self {
            T::Sym(_) | T::Const(_) => 1,
            T::Add(x, y) | T::Sub(x, y) | T::Mul(x, y) | T::Div(x, y) | T::Powf(x, y) => {
                1 + x.size() + y.size()
            }
            T::Neg(x)
            | T::Powi(x, _)
            | T::Sin(x)
            | T::Cos(x)
            | T::Sqrt(x)
            | T::Exp(x)
            | T::Ln(x)
            | T::Recip0(x) => 1 + x.size(),
        }
    }
}

/// Whether `v`, with error bound `e` (in units of [`EPS`]), may be zero but
/// for rounding (never for an exact zero with a zero bound).
fn near_zero(v: f64, e: f64) -> bool {
    e > 0.0 && v.abs() <= 16.0 * EPS * e
}

/// The error of `u^k` propagated from an error bound `e` of `u` (both in
/// units of [`EPS`]), to all orders: |(|u| ± δ)^k − |u|^k| with δ = EPS·e
/// and the sign that grows it. To first order it is k·u^(k−1)·e, which is
/// 0 at u = 0, where the error is δ^k. Written as |u^k|·expm1(k·ln1p(±δ/|u|))
/// since u^(k−1) alone underflows where u^k does not (u = 1e279, k = −1);
/// for k < 0 the callers have checked that δ/|u| ≤ 1/16.
fn powi_propagated(u: f64, e: f64, k: i32) -> f64 {
    let delta = EPS * e;
    if k == 0 {
        0.0 // u^0 = 1 whatever u
    } else if u != 0.0 {
        let t = if k < 0 { -delta } else { delta } / u.abs();
        u.powi(k).abs() * (f64::from(k) * t.ln_1p()).exp_m1() / EPS
    } else {
        delta.powi(k) / EPS
    }
}

/// Largest intermediate part [`T::eval_hd`] accepts.
pub const HD_LIMIT: f64 = 1e100;

/// A hyper-dual number `v + a ε₁ + b ε₂ + ab ε₁ε₂` (`ε₁² = ε₂² = 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hd {
    pub v: f64,
    pub a: f64,
    pub b: f64,
    pub ab: f64,
}

impl Hd {
    pub fn cst(v: f64) -> Hd {
        Hd {
            v,
            a: 0.0,
            b: 0.0,
            ab: 0.0,
        }
    }
    fn abs(self) -> Hd {
        Hd {
            v: self.v.abs(),
            a: self.a.abs(),
            b: self.b.abs(),
            ab: self.ab.abs(),
        }
    }
    fn add(self, o: Hd) -> Hd {
        Hd {
            v: self.v + o.v,
            a: self.a + o.a,
            b: self.b + o.b,
            ab: self.ab + o.ab,
        }
    }
    fn neg(self) -> Hd {
        Hd {
            v: -self.v,
            a: -self.a,
            b: -self.b,
            ab: -self.ab,
        }
    }
    fn mul(self, o: Hd) -> Hd {
        Hd {
            v: self.v * o.v,
            a: self.a * o.v + self.v * o.a,
            b: self.b * o.v + self.v * o.b,
            ab: self.ab * o.v + self.a * o.b + self.b * o.a + self.v * o.ab,
        }
    }
    /// All four parts finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite() && self.a.is_finite() && self.b.is_finite() && self.ab.is_finite()
    }
    /// Largest absolute part.
    pub fn max_abs(&self) -> f64 {
        self.v
            .abs()
            .max(self.a.abs())
            .max(self.b.abs())
            .max(self.ab.abs())
    }

    /// The smallest magnitude among the non-zero parts (∞ if all are 0).
    pub fn min_nonzero_abs(&self) -> f64 {
        [self.v, self.a, self.b, self.ab]
            .into_iter()
            .filter(|p| *p != 0.0)
            .fold(f64::INFINITY, |m, p| m.min(p.abs()))
    }
}

/// `φ(u)` given `[φ, φ′, φ″, φ‴]` at `u.v`, and the error bound of the
/// result given the bound `e` of `u` (`ulps`: rounding of the `φ` values).
fn chain(u: Hd, e: Hd, f: [f64; 4], ulps: f64) -> (Hd, Hd) {
    let [f0, f1, f2, f3] = f;
    let h = Hd {
        v: f0,
        a: f1 * u.a,
        b: f1 * u.b,
        ab: f1 * u.ab + f2 * u.a * u.b,
    };
    let [g1, g2, g3] = [f1.abs(), f2.abs(), f3.abs()];
    // First-order terms, and the second-order ones (`EPS·e·e`) that carry the
    // error where the first-order ones vanish (at a zero of φ').
    let eh = Hd {
        v: g1 * e.v + ulps * f0.abs() + EPS * g2 * e.v * e.v,
        a: g2 * u.a.abs() * e.v + g1 * e.a + (ulps + 1.0) * h.a.abs() + EPS * g2 * e.v * e.a,
        b: g2 * u.b.abs() * e.v + g1 * e.b + (ulps + 1.0) * h.b.abs() + EPS * g2 * e.v * e.b,
        ab: (g2 * u.ab.abs() + g3 * (u.a * u.b).abs()) * e.v
            + g1 * e.ab
            + g2 * (u.b.abs() * e.a + u.a.abs() * e.b)
            + (ulps + 2.0) * ((f1 * u.ab).abs() + (f2 * u.a * u.b).abs())
            + EPS * (g2 * (e.v * e.ab + e.a * e.b) + g3 * e.v * e.v * (u.a * u.b).abs()),
    };
    (h, eh)
}

/// Error bound of `u·v` given the bounds of `u` and `v`: each product term
/// `p q` contributes `|p| e_q + e_p |q|` and the rounding of the sums.
fn mul_err(u: Hd, eu: Hd, v: Hd, ev: Hd) -> Hd {
    let t = |p: f64, ep: f64, q: f64, eq: f64| {
        ep * q.abs() + p.abs() * eq + 2.0 * (p * q).abs() + EPS * ep * eq
    };
    Hd {
        v: t(u.v, eu.v, v.v, ev.v),
        a: t(u.a, eu.a, v.v, ev.v) + t(u.v, eu.v, v.a, ev.a),
        b: t(u.b, eu.b, v.v, ev.v) + t(u.v, eu.v, v.b, ev.b),
        ab: t(u.ab, eu.ab, v.v, ev.v)
            + t(u.a, eu.a, v.b, ev.b)
            + t(u.b, eu.b, v.a, ev.a)
            + t(u.v, eu.v, v.ab, ev.ab),
    }
}

fn recip(u: Hd, e: Hd) -> (Hd, Hd) {
    if near_zero(u.v, e.v) {
        return (u, Hd::cst(f64::NAN));
    }
    let r = 1.0 / u.v;
    chain(
        u,
        e,
        [r, -r * r, 2.0 * r * r * r, -6.0 * r * r * r * r],
        1.0,
    )
}

fn ln(u: Hd, e: Hd) -> (Hd, Hd) {
    let r = 1.0 / u.v;
    chain(u, e, [u.v.ln(), r, -r * r, 2.0 * r * r * r], 1.0)
}

// ---------------------------------------------------------------------------
// Strategies

/// Constants: small integers, halves, and a few awkward values.
pub fn constant() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-3i32..=3).prop_map(f64::from),
        (-6i32..=6).prop_map(|k| f64::from(k) * 0.5),
        prop::sample::select(vec![0.1, -0.7, 1.0 / 3.0, std::f64::consts::PI, 2.5e-3]),
        -2.0..2.0f64,
    ]
}

/// A subtree that is positive whatever its argument.
fn positive(inner: BoxedStrategy<T>) -> BoxedStrategy<T> {
    prop_oneof![
        3 => (0.25..2.0f64, inner.clone())
            .prop_map(|(c, a)| T::Add(b(T::Const(c)), b(T::Powi(b(a), 2)))),
        1 => inner.clone().prop_map(|a| T::Exp(b(a))),
        1 => (0.25..2.0f64, inner).prop_map(|(c, a)| T::Add(b(T::Mul(b(a.clone()), b(a))), b(T::Const(c)))),
    ]
    .boxed()
}

/// Random trees over the first `nsym` symbols, up to about `size` nodes.
pub fn strategy_n(nsym: usize, depth: u32, size: u32) -> BoxedStrategy<T> {
    let leaf = prop_oneof![
        3 => (0..nsym).prop_map(T::Sym),
        1 => constant().prop_map(T::Const),
    ];
    leaf.prop_recursive(depth, size, 2, |inner| {
        let pos = positive(inner.clone());
        let exponent = prop_oneof![
            2 => inner.clone(),
            1 => prop::sample::select(vec![0.5, -0.5, 1.5, -1.25, 2.0, 1.0 / 3.0]).prop_map(T::Const),
        ];
        prop_oneof![
            3 => (inner.clone(), inner.clone()).prop_map(|(x, y)| T::Add(b(x), b(y))),
            3 => (inner.clone(), inner.clone()).prop_map(|(x, y)| T::Sub(b(x), b(y))),
            3 => (inner.clone(), inner.clone()).prop_map(|(x, y)| T::Mul(b(x), b(y))),
            2 => (inner.clone(), inner.clone()).prop_map(|(x, y)| T::Div(b(x), b(y))),
            1 => inner.clone().prop_map(|x| T::Neg(b(x))),
            2 => (inner.clone(), -3i32..=4).prop_map(|(x, k)| T::Powi(b(x), k)),
            1 => (pos.clone(), exponent).prop_map(|(x, y)| T::Powf(b(x), b(y))),
            1 => inner.clone().prop_map(|x| T::Sin(b(x))),
            1 => inner.clone().prop_map(|x| T::Cos(b(x))),
            1 => pos.clone().prop_map(|x| T::Sqrt(b(x))),
            1 => inner.clone().prop_map(|x| T::Exp(b(x))),
            1 => pos.prop_map(|x| T::Ln(b(x))),
            1 => inner.prop_map(|x| T::Recip0(b(x))),
        ]
    })
    .boxed()
}

/// Random trees over all [`NSYM`] symbols.
pub fn strategy() -> BoxedStrategy<T> {
    strategy_n(NSYM, 4, 24)
}

/// A random point, each coordinate in `[−2, 2]`.
pub fn point() -> impl Strategy<Value = [f64; NSYM]> {
    prop::array::uniform4(-2.0..2.0f64)
}

/// The symbols of [`NAMES`] in `cx`.
pub fn symbols(cx: &Ctx) -> Vec<Id> {
    NAMES.iter().map(|n| cx.symbol(n)).collect()
}

/// `Ctx::eval` at a point given per symbol.
pub fn ctx_eval(cx: &Ctx, e: Id, syms: &[Id], x: &[f64]) -> f64 {
    let map: HashMap<Id, f64> = syms.iter().copied().zip(x.iter().copied()).collect();
    cx.eval(e, &|s| map[&s])
}

/// `Ctx::eval_many` at a point given per symbol.
pub fn ctx_eval_many(cx: &Ctx, es: &[Id], syms: &[Id], x: &[f64]) -> Vec<f64> {
    let map: HashMap<Id, f64> = syms.iter().copied().zip(x.iter().copied()).collect();
    cx.eval_many(es, &|s| map[&s])
}

/// Whether a constant beyond ±1e±100 (say ∞ from `1/0`, or `exp(1/0.0025)`)
/// occurs in `e`: there folding and regrouping constants overflows where the
/// unfolded form may not, and `∞·0` may or may not arise.
pub fn has_extreme_constant(cx: &Ctx, e: Id) -> bool {
    let mut stack = vec![e];
    while let Some(id) = stack.pop() {
        if cx
            .as_const(id)
            .is_some_and(|c| c != 0.0 && !(1e-100..=1e100).contains(&c.abs()))
        {
            return true;
        }
        stack.extend(cx.node(id).children());
    }
    false
}
