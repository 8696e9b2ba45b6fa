//! Campbell sweeps: tracking through crossings, failures, determinism.
#![allow(clippy::needless_range_loop)] // index loops read as the maths
mod common;

use common::*;
use rotor_sim::campbell::campbell_serial;
use rotor_sim::modes::{EigenPath, Hint, modes, modes_with_hint};
use rotor_sim::tracking::{mac, track};
use rotor_sim::{CampbellOptions, Model, Parallelism, SimError, TrackingMetric, Whirl, campbell};

/// (d) Isotropic Jeffcott: the four lines ν_n, −ν_n, 2ν_s ± ν_n are straight
/// and 2ν_s − ν_n crosses ν_n at ν_s = ν_n. Tracked columns must stay on
/// their lines (zero second difference) and keep their whirl, where sorting
/// by frequency would swap them at the crossing.
#[test]
fn tracking_follows_straight_lines_through_the_crossing() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let spins: Vec<f64> = (0..300).map(|k| 0.005 + 0.01 * k as f64).collect();
    let c = campbell(
        &model,
        &p,
        &spins,
        &[p[EPS], 0.0],
        &CampbellOptions::default(),
    );
    assert!(c.failures.is_empty(), "{:?}", c.failures);
    assert_eq!(c.modes.len(), 4);
    assert!(c.equilibria.iter().all(Option::is_some));
    let mut slopes = Vec::new();
    for (j, col) in c.modes.iter().enumerate() {
        let f = &col.freq_hz;
        for k in 1..f.len() - 1 {
            let d2 = f[k + 1] - 2.0 * f[k] + f[k - 1];
            assert!(
                d2.abs() < 1e-9,
                "column {j} bends at ν = {}: {d2}",
                spins[k]
            );
        }
        let w0 = col.whirl[0].unwrap();
        assert!(
            col.whirl.iter().all(|w| *w == Some(w0)),
            "column {j} changes whirl"
        );
        assert!(
            col.mac.iter().skip(1).all(|m| *m > 0.99),
            "column {j}: low MAC"
        );
        let slope = (f[f.len() - 1] - f[0]) / (spins[spins.len() - 1] - spins[0]);
        slopes.push((slope.round() as i64, f[0].round() as i64, w0));
    }
    slopes.sort();
    // (slope, intercept) of the four lines, with their whirl: the lines
    // 2ν_s ± ν_n are the images of the two whirls (no lab motion).
    assert_eq!(
        slopes,
        vec![
            (0, -1, Whirl::Backward),
            (0, 1, Whirl::Forward),
            (2, -1, Whirl::Image),
            (2, 1, Whirl::Image),
        ]
    );
    // Sorting alone would not do: the sorted second line bends at ν = 1.
    let sorted_second: Vec<f64> = (0..spins.len())
        .map(|k| {
            let mut f: Vec<f64> = c.modes.iter().map(|m| m.freq_hz[k]).collect();
            f.sort_by(f64::total_cmp);
            f[2]
        })
        .collect();
    let bent = (1..spins.len() - 1).any(|k| {
        (sorted_second[k + 1] - 2.0 * sorted_second[k] + sorted_second[k - 1]).abs() > 1e-3
    });
    assert!(bent, "the test must contain a crossing");
}

