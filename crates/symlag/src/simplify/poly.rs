//! Polynomials in atoms with integer exponents, and the rational numbers
//! their coefficients print as.

use std::collections::BTreeMap;

use crate::expr::Id;

/// A monomial: atoms with non-zero integer exponents, sorted by atom id.
pub(super) type Mono = Vec<(Id, i32)>;

/// A sum of monomials with real coefficients (never a zero coefficient).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Poly(pub(super) BTreeMap<Mono, f64>);

/// Products larger than this many terms are not expanded.
pub(super) const MAX_TERMS: usize = 4096;

/// Positive integer powers of sums are expanded up to this exponent.
pub(super) const MAX_EXPAND_POW: i32 = 4;

pub(super) fn mono_mul(a: &Mono, b: &Mono) -> Mono {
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

pub(super) fn mono_pow(a: &Mono, k: i32) -> Option<Mono> {
    a.iter()
        .map(|&(x, e)| e.checked_mul(k).map(|ek| (x, ek)))
        .collect()
}

impl Poly {
    pub(super) fn constant(c: f64) -> Poly {
        let mut p = Poly::default();
        if c != 0.0 {
            p.0.insert(Vec::new(), c);
        }
        p
    }

    pub(super) fn atom(id: Id, k: i32) -> Poly {
        let mut p = Poly::default();
        p.0.insert(vec![(id, k)], 1.0);
        p
    }

    pub(super) fn as_const(&self) -> Option<f64> {
        match self.0.len() {
            0 => Some(0.0),
            1 => self.0.get(&Vec::new()).copied(),
            _ => None,
        }
    }

    /// Add `c·m`. A sum that cancels to within rounding of its parts is
    /// zero: the coefficients come from exact model numbers, so a tiny
    /// remainder is the rounding of an exact cancellation.
    pub(super) fn add_term(&mut self, m: Mono, c: f64) {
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

    pub(super) fn add(&self, o: &Poly) -> Poly {
        let mut out = self.clone();
        for (m, &c) in &o.0 {
            out.add_term(m.clone(), c);
        }
        out
    }

    pub(super) fn scale(&self, s: f64) -> Poly {
        let mut out = Poly::default();
        for (m, &c) in &self.0 {
            out.add_term(m.clone(), c * s);
        }
        out
    }

    pub(super) fn mul(&self, o: &Poly) -> Poly {
        let mut out = Poly::default();
        for (ma, &ca) in &self.0 {
            for (mb, &cb) in &o.0 {
                out.add_term(mono_mul(ma, mb), ca * cb);
            }
        }
        out
    }

    pub(super) fn single(&self) -> Option<(&Mono, f64)> {
        (self.0.len() == 1).then(|| self.0.iter().next().map(|(m, &c)| (m, c)))?
    }
}

/// The rational `p/q` that `c` is to within rounding, for small `q`.
pub(super) fn rational(c: f64) -> Option<(i64, i64)> {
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

/// Total degree of a monomial (for term order: higher first).
pub(super) fn degree(m: &Mono) -> i32 {
    m.iter().map(|t| t.1.max(0)).sum()
}

/// Split `p = c · g · rest` with `c` the rational content, `g` the atoms
/// common to every term at their lowest power.
pub(super) fn split_content(p: &Poly) -> (f64, Mono, Poly) {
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
