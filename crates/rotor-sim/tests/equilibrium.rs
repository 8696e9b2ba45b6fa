//! Newton, line search, continuation and their errors.
mod common;

use common::*;
use rotor_sim::{
    EquilibriumOptions, Model, SimError, not_isolated, omega_of_hz, solve_equilibrium,
    solve_equilibrium_path, solve_equilibrium_path_with,
};

/// Self-centering of the Jeffcott rotor: r/ε = ω_n² / |ω_n² − ω_s²| without
/// non-rotating damping (below and above the critical speed).
#[test]
fn jeffcott_self_centering_matches_closed_form() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let eps = p[EPS];
    let wn2 = p[KX] / p[M];
    for nu in [0.0, 0.3, 0.9, 0.999, 1.001, 1.5, 3.0, 10.0] {
        let w = omega_of_hz(nu);
        let eq =
            solve_equilibrium(&model, nu, &p, &[eps, 0.0], &EquilibriumOptions::default()).unwrap();
        let r = eq.q[0].hypot(eq.q[1]);
        let expect = wn2 / (wn2 - w * w).abs();
        assert!(
            (r / eps - expect).abs() <= 1e-13 * expect,
            "ν = {nu}: r/ε = {} vs {expect}",
            r / eps
        );
        // Above the critical speed the mass sits on the far side of the offset.
        assert_eq!(eq.q[0] > 0.0, nu < 1.0, "ν = {nu}");
        assert!(
            eq.iterations <= 3,
            "linear model, {} iterations",
            eq.iterations
        );
        assert!((eq.spin_hz - nu).abs() <= 1e-15 * nu, "{}", eq.spin_hz);
    }
}

/// With non-rotating damping the root leaves the X' axis:
/// r = kε / √((mω² − k)² + c_n²ω²), y/x = c_n ω / (mω² − k).
#[test]
fn jeffcott_with_nonrotating_damping() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[CN] = 0.8;
    for nu in [0.5, 1.0, 2.0] {
        let w = omega_of_hz(nu);
        let eq = solve_equilibrium(&model, nu, &p, &[p[EPS], 0.0], &Default::default()).unwrap();
        let d = p[M] * w * w - p[KX];
        let den = d * d + (p[CN] * w).powi(2);
        let (x, y) = (-p[KX] * p[EPS] * d / den, -p[KX] * p[EPS] * p[CN] * w / den);
        assert!(
            (eq.q[0] - x).abs() <= 1e-14 * x.abs().max(y.abs()),
            "ν = {nu}"
        );
        assert!(
            (eq.q[1] - y).abs() <= 1e-14 * x.abs().max(y.abs()),
            "ν = {nu}"
        );
    }
}

/// Large (cgs-like) residual scale, nonlinear, start far away: plain Newton on
/// atan diverges from |u − c| > 1.39; the line search converges, to machine
/// precision in q, and reports the residual.
#[test]
fn line_search_converges_from_far_to_machine_precision() {
    let model = Atan::new();
    let p = model.info().default_params();
    let root = Atan::root(&p, 0.0);
    for start in [[25.0, -3.0], [-40.0, 10.0], [3.0, 0.0], [0.70000001, 0.3]] {
        let eq = solve_equilibrium(&model, 0.0, &p, &start, &EquilibriumOptions::default())
            .unwrap_or_else(|e| panic!("start {start:?}: {e}"));
        for k in 0..2 {
            assert!(
                (eq.q[k] - root[k]).abs() <= 4.0 * f64::EPSILON * root[k].abs(),
                "start {start:?}: q = {:?}, root {root:?}",
                eq.q
            );
        }
        // The residual is at round-off of its terms (K ~ 1e8), not zero.
        assert!(eq.residual <= 1e-6, "residual {}", eq.residual);
        assert!(eq.step <= 1e-9);
        assert!(eq.iterations < 60, "{} iterations", eq.iterations);
    }
}

#[test]
fn exact_root_at_start_takes_no_iteration() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[EPS] = 0.0;
    // Even at the critical speed, where the Jacobian is singular.
    let eq = solve_equilibrium(&model, 1.0, &p, &[0.0, 0.0], &Default::default()).unwrap();
    assert_eq!(eq.iterations, 0);
    assert_eq!(eq.q, vec![0.0, 0.0]);
    assert_eq!(eq.residual, 0.0);
}

/// A start that is an exact root is returned as it is, even where the
/// Jacobian is singular; `not_isolated` says when it is (a free mass: any
/// point is an equilibrium), and not for a regular root.
#[test]
fn an_equilibrium_that_is_not_isolated_is_told_apart() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[KX] = 0.0;
    p[KY] = 0.0;
    let opts = Default::default();
    let eq = solve_equilibrium(&model, 0.0, &p, &[0.3, -0.2], &opts).unwrap();
    assert_eq!((eq.iterations, eq.q.clone()), (0, vec![0.3, -0.2]));
    let (rcond, along) = not_isolated(&model, &eq, &p, &opts).expect("a flat potential");
    assert_eq!(rcond, 0.0);
    assert_eq!(along, vec!["x".to_string(), "y".to_string()]);
    let p = model.info().default_params();
    let eq = solve_equilibrium(&model, 0.5, &p, &[0.0, 0.0], &opts).unwrap();
    assert!(eq.iterations > 0);
    assert_eq!(not_isolated(&model, &eq, &p, &opts), None);
}

