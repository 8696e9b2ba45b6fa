//! H(f): the dynamic stiffness `Z(Ω)` of a [`Plant`] factored per frequency
//! (a complex LU), its solves, and the reusable [`Workspace`].

use faer::c64;

use super::Plant;
use crate::Size;
use crate::dense::{lu_back_step, lu_factor_step, lu_forward_step};
use crate::error::SimError;
use crate::omega_of_hz;

impl Plant {
    /// The dynamic stiffness `Z(Ω) = −Ω² M − iΩ (C2 + B1) − (A2 + A1)` at
    /// `f_hz`, into `z` (n × n, row-major).
    fn dynamic_stiffness(&self, f_hz: f64, z: &mut Vec<c64>) {
        let mt = &self.matrices;
        let w = omega_of_hz(f_hz);
        z.clear();
        z.extend((0..mt.m.len()).map(|e| {
            c64::new(
                -w * w * mt.m[e] - (mt.a2[e] + mt.a1[e]),
                -w * (mt.c2[e] + mt.b1[e]),
            )
        }));
        if !self.loss_sum.is_empty() {
            // The viscous equivalents swapped for the structural loss.
            let c = crate::hysteretic::frequency_factor(f_hz, self.spin_hz);
            for (z, k) in z.iter_mut().zip(&self.loss_sum) {
                z.im += c * k;
            }
        }
    }

    /// `Z(Ω)⁻¹ R` for the real `n × w` block `rhs`, into `x` (complex, n × w).
    fn solve(&self, f_hz: f64, rhs: &[f64], w: usize, ws: &mut Workspace) -> Result<(), SimError> {
        self.dynamic_stiffness(f_hz, &mut ws.z);
        self.factor_into_x(f_hz, rhs, w, ws)
    }

    /// `Z(Ω)⁻ᵀ r` for one real right-hand side `r`, into `ws.x`.
    pub(super) fn solve_transposed(
        &self,
        f_hz: f64,
        rhs: &[f64],
        ws: &mut Workspace,
    ) -> Result<(), SimError> {
        let n = self.n();
        self.dynamic_stiffness(f_hz, &mut ws.z);
        for j in 0..n {
            for k in j + 1..n {
                ws.z.swap(j * n + k, k * n + j);
            }
        }
        self.factor_into_x(f_hz, rhs, 1, ws)
    }

    /// Factor `ws.z` and solve it for the real `n × w` block `rhs`, into `ws.x`.
    fn factor_into_x(
        &self,
        f_hz: f64,
        rhs: &[f64],
        w: usize,
        ws: &mut Workspace,
    ) -> Result<(), SimError> {
        let n = self.n();
        ws.set_rhs(n, rhs);
        let [regular, ..] = solve_lanes(n, std::slice::from_mut(ws), w);
        self.check_solution(f_hz, regular, &ws.x)
    }

