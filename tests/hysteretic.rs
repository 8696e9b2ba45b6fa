//! The exact structural (hysteretic) loss, `potential … loss 1/Q`
//! (docs/physics.md §3), against the Jeffcott rotor's closed forms: the
//! modes at every spin, the receptance at every frequency, the thermal
//! noise at rest, and the instability growth independent of the spin.

mod common;

use std::f64::consts::TAU;

use common::{modes, params, plant};
use rotor_sim::forced::Workspace;
use rotor_sim::{Model, Whirl, c64, omega_of_hz};

fn jeffcott() -> Box<dyn Model> {
    rotor::bundled_model("jeffcott-hysteretic").expect("jeffcott-hysteretic")
}

fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The lab whirls of the Jeffcott rotor with a structural rotating loss φ:
/// `m W² = k (1 + iσφ)`, σ = sgn(W − Ω) the sign of the rotating-frame
/// frequency, so `s_lab = i W = ±i ω_n √(1 + iσφ)`; as rotating-frame
/// eigenvalues, `s_lab − iΩ`.
fn closed_form(wn: f64, phi: f64, w: f64) -> Vec<c64> {
    let i = c64::new(0.0, 1.0);
    let mut out = Vec::new();
    for dir in [1.0, -1.0] {
        // σ from the undamped whirl ±ω_n (φ is small).
        let sigma = sgn(dir * wn - w);
        let big_w = dir * wn * (c64::new(1.0, sigma * phi)).sqrt();
        let s = i * big_w - i * w;
        out.extend([s, s.conj()]);
    }
    out.sort_by(|a, b| a.im.total_cmp(&b.im));
    out
}

#[test]
fn the_whirls_have_the_structural_loss_at_every_spin() {
    let m = jeffcott();
    let p = params(m.as_ref(), &[("eps", 0.0)]);
    let g = |n: &str| p[m.info().param_index(n).expect(n)];
    let (mass, k, q) = (g("m"), g("k"), g("Q"));
    let (wn, phi) = ((k / mass).sqrt(), 1.0 / q);
    let nu_n = wn / TAU;
    // At rest, below and above the critical speed, and far above.
    for ratio in [0.0, 0.3, 0.7, 1.5, 2.0, 5.0, 100.0] {
        let nu = ratio * nu_n;
        let ms = modes(m.as_ref(), &p, nu);
        let mut got: Vec<c64> = ms.modes.iter().map(|m| m.s).collect();
        got.sort_by(|a, b| a.im.total_cmp(&b.im));
        let want = closed_form(wn, phi, omega_of_hz(nu));
        for (a, b) in got.iter().zip(&want) {
            assert!(
                (a - b).norm() <= 1e-9 * b.norm(),
                "ν_s = {ratio} ν_n: {got:?} vs {want:?}"
            );
        }
        // Above the critical speed the forward whirl grows at
        // −ω_n Im √(1 − iφ) (≈ π ν_n / Q), whatever the spin.
        let g = ms.max_growth().expect("modes");
        let growth = -wn * c64::new(1.0, -phi).sqrt().im;
        if ratio > 1.0 {
            assert!(
                (g.re - growth).abs() <= 1e-9 * growth,
                "{} vs {growth}",
                g.re
            );
            assert!((growth - std::f64::consts::PI * nu_n / q).abs() <= 1e-4 * growth);
            let line = ms.lab_line(g);
            assert_eq!(line.whirl, Whirl::Forward);
            assert!(
                (line.freq_hz - nu_n).abs() <= 1e-3 * nu_n,
                "{}",
                line.freq_hz
            );
        } else {
            assert!(g.re < 0.0, "ν_s = {ratio} ν_n: stable, {}", g.re);
        }
    }
}