#[test]
fn singular_jacobian_at_critical_speed_is_reported() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let err = solve_equilibrium(&model, 1.0, &p, &[0.01, 0.0], &Default::default()).unwrap_err();
    match &err {
        SimError::SingularJacobian {
            spin_hz,
            coordinates,
            iteration,
            ..
        } => {
            assert_eq!(*spin_hz, 1.0);
            assert_eq!(*iteration, 0);
            assert!(!coordinates.is_empty());
        }
        e => panic!("expected SingularJacobian, got {e}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("1 Hz") && msg.contains("critical speed"),
        "{msg}"
    );
}

#[test]
fn no_root_is_not_converged_with_spin_and_advice() {
    let model = NoRoot::new();
    let opts = EquilibriumOptions {
        max_iter: 30,
        ..Default::default()
    };
    let err = solve_equilibrium(&model, 2.5, &[1e6], &[0.0], &opts).unwrap_err();
    match &err {
        SimError::NotConverged {
            spin_hz,
            iterations,
            residual,
            ..
        } => {
            assert!((spin_hz - 2.5).abs() < 1e-15);
            assert_eq!(*iterations, 30);
            assert!(*residual > 0.0);
        }
        e => panic!("expected NotConverged, got {e}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("2.5 Hz") && msg.contains("finer spin sweep"),
        "{msg}"
    );
}

#[test]
fn bad_lengths_and_non_finite_start_are_errors() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let e = solve_equilibrium(&model, 0.0, &p[..3], &[0.0, 0.0], &Default::default()).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::BadLength {
                expected: 6,
                got: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = solve_equilibrium(&model, 0.0, &p, &[0.0], &Default::default()).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::BadLength {
                expected: 2,
                got: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = solve_equilibrium(&model, 0.0, &p, &[f64::NAN, 0.0], &Default::default()).unwrap_err();
    assert!(matches!(e, SimError::NonFinite { .. }), "{e}");
}

/// Continuation over the critical speed: the exact point fails, the sweep goes
/// on from the last good root and every other point is right.
#[test]
fn path_continues_past_a_failed_point() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let spins: Vec<f64> = (0..=20).map(|k| 0.1 * k as f64).collect();
    let path = solve_equilibrium_path(&model, &p, &spins, &[0.01, 0.0]);
    assert_eq!(path.len(), spins.len());
    for (k, r) in path.iter().enumerate() {
        let w = omega_of_hz(spins[k]);
        let d = p[M] * w * w - p[KX];
        if d == 0.0 {
            assert!(
                matches!(r, Err(SimError::SingularJacobian { .. })),
                "ν = {}",
                spins[k]
            );
        } else {
            let x = -p[KX] * p[EPS] / d;
            let eq = r.as_ref().unwrap();
            assert!((eq.q[0] - x).abs() <= 1e-13 * x.abs(), "ν = {}", spins[k]);
        }
    }
    assert!(path[10].is_err(), "1.0 Hz is the critical speed");
}

/// A step that fails within the iteration budget succeeds in sub-steps from
/// the last good root.
#[test]
fn path_retries_failed_step_with_substeps() {
    let model = Atan::new();
    let mut p = model.info().default_params();
    p[3] = 0.05; // root u = 0.7 + 0.05 ω²: moves ~7.9 between 0 and 2 Hz
    let opts = EquilibriumOptions {
        max_iter: 6,
        ..Default::default()
    };
    let root0 = Atan::root(&p, 0.0);
    assert!(
        solve_equilibrium(&model, 2.0, &p, &root0, &opts).is_err(),
        "the big step must fail in 6 iterations for this test to mean anything"
    );
    let path = solve_equilibrium_path_with(&model, &p, &[0.0, 2.0, 2.01], &root0, &opts);
    let eq = path[1].as_ref().expect("sub-steps rescue the jump");
    let root = Atan::root(&p, omega_of_hz(2.0));
    assert!((eq.q[0] - root[0]).abs() <= 1e-14 * root[0]);
    assert!(path[2].is_ok());
}

/// The optional step cap (a trust-region guard) still reaches the root.
#[test]
fn capped_steps_reach_the_root() {
    let model = Atan::new();
    let p = model.info().default_params();
    let opts = EquilibriumOptions {
        max_step: Some(0.5),
        ..Default::default()
    };
    let eq = solve_equilibrium(&model, 0.0, &p, &[12.0, 0.0], &opts).unwrap();
    let root = Atan::root(&p, 0.0);
    assert!((eq.q[0] - root[0]).abs() <= 4.0 * f64::EPSILON * root[0]);
    assert!(
        eq.iterations >= 23,
        "11.3 in steps of 0.5: {}",
        eq.iterations
    );
}

/// θ → 0 makes the φ column of the Jacobian vanish (∝ sin²θ): the solver
/// says the coordinate is degenerate instead of returning a noisy φ.
#[test]
fn degenerate_coordinate_is_a_singular_jacobian() {
    let model = Spherical::new();
    let e = solve_equilibrium(&model, 0.0, &[1e7], &[0.1, 0.0], &Default::default()).unwrap_err();
    match &e {
        SimError::SingularJacobian {
            coordinates, rcond, ..
        } => {
            assert_eq!(coordinates, &vec!["phi".to_string()]);
            assert!(*rcond < 1e-30);
        }
        e => panic!("expected SingularJacobian, got {e}"),
    }
    assert!(e.to_string().contains("coordinate singularity"), "{e}");
}
