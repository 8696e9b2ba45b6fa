//! Instability regions: narrow regions are found at the default scan step,
//! and region edges are the zeros of a smooth function.
//!
//! * An anisotropic Jeffcott rotor, undamped, has exactly one (divergence)
//!   region, between its two critical speeds `√(k_x/m)/2π` and `√(k_y/m)/2π`:
//!   a closed form for regions of any width.
//! * The bundled damped Jeffcott rotor with stationary damping `c_n` loses
//!   stability at `ω = ω_n / (1 − ω_n c_n Q / k)` (Crandall's
//!   `ω_n (1 + c_n/c_r)`, `c_r = k/(Q ω)`).
//! * The GGG models at small anisotropy have regions about 1e-7–1e-5 Hz wide;
//!   each is compared with a brute-force uniform scan (no refinement) at a
//!   step far below its width.

mod common;

use common::{Rng, params};
use rotor::interp::InterpretedModel;
use rotor_sim::{InstabilityKind, Model, Stability, StabilityOptions, instability_regions};

/// An undamped point mass on a shaft whose stiffness is `k_x` along X' and
/// `k_y` along Y' (rotating frame).
fn anisotropic_jeffcott() -> InterpretedModel {
    let src = r#"
model "anisotropic Jeffcott rotor"
param m = 1000
param k_x = 4e7
param k_y = 4.1e7
spin w
coord x rate dx start 1e-4
coord y rate dy
let Z = [0, 0, 1]
let r = [x, y, 0]
kinetic T = 0.5*m*norm2(dt(r) + cross(w*Z, r))
potential U = 0.5*k_x*x^2 + 0.5*k_y*y^2
report r
"#;
    let compiled =
        rotor_gen::compile_str("aniso", "aniso.rotor", src).unwrap_or_else(|e| panic!("{e}"));
    InterpretedModel::new(compiled)
}

fn regions(m: &dyn Model, p: &[f64], from: f64, to: f64, opts: &StabilityOptions) -> Stability {
    instability_regions(m, p, from, to, &m.info().initial_guess, opts).expect("stability")
}

/// A uniform scan at `step` with the collision refinement switched off.
fn brute_force(step: f64) -> StabilityOptions {
    StabilityOptions {
        step_hz: step,
        resolution_hz: f64::INFINITY,
        ..Default::default()
    }
}

fn critical_hz(k: f64, m: f64) -> f64 {
    (k / m).sqrt() / (2.0 * std::f64::consts::PI)
}

#[test]
fn a_region_a_millionth_of_a_hertz_wide_is_found_at_the_default_step() {
    let model = anisotropic_jeffcott();
    let mut rng = Rng(17);
    let m = 1000.0;
    // Widths 1e-6 Hz and random ones from 1e-6 to 1e-4 Hz, at random k_x.
    let mut cases = vec![(4e7, 1e-6)];
    for _ in 0..4 {
        cases.push((rng.range(1e7, 9e7), 10f64.powf(rng.range(-6.0, -4.0))));
    }
    for (kx, width) in cases {
        let nu_x = critical_hz(kx, m);
        let nu_y = nu_x + width;
        let ky = m * (2.0 * std::f64::consts::PI * nu_y).powi(2);
        let p = params(&model, &[("k_x", kx), ("k_y", ky)]);
        let from = (nu_x - 1.0).max(0.01);
        let st = regions(&model, &p, from, nu_x + 1.0, &StabilityOptions::default());
        assert_eq!(
            st.regions.len(),
            1,
            "k_x = {kx}, width {width}: {:?}",
            st.regions
        );
        let r = &st.regions[0];
        // The edge is where σ = √((ν−ν_x)(ν_y−ν))·2π first passes the
        // detection threshold 1e-9·max|s|: within a few 1e-9 Hz of the
        // branch point for these widths.
        assert!(
            (r.from_hz - nu_x).abs() < 1e-8,
            "from {} vs {nu_x}",
            r.from_hz
        );
        assert!((r.to_hz - nu_y).abs() < 1e-8, "to {} vs {nu_y}", r.to_hz);
        if width == 1e-6 {
            // Without the refinement, the same scan misses it.
            let plain = regions(&model, &p, from, nu_x + 1.0, &brute_force(1e-3));
            assert!(plain.regions.is_empty(), "{:?}", plain.regions);
        }
    }
}

