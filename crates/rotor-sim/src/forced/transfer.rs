//! H(f): the dynamic stiffness `Z(Ω)` of a [`Plant`] factored per frequency
//! (a complex LU), its solves, and the reusable [`Workspace`].

use faer::c64;

use super::Plant;
use super::lanes::{LANES, Lanes};
use crate::Size;
use crate::dense::{lu_factor, lu_solve};
use crate::error::SimError;
use crate::omega_of_hz;

impl Plant {
    /// The dynamic stiffness `Z(Ω) = −Ω² M − iΩ (C2 + B1) − (A2 + A1)` at
    /// `f_hz`, into `ws.z` (n × n, row-major).
    fn dynamic_stiffness(&self, f_hz: f64, ws: &mut Workspace) {
        self.parts_into(&mut ws.parts);
        ws.z.clear();
        ws.z.extend(self.dynamic_stiffness_entries(&ws.parts, f_hz));
    }

    /// `Z(Ω)`'s parts that do not depend on `Ω`, into `parts`.
    fn parts_into(&self, parts: &mut Parts) {
        let mt = &self.matrices;
        let sum = |a: &[f64], b: &[f64], out: &mut Vec<f64>| {
            out.clear();
            out.extend(a.iter().zip(b).map(|(a, b)| a + b));
        };
        sum(&mt.a2, &mt.a1, &mut parts.stiffness);
        sum(&mt.c2, &mt.b1, &mut parts.damping);
    }

    /// The entries of [`Plant::dynamic_stiffness`], row by row, from its
    /// `parts`.
    #[inline(always)]
    fn dynamic_stiffness_entries<'a>(
        &'a self,
        parts: &'a Parts,
        f_hz: f64,
    ) -> impl Iterator<Item = c64> + 'a {
        let w = omega_of_hz(f_hz);
        // With a structural loss, the viscous equivalents swapped for it.
        let loss = (!self.loss_sum.is_empty()).then(|| {
            let c = crate::hysteretic::frequency_factor(f_hz, self.spin_hz);
            (c, &self.loss_sum[..])
        });
        let entries = self
            .matrices
            .m
            .iter()
            .zip(&parts.stiffness)
            .zip(&parts.damping);
        entries.enumerate().map(move |(e, ((m, k), d))| {
            let mut z = c64::new(-w * w * m - k, -w * d);
            if let Some((c, loss)) = loss {
                z.im += c * loss[e];
            }
            z
        })
    }

    /// `Z(Ω)⁻¹ R` for the real `n × w` block `rhs`, into `x` (complex, n × w).
    fn solve(&self, f_hz: f64, rhs: &[f64], w: usize, ws: &mut Workspace) -> Result<(), SimError> {
        self.dynamic_stiffness(f_hz, ws);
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
        self.dynamic_stiffness(f_hz, ws);
        for j in 0..n {
            for k in j + 1..n {
                ws.z.swap(j * n + k, k * n + j);
            }
        }
        self.factor_into_x(f_hz, rhs, 1, ws)
    }

    /// Factor `ws.z` and solve it for the real `n × w` block `rhs`, into `ws.x`
    /// (dense.rs's LU: a lane of `Lanes` computes the same bits).
    fn factor_into_x(
        &self,
        f_hz: f64,
        rhs: &[f64],
        w: usize,
        ws: &mut Workspace,
    ) -> Result<(), SimError> {
        let n = self.n();
        ws.piv.resize(n, 0);
        ws.x.clear();
        ws.x.extend(rhs.iter().map(|&v| c64::new(v, 0.0)));
        let regular = factor_solve(n, &mut ws.z, &mut ws.piv, &mut ws.x, w);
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

    /// `C x` for the solution `x = Z⁻¹ B` (outputs × inputs, row-major),
    /// appended to `h`.
    fn outputs_of(&self, x: &[c64], h: &mut Vec<c64>) {
        let (n, m, p) = (self.n(), self.inputs.len(), self.outputs.len());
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
        h.clear();
        self.outputs_of(&ws.x, h);
        Ok(())
    }

    /// `H(f)` (outputs × inputs, row-major).
    pub fn transfer(&self, f_hz: f64) -> Result<Vec<c64>, SimError> {
        let mut h = Vec::new();
        self.transfer_into(f_hz, &mut Workspace::default(), &mut h)?;
        Ok(h)
    }

    /// `H(f)` at each frequency (an outputs × inputs block each). Four
    /// frequencies at a time, their factorizations and solves side by side
    /// (the same arithmetic as [`Plant::transfer`], so the same bits).
    pub fn frequency_response(&self, freqs_hz: &[f64]) -> Result<FrequencyResponse, SimError> {
        let (n, m) = (self.n(), self.inputs.len());
        let width = self.outputs.len() * m;
        let mut lanes = Lanes::new(n, m);
        let mut parts = Parts::default();
        self.parts_into(&mut parts);
        let mut x = Vec::with_capacity(n * m);
        let mut values = Vec::with_capacity(freqs_hz.len() * width);
        for chunk in freqs_hz.chunks(LANES) {
            for (l, &f) in chunk.iter().enumerate() {
                lanes.load(l, self.dynamic_stiffness_entries(&parts, f), &self.b);
            }
            // The last chunk's lanes past its end: the identity.
            (chunk.len()..LANES).for_each(|l| lanes.unload(l));
            let regular = lanes.solve();
            for (l, (&f, ok)) in chunk.iter().zip(regular).enumerate() {
                x.clear();
                x.extend(lanes.solution(l));
                self.check_solution(f, ok, &x)?;
                self.outputs_of(&x, &mut values);
            }
        }
        Ok(FrequencyResponse {
            len: freqs_hz.len(),
            width,
            values,
        })
    }
}

