//! What a mode is, in words a physicist uses: its shape per coordinate, each
//! body's share of its kinetic energy, and whether the test cylinders move
//! against each other (differential) or together (common).
//!
//! * **Kinetic-energy shares.** Each `kinetic` statement of the model file
//!   with a part `M_t = ∂²T_t/∂q̇∂q̇` of the mass matrix gets the share
//!   `qᴴ M_t q / qᴴ M q` of a mode with coordinate amplitudes `q` (velocity
//!   `s q`): the shares add up to 1, and they do not depend on the
//!   coordinates. Written one statement per body (as the bundled GGG models
//!   are: `T_a`, `T_o`, `T_i`), they are each body's share.
//! * **Label.** In a model that reports the test cylinders' centres of mass
//!   as `R_i` and `R_o` (the GGG models), a mode is `differential` when the
//!   cylinders' horizontal displacements differ more than they agree,
//!   `‖δR_i − δR_o‖ > ‖δR_i + δR_o‖ / 2`, and `common` otherwise.

use faer::c64;

use crate::model::{Model, ModelInfo};
use crate::modes::{Mode, Modes};
use crate::omega_of_hz;

/// A mode in words.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeCharacter {
    /// Coordinate amplitudes, scaled so that the largest is 1 (real, positive).
    pub shape: Vec<c64>,
    /// Each `kinetic` statement's share of the kinetic energy (name,
    /// share), in file order; empty when the model names none.
    pub energy_shares: Vec<(String, f64)>,
    /// `differential` or `common` (see the module docs), when the model
    /// reports `R_i` and `R_o`.
    pub label: Option<Label>,
}

/// The relative motion of the two test cylinders in a mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    /// The cylinders move against each other.
    Differential,
    /// The cylinders move together.
    Common,
}

impl Label {
    /// The name used in tables and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Label::Differential => "differential",
            Label::Common => "common",
        }
    }
}

/// The offsets of `R_i` and `R_o` among the vector reports' displacements
/// (see [`Mode::displacement`]), when the model reports both.
pub fn cylinder_offsets(info: &ModelInfo) -> Option<(usize, usize)> {
    let offset = |name: &str| {
        info.reports
            .iter()
            .filter(|r| r.dim == 3)
            .position(|r| r.name == name)
            .map(|k| 3 * k)
    };
    offset("R_i").zip(offset("R_o"))
}

/// The label of a mode from its vector reports' displacements, with the
/// test cylinders at the offsets `(i, o)` ([`cylinder_offsets`]).
pub fn label(displacement: &[c64], (i, o): (usize, usize)) -> Option<Label> {
    let d = displacement;
    if d.len() < i.max(o) + 3 {
        return None;
    }
    let (mut diff, mut sum) = (0.0, 0.0);
    for c in 0..2 {
        diff += (d[i + c] - d[o + c]).norm_sqr();
        sum += (d[i + c] + d[o + c]).norm_sqr();
    }
    Some(if diff.sqrt() > 0.5 * sum.sqrt() {
        Label::Differential
    } else {
        Label::Common
    })
}

/// The character of each mode of `modes` (same order), at the equilibrium
/// `q0` of the model with parameters `params`.
pub fn characterize(
    model: &dyn Model,
    q0: &[f64],
    params: &[f64],
    modes: &Modes,
) -> Vec<ModeCharacter> {
    let info = model.info();
    let n = info.n();
    let mut parts = vec![0.0; info.kinetic.len() * n * n];
    model.kinetic_terms(q0, omega_of_hz(modes.spin_hz), params, &mut parts);
    let terms: Vec<(&str, &[f64])> = info
        .kinetic
        .iter()
        .map(String::as_str)
        .zip(parts.chunks(n * n.max(1)))
        .collect();
    let cylinders = cylinder_offsets(info);
    modes
        .modes
        .iter()
        .map(|m| character(m, &terms, cylinders))
        .collect()
}

fn character(
    m: &Mode,
    terms: &[(&str, &[f64])],
    cylinders: Option<(usize, usize)>,
) -> ModeCharacter {
    let q: Vec<c64> = m.vector.iter().step_by(2).copied().collect();
    let n = q.len();
    let big = q
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .unwrap_or(c64::new(0.0, 0.0));
    let shape = if big.norm() > 0.0 {
        q.iter().map(|z| z / big).collect()
    } else {
        q.clone()
    };
    // qᴴ M_t q (real: M_t is symmetric).
    let energy = |mt: &[f64]| {
        let mut e = 0.0;
        for j in 0..n {
            for k in 0..n {
                e += (q[j].conj() * q[k]).re * mt[j * n + k];
            }
        }
        e
    };
    let energies: Vec<f64> = terms.iter().map(|t| energy(t.1)).collect();
    let total: f64 = energies.iter().sum();
    let energy_shares = if total > 0.0 {
        terms
            .iter()
            .zip(&energies)
            .map(|(t, e)| (t.0.to_string(), e / total))
            .collect()
    } else {
        Vec::new()
    };
    let label = cylinders.and_then(|c| label(&m.displacement, c));
    ModeCharacter {
        shape,
        energy_shares,
        label,
    }
}