#[test]
fn the_damped_jeffcott_edge_is_crandalls_threshold_speed() {
    let model = rotor::bundled_model("jeffcott").expect("bundled");
    for c_n in [100.0, 400.0, 1000.0] {
        let p = params(model.as_ref(), &[("c_nr", c_n)]);
        let (m, k, q) = (p[0], p[1], p[3]);
        let wn = (k / m).sqrt();
        let onset = wn / (1.0 - wn * c_n * q / k) / (2.0 * std::f64::consts::PI);
        let st = regions(
            model.as_ref(),
            &p,
            30.0,
            onset + 20.0,
            &StabilityOptions::default(),
        );
        assert_eq!(st.regions.len(), 1, "c_n = {c_n}: {:?}", st.regions);
        let rel = (st.regions[0].from_hz - onset).abs() / onset;
        assert!(
            rel < 1e-9,
            "c_n = {c_n}: edge {} vs {onset} (rel {rel:e})",
            st.regions[0].from_hz
        );
    }
}

#[test]
fn the_undamped_at_rest_jeffcott_edge_is_the_critical_speed_at_any_step() {
    // Shaft damping alone destabilizes the forward whirl from ν_n exactly.
    // Its Re s crosses 0 there with a slope of 0.03 /s per Hz and passes
    // the threshold 1e-9·|s| ≈ 4e-7 /s only 1.3e-5 Hz later. At ν_s = 0 the
    // rotor is undamped (a coarse scan bisects from there), and a fine scan
    // refines the eigenvalue collision at ν_n with points close to the
    // edge: on both sides of it |max Re s| is below the threshold, and
    // the edge is still the zero of max Re s.
    let model = rotor::bundled_model("jeffcott").expect("bundled");
    let p = params(model.as_ref(), &[]);
    let nu_n = critical_hz(p[1], p[0]);
    for (from, to, step) in [
        (0.0, 100.0, 50.0),
        (0.0, 100.0, 7.0),
        (0.0, 100.0, 1e-3),
        (31.82, 31.84, 1e-3),
    ] {
        let opts = StabilityOptions {
            step_hz: step,
            ..StabilityOptions::default()
        };
        let st = regions(model.as_ref(), &p, from, to, &opts);
        let [r] = &st.regions[..] else {
            panic!("step {step}: {:?}", st.regions)
        };
        let off = (r.from_hz - nu_n).abs();
        assert!(
            off <= r.from_err_hz + 1e-9 && r.from_err_hz <= 1e-9,
            "step {step}: edge {} ± {:e} vs ν_n = {nu_n} ({off:e} off)",
            r.from_hz,
            r.from_err_hz
        );
    }
}

/// Every region the default scan finds at small anisotropy agrees with a
/// brute-force scan of its neighbourhood at a step of 2e-8 Hz, which finds
/// that one region and no other there.
fn check_against_brute_force(name: &str, set: &[(&str, f64)], expected: usize) {
    let model = rotor::bundled_model(name).expect("bundled");
    let p = params(model.as_ref(), set);
    let st = regions(model.as_ref(), &p, 0.05, 1.4, &StabilityOptions::default());
    assert_eq!(
        st.regions.len(),
        expected,
        "{name} {set:?}: {:?}",
        st.regions
    );
    for r in &st.regions {
        let width = r.to_hz - r.from_hz;
        assert!(width < 2e-5, "{name} {set:?}: region {r:?} is not narrow");
        let fine = regions(
            model.as_ref(),
            &p,
            r.from_hz - 2e-5,
            r.to_hz + 2e-5,
            &brute_force(2e-8),
        );
        assert_eq!(
            fine.regions.len(),
            1,
            "{name} {set:?} near {}: {:?}",
            r.from_hz,
            fine.regions
        );
        let f = &fine.regions[0];
        let offset = p[model.info().param_index("eps").expect("eps")] != 0.0;
        if offset && r.kind == InstabilityKind::Divergence {
            // Near a critical speed with ε ≠ 0 the equilibrium is a steep
            // function of the spin with neighbouring roots: a dense
            // continuation and a bisection from points 1e-6 Hz apart can
            // settle on different ones near the edge. Both find the region.
            assert!(
                f.from_hz < r.to_hz && r.from_hz < f.to_hz,
                "{name} {set:?}: {}..{} against the brute force {}..{}",
                r.from_hz,
                r.to_hz,
                f.from_hz,
                f.to_hz
            );
            continue;
        }
        assert!(
            (f.from_hz - r.from_hz).abs() < 1e-8 && (f.to_hz - r.to_hz).abs() < 1e-8,
            "{name} {set:?}: {}..{} against the brute force {}..{}",
            r.from_hz,
            r.to_hz,
            f.from_hz,
            f.to_hz
        );
    }
}