/// `H(f)` at many frequencies ([`Plant::frequency_response`]): at each, the
/// outputs × inputs block (row-major), the blocks one after another.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyResponse {
    /// The frequencies (kept: with no inputs or outputs the blocks are empty).
    len: usize,
    width: usize,
    values: Vec<c64>,
}

impl FrequencyResponse {
    /// The number of frequencies.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no frequencies.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The entries of one block: outputs × inputs.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The block at frequency `k` (outputs × inputs, row-major).
    pub fn at(&self, k: usize) -> &[c64] {
        &self.values[k * self.width..(k + 1) * self.width]
    }

    /// The blocks, frequency by frequency.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[c64]> + '_ {
        (0..self.len()).map(|k| self.at(k))
    }

    /// All entries, frequency by frequency (frequencies × width, row-major).
    pub fn as_slice(&self) -> &[c64] {
        &self.values
    }
}

/// Reusable buffers for the per-frequency solves.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    parts: Parts,
    z: Vec<c64>,
    piv: Vec<usize>,
    pub(super) x: Vec<c64>,
}

/// The parts of `Z(Ω)` that do not depend on `Ω`: the stiffness `A2 + A1`
/// and the damping `C2 + B1` (n × n, row-major), summed once for many
/// frequencies.
#[derive(Debug, Clone, Default)]
struct Parts {
    stiffness: Vec<f64>,
    damping: Vec<f64>,
}

wide_fn! {
    /// [`factor_solve_sized`] in the AVX2 build where the CPU has it.
    fn factor_solve(n: usize, z: &mut [c64], piv: &mut [usize], x: &mut [c64], w: usize) -> bool
        => factor_solve_sized
}

/// LU-factor the `n × n` `z` and solve it for the `n × w` block `x` in
/// place, the size known at compile time for small models (unrolled);
/// whether `z` was regular.
#[inline(always)]
fn factor_solve_sized(n: usize, z: &mut [c64], piv: &mut [usize], x: &mut [c64], w: usize) -> bool {
    with_size!(n, s => {
        let n = s.get();
        let regular = lu_factor(n, z, piv);
        if regular {
            lu_solve(n, z, piv, x, w);
        }
        regular
    })
}
