//! Models as the laboratory sees them: lab weights and images, models
//! written in the laboratory frame (`frame lab`), the exact spinning rigid
//! body, and the unit system. Each against something independent: closed
//! forms (the Stodola–Green whirl quartic, the Jeffcott rotor on anisotropic
//! bearings), the same rotor written in the other frame, and a quadratic
//! eigenproblem built by hand.

mod common;

use std::f64::consts::TAU;

use common::cli::{fails_saying, json, rotor, scratch, stderr, stdout};
use common::{model_path, modes, params, plant};
use nalgebra::DMatrix;
use rotor::interp::InterpretedModel;
use rotor_sim::forced::Workspace;
use rotor_sim::{Model, Modes, Whirl, c64, omega_of_hz};

fn bundled(name: &str) -> Box<dyn Model> {
    rotor::bundled_model(name).unwrap_or_else(|| panic!("bundled model {name}"))
}

/// The lines of `ms` that carry the motion (lab weight ≥ ½), as signed lab
/// frequencies (Hz), sorted.
fn real_lines(ms: &Modes) -> Vec<f64> {
    let mut f: Vec<f64> = ms
        .modes
        .iter()
        .filter(|m| m.nr_weight >= 0.5)
        .map(|m| m.freq_hz)
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// The real roots of a polynomial (coefficients from the highest power),
/// from its companion matrix's eigenvalues, each polished by Newton's
/// method on the polynomial itself.
fn real_roots(c: &[f64]) -> Vec<f64> {
    let n = c.len() - 1;
    let mut comp = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        comp[(0, j)] = -c[j + 1] / c[0];
    }
    for i in 1..n {
        comp[(i, i - 1)] = 1.0;
    }
    let eval = |x: f64| {
        let (mut p, mut d) = (0.0, 0.0);
        for &a in c {
            d = d * x + p;
            p = p * x + a;
        }
        (p, d)
    };
    let mut roots: Vec<f64> = comp
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im.abs() <= 1e-6 * z.norm())
        .map(|z| {
            let mut x = z.re;
            for _ in 0..50 {
                let (p, d) = eval(x);
                let step = p / d;
                x -= step;
                if step.abs() <= 1e-16 * x.abs() {
                    break;
                }
            }
            x
        })
        .collect();
    roots.sort_by(f64::total_cmp);
    roots
}

/// The Stodola–Green whirl quartic in the lab whirl frequency W (rad/s):
/// (k11 − m W²)(k22 − I_t W² + I_p Ω W) − k12² = 0, highest power first.
fn stodola_quartic(m: &dyn Model, p: &[f64], spin_hz: f64) -> [f64; 5] {
    let g = |n: &str| p[m.info().param_index(n).expect(n)];
    let (mass, it, ip) = (g("m"), g("I_t"), g("I_p"));
    let (k11, k12, k22) = (g("k11"), g("k12"), g("k22"));
    let w = omega_of_hz(spin_hz);
    [
        mass * it,
        -mass * ip * w,
        -(mass * k22 + k11 * it),
        k11 * ip * w,
        k11 * k22 - k12 * k12,
    ]
}

