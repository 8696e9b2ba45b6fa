//! Four complex LU solves side by side, for the frequency response: each
//! entry of the four matrices (and right-hand sides) is kept as the four
//! lanes' real parts and their imaginary parts ([`Quad`]), so that one
//! vector instruction takes the same step in all four (an AVX2 register
//! holds one part of all four lanes).
//!
//! Each lane's arithmetic is that of dense.rs's LU on `c64` (`num_complex`'s
//! multiplication, reciprocal and division), operation for operation and in
//! the same order, so that a lane's solution is the one-matrix LU's to the
//! bit. Unused lanes solve the identity.

use faer::c64;

use crate::Size;

/// The matrices solved side by side.
pub(super) const LANES: usize = 4;

/// One entry of the four lanes: `c64` per lane, as two arrays.
#[derive(Debug, Clone, Copy, Default)]
struct Quad {
    re: [f64; LANES],
    im: [f64; LANES],
}

impl Quad {
    /// `(a + ib)(c + id) = (ac − bd) + i(ad + bc)`, lane by lane.
    #[inline(always)]
    fn mul(self, o: Quad) -> Quad {
        let mut r = Quad::default();
        for l in 0..LANES {
            r.re[l] = self.re[l] * o.re[l] - self.im[l] * o.im[l];
            r.im[l] = self.re[l] * o.im[l] + self.im[l] * o.re[l];
        }
        r
    }

    /// `self −= o`.
    #[inline(always)]
    fn sub_assign(&mut self, o: Quad) {
        for l in 0..LANES {
            self.re[l] -= o.re[l];
            self.im[l] -= o.im[l];
        }
    }

    /// `1 / z = (re − i im) / |z|²`.
    #[inline(always)]
    fn inv(self) -> Quad {
        let mut r = Quad::default();
        for l in 0..LANES {
            let norm_sqr = self.re[l] * self.re[l] + self.im[l] * self.im[l];
            r.re[l] = self.re[l] / norm_sqr;
            r.im[l] = -self.im[l] / norm_sqr;
        }
        r
    }

    /// `self /= o = self · conj(o) / |o|²`.
    #[inline(always)]
    fn div_assign(&mut self, o: Quad) {
        for l in 0..LANES {
            let norm_sqr = o.re[l] * o.re[l] + o.im[l] * o.im[l];
            let re = self.re[l] * o.re[l] + self.im[l] * o.im[l];
            let im = self.im[l] * o.re[l] - self.re[l] * o.im[l];
            self.re[l] = re / norm_sqr;
            self.im[l] = im / norm_sqr;
        }
    }

    /// `|re| + |im|` of lane `l`, the size a pivot is chosen by.
    #[inline(always)]
    fn magnitude(&self, l: usize) -> f64 {
        self.re[l].abs() + self.im[l].abs()
    }

    #[inline(always)]
    fn get(&self, l: usize) -> c64 {
        c64::new(self.re[l], self.im[l])
    }

    #[inline(always)]
    fn set(&mut self, l: usize, z: c64) {
        (self.re[l], self.im[l]) = (z.re, z.im);
    }

    /// Swap lane `l` of `a` and `b`.
    #[inline(always)]
    fn swap_lane(a: &mut Quad, b: &mut Quad, l: usize) {
        std::mem::swap(&mut a.re[l], &mut b.re[l]);
        std::mem::swap(&mut a.im[l], &mut b.im[l]);
    }
}

/// Four `n × n` systems `Z X = R`, `R` an `n × w` block, solved side by side.
#[derive(Debug, Clone)]
pub(super) struct Lanes {
    n: usize,
    w: usize,
    /// The four `Z` (then their factors), row-major.
    z: Vec<Quad>,
    /// The four right-hand sides (then the solutions), row-major.
    x: Vec<Quad>,
    /// `piv[k][l]`: the row swapped with row `k` at step `k` in lane `l`.
    piv: Vec<[usize; LANES]>,
}