    /// The error of a solve at `f_hz` whose matrix was singular (`regular`
    /// false) or whose solution `x` is not finite.
    fn check_solution(&self, f_hz: f64, regular: bool, x: &[c64]) -> Result<(), SimError> {
        if !regular {
            return Err(SimError::InvalidArgument(format!(
                "the dynamic stiffness is singular at f = {} Hz (ν_s = {} Hz): \
                 an undamped mode sits exactly at this frequency",
                crate::Num(f_hz),
                crate::Num(self.spin_hz)
            )));
        }
        if x.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!("the response at f = {} Hz", crate::Num(f_hz)),
            });
        }
        Ok(())
    }

    /// `C x` for the solution `x = Z⁻¹ B` (outputs × inputs, row-major), into `h`.
    fn outputs_of(&self, x: &[c64], h: &mut Vec<c64>) {
        let (n, m, p) = (self.n(), self.inputs.len(), self.outputs.len());
        h.clear();
        for r in 0..p {
            for k in 0..m {
                let mut s = c64::new(0.0, 0.0);
                for j in 0..n {
                    s += x[j * m + k] * self.c[r * n + j];
                }
                h.push(s);
            }
        }
    }

    /// `H(f) = C Z(Ω)⁻¹ B` (outputs × inputs, row-major) into `h`.
    pub fn transfer_into(
        &self,
        f_hz: f64,
        ws: &mut Workspace,
        h: &mut Vec<c64>,
    ) -> Result<(), SimError> {
        self.solve(f_hz, &self.b, self.inputs.len(), ws)?;
        self.outputs_of(&ws.x, h);
        Ok(())
    }

    /// `H(f)` (outputs × inputs, row-major).
    pub fn transfer(&self, f_hz: f64) -> Result<Vec<c64>, SimError> {
        let mut h = Vec::new();
        self.transfer_into(f_hz, &mut Workspace::default(), &mut h)?;
        Ok(h)
    }

    /// `H(f)` at each frequency: one block of outputs × inputs per frequency.
    /// Four frequencies at a time (`LANES`), their factorizations and solves in
    /// lockstep (the same arithmetic as [`Plant::transfer`], so the same
    /// bits), so that the dependency chains of one overlap the others'.
    pub fn frequency_response(&self, freqs_hz: &[f64]) -> Result<Vec<Vec<c64>>, SimError> {
        let (n, m) = (self.n(), self.inputs.len());
        let mut lanes: [Workspace; LANES] = Default::default();
        let mut out = Vec::with_capacity(freqs_hz.len());
        for chunk in freqs_hz.chunks(LANES) {
            let lanes = &mut lanes[..chunk.len()];
            for (ws, &f) in lanes.iter_mut().zip(chunk) {
                self.dynamic_stiffness(f, &mut ws.z);
                ws.set_rhs(n, &self.b);
            }
            let regular = solve_lanes(n, lanes, m);
            for ((ws, &f), ok) in lanes.iter().zip(chunk).zip(regular) {
                self.check_solution(f, ok, &ws.x)?;
                let mut h = Vec::with_capacity(self.outputs.len() * m);
                self.outputs_of(&ws.x, &mut h);
                out.push(h);
            }
        }
        Ok(out)
    }
}

/// The frequencies [`Plant::frequency_response`] solves together.
const LANES: usize = 4;

wide_fn! {
    /// [`factor_solve_lanes`] for the size `n` (known at compile time for
    /// small models: unrolled), in the AVX2 build where the CPU has it (the
    /// same results to the bit, see `wide_fn!` in lib.rs).
    fn solve_lanes(n: usize, lanes: &mut [Workspace], w: usize) -> [bool; LANES] => solve_lanes_sized
}

#[inline(always)]
fn solve_lanes_sized(n: usize, lanes: &mut [Workspace], w: usize) -> [bool; LANES] {
    with_size!(n, s => factor_solve_lanes(s.get(), lanes, w))
}

/// Factor each workspace's `z` and solve `z X = x` in place (`w` columns),
/// the LU's steps taken in lockstep across them (one workspace: the plain
/// LU); whether each `z` was regular.
#[inline(always)]
fn factor_solve_lanes(n: usize, lanes: &mut [Workspace], w: usize) -> [bool; LANES] {
    let mut ok = [true; LANES];
    for k in 0..n {
        for (ws, ok) in lanes.iter_mut().zip(&mut ok) {
            *ok = *ok && lu_factor_step(n, n, &mut ws.z, &mut ws.piv, k);
        }
    }
    for k in 0..n {
        for (ws, _) in lanes.iter_mut().zip(&ok).filter(|(_, ok)| **ok) {
            lu_forward_step(n, n, &ws.z, &ws.piv, &mut ws.x, w, k);
        }
    }
    for i in (0..n).rev() {
        for (ws, _) in lanes.iter_mut().zip(&ok).filter(|(_, ok)| **ok) {
            lu_back_step(n, n, &ws.z, &mut ws.x, w, i);
        }
    }
    ok
}

/// Reusable buffers for the per-frequency solves.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    z: Vec<c64>,
    piv: Vec<usize>,
    pub(super) x: Vec<c64>,
}

impl Workspace {
    /// Make `x` the real `n × w` block `rhs` as complex numbers, ready for
    /// a solve of an `n × n` matrix.
    fn set_rhs(&mut self, n: usize, rhs: &[f64]) {
        self.piv.resize(n, 0);
        self.x.clear();
        self.x.extend(rhs.iter().map(|&v| c64::new(v, 0.0)));
    }
}