#[test]
fn stodola_green_lab_whirls_solve_the_quartic() {
    let m = bundled("stodola-green-lab");
    let p = params(m.as_ref(), &[]);
    // At rest the whirls are degenerate pairs ±W (any planar mix is a
    // mode, so the weights are not 0 or 1): |ν| lists each root twice.
    let roots = real_roots(&stodola_quartic(m.as_ref(), &p, 0.0));
    let mut abs: Vec<f64> = modes(m.as_ref(), &p, 0.0)
        .modes
        .iter()
        .map(|m| m.freq_hz.abs())
        .collect();
    abs.sort_by(f64::total_cmp);
    let mut want: Vec<f64> = roots.iter().map(|w| w.abs() / TAU).collect();
    want.extend(want.clone());
    want.sort_by(f64::total_cmp);
    for (a, b) in abs.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-10 * b, "at rest: {abs:?} vs {want:?}");
    }
    for nu in [0.5, 10.0, 50.0, 200.0, 1000.0] {
        let ms = modes(m.as_ref(), &p, nu);
        let lines = real_lines(&ms);
        let want: Vec<f64> = real_roots(&stodola_quartic(m.as_ref(), &p, nu))
            .iter()
            .map(|w| w / TAU)
            .collect();
        assert_eq!(lines.len(), 4, "ν_s = {nu}: {lines:?}");
        assert_eq!(want.len(), 4, "ν_s = {nu}: {want:?}");
        for (a, b) in lines.iter().zip(&want) {
            assert!(
                (a - b).abs() <= 1e-10 * b.abs(),
                "ν_s = {nu}: lines {lines:?} vs roots {want:?}"
            );
        }
        // A lab model lists its frequencies unshifted; the rotating-frame
        // frequency is the lab one less the spin.
        for md in &ms.modes {
            assert_eq!(md.freq_hz, md.s.im / TAU);
            let rot = md.freq_hz - nu;
            assert!((md.freq_rot_hz - rot).abs() <= 1e-13 * rot.abs().max(nu));
        }
    }
    // At 50 Hz: two backward and two forward whirls, gyroscopically split.
    let ms = modes(m.as_ref(), &p, 50.0);
    let whirls: Vec<Whirl> = ms
        .modes
        .iter()
        .filter(|m| m.nr_weight >= 0.5)
        .map(|m| m.whirl)
        .collect();
    assert_eq!(
        whirls,
        [
            Whirl::Backward,
            Whirl::Backward,
            Whirl::Forward,
            Whirl::Forward
        ]
    );
}

#[test]
fn stodola_green_in_either_frame_is_the_same_rotor() {
    let rot = bundled("stodola-green");
    let lab = bundled("stodola-green-lab");
    let p = params(rot.as_ref(), &[]);
    assert_eq!(p, params(lab.as_ref(), &[]));
    for nu in [0.5, 5.0, 50.0, 300.0] {
        let (a, b) = (modes(rot.as_ref(), &p, nu), modes(lab.as_ref(), &p, nu));
        let (la, lb) = (real_lines(&a), real_lines(&b));
        assert_eq!(la.len(), 4, "ν_s = {nu}: {la:?}");
        for (x, y) in la.iter().zip(&lb) {
            assert!(
                (x - y).abs() <= 1e-10 * y.abs(),
                "ν_s = {nu}: {la:?} vs {lb:?}"
            );
        }
        // The same weights on the real lines (1), and images of weight
        // ≤ 1e-6 in both (an axisymmetric rotor).
        for ms in [&a, &b] {
            for md in &ms.modes {
                assert!(
                    md.nr_weight <= 1e-6 || md.nr_weight >= 1.0 - 1e-6,
                    "ν_s = {nu}: {} weight {}",
                    md.freq_hz,
                    md.nr_weight
                );
                assert_eq!(md.whirl == Whirl::Image, md.nr_weight < 1e-3);
            }
        }
    }
}

/// The disk of `stodola-green-lab` on supports of different stiffness
/// along X and Y (`k11x`, `k11y`, each with k12 and k22 a positive
/// definite pair): no closed form.
const ANISOTROPIC_DISK: &str = r#"
model "A spinning disk on an anisotropic cantilever (laboratory frame)"
units si
frame lab
param m = 10 in (0, inf)
param I_t = 0.05 in (0, inf)
param I_p = 0.1 in [0, inf)
param k11x = 9.6e5 in (0, inf)
param k11y = 8.2e5 in (0, inf)
param k12 = -2.4e5
param k22 = 8e4 in (0, inf)
spin w
coord x rate dx
coord y rate dy
coord a rate da in (-1, 1)
coord b rate db in (-1, 1)
let Z = [0, 0, 1]
let r = [x, y, 0]
let n = [a, b, sqrt(1 - a^2 - b^2)]
let v = cross(Z, n)
let Rot = identity() + skew(v) + (skew(v)*skew(v))*(1/(1 + dot(Z, n)))
let W = vee(dt(Rot)*transpose(Rot)) + w*n
kinetic T_trans = 0.5*m*norm2(dt(r))
kinetic T_rot = 0.5*dot(W, Rot*diag([I_t, I_t, I_p])*transpose(Rot)*W)
potential U = 0.5*k11x*x^2 + 0.5*k11y*y^2 + k12*(x*a + y*b) + 0.5*k22*(a^2 + b^2)
report r
report n
"#;