#[test]
fn narrow_ggg_tilt_regions_match_a_brute_force_scan() {
    // With ε = 0 the common modes' divergence regions (near 0.91 and 1.27 Hz)
    // are there too; the offset ε = 2e-3 removes them.
    check_against_brute_force(
        "ggg-tilt",
        &[("Q", f64::INFINITY), ("eps", 0.0), ("Lambda", 1.001)],
        6,
    );
    check_against_brute_force("ggg-tilt", &[("Q", f64::INFINITY), ("Lambda", 1.001)], 4);
}

#[test]
fn narrow_regions_of_perturbed_ggg_models_match_a_brute_force_scan() {
    let mut rng = Rng(2026);
    // The paper's chart is singular at rest, so `ggg` keeps an offset.
    for (name, zero_offset) in [("ggg", false), ("ggg-tilt", true), ("ggg-tilt", false)] {
        {
            let eps = if zero_offset {
                0.0
            } else {
                rng.range(1e-3, 2e-3)
            };
            let lambda = rng.range(1.0008, 1.002);
            let dl = -0.1353 * rng.range(0.95, 1.05);
            let expected = if eps == 0.0 { 6 } else { 4 };
            check_against_brute_force(
                name,
                &[
                    ("Q", f64::INFINITY),
                    ("eps", eps),
                    ("Lambda", lambda),
                    ("dL", dl),
                ],
                expected,
            );
        }
    }
}

#[test]
fn the_default_ggg_tilt_run_finds_the_two_narrow_divergence_regions() {
    let model = rotor::bundled_model("ggg-tilt").expect("bundled");
    let p = params(model.as_ref(), &[("Q", f64::INFINITY), ("eps", 0.0)]);
    let st = regions(
        model.as_ref(),
        &p,
        0.001,
        10.0,
        &StabilityOptions::default(),
    );
    assert_eq!(st.regions.len(), 6, "{:?}", st.regions);
    let plain = regions(model.as_ref(), &p, 0.001, 10.0, &brute_force(1e-3));
    assert_eq!(
        plain.regions.len(),
        4,
        "the plain scan misses two: {:?}",
        plain.regions
    );
    for (lo, hi) in [(0.9106, 0.9109), (1.2690, 1.2698)] {
        let r = st
            .regions
            .iter()
            .find(|r| r.from_hz > lo && r.to_hz < hi)
            .unwrap_or_else(|| panic!("no region in {lo}..{hi}: {:?}", st.regions));
        let fine = regions(model.as_ref(), &p, lo, hi, &brute_force(1e-6));
        assert_eq!(fine.regions.len(), 1);
        assert!((fine.regions[0].from_hz - r.from_hz).abs() < 1e-8);
        assert!((fine.regions[0].to_hz - r.to_hz).abs() < 1e-8);
    }
}

#[test]
fn a_region_behind_a_failed_scan_point_is_found() {
    // ggg-tilt undamped with its offset ε = 2e-3: the scan point 1.268 Hz
    // fails (the equilibrium, continued from 1.267 Hz, leaves its branch
    // at a critical speed there), and the divergence region around it,
    // 0.85 mHz wide, lies between two good scan points. The points the
    // search adds inside that gap find it, as a scan 100 times finer does.
    let model = rotor::bundled_model("ggg-tilt").expect("bundled");
    let p = params(model.as_ref(), &[("Q", f64::INFINITY)]);
    let st = regions(model.as_ref(), &p, 1.0, 1.5, &StabilityOptions::default());
    assert!(
        st.failures.iter().any(|f| (f.spin_hz - 1.268).abs() < 1e-9),
        "{:?}",
        st.failures
    );
    let in_gap = |s: &Stability| {
        s.regions
            .iter()
            .find(|r| r.from_hz < 1.2683 && 1.2683 < r.to_hz)
            .cloned()
    };
    let r = in_gap(&st).unwrap_or_else(|| panic!("missed: {:?}", st.regions));
    let fine = regions(model.as_ref(), &p, 1.26, 1.28, &brute_force(1e-5));
    let f = in_gap(&fine).unwrap_or_else(|| panic!("fine scan: {:?}", fine.regions));
    // The upper edge is a smooth crossing; the lower one is where the
    // continued equilibrium stops (Newton fails on the far side), found
    // to within the fine scan's step.
    assert!((r.to_hz - f.to_hz).abs() < 1e-8, "{r:?} against {f:?}");
    assert!((r.from_hz - f.from_hz).abs() < 1e-5, "{r:?} against {f:?}");
    assert_eq!(r.kind, InstabilityKind::Divergence);
}