#[test]
fn instability_grows_at_pi_nu_n_over_q_above_the_critical_speed() {
    let d = common::cli::scratch("hysteretic-instability");
    let o = common::cli::rotor(
        &[
            "instability",
            "--model",
            "jeffcott-hysteretic",
            "--from",
            "1",
            "--to",
            "200",
            "--step",
            "0.01",
            "--json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", common::cli::stderr(&o));
    let v = common::cli::json(&o);
    let regions = v["regions"].as_array().expect("regions");
    assert_eq!(regions.len(), 1, "{v}");
    let r = &regions[0];
    let m = jeffcott();
    let p = params(m.as_ref(), &[]);
    let g = |n: &str| p[m.info().param_index(n).expect(n)];
    let (wn, phi) = ((g("k") / g("m")).sqrt(), 1.0 / g("Q"));
    let growth = -wn * c64::new(1.0, -phi).sqrt().im;
    let from = r["from_hz"].as_f64().unwrap();
    assert!(
        (from - wn / TAU).abs() <= 1e-3,
        "the region opens at ν_n: {r}"
    );
    assert_eq!(r["to_hz"].as_f64(), Some(200.0), "{r}");
    let max = r["max_growth"].as_f64().unwrap();
    assert!((max - growth).abs() <= 1e-9 * growth, "{max} vs {growth}");
    // The growing whirl is named by its lab line, ν_n.
    let lab = r["whirl_hz"].as_f64().unwrap();
    assert!((lab - wn / TAU).abs() <= 1e-3 * lab, "{r}");
}

#[test]
fn the_receptance_has_the_complex_stiffness_at_every_frequency() {
    let m = jeffcott();
    for (nu, c_nr) in [(0.0, 0.0), (3.0, 0.0), (50.0, 300.0)] {
        let p = params(m.as_ref(), &[("c_nr", c_nr), ("eps", 0.0)]);
        let g = |n: &str| p[m.info().param_index(n).expect(n)];
        let (mass, k, phi) = (g("m"), g("k"), 1.0 / g("Q"));
        let pl = plant(m.as_ref(), &p, nu, &["F_x"], &["r"]);
        let w = omega_of_hz(nu);
        // z = x + iy in the rotating frame, a circular force e^{iΩt}:
        // G(Ω) = 1/(k(1 + iφ sgn Ω) − m(Ω + ω)² + i c_nr (Ω + ω)).
        let gz = |big_w: f64| {
            c64::new(
                k - mass * (big_w + w).powi(2),
                k * phi * sgn(big_w) + c_nr * (big_w + w),
            )
            .inv()
        };
        for f in [0.5, 7.3, 31.0, 31.830988, 200.0] {
            let h = pl.transfer(f).expect("H");
            let big_w = TAU * f;
            let (gp, gm) = (gz(big_w), gz(-big_w));
            let hxx = (gp + gm.conj()) * 0.5;
            let hyx = (c64::new(0.0, -1.0) * gp + c64::new(0.0, 1.0) * gm.conj()) * 0.5;
            for (got, want) in [(h[0], hxx), (h[1], hyx)] {
                assert!(
                    (got - want).norm() <= 1e-12 * want.norm(),
                    "ν_s = {nu}, f = {f}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn thermal_noise_at_rest_is_that_of_a_structural_loss() {
    // S_x(f) = 4 k_B T k φ / (ω [(k − m ω²)² + (k φ)²]), ω = 2πf: 1/f far
    // below the resonance, where the viscous stand-in would be white.
    let m = jeffcott();
    let p = params(m.as_ref(), &[("eps", 0.0)]);
    let g = |n: &str| p[m.info().param_index(n).expect(n)];
    let (mass, k, phi) = (g("m"), g("k"), 1.0 / g("Q"));
    let kt = m.info().units.expect("units").boltzmann() * 300.0;
    let pl = plant(m.as_ref(), &p, 0.0, &["F_x"], &["r"]);
    let mut ws = Workspace::default();
    for f in [1e-3, 0.1, 5.0, 31.0, 31.830988, 100.0, 1e4] {
        let pt = pl.thermal_noise(f, kt, 0, &mut ws).expect("noise");
        let w = TAU * f;
        let want = 4.0 * kt * k * phi / (w * ((k - mass * w * w).powi(2) + (k * phi).powi(2)));
        assert!(
            (pt.psd - want).abs() <= 1e-9 * want,
            "f = {f}: {} vs {want}",
            pt.psd
        );
    }
}

#[test]
fn the_ggg_structural_loss_grows_the_whirl_at_one_rate_and_agrees_with_the_stand_in_at_the_spin() {
    // results.md, "The structural loss".
    let h = rotor::bundled_model("ggg-tilt-hysteretic").expect("model");
    let v = rotor::bundled_model("ggg-tilt").expect("model");
    let p = params(h.as_ref(), &[]);
    let growth: Vec<f64> = [1.0, 2.0, 3.9]
        .iter()
        .map(|&nu| modes(h.as_ref(), &p, nu).max_growth().expect("modes").re)
        .collect();
    for g in &growth {
        assert!((g - 2.2568e-4).abs() <= 1e-3 * 2.2568e-4, "{growth:?}");
    }
    // The noise at f = ν_s is the stand-in's; at f = ν_s/4 it is twice
    // the stand-in's ASD (√(ν_s/f)) to the precision of the loss's form.
    let kt = h.info().units.expect("units").boltzmann() * 300.0;
    let asd = |m: &dyn Model, f: f64| {
        let pl = plant(m, &params(m, &[]), 2.0, &["d_x"], &["dR_io"]);
        pl.thermal_noise(f, kt, 0, &mut Workspace::default())
            .expect("noise")
            .psd
            .sqrt()
    };
    let (a, b) = (asd(h.as_ref(), 2.0), asd(v.as_ref(), 2.0));
    assert!((a - b).abs() <= 1e-6 * b, "{a} vs {b}");
    let (a, b) = (asd(h.as_ref(), 0.5), asd(v.as_ref(), 0.5));
    assert!((a / b - 2.0).abs() <= 1e-3, "{a} vs {b}");
}
