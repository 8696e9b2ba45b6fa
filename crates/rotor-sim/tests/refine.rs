//! Continuation of eigenpairs along a sweep on a model with 20 coordinates
//! (ten coupled anisotropic rotors in the rotating frame), against the
//! eigenpairs computed from scratch at every point.
mod common;

use common::info;
use rotor_sim::modes::{EigenPath, Hint, ModeOptions, Modes, modes, modes_with_hint};
use rotor_sim::refine::HISTORY;
use rotor_sim::{Matrices, Model, ModelInfo};

/// Ten point masses `m_i` in the rotating frame, each on an anisotropic
/// spring (`k_i`, `1.3 k_i`), neighbours coupled by springs `c`, with light
/// damping `d` (force `−d q̇`). Coordinates `x_i, y_i`; the equilibrium is
/// `q = 0`. Reports: the vector `(x_i, y_i, 0)` of each mass.
///
/// L = Σ ½ m_i (ẋ² + ẏ²) + m_i ω (x ẏ − y ẋ) + ½ m_i ω² (x² + y²) − U.
struct Chain {
    info: ModelInfo,
}

const RINGS: usize = 10;
const N: usize = 2 * RINGS;

impl Chain {
    fn new() -> Self {
        let names: Vec<String> = (0..RINGS)
            .flat_map(|i| [format!("x{i}"), format!("y{i}")])
            .collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let reports: Vec<(String, usize)> = (0..RINGS).map(|i| (format!("R{i}"), 3)).collect();
        let reports: Vec<(&str, usize)> = reports.iter().map(|(n, d)| (n.as_str(), *d)).collect();
        Chain {
            info: info("chain", &names, &[("c", 2.0), ("d", 0.05)], &reports),
        }
    }

    fn mass(i: usize) -> f64 {
        1.0 + 0.1 * i as f64
    }

    /// The stiffness matrix `K` (row-major `N × N`).
    fn stiffness(c: f64) -> Vec<f64> {
        let mut k = vec![0.0; N * N];
        for i in 0..RINGS {
            let ki = 10.0 * (1.0 + i as f64).powi(2);
            for (axis, factor) in [(0, 1.0), (1, 1.3)] {
                let a = 2 * i + axis;
                k[a * N + a] += ki * factor;
                if i + 1 < RINGS {
                    let b = 2 * (i + 1) + axis;
                    k[a * N + a] += c;
                    k[b * N + b] += c;
                    k[a * N + b] -= c;
                    k[b * N + a] -= c;
                }
            }
        }
        k
    }

    /// `A2 = m ω² − K` (row-major).
    fn a2(omega: f64, c: f64) -> Vec<f64> {
        let mut a = Self::stiffness(c);
        a.iter_mut().for_each(|x| *x = -*x);
        for j in 0..N {
            a[j * N + j] += Self::mass(j / 2) * omega * omega;
        }
        a
    }
}

impl Model for Chain {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let a = Self::a2(omega, p[0]);
        for i in 0..N {
            r[i] = (0..N).map(|j| a[i * N + j] * q[j]).sum();
        }
        jac.copy_from_slice(&a);
    }

    fn matrices(&self, _q: &[f64], omega: f64, p: &[f64], out: &mut Matrices) {
        out.a2 = Self::a2(omega, p[0]);
        out.m.iter_mut().for_each(|x| *x = 0.0);
        out.c2.iter_mut().for_each(|x| *x = 0.0);
        out.a1.iter_mut().for_each(|x| *x = 0.0);
        out.b1.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..RINGS {
            let (x, y, m) = (2 * i, 2 * i + 1, Self::mass(i));
            out.m[x * N + x] = m;
            out.m[y * N + y] = m;
            out.c2[x * N + y] = 2.0 * m * omega;
            out.c2[y * N + x] = -2.0 * m * omega;
            out.b1[x * N + x] = -p[1];
            out.b1[y * N + y] = -p[1];
        }
    }

    fn report(&self, q: &[f64], _omega: f64, _p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        jac.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..RINGS {
            val[3 * i] = q[2 * i];
            val[3 * i + 1] = q[2 * i + 1];
            val[3 * i + 2] = 0.0;
            jac[(3 * i) * N + 2 * i] = 1.0;
            jac[(3 * i + 1) * N + 2 * i + 1] = 1.0;
        }
    }
}

/// Each point of a sweep continued from the ones before it (the path a
/// Campbell sweep takes, here for 20 coordinates) gives the eigenpairs
/// computed from scratch, and the continuation is what produced them.
#[test]
fn twenty_coordinates_are_continued_to_the_eigenpairs_from_scratch() {
    let model = Chain::new();
    let p = model.info().default_params();
    let q = vec![0.0; N];
    let opts = ModeOptions::default();
    let mut got: Vec<Modes> = Vec::new();
    let mut refined = 0;
    let points = 40;
    for k in 0..points {
        let nu = 0.0125 * k as f64;
        let history: Vec<&Modes> = got.iter().rev().take(HISTORY).collect();
        let hint = (!history.is_empty()).then_some(Hint {
            history: &history,
            whitening: None,
        });
        let md = modes_with_hint(&model, &q, nu, &p, &opts, hint).expect("continued modes");
        let scratch = modes(&model, &q, nu, &p, &opts).expect("modes from scratch");
        assert_ne!(scratch.eigen_path, EigenPath::Refined);
        assert_eq!(md.modes.len(), 2 * N);
        let rho = scratch.spectral_radius;
        for (a, b) in md.modes.iter().zip(&scratch.modes) {
            assert!(
                (a.s - b.s).norm() <= 1e-11 * rho,
                "{nu} Hz: {} against {}",
                a.s,
                b.s
            );
            assert_eq!(a.whirl, b.whirl, "{nu} Hz, {}", a.s);
            assert!(a.residual <= 1e-13, "{nu} Hz: residual {:e}", a.residual);
        }
        if md.eigen_path == EigenPath::Refined {
            refined += 1;
        }
        got.push(md);
    }
    // Most points after the first were continued (a point where the
    // continuation declines is computed from scratch).
    assert!(refined >= 3 * points / 4, "{refined} of {points} continued");
}