#[test]
fn an_edge_beyond_which_every_spin_failed_is_a_bracket_to_the_range_limit() {
    // ggg is unstable (flutter) at 1 Hz, and its equilibrium residual is
    // not finite at spins of 1e307 Hz and more: the region's far edge is
    // somewhere in what failed, not at the last good point.
    let model = rotor::bundled_model("ggg").expect("bundled");
    let p = params(model.as_ref(), &[]);
    let opts = StabilityOptions {
        step_hz: 1e307,
        ..StabilityOptions::default()
    };
    let st = regions(model.as_ref(), &p, 1.0, 1e308, &opts);
    assert_eq!(st.failures.len(), 10, "{:?}", st.failures);
    let [r] = &st.regions[..] else {
        panic!("{:?}", st.regions)
    };
    assert!(
        r.from_is_range_limit && r.from_hz == 1.0 && r.from_err_hz == 0.0,
        "{r:?}"
    );
    assert!(!r.to_is_range_limit, "{r:?}");
    let (lo, hi) = (r.to_hz - r.to_err_hz, r.to_hz + r.to_err_hz);
    assert!(
        (lo - 1.0).abs() < 1e292 && (hi - 1e308).abs() < 1e292,
        "{r:?}"
    );
    // The mirror image: everything below the last spin failed.
    let st = regions(model.as_ref(), &p, -1e308, 1.0, &opts);
    let [r] = &st.regions[..] else {
        panic!("{:?}", st.regions)
    };
    assert!(
        r.to_is_range_limit && r.to_hz == 1.0 && r.to_err_hz == 0.0,
        "{r:?}"
    );
    assert!(!r.from_is_range_limit, "{r:?}");
    let (lo, hi) = (r.from_hz - r.from_err_hz, r.from_hz + r.from_err_hz);
    assert!(
        (lo + 1e308).abs() < 1e292 && (hi - 1.0).abs() < 1e292,
        "{r:?}"
    );
}

#[test]
fn a_fold_edge_is_found_in_both_charts_and_its_skipped_spins_are_not_failures() {
    // The undamped GGG's divergence region near 1.268 Hz opens where the
    // equilibrium continued up in spin reaches a fold and ends. Both charts
    // put the edge there to the bisection's tolerance; the spins past the
    // fold that the bisection tried are skipped, not failed points of the
    // search (the polar chart's scan has none).
    let mut edges = Vec::new();
    for name in ["ggg", "ggg-tilt"] {
        let model = rotor::bundled_model(name).expect("bundled");
        let p = params(model.as_ref(), &[("Q", f64::INFINITY), ("Gamma_NR", 0.0)]);
        let st = regions(model.as_ref(), &p, 1.2, 1.3, &StabilityOptions::default());
        let [r] = &st.regions[..] else {
            panic!("{name}: {:?}", st.regions)
        };
        assert!(r.from_err_hz <= 1e-9, "{name}: {r:?}");
        assert!(!st.skipped.is_empty(), "{name}");
        if name == "ggg" {
            assert!(st.failures.is_empty(), "{:?}", st.failures);
        }
        edges.push((r.from_hz, r.to_hz));
    }
    assert!((edges[0].0 - edges[1].0).abs() < 2e-9, "{edges:?}");
    assert!((edges[0].1 - edges[1].1).abs() < 2e-9, "{edges:?}");
}

#[test]
fn edges_next_to_a_jump_lie_on_the_scans_branch_and_a_region_can_reach_the_range_start() {
    // Damped GGG: the divergence region opens at 0.08553266 Hz, where the
    // equilibrium continued up in spin jumps (a scan 1e-9 Hz fine, on the
    // scan's own path, puts it there). Bisection spins continued by the
    // path's rules land on that branch at any step.
    let model = rotor::bundled_model("ggg-tilt").expect("bundled");
    let p = params(model.as_ref(), &[]);
    let fine = regions(
        model.as_ref(),
        &p,
        0.0855326,
        0.0855327,
        &brute_force(1e-10),
    );
    let edge = fine.regions[0].from_hz;
    for step in [1e-3, 1e-2] {
        let opts = StabilityOptions {
            step_hz: step,
            ..StabilityOptions::default()
        };
        let st = regions(model.as_ref(), &p, 0.05, 0.2, &opts);
        let r = &st.regions[0];
        assert!(
            (r.from_hz - edge).abs() < 2e-9,
            "step {step}: {r:?} vs {edge}"
        );
    }
    // The Jeffcott rotor is unstable (max Re s > 0, below the threshold)
    // at 31.830995 Hz: a range starting there starts inside the region.
    let model = rotor::bundled_model("jeffcott").expect("bundled");
    let p = params(model.as_ref(), &[]);
    let st = regions(
        model.as_ref(),
        &p,
        31.830995,
        31.84,
        &StabilityOptions::default(),
    );
    let [r] = &st.regions[..] else {
        panic!("{:?}", st.regions)
    };
    assert!(r.from_is_range_limit && r.from_hz == 31.830995, "{r:?}");
}