/// A failed point (the critical speed, singular Jacobian) is reported with
/// its message, leaves NaN in the columns, and tracking resumes after it.
#[test]
fn failures_are_listed_and_the_sweep_goes_on() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let spins: Vec<f64> = (0..=40).map(|k| 0.05 * k as f64).collect(); // contains 1.0
    let c = campbell(
        &model,
        &p,
        &spins,
        &[p[EPS], 0.0],
        &CampbellOptions::default(),
    );
    assert_eq!(c.failures.len(), 1, "{:?}", c.failures);
    let f = &c.failures[0];
    assert_eq!(f.spin_hz, 1.0);
    assert!(matches!(f.error, SimError::SingularJacobian { .. }));
    assert!(f.message.contains("1 Hz"), "{}", f.message);
    assert!(c.equilibria[20].is_none());
    for col in &c.modes {
        assert!(col.freq_hz[20].is_nan() && col.whirl[20].is_none());
        assert!(
            col.freq_hz
                .iter()
                .enumerate()
                .all(|(k, v)| k == 20 || v.is_finite())
        );
        // Lines stay straight across the gap (second differences at k = 1 step).
        for k in 1..spins.len() - 1 {
            if (19..=21).contains(&k) {
                continue;
            }
            let d2 = col.freq_hz[k + 1] - 2.0 * col.freq_hz[k] + col.freq_hz[k - 1];
            assert!(d2.abs() < 1e-9, "bend at {}", spins[k]);
        }
        let across = col.freq_hz[21] - col.freq_hz[19];
        let before = col.freq_hz[19] - col.freq_hz[18];
        assert!((across - 2.0 * before).abs() < 1e-9, "jump across the gap");
    }
}

/// Serial and parallel sweeps give identical results.
#[test]
fn serial_and_parallel_agree_exactly() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[KY] = (TAU * 1.2).powi(2);
    p[CR] = 0.05;
    p[CN] = 0.02;
    let spins: Vec<f64> = (0..120).map(|k| 0.0125 + 0.025 * k as f64).collect();
    let par = campbell(
        &model,
        &p,
        &spins,
        &[p[EPS], 0.0],
        &CampbellOptions {
            parallelism: Parallelism::Parallel,
            ..Default::default()
        },
    );
    let ser = campbell_serial(&model, &p, &spins, &[p[EPS], 0.0], &Default::default());
    assert_eq!(par, ser);
    // Through the anisotropic instability band (eigenvalues merge on the
    // real axis) the columns stay continuous.
    assert!(par.failures.is_empty());
    for col in &par.modes {
        for k in 1..spins.len() {
            let jump = (col.freq_hz[k] - col.freq_hz[k - 1]).abs();
            assert!(jump < 0.1, "jump {jump} at ν = {}", spins[k]);
        }
    }
}

#[test]
fn mac_basics() {
    use rotor_sim::c64;
    let u = [c64::new(1.0, 0.0), c64::new(0.0, -1.0)];
    let v = [c64::new(1.0, 0.0), c64::new(0.0, 1.0)];
    assert_eq!(mac(&u, &v), 0.0); // forward vs backward circular
    let w: Vec<c64> = u.iter().map(|x| x * c64::new(0.0, 3.0)).collect();
    assert!((mac(&u, &w) - 1.0).abs() < 1e-15); // phase and scale invariant
    assert_eq!(mac(&u, &[c64::new(0.0, 0.0); 2]), 0.0);
}

#[test]
fn track_of_nothing_is_empty() {
    assert!(track(&[1.0], &[None], 0.2, TrackingMetric::Auto).is_empty());
}