#[test]
fn a_gyroscopic_disk_on_anisotropic_supports_matches_its_quadratic_eigenproblem() {
    let compiled = rotor_gen::compile_str("disk", "disk.rotor", ANISOTROPIC_DISK)
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let model = InterpretedModel::new(compiled);
    let p = params(&model, &[]);
    let g = |n: &str| p[model.info().param_index(n).expect(n)];
    for nu in [0.0, 20.0, 80.0, 400.0] {
        // M q̈ + G q̇ + K q = 0 in q = (x, y, a, b), linearized by hand: the
        // spin enters as L ∋ −I_p Ω a ḃ (the disk's axis n ≈ (a, b, 1)).
        let w = omega_of_hz(nu);
        let mass = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
            g("m"),
            g("m"),
            g("I_t"),
            g("I_t"),
        ]));
        let (k12, k22) = (g("k12"), g("k22"));
        #[rustfmt::skip]
        let stiff = DMatrix::from_row_slice(4, 4, &[
            g("k11x"), 0.0, k12, 0.0,
            0.0, g("k11y"), 0.0, k12,
            k12, 0.0, k22, 0.0,
            0.0, k12, 0.0, k22,
        ]);
        let mut gyro = DMatrix::<f64>::zeros(4, 4);
        gyro[(2, 3)] = g("I_p") * w;
        gyro[(3, 2)] = -g("I_p") * w;
        let minv = mass.clone().try_inverse().expect("M");
        let mut a = DMatrix::<f64>::zeros(8, 8);
        a.view_mut((0, 4), (4, 4))
            .copy_from(&DMatrix::identity(4, 4));
        a.view_mut((4, 0), (4, 4)).copy_from(&(-&minv * &stiff));
        a.view_mut((4, 4), (4, 4)).copy_from(&(-&minv * &gyro));
        let mut want: Vec<f64> = a.complex_eigenvalues().iter().map(|s| s.im).collect();
        want.sort_by(f64::total_cmp);
        let ms = modes(&model, &p, nu);
        let mut got: Vec<f64> = ms.modes.iter().map(|m| m.im).collect();
        got.sort_by(f64::total_cmp);
        let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in got.iter().zip(&want) {
            assert!(
                (x - y).abs() <= 1e-10 * scale,
                "ν_s = {nu}: {got:?} vs {want:?}"
            );
        }
        let worst = ms.modes.iter().fold(0.0f64, |w, m| w.max(m.re.abs()));
        assert!(
            worst <= 1e-10 * scale,
            "ν_s = {nu}: Re s up to {worst:e}, |s| {scale:e}"
        );
        // Anisotropic: elliptical whirls, each pair's two lines weigh
        // what they weigh, and add up to 1.
        pairs_add_up(&ms, &format!("disk at {nu} Hz"));
    }
}

/// Each eigenvalue's lab weight and its conjugate twin's add up to 1.
fn pairs_add_up(ms: &Modes, what: &str) {
    for md in &ms.modes {
        if md.nr_weight.is_nan() {
            continue;
        }
        if md.im == 0.0 {
            assert_eq!(
                md.nr_weight, 1.0,
                "{what}: a real eigenvalue is its own twin"
            );
            continue;
        }
        let twin = ms
            .modes
            .iter()
            .filter(|t| t.im == -md.im && t.re == md.re)
            .map(|t| t.nr_weight)
            .collect::<Vec<_>>();
        assert!(!twin.is_empty(), "{what}: no twin of {}", md.s);
        assert!(
            twin.iter().any(|w| (w + md.nr_weight - 1.0).abs() <= 1e-12),
            "{what}: {} weighs {} and its twin {twin:?}",
            md.s,
            md.nr_weight
        );
    }
}