impl Lanes {
    /// Four `n × n` systems of `w` right-hand sides, each the identity with
    /// a zero right-hand side until [`Lanes::load`] sets it.
    pub(super) fn new(n: usize, w: usize) -> Self {
        let mut lanes = Lanes {
            n,
            w,
            z: vec![Quad::default(); n * n],
            x: vec![Quad::default(); n * w],
            piv: vec![[0; LANES]; n],
        };
        (0..LANES).for_each(|l| lanes.unload(l));
        lanes
    }

    /// Make lane `l` the identity with a zero right-hand side again.
    pub(super) fn unload(&mut self, l: usize) {
        let n = self.n;
        let one = c64::new(1.0, 0.0);
        let zero = c64::new(0.0, 0.0);
        for (e, q) in self.z.iter_mut().enumerate() {
            q.set(l, if e % (n + 1) == 0 { one } else { zero });
        }
        self.x.iter_mut().for_each(|q| q.set(l, zero));
    }

    /// Lane `l`'s system: the entries of `Z` (`z`, row by row) and the
    /// real block `rhs`.
    #[inline(always)]
    pub(super) fn load(&mut self, l: usize, z: impl Iterator<Item = c64>, rhs: &[f64]) {
        for (q, v) in self.z.iter_mut().zip(z) {
            q.set(l, v);
        }
        for (q, &v) in self.x.iter_mut().zip(rhs) {
            q.set(l, c64::new(v, 0.0));
        }
    }

    /// Lane `l`'s solution (`n × w`, row-major).
    pub(super) fn solution(&self, l: usize) -> impl Iterator<Item = c64> + '_ {
        self.x.iter().map(move |q| q.get(l))
    }

    /// Factor and solve all four; whether each lane's `Z` was regular (a
    /// lane whose pivot is zero is left unsolved).
    pub(super) fn solve(&mut self) -> [bool; LANES] {
        solve_wide(self)
    }
}

wide_fn! {
    /// [`solve_sized`] in the AVX2 build where the CPU has it (the same
    /// results to the bit, see `wide_fn!` in lib.rs).
    fn solve_wide(lanes: &mut Lanes) -> [bool; LANES] => solve_sized
}

#[inline(always)]
fn solve_sized(lanes: &mut Lanes) -> [bool; LANES] {
    with_size!(lanes.n, s => factor_solve(s.get(), lanes))
}

