//! Linear time response at constant spin, by the exact propagator.
//!
//! About an equilibrium q⁰ the motion obeys `Ẋ = A X + G δp(t)` (interleaved
//! state, docs/physics.md §4), where `G`'s even rows are `M⁻¹ ∂r/∂p`: a parameter
//! that is the amplitude of an applied force is an input. Inputs here are
//! harmonic at one frequency Ω (0 for constant): `δp(t) = u_c cos Ωt + u_s sin Ωt`.
//! They are generated exactly by the exosystem `ż = [[0, −Ω], [Ω, 0]] z`,
//! `z(0) = (1, 0)`, so the augmented system is time-invariant and one matrix
//! exponential `Φ = exp(A_aug Δt)` advances it exactly: no step-size hunting.
//! A force fixed in the non-rotating frame is such an input at Ω = ω_s.

use nalgebra::{DMatrix, DVector};

use crate::error::SimError;
use crate::linear::{LinearOptions, linearize};
use crate::model::{Matrices, Model};
use crate::omega_of_hz;

/// The linear system about one equilibrium.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    /// Spin ν_s (Hz).
    pub spin_hz: f64,
    /// Equilibrium coordinates q⁰.
    pub q0: Vec<f64>,
    /// The five matrices at q⁰.
    pub matrices: Matrices,
    /// State matrix (2n × 2n, interleaved state).
    pub a: DMatrix<f64>,
    /// Input matrix (2n × n_params): response of `Ẋ` to each parameter.
    pub g: DMatrix<f64>,
}

/// Harmonic parameter inputs `δp(t) = u_c cos Ωt + u_s sin Ωt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Forcing {
    /// Ω (rad/s); 0 for constant inputs (then `u_s` is unused).
    pub omega: f64,
    /// Cosine amplitudes, one per parameter.
    pub u_cos: Vec<f64>,
    /// Sine amplitudes, one per parameter.
    pub u_sin: Vec<f64>,
}

impl Forcing {
    /// No input.
    pub fn none(n_params: usize) -> Self {
        Forcing {
            omega: 0.0,
            u_cos: vec![0.0; n_params],
            u_sin: vec![0.0; n_params],
        }
    }

    /// `δp(t)` at time `t`.
    pub fn at(&self, t: f64) -> Vec<f64> {
        let (c, s) = ((self.omega * t).cos(), (self.omega * t).sin());
        self.u_cos
            .iter()
            .zip(&self.u_sin)
            .map(|(a, b)| a * c + b * s)
            .collect()
    }
}

/// Linearize `model` at the equilibrium `q0` (spin in Hz) with its input matrix.
pub fn linear_system(
    model: &dyn Model,
    q0: &[f64],
    spin_hz: f64,
    params: &[f64],
    opts: &LinearOptions,
) -> Result<LinearSystem, SimError> {
    let info = model.info();
    let (n, np) = (info.n(), params.len());
    let (matrices, a) = linearize(model, q0, spin_hz, params, opts)?;
    let mut rp = vec![0.0; n * np];
    model.residual_params(q0, omega_of_hz(spin_hz), params, &mut rp);
    if let Some(k) = rp.iter().position(|x| !x.is_finite()) {
        return Err(SimError::NonFinite {
            spin_hz,
            quantity: format!(
                "∂r[{}]/∂{}",
                info.coordinates[k / np],
                info.params[k % np].name
            ),
        });
    }
    let m = DMatrix::from_row_slice(n, n, &matrices.m);
    let b = DMatrix::from_row_slice(n, np, &rp);
    let x = m.lu().solve(&b).ok_or(SimError::SingularMass {
        spin_hz,
        coordinates: Vec::new(),
        ratio: 0.0,
    })?;
    let mut g = DMatrix::zeros(2 * n, np);
    for j in 0..n {
        for k in 0..np {
            g[(2 * j + 1, k)] = x[(j, k)];
        }
    }
    Ok(LinearSystem {
        spin_hz,
        q0: q0.to_vec(),
        matrices,
        a,
        g,
    })
}