/// The same physics in other coordinates (scaled, sheared and with the sense
/// of one axis flipped, as the paper's φ flips where θ⁰ changes sign) gives
/// the same tracked diagram, whirls included: the default tracking compares
/// physical displacements in the kinetic-energy metric.
#[test]
fn tracking_is_independent_of_the_coordinates() {
    let base = Jeffcott::new();
    let mut p = base.info().default_params();
    p[KY] = (TAU * 1.2).powi(2);
    p[CR] = 0.05;
    let j = vec![1e-3, 0.4, 0.0, -50.0];
    let other = Transformed::new(Jeffcott::new(), j);
    let spins: Vec<f64> = (0..150).map(|k| 0.0125 + 0.02 * k as f64).collect();
    let a = campbell(&base, &p, &spins, &[p[EPS], 0.0], &Default::default());
    // Start of the transformed model: q' = J⁻¹ q.
    let det = 1e-3 * -50.0;
    let start = [(-50.0 * p[EPS]) / det, 0.0];
    let b = campbell(&other, &p, &spins, &start, &Default::default());
    assert!(a.failures.is_empty() && b.failures.is_empty());
    for (ca, cb) in a.modes.iter().zip(&b.modes) {
        for k in 0..spins.len() {
            assert!(
                (ca.freq_hz[k] - cb.freq_hz[k]).abs() < 1e-9,
                "ν = {}: {} vs {}",
                spins[k],
                ca.freq_hz[k],
                cb.freq_hz[k]
            );
            assert!((ca.re[k] - cb.re[k]).abs() < 1e-9);
            assert_eq!(ca.whirl[k], cb.whirl[k]);
            assert!(
                (ca.mac[k] - cb.mac[k]).abs() < 1e-6,
                "{} vs {}",
                ca.mac[k],
                cb.mac[k]
            );
        }
    }
    // Tracking on the raw coordinates does depend on them (MACs differ).
    let raw = CampbellOptions {
        metric: TrackingMetric::Coordinates,
        ..Default::default()
    };
    let a = campbell(&base, &p, &spins, &[p[EPS], 0.0], &raw);
    let b = campbell(&other, &p, &spins, &start, &raw);
    let differs = a.modes.iter().zip(&b.modes).any(|(ca, cb)| {
        ca.mac
            .iter()
            .zip(&cb.mac)
            .any(|(x, y)| (x - y).abs() > 1e-3)
    });
    assert!(differs);
}

/// Eigenpairs continued along a sweep (Newton refinement of the previous
/// point's, `rotor_sim::refine`) agree with eigenpairs computed from scratch
/// at every point, in badly scaled coordinates too, and the continuation is
/// what the sweep actually uses.
#[test]
fn continued_eigenpairs_match_those_from_scratch() {
    let base = Jeffcott::new();
    let mut p = base.info().default_params();
    p[KY] = (TAU * 1.2).powi(2);
    p[CR] = 0.05;
    let other = Transformed::new(Jeffcott::new(), vec![1e-3, 0.4, 0.0, -50.0]);
    let start = [(-50.0 * p[EPS]) / (1e-3 * -50.0), 0.0];
    let spins: Vec<f64> = (0..150).map(|k| 0.0125 + 0.02 * k as f64).collect();
    for (m, st) in [(&base as &dyn Model, [p[EPS], 0.0]), (&other, start)] {
        let eqs = rotor_sim::solve_equilibrium_path(m, &p, &spins, &st);
        let mut got: Vec<rotor_sim::Modes> = Vec::new();
        let mut refined = 0;
        for eq in &eqs {
            let eq = eq.as_ref().expect("equilibrium");
            let history: Vec<&rotor_sim::Modes> = got.iter().rev().take(3).collect();
            let hint = (!history.is_empty()).then_some(Hint {
                history: &history,
                whitening: None,
            });
            let md = modes_with_hint(m, &eq.q, eq.spin_hz, &p, &Default::default(), hint).unwrap();
            let md0 = modes(m, &eq.q, eq.spin_hz, &p, &Default::default()).unwrap();
            refined += (md.eigen_path == EigenPath::Refined) as usize;
            assert_eq!(md0.eigen_path, EigenPath::Hessenberg);
            for (x, y) in md.modes.iter().zip(&md0.modes) {
                assert!(
                    (x.s - y.s).norm() <= 1e-13 * md0.spectral_radius,
                    "ν = {}: {} vs {}",
                    eq.spin_hz,
                    x.s,
                    y.s
                );
                assert_eq!(x.whirl, y.whirl);
                assert!(x.residual <= 1e-14, "residual {:e}", x.residual);
            }
            got.push(md);
        }
        assert!(
            refined >= spins.len() - 10,
            "refined {refined} of {}",
            spins.len()
        );
    }
}
