//! The response to an input fixed in the non-rotating frame.

use faer::c64;

use super::Plant;
use super::transfer::Workspace;
use crate::error::SimError;
use crate::omega_of_hz;

impl Plant {
    /// The response to an input fixed in the non-rotating frame: the input
    /// pair `(x, y)` (indices into [`Plant::inputs`]) are the rotating-frame
    /// components of a unit vector along the non-rotating X, harmonic at
    /// `f_hz` (`cos 2πf t`; 0 for a static input), and the output pair
    /// `(x, y)` (indices into [`Plant::outputs`]) the rotating-frame
    /// components of a vector read in the non-rotating frame (X, Y).
    ///
    /// The input reaches the rotor at the rotating frequencies `f − ν_s` and
    /// `f + ν_s`; read back in the non-rotating frame the response has a term
    /// at `f` and images at `|f − 2ν_s|` and `f + 2ν_s` (docs/physics.md §9).
    /// Terms at the same frequency are added (at `f = 0` both images are at
    /// `2ν_s`; at `f = ν_s` one image is at `f`).
    pub fn inertial(
        &self,
        f_hz: f64,
        input: (usize, usize),
        output: (usize, usize),
    ) -> Result<InertialResponse, SimError> {
        let (m, p) = (self.inputs.len(), self.outputs.len());
        if input.0 >= m || input.1 >= m || output.0 >= p || output.1 >= p {
            return Err(SimError::InvalidArgument(format!(
                "input pair ({}, {}) or output pair ({}, {}) out of range \
                 ({m} inputs, {p} outputs)",
                input.0, input.1, output.0, output.1
            )));
        }
        if !(f_hz.is_finite() && f_hz >= 0.0) {
            return Err(SimError::InvalidArgument(format!(
                "the frequency of an input fixed in the non-rotating frame is {f_hz} Hz; \
                 it must be ≥ 0 (0 for a static input)"
            )));
        }
        let nu = self.spin_hz;
        let i = c64::new(0.0, 1.0);
        let half = 0.5;
        let mut ws = Workspace::default();
        let mut h = Vec::new();
        // The rotating-frame response to û at the (signed) frequency ν, as
        // the complex amplitudes of the output pair.
        let mut pair = |nu_rot: f64, sign: f64| -> Result<(c64, c64), SimError> {
            self.transfer_into(nu_rot, &mut ws, &mut h)?;
            let at = |r: usize| (h[r * m + input.0] + i * sign * h[r * m + input.1]) * half;
            Ok((at(output.0), at(output.1)))
        };
        // u' = ½ Re[(1, −i) e^{i(Ω−ω)t}] + ½ Re[(1, i) e^{i(Ω+ω)t}].
        let (a1x, a1y) = pair(f_hz - nu, -1.0)?;
        let (a2x, a2y) = pair(f_hz + nu, 1.0)?;
        // Read in the non-rotating frame, X + iY = e^{iωt} (x' + i y').
        let c1 = (a1x + i * a1y) * half; // e^{iΩt}
        let c3 = (a1x.conj() + i * a1y.conj()) * half; // e^{i(2ω−Ω)t}
        let c4 = (a2x + i * a2y) * half; // e^{i(2ω+Ω)t}
        let c2 = (a2x.conj() + i * a2y.conj()) * half; // e^{−iΩt}
        // Each exponential c e^{iθt} as the phasors of X = Re and Y = Im.
        let phasors = |c: c64| [c, -i * c];
        let direct = {
            let [x1, y1] = phasors(c1);
            let [x2, y2] = phasors(c2);
            [x1 + x2.conj(), y1 + y2.conj()]
        };
        let mut terms = vec![InertialTerm {
            f_hz,
            kind: InertialKind::Direct,
            h: direct,
        }];
        let lower = 2.0 * nu - f_hz;
        let [qx, qy] = phasors(c3);
        let image_lower = if lower < 0.0 {
            [qx.conj(), qy.conj()]
        } else {
            [qx, qy]
        };
        for (f, kind, h) in [
            (lower.abs(), InertialKind::ImageLower, image_lower),
            (f_hz + 2.0 * nu, InertialKind::ImageUpper, phasors(c4)),
        ] {
            match terms.iter_mut().find(|t| t.f_hz == f) {
                Some(t) => {
                    t.h[0] += h[0];
                    t.h[1] += h[1];
                }
                None => terms.push(InertialTerm { f_hz: f, kind, h }),
            }
        }
        Ok(InertialResponse {
            spin_hz: nu,
            f_hz,
            terms,
        })
    }
}

/// Which term of the response to an input fixed in the non-rotating frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertialKind {
    /// At the input's frequency f.
    Direct,
    /// The image at |f − 2ν_s|.
    ImageLower,
    /// The image at f + 2ν_s.
    ImageUpper,
}

impl InertialKind {
    /// The name used in tables and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            InertialKind::Direct => "direct",
            InertialKind::ImageLower => "image_lower",
            InertialKind::ImageUpper => "image_upper",
        }
    }
}

/// One frequency of the non-rotating-frame response.
#[derive(Debug, Clone, PartialEq)]
pub struct InertialTerm {
    /// Frequency (Hz, ≥ 0).
    pub f_hz: f64,
    /// Which term (the first, when terms at one frequency were added).
    pub kind: InertialKind,
    /// The phasors of the output's X and Y per unit input: the signal is
    /// `Re[h e^{2πi f t}]` (only the real part counts at `f = 0`).
    pub h: [c64; 2],
}

/// The non-rotating-frame response to an input fixed in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct InertialResponse {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// The input's frequency (Hz).
    pub f_hz: f64,
    /// The terms, by frequency: the direct term first.
    pub terms: Vec<InertialTerm>,
}

impl InertialResponse {
    /// The output pair (X, Y) at time `t` (s).
    pub fn at(&self, t: f64) -> [f64; 2] {
        let mut y = [0.0; 2];
        for term in &self.terms {
            let e = c64::cis(omega_of_hz(term.f_hz) * t);
            y[0] += (term.h[0] * e).re;
            y[1] += (term.h[1] * e).re;
        }
        y
    }
}