#[test]
fn every_bundled_models_pairs_share_the_motion_and_isotropic_images_weigh_nothing() {
    let isotropic = ["jeffcott", "stodola-green", "stodola-green-lab"];
    for name in rotor::bundled_names() {
        let m = bundled(name);
        let p = params(m.as_ref(), &[]);
        for nu in [0.3, 1.0, 2.0, 7.5] {
            let ms = modes(m.as_ref(), &p, nu);
            pairs_add_up(&ms, &format!("{name} at {nu} Hz"));
            if isotropic.contains(&name) {
                for md in &ms.modes {
                    assert!(
                        md.nr_weight <= 1e-6 || md.nr_weight >= 1.0 - 1e-6,
                        "{name} at {nu} Hz: weight {}",
                        md.nr_weight
                    );
                }
                // Half of the lines are images.
                let images = ms.modes.iter().filter(|m| m.whirl == Whirl::Image).count();
                assert_eq!(2 * images, ms.modes.len(), "{name} at {nu} Hz");
            }
        }
    }
}

#[test]
fn jeffcott_on_anisotropic_bearings_has_its_closed_forms() {
    let m = bundled("jeffcott-bearings");
    let info = m.info();
    assert_eq!(info.frame, rotor_sim::model::Frame::Lab);
    let p = params(m.as_ref(), &[]);
    let g = |n: &str| p[info.param_index(n).expect(n)];
    let mass = g("m");
    for nu in [0.0, 15.0, 60.0] {
        let ms = modes(m.as_ref(), &p, nu);
        // Two decoupled damped oscillators: s = −c/2m ± i √(k/m − (c/2m)²).
        let mut want: Vec<c64> = Vec::new();
        for (k, c) in [(g("k_X"), g("c_X")), (g("k_Y"), g("c_Y"))] {
            let (sigma, wd) = (
                -c / (2.0 * mass),
                (k / mass - (c / (2.0 * mass)).powi(2)).sqrt(),
            );
            want.extend([c64::new(sigma, wd), c64::new(sigma, -wd)]);
        }
        want.sort_by(|a, b| a.im.total_cmp(&b.im));
        let mut got: Vec<c64> = ms.modes.iter().map(|m| m.s).collect();
        got.sort_by(|a, b| a.im.total_cmp(&b.im));
        for (x, y) in got.iter().zip(&want) {
            assert!(
                (x - y).norm() <= 1e-10 * y.norm(),
                "ν_s = {nu}: {got:?} vs {want:?}"
            );
        }
        // Linearly polarized along X or Y: each line carries half.
        for md in &ms.modes {
            assert!((md.nr_weight - 0.5).abs() <= 1e-12, "{}", md.nr_weight);
        }
    }
    // Undamped: the support frequencies √(k/m)/2π.
    let p0 = params(m.as_ref(), &[("c_X", 0.0), ("c_Y", 0.0)]);
    let lines = real_lines(&modes(m.as_ref(), &p0, 30.0));
    let (fx, fy) = (
        (g("k_X") / mass).sqrt() / TAU,
        (g("k_Y") / mass).sqrt() / TAU,
    );
    let mut want = vec![-fy, -fx, fx, fy];
    want.sort_by(f64::total_cmp);
    for (a, b) in lines.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{lines:?} vs {want:?}");
    }
    // The receptance X/F_x = 1/(k_X − m W² + i c_X W) at every spin.
    let pl = plant(m.as_ref(), &p, 40.0, &["F_x"], &["r"]);
    let freqs = [0.0, 1.0, 20.0, (g("k_X") / mass).sqrt() / TAU, 500.0];
    let h = pl.frequency_response(&freqs).expect("response");
    for (f, row) in freqs.iter().zip(h.iter()) {
        let big_w = TAU * f;
        let want = c64::new(g("k_X") - mass * big_w * big_w, g("c_X") * big_w).inv();
        assert!(
            (row[0] - want).norm() <= 1e-10 * want.norm(),
            "f = {f}: {} vs {want}",
            row[0]
        );
        assert!(row[1].norm() <= 1e-12 * want.norm(), "no Y response to F_x");
    }
}