/// The LU of each lane with partial pivoting (the largest `|re| + |im|`,
/// the last of equal ones; rows swapped from the pivot column on), then
/// the forward and back substitutions: dense.rs's `lu_factor_step`,
/// `lu_forward_step` and `lu_back_step` in every lane.
#[inline(always)]
fn factor_solve(n: usize, lanes: &mut Lanes) -> [bool; LANES] {
    let w = lanes.w;
    let (z, x, piv) = (
        &mut lanes.z[..n * n],
        &mut lanes.x[..n * w],
        &mut lanes.piv[..n],
    );
    let mut ok = [true; LANES];
    for k in 0..n {
        for (l, ok) in ok.iter_mut().enumerate() {
            piv[k][l] = k;
            if !*ok {
                continue;
            }
            let (mut p, mut best) = (k, z[k * n + k].magnitude(l));
            for i in k + 1..n {
                let v = z[i * n + k].magnitude(l);
                if v.total_cmp(&best).is_ge() {
                    (p, best) = (i, v);
                }
            }
            if z[p * n + k].get(l) == c64::new(0.0, 0.0) {
                *ok = false;
                continue;
            }
            piv[k][l] = p;
            if p != k {
                for j in k..n {
                    let (top, bottom) = z.split_at_mut(p * n);
                    Quad::swap_lane(&mut top[k * n + j], &mut bottom[j], l);
                }
            }
        }
        let inv = z[k * n + k].inv();
        for i in k + 1..n {
            let f = z[i * n + k].mul(inv);
            z[i * n + k] = f;
            for j in k + 1..n {
                let u = z[k * n + j];
                z[i * n + j].sub_assign(f.mul(u));
            }
        }
    }
    for k in 0..n {
        for (l, &p) in piv[k].iter().enumerate() {
            if p != k {
                for c in 0..w {
                    let (top, bottom) = x.split_at_mut(p * w);
                    Quad::swap_lane(&mut top[k * w + c], &mut bottom[c], l);
                }
            }
        }
        for i in k + 1..n {
            let f = z[i * n + k];
            for c in 0..w {
                let v = x[k * w + c];
                x[i * w + c].sub_assign(f.mul(v));
            }
        }
    }
    for i in (0..n).rev() {
        for j in i + 1..n {
            let f = z[i * n + j];
            for c in 0..w {
                let v = x[j * w + c];
                x[i * w + c].sub_assign(f.mul(v));
            }
        }
        let d = z[i * n + i];
        for c in 0..w {
            x[i * w + c].div_assign(d);
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::{lu_factor, lu_solve};

    /// Entries from a small set of values, so that pivot magnitudes tie.
    fn entries(seed: u64, count: usize) -> Vec<c64> {
        let mut s = seed;
        (0..count)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let pick = |b: u64| [-2.0, -0.5, 0.0, 0.25, 1.0, 3.0, 1e-9][(b % 7) as usize];
                c64::new(pick(s >> 33), pick(s >> 45))
            })
            .collect()
    }

    /// Every lane's solution is dense.rs's LU on `c64` to the bit, for the
    /// sizes unrolled at compile time and the general one, and a singular
    /// lane is reported without touching the others.
    #[test]
    fn each_lane_is_the_one_matrix_lu_to_the_bit() {
        for n in 1..=12 {
            for w in 1..=3 {
                let mut lanes = Lanes::new(n, w);
                let mut expected = Vec::new();
                for l in 0..LANES {
                    let mut z = entries((n * 100 + w * 10 + l) as u64, n * n);
                    if l == 2 {
                        // A zero column: singular.
                        (0..n).for_each(|i| z[i * n + n / 2] = c64::new(0.0, 0.0));
                    }
                    let rhs: Vec<f64> = (0..n * w).map(|k| k as f64 - 1.5).collect();
                    lanes.load(l, z.iter().copied(), &rhs);
                    let mut piv = vec![0; n];
                    let regular = lu_factor(n, &mut z, &mut piv);
                    let mut x: Vec<c64> = rhs.iter().map(|&v| c64::new(v, 0.0)).collect();
                    if regular {
                        lu_solve(n, &z, &piv, &mut x, w);
                    }
                    expected.push((regular, x));
                }
                let regular = lanes.solve();
                for (l, (ok, x)) in expected.iter().enumerate() {
                    assert_eq!(regular[l], *ok, "n {n} w {w} lane {l}");
                    if *ok {
                        let got: Vec<c64> = lanes.solution(l).collect();
                        let bits = |v: &[c64]| -> Vec<(u64, u64)> {
                            v.iter().map(|z| (z.re.to_bits(), z.im.to_bits())).collect()
                        };
                        assert_eq!(bits(&got), bits(x), "n {n} w {w} lane {l}");
                    }
                }
                assert!(!regular[2], "n {n}: the singular lane");
            }
        }
    }

    /// Lanes left unloaded solve the identity with a zero right-hand side.
    #[test]
    fn unused_lanes_stay_regular_and_zero() {
        let mut lanes = Lanes::new(3, 2);
        lanes.load(0, entries(7, 9).into_iter(), &[1.0; 6]);
        let regular = lanes.solve();
        for (l, regular) in regular.iter().enumerate().skip(1) {
            assert!(regular);
            assert!(lanes.solution(l).all(|z| z == c64::new(0.0, 0.0)));
        }
    }
}
