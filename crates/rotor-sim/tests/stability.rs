//! Instability regions: scan + bisection against analytic edges.
mod common;

use common::*;
use rotor_sim::stability::{growth_at, undamped};
use rotor_sim::{InstabilityKind, Model, SimError, StabilityOptions, Whirl, instability_regions};

/// (b) Undamped rotor with rotating-frame stiffnesses k_x ≠ k_y: unstable
/// exactly for spins between the two natural frequencies (a real positive
/// eigenvalue). Edges to ~1e-9 Hz.
#[test]
fn anisotropic_rotor_unstable_between_its_natural_frequencies() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[EPS] = 0.0;
    let (nu_x, nu_y) = (1.0, 1.3);
    p[KX] = (TAU * nu_x).powi(2);
    p[KY] = (TAU * nu_y).powi(2);
    let opts = StabilityOptions {
        step_hz: 0.01,
        ..Default::default()
    };
    let st = instability_regions(&model, &p, 0.0, 3.0, &[0.0, 0.0], &opts).unwrap();
    assert!(st.failures.is_empty(), "{:?}", st.failures);
    assert_eq!(st.regions.len(), 1, "{:?}", st.regions);
    let r = &st.regions[0];
    assert!(
        (r.from_hz - nu_x).abs() <= 2e-9,
        "from {} vs {nu_x}",
        r.from_hz
    );
    assert!((r.to_hz - nu_y).abs() <= 2e-9, "to {} vs {nu_y}", r.to_hz);
    assert!(r.from_err_hz <= 1e-9 && r.to_err_hz <= 1e-9);
    assert!(!r.from_is_range_limit && !r.to_is_range_limit);
    assert_eq!(r.kind, InstabilityKind::Divergence);
    assert!(r.max_growth > 0.0 && r.max_growth_at_hz > nu_x && r.max_growth_at_hz < nu_y);
    assert!(
        st.method.contains("300 steps") && st.method.contains("bisected"),
        "{}",
        st.method
    );
    // The scan's 301 points and those the collision refinement added.
    assert_eq!(st.scan.len(), 301 + st.refined_points);
}

/// Rotating + non-rotating damping: the forward whirl is unstable above
/// ω_n (1 + c_n/c_r), exactly (the neutral root is s = i(ω_n − ω_s)).
/// The edge is the zero of max Re s, bisected to 1e-9 Hz. It is flutter and
/// reaches the range end.
#[test]
fn damped_rotor_threshold_and_kind() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[CR] = 0.4;
    p[CN] = 0.2;
    let opts = StabilityOptions {
        step_hz: 0.02,
        ..Default::default()
    };
    // The range avoids the critical speed 1 Hz, where the offset ε makes the
    // equilibrium singular without c_n (here c_n keeps it regular anyway).
    let st = instability_regions(&model, &p, 0.0, 2.5, &[p[EPS], 0.0], &opts).unwrap();
    assert!(st.failures.is_empty(), "{:?}", st.failures);
    assert_eq!(st.regions.len(), 1, "{:?}", st.regions);
    let r = &st.regions[0];
    let threshold = 1.0 + p[CN] / p[CR];
    assert!(
        (r.from_hz - threshold).abs() <= 2e-9,
        "{} vs {threshold}",
        r.from_hz
    );
    assert!(r.to_is_range_limit && r.to_hz == 2.5);
    assert_eq!(r.kind, InstabilityKind::Flutter);
    assert_eq!(r.max_growth_at_hz, 2.5);
    // The growing motion whirls forward at ~ν_n in the inertial frame.
    assert_eq!(r.whirl, Whirl::Forward);
    assert!((r.whirl_hz - 1.0).abs() < 0.05, "{}", r.whirl_hz);
}

/// Undamped isotropic rotor: a purely imaginary spectrum, so no region at all
/// (round-off real parts are below the relative threshold), while the
/// critical-speed point fails and is listed (with the points next to it
/// that the collision refinement tried: the pair crossing 0 there).
#[test]
fn undamped_helper_and_no_false_regions() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[CR] = 0.4;
    p[CN] = 0.1;
    let p0 = undamped(&p, &[(CR, 0.0), (CN, 0.0)]).unwrap();
    assert_eq!(p0[CR], 0.0);
    assert_eq!(p0[CN], 0.0);
    assert_eq!(p0[KX], p[KX]);
    let opts = StabilityOptions {
        step_hz: 0.05,
        ..Default::default()
    };
    let st = instability_regions(&model, &p0, 0.0, 3.0, &[p[EPS], 0.0], &opts).unwrap();
    assert!(st.regions.is_empty(), "{:?}", st.regions);
    assert!(!st.failures.is_empty());
    assert!(st.failures.iter().any(|f| f.spin_hz == 1.0));
    for f in &st.failures {
        assert!((f.spin_hz - 1.0).abs() < 1e-6, "{:?}", st.failures);
    }
    let failed = format!("{} of {} point(s) failed", st.failures.len(), st.attempted);
    assert!(st.method.contains(&failed), "{}", st.method);
    // With damping it is unstable above 1.25 Hz.
    let st = instability_regions(&model, &p, 0.0, 3.0, &[p[EPS], 0.0], &opts).unwrap();
    assert_eq!(st.regions.len(), 1);
    assert!(
        (st.regions[0].from_hz - 1.25).abs() < 2e-9,
        "{:?}",
        st.regions
    );

    let e = undamped(&p, &[(17, 0.0)]).unwrap_err();
    assert!(matches!(e, SimError::InvalidArgument(_)));
    assert!(e.to_string().contains("17"), "{e}");
}

