//! The GGG rotor Lagrangian of shared/docs/physics.md §2, built through the symlag
//! API (`common/ggg.rs`), against a plain `f64` implementation of the same
//! formulas written out here by hand (vectors as `[f64; 3]`, the beam
//! velocities differentiated by hand); and the linearisation pipeline the
//! bench times (M, A2, C2, residual, Jacobian at q̇ = 0, one tape) against
//! differences of that reference.

mod common;

use std::cell::Cell;
use std::f64::consts::PI;

use common::ggg::{self, N, Params};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use symlag::{Ctx, Id, Tape};

type V = [f64; 3];

fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(s: f64, a: V) -> V {
    [s * a[0], s * a[1], s * a[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V, b: V) -> V {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// L(q, q̇, ν_s) by hand, and the sum of the magnitudes of its terms (the
/// scale of its rounding error).
fn lagrangian(p: &Params, q: &[f64; N], qd: &[f64; N], nu_s: f64) -> (f64, f64) {
    let ws = 2.0 * PI * nu_s;
    let w = [0.0, 0.0, ws];
    let (la, dl, li) = (p.l_a, p.dl, p.l_i);
    let lo = 2.0 * la + li + dl;
    let height = [2.0 * la + dl, p.r_oh, p.r_ih];
    let mut lhat = [[0.0; 3]; 3];
    let mut dlhat = [[0.0; 3]; 3];
    for b in 0..3 {
        let (th, ph, thd, phd) = (q[2 * b], q[2 * b + 1], qd[2 * b], qd[2 * b + 1]);
        let (st, ct, sp, cp) = (th.sin(), th.cos(), ph.sin(), ph.cos());
        lhat[b] = [st * cp, st * sp, -ct];
        // dL̂/dt = θ̇ ∂L̂/∂θ + φ̇ ∂L̂/∂φ
        dlhat[b] = add(
            scale(thd, [ct * cp, ct * sp, st]),
            scale(phd, [-st * sp, st * cp, 0.0]),
        );
    }
    let eps = [p.eps, 0.0, 0.0];
    let r = [
        add(eps, scale(-0.5 * dl, lhat[0])),
        add(add(eps, scale(-(la + dl), lhat[0])), scale(lo, lhat[1])),
        add(add(eps, scale(la, lhat[0])), scale(li, lhat[2])),
    ];
    let v = [
        scale(-0.5 * dl, dlhat[0]),
        add(scale(-(la + dl), dlhat[0]), scale(lo, dlhat[1])),
        add(scale(la, dlhat[0]), scale(li, dlhat[2])),
    ];
    let mut terms = Vec::new(); // signed contributions to L
    for b in 0..3 {
        let m = p.m[b];
        let (ri, re, h) = (p.r_in[b], p.r_out[b], height[b]);
        let ixi = m * (3.0 * ri * ri + 3.0 * re * re + h * h) / 12.0;
        let izeta = m * (ri * ri + re * re) / 2.0;
        let (th, thd, phd) = (q[2 * b], qd[2 * b], qd[2 * b + 1]);
        let s2 = th.sin().powi(2);
        let wr = cross(w, r[b]);
        // T_kin, T_Cor
        terms.push(0.5 * m * dot(v[b], v[b]));
        terms.push(0.5 * ixi * (phd * phd * s2 + thd * thd));
        terms.push(m * dot(v[b], wr));
        terms.push(ixi * ws * phd * s2);
        // −U_g, +U_Cor, +U_c
        terms.push(-m * p.g * r[b][2]);
        terms.push(p.s_cor * izeta * ws * ws * th.cos());
        terms.push(0.5 * m * dot(wr, wr));
        terms.push(0.5 * (ixi * s2 + izeta * th.cos().powi(2)) * ws * ws);
    }
    // −U_el
    let kc = p.k_central * (p.l / la) * (p.l / la);
    for (b, k) in [(1, p.k_o), (2, p.k_i)] {
        let c = cross(lhat[0], lhat[b]);
        terms.push(-0.5 * k * p.l * p.l * dot(c, c));
    }
    terms.push(-0.5 * la * la * kc * lhat[0][0] * lhat[0][0]);
    terms.push(-0.5 * la * la * p.lambda * kc * lhat[0][1] * lhat[0][1]);
    let l: f64 = terms.iter().sum();
    (l, terms.iter().map(|t| t.abs()).sum())
}

fn runner(cases: u32) -> TestRunner {
    TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    })
}

/// (q, q̇, ν_s): tilts up to 1.2 rad, any azimuth, rates up to 2 rad/s,
/// spins up to 10 Hz.
fn state() -> impl Strategy<Value = ([f64; N], [f64; N], f64)> {
    let q = prop::array::uniform6(-1.2..1.2f64).prop_flat_map(|th| {
        prop::array::uniform6(-PI..PI).prop_map(move |ph| {
            let mut q = [0.0; N];
            for b in 0..3 {
                q[2 * b] = th[2 * b];
                q[2 * b + 1] = ph[2 * b + 1];
            }
            q
        })
    });
    (q, prop::array::uniform6(-2.0..2.0f64), 0.0..10.0f64)
}

#[test]
fn lagrangian_matches_hand_written_f64() {
    let p = Params::ggg();
    let cx = Ctx::new();
    let g = ggg::build(&cx, &p);
    let mut inputs: Vec<Id> = g.q.to_vec();
    inputs.extend(g.qd);
    inputs.push(g.nu_s);
    let tape = Tape::build(&cx, &inputs, &[g.lagrangian]).unwrap();
    let checked = Cell::new(0);
    runner(256)
        .run(&state(), |(q, qd, nu)| {
            let (want, scale) = lagrangian(&p, &q, &qd, nu);
            let mut x = q.to_vec();
            x.extend(qd);
            x.push(nu);
            let got = cx.eval(g.lagrangian, &|s| {
                x[inputs.iter().position(|&i| i == s).unwrap()]
            });
            let taped = tape.eval_vec(&x)[0];
            let tol = 1e-13 * scale;
            prop_assert!((got - want).abs() <= tol, "Ctx::eval {got} vs {want}");
            prop_assert!((taped - want).abs() <= tol, "Tape::eval {taped} vs {want}");
            checked.set(checked.get() + 1);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(checked.get() >= 256);
}

/// Twice Richardson-extrapolated central difference.
fn diff1(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    let d = |h: f64| (f(x + h) - f(x - h)) / (2.0 * h);
    let (d1, d2, d4) = (d(h), d(h / 2.0), d(h / 4.0));
    let (r1, r2) = ((4.0 * d2 - d1) / 3.0, (4.0 * d4 - d2) / 3.0);
    r2 + (r2 - r1) / 15.0
}

fn max_abs(m: &[f64]) -> f64 {
    m.iter().fold(0.0, |a, &b| a.max(b.abs()))
}

fn assert_close(what: &str, got: &[f64], want: &[f64], rel: f64) -> Result<(), TestCaseError> {
    let scale = max_abs(want).max(max_abs(got));
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        prop_assert!(
            (g - w).abs() <= rel * scale,
            "{what}[{}][{}]: {g:e} vs {w:e} (scale {scale:e})",
            k / N,
            k % N
        );
    }
    Ok(())
}

#[test]
fn linearisation_matches_differences_of_the_reference() {
    let p = Params::ggg();
    let (_, _, _, tape) = ggg::pipeline(&p);
    assert_eq!(tape.outputs.len(), 4 * N * N + N);
    let zero = [0.0; N];
    let lref = |q: &[f64; N], qd: &[f64; N], nu: f64| lagrangian(&p, q, qd, nu).0;
    let unit = |j: usize, s: f64| {
        let mut v = [0.0; N];
        v[j] += s;
        v
    };
    let plus = |a: [f64; N], b: [f64; N]| std::array::from_fn::<f64, N, _>(|i| a[i] + b[i]);
    let along = |q: &[f64; N], j: usize, t: f64| {
        let mut y = *q;
        y[j] = t;
        y
    };
    let h = 1e-3;
    runner(16)
        .run(&state(), |(q, _, nu)| {
            let mut x = q.to_vec();
            x.push(nu);
            let out = tape.eval_vec(&x);
            let (m, a2, c2) = (
                &out[..N * N],
                &out[N * N..2 * N * N],
                &out[2 * N * N..3 * N * N],
            );
            let (res, jac) = (&out[3 * N * N..3 * N * N + N], &out[3 * N * N + N..]);
            // L is quadratic in q̇: unit-step differences in q̇ are exact.
            let mut m_ref = vec![0.0; N * N];
            let mut c_ref = vec![0.0; N * N];
            let mut a_ref = vec![0.0; N * N];
            let mut r_ref = vec![0.0; N];
            let dl_dqd = |q: &[f64; N], k: usize| {
                (lref(q, &unit(k, 1.0), nu) - lref(q, &unit(k, -1.0), nu)) / 2.0
            };
            for j in 0..N {
                for k in 0..N {
                    let l = |a: f64, b: f64| lref(&q, &plus(unit(j, a), unit(k, b)), nu);
                    m_ref[j * N + k] =
                        (l(1.0, 1.0) - l(1.0, -1.0) - l(-1.0, 1.0) + l(-1.0, -1.0)) / 4.0;
                    c_ref[j * N + k] = diff1(|t| dl_dqd(&along(&q, j, t), k), q[j], h);
                    // offsets, so that j = k gives the second derivative
                    let shifted = |t: f64, u: f64| plus(plus(q, unit(k, t)), unit(j, u));
                    a_ref[j * N + k] = diff1(
                        |t| diff1(|u| lref(&shifted(t, u), &zero, nu), 0.0, h),
                        0.0,
                        h,
                    );
                }
                r_ref[j] = diff1(|t| lref(&along(&q, j, t), &zero, nu), q[j], h);
            }
            let c2_ref: Vec<f64> = (0..N * N)
                .map(|jk| c_ref[jk] - c_ref[(jk % N) * N + jk / N])
                .collect();
            assert_close("M", m, &m_ref, 1e-10)?;
            assert_close("A2", a2, &a_ref, 1e-7)?;
            assert_close("C2", c2, &c2_ref, 1e-8)?;
            assert_close("residual", res, &r_ref, 1e-8)?;
            // The Jacobian of the substituted residual is A2 by another route.
            assert_close("Jacobian", jac, a2, 1e-12)?;
            // symmetries
            for j in 0..N {
                for k in 0..N {
                    let (jk, kj) = (j * N + k, k * N + j);
                    prop_assert!((m[jk] - m[kj]).abs() <= 1e-12 * max_abs(m));
                    prop_assert!((a2[jk] - a2[kj]).abs() <= 1e-12 * max_abs(a2));
                    prop_assert_eq!(c2[jk], -c2[kj]);
                }
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}

/// At zero spin the beams hang straight down: θ = 0 is an equilibrium for
/// any azimuth, with no Coriolis coupling.
#[test]
fn hanging_straight_is_an_equilibrium_at_rest() {
    let p = Params::ggg();
    let (_, _, _, tape) = ggg::pipeline(&p);
    let x = [0.0, 0.3, 0.0, -1.0, 0.0, 2.0, 0.0];
    let out = tape.eval_vec(&x);
    let res = &out[3 * N * N..3 * N * N + N];
    assert!(res.iter().all(|r| r.abs() < 1e-6), "{res:?}");
    assert!(out[2 * N * N..3 * N * N].iter().all(|&c| c == 0.0));
}

/// Setting the rates to zero before differentiating by q gives the same
/// matrices (and A2 and the Jacobian become one set of ids).
#[test]
fn early_substitution_gives_the_same_linearisation() {
    let p = Params::ggg();
    let (_, _, _, late) = ggg::pipeline(&p);
    let (_, _, lin, early) = ggg::pipeline_with(&p, ggg::linearise_subs_early);
    assert_eq!(lin.a2, lin.jacobian);
    assert!(early.counts.tape <= late.counts.tape);
    runner(32)
        .run(&state(), |(q, _, nu)| {
            let mut x = q.to_vec();
            x.push(nu);
            let (a, b) = (late.eval_vec(&x), early.eval_vec(&x));
            for blk in 0..5 {
                let r = if blk == 3 {
                    3 * N * N..3 * N * N + N
                } else {
                    let s = if blk == 4 { 3 * N * N + N } else { blk * N * N };
                    s..s + N * N
                };
                assert_close("early vs late", &b[r.clone()], &a[r], 1e-12)?;
            }
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{e}"));
}