/// A sampled time response.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Sample times (s), `t_k = k Δt`.
    pub t: Vec<f64>,
    /// State deviation `X(t_k)` from equilibrium (interleaved q, q̇).
    pub x: Vec<Vec<f64>>,
}

impl LinearSystem {
    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.matrices.n
    }

    /// The augmented matrix `[[A, G U], [0, Ω J]]` with `U = [u_c u_s]`.
    fn augmented(&self, f: &Forcing) -> DMatrix<f64> {
        let m = self.a.nrows();
        let mut aug = DMatrix::zeros(m + 2, m + 2);
        aug.view_mut((0, 0), (m, m)).copy_from(&self.a);
        let uc = DVector::from_column_slice(&f.u_cos);
        let us = DVector::from_column_slice(&f.u_sin);
        let gc = &self.g * uc;
        let gs = &self.g * us;
        for i in 0..m {
            aug[(i, m)] = gc[i];
            aug[(i, m + 1)] = if f.omega == 0.0 { 0.0 } else { gs[i] };
        }
        aug[(m, m + 1)] = -f.omega;
        aug[(m + 1, m)] = f.omega;
        aug
    }

    /// Propagate the state deviation `x0` for `steps` steps of `dt` seconds
    /// under `forcing` with the exact propagator `exp(A_aug Δt)`.
    pub fn simulate(
        &self,
        x0: &[f64],
        forcing: &Forcing,
        dt: f64,
        steps: usize,
    ) -> Result<Response, SimError> {
        let m = self.a.nrows();
        if x0.len() != m
            || forcing.u_cos.len() != self.g.ncols()
            || forcing.u_sin.len() != self.g.ncols()
        {
            return Err(SimError::InvalidArgument(format!(
                "initial state has {} entries (needs {m}), forcing {}/{} (needs {})",
                x0.len(),
                forcing.u_cos.len(),
                forcing.u_sin.len(),
                self.g.ncols()
            )));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::InvalidArgument(format!(
                "time step {dt} s must be positive"
            )));
        }
        let phi = (self.augmented(forcing) * dt).exp();
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(SimError::NonFinite {
                spin_hz: self.spin_hz,
                quantity: format!(
                    "propagator exp(A Δt) for Δt = {} s (the response grows too fast: shorten Δt)",
                    crate::Num(dt)
                ),
            });
        }
        let mut state = DVector::zeros(m + 2);
        state.rows_mut(0, m).copy_from_slice(x0);
        state[m] = 1.0;
        let mut out = Response {
            t: Vec::with_capacity(steps + 1),
            x: Vec::with_capacity(steps + 1),
        };
        for k in 0..=steps {
            // (A stop request is looked for every 4096 steps.)
            if k % 4096 == 0 {
                crate::interrupt::check()?;
            }
            out.t.push(k as f64 * dt);
            out.x.push(state.rows(0, m).iter().copied().collect());
            if k < steps {
                state = &phi * &state;
            }
        }
        Ok(out)
    }

    /// The quadratic energy of the linear system, `½ q̇ᵀ M q̇ − ½ qᵀ A2 q`,
    /// conserved when there is no damping and no applied force (the
    /// gyroscopic part C2 does no work).
    pub fn energy(&self, x: &[f64]) -> f64 {
        let n = self.n();
        let (mut e, m, a2) = (0.0, &self.matrices.m, &self.matrices.a2);
        for j in 0..n {
            for k in 0..n {
                e += 0.5 * x[2 * j + 1] * m[j * n + k] * x[2 * k + 1]
                    - 0.5 * x[2 * j] * a2[j * n + k] * x[2 * k];
            }
        }
        e
    }

    /// `Ẋ = A X + G δp(t)` (for checks against ODE integrators).
    pub fn derivative(&self, x: &[f64], forcing: &Forcing, t: f64) -> Vec<f64> {
        let xv = DVector::from_column_slice(x);
        let dp = DVector::from_vec(forcing.at(t));
        (&self.a * xv + &self.g * dp).iter().copied().collect()
    }
}