#[test]
fn thermal_noise_integrates_to_equipartition_in_si() {
    // ∫ S_x df = k_B T / k_X with k_B in J/K (the model declares `units si`).
    let m = bundled("jeffcott-bearings");
    let info = m.info();
    let units = info.units.expect("jeffcott-bearings declares its units");
    assert_eq!(units, rotor_sim::model::Units::Si);
    let p = params(m.as_ref(), &[]);
    let (mass, k, c) = (p[0], p[1], p[3]);
    let kt = units.boltzmann() * 300.0;
    let pl = plant(m.as_ref(), &p, 10.0, &["F_x"], &["r"]);
    let mut ws = Workspace::default();
    let mut s = |f: f64| pl.thermal_noise(f, kt, 0, &mut ws).expect("noise").psd;
    // Simpson's rule on a grid fine at the resonance, the tail in closed
    // form (S ≈ 4 k_B T c / (m² W⁴) far above it).
    let f0 = (k / mass).sqrt() / TAU;
    let top = 200.0 * f0;
    let n = 400_000;
    let h = top / n as f64;
    let mut sum = s(0.0) + s(top);
    for i in 1..n {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * s(i as f64 * h);
    }
    let tail = 4.0 * kt * c / (mass * mass * TAU.powi(4)) / (3.0 * top.powi(3));
    let total = sum * h / 3.0 + tail;
    let want = kt / k;
    assert!(
        (total - want).abs() <= 1e-6 * want,
        "∫S_x = {total:e}, k_B T/k = {want:e}"
    );
}

