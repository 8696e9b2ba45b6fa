//! The generated matrices equal finite-difference Hessians of the
//! interpreted Lagrangian (and Jacobians of the interpreted generalized
//! forces), and the residual equals its gradient: an independent check of
//! the symbolic differentiation, through a different evaluation path.

#![allow(clippy::needless_range_loop)] // matrix index arithmetic reads best as loops

mod common;

use common::{Rng, TraitDefaults, interpreted};
use rotor_sim::{Matrices, Model};

/// Evaluates [T, U, L, D, F_1..F_n] of the interpreted Lagrangian tape.
struct Lag {
    model: rotor::interp::InterpretedModel,
    n: usize,
}

impl Lag {
    fn eval(&self, q: &[f64], u: &[f64], omega: f64, p: &[f64]) -> Vec<f64> {
        let mut inputs = q.to_vec();
        inputs.extend_from_slice(u);
        inputs.push(omega);
        inputs.extend_from_slice(p);
        self.model.compiled().lagrangian.eval_vec(&inputs)
    }
    fn l(&self, q: &[f64], u: &[f64], omega: f64, p: &[f64]) -> f64 {
        self.eval(q, u, omega, p)[2]
    }
    fn force(&self, q: &[f64], u: &[f64], omega: f64, p: &[f64], j: usize) -> f64 {
        self.eval(q, u, omega, p)[4 + j]
    }
}

fn bump(x: &[f64], i: usize, h: f64) -> Vec<f64> {
    let mut y = x.to_vec();
    y[i] += h;
    y
}

/// Fourth-order central difference of f along one variable.
fn d1(f: &dyn Fn(f64) -> f64, h: f64) -> f64 {
    (-f(2.0 * h) + 8.0 * f(h) - 8.0 * f(-h) + f(-2.0 * h)) / (12.0 * h)
}

fn check(name: &str) {
    let model = interpreted(name);
    let info = model.info().clone();
    let n = info.n();
    let lag = Lag {
        model: model.clone(),
        n,
    };
    let generated = rotor::bundled_model(name).expect("bundled");
    let mut rng = Rng(42 + n as u64);
    for _ in 0..4 {
        let q: Vec<f64> = (0..lag.n).map(|_| rng.range(-0.2, 0.2)).collect();
        let zero = vec![0.0; n];
        let omega = rng.range(1.0, 40.0);
        let mut p = info.default_params();
        // Turn on every damping mechanism so A1 and B1 are non-trivial.
        for (k, pi) in info.params.iter().enumerate() {
            if pi.name == "Gamma_NR" {
                p[k] = 3.0;
            }
        }
        let mut mats = Matrices::zeros(n);
        generated.matrices(&q, omega, &p, &mut mats);
        let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
        generated.residual(&q, omega, &p, &mut r, &mut jac);
        let hq = 1e-3;
        let hu = 1e-1;
        let mut fd = Matrices::zeros(n);
        let mut fd_r = vec![0.0; n];
        for j in 0..n {
            // residual: ∂L/∂q_j + F_j at rest
            fd_r[j] = d1(&|h| lag.l(&bump(&q, j, h), &zero, omega, &p), hq)
                + lag.force(&q, &zero, omega, &p, j);
            for k in 0..n {
                // M = ∂²L/∂u_j∂u_k, A2 = ∂²L/∂q_j∂q_k, C = ∂²L/∂q_j∂u_k
                fd.m[j * n + k] = d1(
                    &|h| {
                        d1(
                            &|g| lag.l(&q, &bump(&bump(&zero, j, h), k, g), omega, &p),
                            hu,
                        )
                    },
                    hu,
                );
                fd.a2[j * n + k] = d1(
                    &|h| {
                        d1(
                            &|g| lag.l(&bump(&bump(&q, j, h), k, g), &zero, omega, &p),
                            hq,
                        )
                    },
                    hq,
                );
                fd.c2[j * n + k] = d1(
                    &|h| {
                        d1(
                            &|g| lag.l(&bump(&q, j, h), &bump(&zero, k, g), omega, &p),
                            hu,
                        )
                    },
                    hq,
                );
                fd.a1[j * n + k] = d1(&|h| lag.force(&bump(&q, k, h), &zero, omega, &p, j), hq);
                fd.b1[j * n + k] = d1(&|h| lag.force(&q, &bump(&zero, k, h), omega, &p, j), hu);
            }
        }
        let c = fd.c2.clone();
        for j in 0..n {
            for k in 0..n {
                fd.c2[j * n + k] = c[j * n + k] - c[k * n + j];
            }
        }
        let close = |what: &str, a: &[f64], b: &[f64], scale_of: &[f64]| {
            let scale = scale_of
                .iter()
                .fold(0.0f64, |m, x| m.max(x.abs()))
                .max(1e-300);
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-6 * scale,
                    "{name}: {what}[{},{}] generated {x:e} vs finite differences {y:e} (scale {scale:e})",
                    i / n,
                    i % n
                );
            }
        };
        // Scales: the Lagrangian's natural magnitude for each block.
        close("M", &mats.m, &fd.m, &mats.m);
        close("A2", &mats.a2, &fd.a2, &mats.a2);
        close(
            "C2",
            &mats.c2,
            &fd.c2,
            &[&mats.c2[..], &mats.m[..]]
                .concat()
                .iter()
                .map(|x| x * omega)
                .collect::<Vec<_>>(),
        );
        close("A1", &mats.a1, &fd.a1, &[&mats.a1[..], &[1e-3]].concat());
        close("B1", &mats.b1, &fd.b1, &[&mats.b1[..], &[1e-3]].concat());
        close("residual", &r, &fd_r, &mats.a2);
        // The Jacobian of the residual is A2 + A1.
        let s: Vec<f64> = mats.a2.iter().zip(&mats.a1).map(|(a, b)| a + b).collect();
        close("jacobian", &jac, &s, &s);
    }
}

#[test]
fn ggg_matrices_match_finite_differences() {
    check("ggg");
}

#[test]
fn ggg_tilt_matrices_match_finite_differences() {
    check("ggg-tilt");
}

#[test]
fn one_cylinder_matrices_match_finite_differences() {
    check("one-cylinder");
}

#[test]
fn residual_parameter_sensitivities_match_finite_differences() {
    for name in rotor::bundled_names() {
        let m = rotor::bundled_model(name).expect("bundled");
        let info = m.info().clone();
        let (n, np) = (info.n(), info.params.len());
        let mut rng = Rng(7);
        let q: Vec<f64> = (0..n).map(|_| rng.range(-0.2, 0.2)).collect();
        let p = info.default_params();
        let (mut exact, mut fd) = (vec![0.0; n * np], vec![0.0; n * np]);
        m.residual_params(&q, 12.0, &p, &mut exact);
        TraitDefaults(m.as_ref()).residual_params(&q, 12.0, &p, &mut fd);
        // Finite differences with step h_k = 1e-4 max(|p_k|, 1) carry a
        // round-off error of about ε·|r|/h_k; allow that plus 1e-6 relative.
        let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
        m.residual(&q, 12.0, &p, &mut r, &mut jac);
        let rscale = r.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for j in 0..n {
            for k in 0..np {
                let h = 1e-4 * p[k].abs().max(1.0);
                let (e, f) = (exact[j * np + k], fd[j * np + k]);
                assert!(
                    (e - f).abs() <= 1e-6 * e.abs() + 1e3 * f64::EPSILON * rscale / h,
                    "{name}: ∂r[{}]/∂{} = {e:e}, finite differences {f:e}",
                    info.coordinates[j],
                    info.params[k].name,
                );
            }
        }
    }
}
