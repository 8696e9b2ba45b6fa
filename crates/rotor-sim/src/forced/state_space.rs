//! The state-space form `ẋ = A x + B u`, `y = C x` of a [`Plant`].

use super::Plant;
use crate::dense::{lu_factor, lu_solve};
use crate::error::SimError;
use crate::model::ModelInfo;

impl Plant {
    /// The state-space form `Ẋ = A X + B u`, `y = C X + D u` in the
    /// interleaved state of docs/physics.md §4 (`X = [q_1, q̇_1, q_2, …]`).
    pub fn state_space(&self, info: &ModelInfo) -> Result<StateSpace, SimError> {
        let (n, m, p) = (self.n(), self.inputs.len(), self.outputs.len());
        let a = crate::linear::state_matrix(
            info,
            &self.matrices,
            self.spin_hz,
            &crate::LinearOptions::default(),
        )?;
        // B's even rows are M⁻¹ B.
        let mut mass = self.matrices.m.clone();
        let mut piv = vec![0; n];
        let mut minv_b = self.b.clone();
        if !lu_factor(n, &mut mass, &mut piv) {
            return Err(SimError::SingularMass {
                spin_hz: self.spin_hz,
                coordinates: Vec::new(),
                ratio: 0.0,
            });
        }
        lu_solve(n, &mass, &piv, &mut minv_b, m);
        let mut b = vec![0.0; 2 * n * m];
        for j in 0..n {
            b[(2 * j + 1) * m..(2 * j + 2) * m].copy_from_slice(&minv_b[j * m..(j + 1) * m]);
        }
        let mut c = vec![0.0; p * 2 * n];
        for r in 0..p {
            for j in 0..n {
                c[r * 2 * n + 2 * j] = self.c[r * n + j];
            }
        }
        let states = info
            .coordinates
            .iter()
            .zip(&info.rates)
            .flat_map(|(q, u)| [q.clone(), u.clone()])
            .collect();
        Ok(StateSpace {
            a: (0..2 * n)
                .flat_map(|i| (0..2 * n).map(move |j| (i, j)))
                .map(|(i, j)| a[(i, j)])
                .collect(),
            b,
            c,
            d: vec![0.0; p * m],
            states,
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
        })
    }
}

/// A state-space realization, row-major, with the names of its states,
/// inputs and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// A (2n × 2n).
    pub a: Vec<f64>,
    /// B (2n × inputs).
    pub b: Vec<f64>,
    /// C (outputs × 2n).
    pub c: Vec<f64>,
    /// D (outputs × inputs), zero: inputs do not enter the reports.
    pub d: Vec<f64>,
    /// State names (coordinate, rate, coordinate, …).
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
}