#[test]
fn the_cli_reads_a_lab_model_in_its_own_frame() {
    let d = scratch("lab-frame-cli");
    // `rotor models` and `rotor check` say the frame and the units.
    let o = rotor(&["models"], &d);
    let text = stdout(&o);
    let block = text
        .split("jeffcott-bearings:")
        .nth(1)
        .expect("jeffcott-bearings listed");
    assert!(
        block
            .lines()
            .nth(1)
            .unwrap()
            .contains("frame:       lab; units si (k_B = 1.380649e-23 J/K)"),
        "{block}"
    );
    let path = model_path("jeffcott-bearings");
    let o = rotor(&["check", path.to_str().unwrap()], &d);
    assert!(
        stdout(&o).contains("  frame:   lab; units si"),
        "{}",
        stdout(&o)
    );
    // The static X compliance is 1/k_X = 5e-6 m/N in either input frame.
    let resp = |frame: &str| {
        let o = rotor(
            &[
                "response",
                "--model",
                "jeffcott-bearings",
                "--spin",
                "20",
                "--input",
                "F_x",
                "--output",
                "r",
                "--freq",
                "0",
                "--input-frame",
                frame,
                "--json",
            ],
            &d,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        json(&o)
    };
    let (a, b) = (resp("rotating"), resp("inertial"));
    assert_eq!(a, b);
    assert_eq!(a["frame"], "lab");
    let x = &a["points"][0]["H"][0];
    assert!((x[0].as_f64().unwrap() - 5e-6).abs() <= 1e-20, "{x}");
    assert_eq!(x[1].as_f64(), Some(0.0), "{x}");
    // What needs a rotating frame says so.
    let o = rotor(
        &[
            "selfcenter",
            "--model",
            "jeffcott-bearings",
            "--plot",
            "none",
        ],
        &d,
    );
    fails_saying(&o, "written in the laboratory frame (`frame lab`)");
    let o = rotor(
        &[
            "cmrr",
            "--model",
            "jeffcott-bearings",
            "--common",
            "F_x",
            "--differential",
            "F_y",
            "--output",
            "r",
        ],
        &d,
    );
    fails_saying(&o, "written in the laboratory frame (`frame lab`)");
    let o = rotor(
        &[
            "noise",
            "--model",
            "jeffcott-bearings",
            "--spin",
            "5",
            "--output",
            "r",
            "--freq",
            "10",
            "--refer-to",
            "F_x",
            "--signal",
            "rotor",
        ],
        &d,
    );
    fails_saying(
        &o,
        "--signal rotor: model jeffcott-bearings is written in the laboratory frame",
    );
}

#[test]
fn a_model_without_units_has_no_thermal_noise_and_an_unused_spin_is_said_in_either_frame() {
    let d = scratch("lab-frame-units");
    let body = "param m = 1 in (0, inf)\nparam k = 4 in (0, inf)\nparam c = 0.1 in [0, inf)\n\
                spin w\ncoord x rate dx\nlet r = [x, 0, 0]\nkinetic T = 0.5*m*norm2(dt(r))\n\
                potential U = 0.5*k*x^2\nforce F_c at r = -c*dt(r)\nreport r\n";
    for (frame, says) in [
        ("", "declare `frame lab`"),
        ("frame lab\n", "nothing in the model spins"),
    ] {
        let file = d.join(format!("osc{}.rotor", frame.len()));
        std::fs::write(&file, format!("model \"An oscillator\"\n{frame}{body}")).expect("write");
        let f = file.to_str().unwrap();
        let o = rotor(&["check", f], &d);
        assert!(o.status.success(), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("W0003") && e.contains(says), "{e}");
        assert!(stdout(&o).contains("no units declared"), "{}", stdout(&o));
        let o = rotor(
            &[
                "noise",
                "--model-file",
                f,
                "--spin",
                "0",
                "--output",
                "r",
                "--freq",
                "1",
            ],
            &d,
        );
        fails_saying(&o, "declares no unit system, so Boltzmann's constant");
    }
    // An unknown frame or unit system, and a second `units` line.
    for (text, says) in [
        ("frame inertial\n", "E0120"),
        ("units mks\n", "E0120"),
        ("units si\nunits cgs\n", "E0119"),
    ] {
        let file = d.join("bad.rotor");
        std::fs::write(&file, format!("model \"An oscillator\"\n{text}{body}")).expect("write");
        let o = rotor(&["check", file.to_str().unwrap()], &d);
        fails_saying(&o, says);
    }
}

#[test]
fn the_paper_scissors_are_images_weighted_by_the_suspension_anisotropy() {
    // results.md, "The Campbell diagram": at 2 Hz the six rising lines of
    // `ggg` weigh 1.2e-9 … 2.4e-7; with Λ = 1 and ε = 0 (`ggg-tilt`, regular
    // there) the rotor is axisymmetric and they weigh nothing.
    let m = bundled("ggg");
    let ms = modes(m.as_ref(), &params(m.as_ref(), &[]), 2.0);
    let images: Vec<&rotor_sim::Mode> = ms
        .modes
        .iter()
        .filter(|m| m.whirl == Whirl::Image)
        .collect();
    assert_eq!(images.len(), 6);
    for md in &images {
        assert!(md.freq_hz > 2.5, "a rising line: {}", md.freq_hz);
        assert!((1.1e-9..2.5e-7).contains(&md.nr_weight), "{}", md.nr_weight);
    }
    let t = bundled("ggg-tilt");
    let iso = modes(
        t.as_ref(),
        &params(t.as_ref(), &[("Lambda", 1.0), ("eps", 0.0)]),
        2.0,
    );
    let worst = iso
        .modes
        .iter()
        .filter(|m| m.whirl == Whirl::Image)
        .fold(0.0f64, |w, m| w.max(m.nr_weight));
    assert!(worst < 1e-26, "{worst:e}");
    pairs_add_up(&iso, "isotropic ggg-tilt");
}
