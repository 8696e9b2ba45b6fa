//! Thermal noise: the damping sources of a [`Plant`], their check against
//! fluctuation–dissipation, and the noise spectrum of each output.

use super::Plant;
use super::transfer::Workspace;
use crate::error::SimError;
use crate::omega_of_hz;

impl Plant {
    /// The damping sources that have thermal noise (all but the active
    /// forces), with their parts of B1, in the order of [`Plant::damping`].
    pub fn thermal_sources(&self) -> impl Iterator<Item = &(String, Vec<f64>)> {
        self.thermal_indices().map(|d| &self.damping[d])
    }

    /// The indices in [`Plant::damping`] of [`Plant::thermal_sources`].
    fn thermal_indices(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.damping.len()).filter(|&d| !self.active[d])
    }

    /// Check that every passive damping source ([`Plant::thermal_sources`])
    /// dissipates at this equilibrium, as fluctuation–dissipation needs
    /// ([`dissipation_of`]); the first that does not is named, with its most
    /// negative eigenvalue.
    pub fn check_dissipative(&self) -> Result<(), SimError> {
        let n = self.n();
        for (name, b1) in self.thermal_sources() {
            match dissipation_of(n, b1) {
                Dissipation::Dissipative => {}
                Dissipation::NotFinite => {
                    return Err(SimError::InvalidArgument(format!(
                        "the damping source `{name}` is not finite at the equilibrium"
                    )));
                }
                Dissipation::FeedsEnergy { lowest, largest } => {
                    return Err(SimError::InvalidArgument(format!(
                        "the damping source `{name}` is not dissipative at the equilibrium: its \
                         part of the dissipation matrix -sym(B1) has the eigenvalue {lowest:e} \
                         (its largest magnitude is {largest:e}); fluctuation-dissipation needs \
                         it positive semi-definite, so this source has no thermal noise (a \
                         negative damping coefficient or a negative dissipation term?)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// The one-sided thermal-noise PSD of output `row` at `f_hz` for the
    /// thermal energy `kt` = k_B T, in the model's energy unit (Boltzmann's
    /// constant of the model's declared units, [`crate::model::Units::boltzmann`],
    /// times the temperature), by fluctuation–dissipation: each passive
    /// damping source `d` ([`Plant::thermal_sources`], whose order the terms
    /// follow) drives the generalized forces with `S_F = −4 k_B T sym(B1_d)`,
    /// and `S_y = h S_F h^†` with `h` the output's row of `C Z(Ω)⁻¹`.
    pub fn thermal_noise(
        &self,
        f_hz: f64,
        kt: f64,
        row: usize,
        ws: &mut Workspace,
    ) -> Result<NoisePoint, SimError> {
        let n = self.n();
        if row >= self.outputs.len() {
            return Err(SimError::InvalidArgument(format!(
                "output row {row} out of range ({} outputs)",
                self.outputs.len()
            )));
        }
        // The output's row of C Z⁻¹ is h with Zᵀ hᵀ = cᵀ (one right-hand side).
        self.solve_transposed(f_hz, &self.c[row * n..(row + 1) * n], ws)?;
        let h = &ws.x;
        let quad = |b: &[f64]| {
            let mut s = 0.0;
            for j in 0..n {
                for k in 0..n {
                    let sym = 0.5 * (b[j * n + k] + b[k * n + j]);
                    s += (h[j] * h[k].conj()).re * sym;
                }
            }
            s
        };
        let terms: Vec<f64> = self
            .thermal_indices()
            .map(|d| {
                // A lossy potential's viscous equivalent is replaced by the
                // structural loss: S_F = 4 k_B T φK / (2π|f|).
                match self.loss.iter().find(|l| l.0 == Some(d)) {
                    Some((_, phi_k)) => 4.0 * kt * quad(phi_k) / omega_of_hz(f_hz.abs()) + 0.0,
                    // (+ 0.0: a source that does not act gives 0, not −0.)
                    None => -4.0 * kt * quad(&self.damping[d].1) + 0.0,
                }
            })
            .collect();
        Ok(NoisePoint {
            f_hz,
            psd: terms.iter().sum(),
            terms,
        })
    }
}

/// The thermal noise of one output at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct NoisePoint {
    /// Frequency (Hz).
    pub f_hz: f64,
    /// Total one-sided PSD (output unit² / Hz).
    pub psd: f64,
    /// Each passive damping source's part, in the order of
    /// [`Plant::thermal_sources`].
    pub terms: Vec<f64>,
}

/// How a damping source's part of B1 stands against fluctuation–dissipation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dissipation {
    /// `−sym(B1)` is positive semi-definite: the source only takes energy.
    Dissipative,
    /// An entry is not finite.
    NotFinite,
    /// `−sym(B1)` has an eigenvalue below `−1e-9` times its largest
    /// magnitude: the source feeds energy in, and has no thermal noise.
    FeedsEnergy {
        /// The most negative eigenvalue.
        lowest: f64,
        /// The largest eigenvalue magnitude.
        largest: f64,
    },
}

/// [`Dissipation`] of a source's part of B1 (`n × n`, row-major): the
/// force spectral density over `4 k_B T` is `−sym(B1)`, which must be
/// positive semi-definite.
pub fn dissipation_of(n: usize, b1: &[f64]) -> Dissipation {
    let d = nalgebra::DMatrix::from_fn(n, n, |j, k| -0.5 * (b1[j * n + k] + b1[k * n + j]));
    if d.iter().any(|x| !x.is_finite()) {
        return Dissipation::NotFinite;
    }
    let eig = nalgebra::SymmetricEigen::new(d).eigenvalues;
    let largest = eig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let lowest = eig.iter().copied().fold(f64::INFINITY, f64::min);
    if largest > 0.0 && lowest < -1e-9 * largest {
        Dissipation::FeedsEnergy { lowest, largest }
    } else {
        Dissipation::Dissipative
    }
}