#[test]
fn growth_at_one_spin() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[CR] = 0.4;
    let (g, eq) = growth_at(&model, &p, 2.0, &[0.0, 0.0], &Default::default()).unwrap();
    assert!(g.unstable && g.max_re > g.threshold);
    assert_eq!(g.kind, InstabilityKind::Flutter);
    assert_eq!(eq.spin_hz, 2.0);
}

#[test]
fn bad_range_is_rejected() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    for (a, b) in [(1.0, 1.0), (2.0, 1.0), (0.0, f64::NAN)] {
        let e = instability_regions(&model, &p, a, b, &[0.0, 0.0], &Default::default());
        assert!(matches!(e, Err(SimError::InvalidArgument(_))));
    }
}

/// A free mass (no spring, no damping) is neutrally stable: in the
/// rotating frame s = ±i ω_s, each twice (defective), and rounding splits
/// each double eigenvalue by ~√ε |s| with Re s of either sign, far above
/// `growth_rtol · max|s|`. No region may come of it, the verdict at a
/// spin says the threshold is the eigenvalue's rounding, and the
/// collision refinement does not bisect the multiple eigenvalue (it says
/// so instead).
#[test]
fn a_free_mass_has_no_regions_from_rounding() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[KX] = 0.0;
    p[KY] = 0.0;
    p[EPS] = 0.0;
    let opts = StabilityOptions {
        step_hz: 1e-3,
        ..Default::default()
    };
    let st = instability_regions(&model, &p, 0.01, 10.0, &[0.0, 0.0], &opts).unwrap();
    assert!(st.failures.is_empty(), "{:?}", st.failures);
    assert!(
        st.regions.is_empty(),
        "{} regions: {:?}",
        st.regions.len(),
        &st.regions[..st.regions.len().min(3)]
    );
    assert_eq!(st.refined_points, 0, "{}", st.method);
    assert_eq!(st.unresolved, vec![(0.01, 10.0)], "{}", st.method);
    assert!(st.method.contains("multiple eigenvalue"), "{}", st.method);
    // Some scan points have a rounding Re s above the relative threshold,
    // and each is within the eigenvalue's rounding.
    let rounded: Vec<_> = st
        .scan
        .iter()
        .filter(|g| {
            g.max_re > opts.growth_rtol * g.threshold.max(1e-300) && g.threshold_is_rounding
        })
        .collect();
    assert!(!rounded.is_empty());
    for g in &st.scan {
        assert!(!g.unstable && g.max_re <= g.threshold, "{g:?}");
    }
    let (g, _) = growth_at(&model, &p, 3.0, &[0.0, 0.0], &opts).unwrap();
    assert!(!g.unstable, "{g:?}");
    // A free mass that is damped negatively grows, whatever the rounding.
    p[CR] = -0.1;
    let (g, _) = growth_at(&model, &p, 3.0, &[0.0, 0.0], &opts).unwrap();
    assert!(
        g.unstable && g.max_re > 0.01 && !g.threshold_is_rounding,
        "{g:?}"
    );
}

/// The collision refinement adds at most `max_refined_points` points; the
/// intervals it had no points left for are reported unresolved, and the
/// method says the limit was reached. With the default limit the same
/// narrow region (narrower than the step) is found.
#[test]
fn the_collision_refinement_stops_at_its_limit_and_says_so() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[EPS] = 0.0;
    p[KX] = (TAU * 1.0f64).powi(2);
    p[KY] = (TAU * 1.02f64).powi(2);
    let opts = StabilityOptions {
        step_hz: 0.25,
        ..Default::default()
    };
    let full = instability_regions(&model, &p, 0.1, 3.0, &[0.0, 0.0], &opts).unwrap();
    assert_eq!(full.regions.len(), 1, "{:?}", full.regions);
    assert!(full.refined_points > 4, "{}", full.method);
    assert!(!full.method.contains("limit"), "{}", full.method);
    let limited = StabilityOptions {
        max_refined_points: 1,
        ..opts
    };
    let st = instability_regions(&model, &p, 0.1, 3.0, &[0.0, 0.0], &limited).unwrap();
    assert!(st.refined_points <= 1, "{}", st.method);
    assert!(st.regions.is_empty(), "{:?}", st.regions);
    assert!(
        st.unresolved.iter().any(|&(a, b)| a <= 1.0 && b >= 1.02),
        "{:?}",
        st.unresolved
    );
    assert!(
        st.method.contains("stopped at its limit of 1 point(s)"),
        "{}",
        st.method
    );
}

/// The points a stability scan may keep shrink with the model's size, so
/// that they fit the scan's memory whatever the model.
#[test]
fn the_scan_limit_follows_the_coordinates() {
    use rotor_sim::stability::{MAX_SCAN_POINTS, SCAN_MEMORY, max_scan_points, scan_steps};
    assert_eq!(max_scan_points(2), MAX_SCAN_POINTS);
    for n in [6, 12, 60, 200] {
        let max = max_scan_points(n);
        assert!(
            max * (512 + 128 * n) <= SCAN_MEMORY && max < MAX_SCAN_POINTS,
            "{n}: {max}"
        );
    }
    assert!(scan_steps(0.0, 1.0, 1.0 / 150_000.0, 6).is_ok());
    let e = scan_steps(0.0, 1.0, 1.0 / 300_000.0, 60)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("more than the 196608 a scan of 60 coordinates keeps"),
        "{e}"
    );
}
