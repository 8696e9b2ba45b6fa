//! The forced response (docs/physics.md §9) against closed forms and against
//! the time domain: the Jeffcott rotor's receptance in both frames, the
//! fluctuation–dissipation integral against equipartition, an input fixed in
//! the non-rotating frame against the periodic steady state of the exact
//! propagator, the generated models against the interpreted ones, and the
//! GGG common-mode rejection's minima.

use std::f64::consts::TAU;

use rotor_sim::forced::{Plant, Workspace, input_indices, output_rows};
use rotor_sim::{EquilibriumOptions, Forcing, Model, c64, omega_of_hz};

fn params(m: &dyn Model, set: &[(&str, f64)]) -> Vec<f64> {
    let info = m.info();
    let mut p = info.default_params();
    for (n, v) in set {
        p[info.param_index(n).expect("param")] = *v;
    }
    p
}

fn equilibrium(m: &dyn Model, p: &[f64], nu: f64) -> Vec<f64> {
    rotor_sim::solve_equilibrium(
        m,
        nu,
        p,
        &m.info().initial_guess,
        &EquilibriumOptions::default(),
    )
    .expect("equilibrium")
    .q
}

fn plant(m: &dyn Model, p: &[f64], nu: f64, inputs: &[&str], outputs: &[&str]) -> Plant {
    let info = m.info();
    let q0 = equilibrium(m, p, nu);
    let ins = input_indices(info, inputs).expect("inputs");
    let outs = output_rows(info, outputs).expect("outputs");
    Plant::new(m, &q0, nu, p, &ins, &outs).expect("plant")
}

fn close(a: c64, b: c64, rtol: f64) -> bool {
    (a - b).norm() <= rtol * b.norm()
}

/// The Jeffcott rotor in the rotating frame, as the complex coordinate
/// `z = x + iy`: `m(z̈ + 2iωż − ω²z) + c_r ż + c_nr(ż + iωz) + k z = F`, so a
/// circular force `e^{iΩt}` gives `z = G(Ω) e^{iΩt}` with
/// `G(Ω) = 1/(k − m(Ω + ω)² + i(c_r Ω + c_nr (Ω + ω)))`, `c_r = k/(Q ω)`.
fn jeffcott_g(m: f64, k: f64, c_r: f64, c_nr: f64, w: f64, big_w: f64) -> c64 {
    let d = c64::new(
        k - m * (big_w + w) * (big_w + w),
        c_r * big_w + c_nr * (big_w + w),
    );
    d.inv()
}

/// k_B T at 300 K in the bundled models' cgs units (erg).
const KT_300: f64 = 1.380649e-16 * 300.0;

#[test]
fn jeffcott_rotating_frame_receptance_is_the_closed_form() {
    let model = rotor::bundled_model("jeffcott").expect("jeffcott");
    let m = model.as_ref();
    for (nu, q, c_nr) in [(0.0, 100.0, 50.0), (3.0, 100.0, 0.0), (20.0, 40.0, 300.0)] {
        let p = params(m, &[("Q", q), ("c_nr", c_nr)]);
        let pl = plant(m, &p, nu, &["F_x", "F_y"], &["r"]);
        let (mass, k) = (p[0], p[1]);
        let w = omega_of_hz(nu);
        let c_r = if w == 0.0 { 0.0 } else { k / (q * w) };
        for f in [0.0, 0.5, 7.3, 31.0, 31.830988, 200.0] {
            let h = pl.transfer(f).expect("H");
            let big_w = TAU * f;
            let gp = jeffcott_g(mass, k, c_r, c_nr, w, big_w);
            let gm = jeffcott_g(mass, k, c_r, c_nr, w, -big_w);
            let i = c64::new(0.0, 1.0);
            // F_x = cos Ωt = ½(e^{iΩt} + e^{−iΩt}); x = Re z, y = Im z.
            let hxx = (gp + gm.conj()) * 0.5;
            let hyx = (-i * gp + i * gm.conj()) * 0.5;
            // F_y = cos Ωt is the force i/2 (e^{iΩt} + e^{−iΩt}) in z.
            let hxy = (i * gp - i * gm.conj()) * 0.5;
            let hyy = (gp + gm.conj()) * 0.5;
            // Rows: r.x, r.y, r.z; columns: F_x, F_y.
            for (got, want, what) in [
                (h[0], hxx, "x/F_x"),
                (h[2], hyx, "y/F_x"),
                (h[1], hxy, "x/F_y"),
                (h[3], hyy, "y/F_y"),
            ] {
                assert!(
                    close(got, want, 1e-12),
                    "ν_s = {nu}, f = {f}, {what}: {got} vs the closed form {want}"
                );
            }
            assert!(
                h[4].norm() == 0.0 && h[5].norm() == 0.0,
                "r.z is not driven"
            );
        }
    }
}

#[test]
fn jeffcott_non_rotating_frame_receptance_is_the_plain_oscillator() {
    // An isotropic rotor seen from the non-rotating frame: a force fixed there
    // at Ω meets k − mΩ² + iΩ c_nr + i c_r (Ω − ω), and there are no images.
    let model = rotor::bundled_model("jeffcott").expect("jeffcott");
    let m = model.as_ref();
    let (q, c_nr) = (60.0, 80.0);
    let p = params(m, &[("Q", q), ("c_nr", c_nr)]);
    for nu in [2.0, 45.0] {
        let pl = plant(m, &p, nu, &["F_x", "F_y"], &["r"]);
        let (mass, k) = (p[0], p[1]);
        let w = omega_of_hz(nu);
        let c_r = k / (q * w);
        for f in [0.0, 1.0, 13.0, 31.8, 90.0] {
            let resp = pl.inertial(f, (0, 1), (0, 1)).expect("inertial");
            let g = |big_w: f64| {
                c64::new(k - mass * big_w * big_w, c_nr * big_w + c_r * (big_w - w)).inv()
            };
            let big_w = TAU * f;
            let i = c64::new(0.0, 1.0);
            let hx = (g(big_w) + g(-big_w).conj()) * 0.5;
            let hy = (-i * g(big_w) + i * g(-big_w).conj()) * 0.5;
            let direct = &resp.terms[0];
            assert_eq!(direct.f_hz, f);
            let (dx, dy) = if f == 0.0 {
                // At f = 0 only the real parts are the (static) response.
                (c64::new(direct.h[0].re, 0.0), c64::new(direct.h[1].re, 0.0))
            } else {
                (direct.h[0], direct.h[1])
            };
            let (hx, hy) = if f == 0.0 {
                (c64::new(hx.re, 0.0), c64::new(hy.re, 0.0))
            } else {
                (hx, hy)
            };
            assert!(close(dx, hx, 1e-12), "ν_s {nu} f {f}: X {dx} vs {hx}");
            assert!(
                (dy - hy).norm() <= 1e-12 * hx.norm().max(hy.norm()),
                "ν_s {nu} f {f}: Y {dy} vs {hy}"
            );
            for t in &resp.terms[1..] {
                let size = t.h[0].norm().max(t.h[1].norm());
                assert!(
                    size <= 1e-12 * hx.norm(),
                    "an isotropic rotor has no image at {} Hz: {size:e}",
                    t.f_hz
                );
            }
        }
    }
}

/// `∫₀^∞ g(f) df` by adaptive Simpson on `f = s tan θ`.
fn integral(g: &dyn Fn(f64) -> f64, scale: f64, tol: f64) -> f64 {
    let h = |t: f64| {
        if t >= std::f64::consts::FRAC_PI_2 {
            return 0.0;
        }
        let c = t.cos();
        g(scale * t.tan()) * scale / (c * c)
    };
    /// Simpson on the panel of the three (x, h(x)) points, halved until the
    /// estimate settles.
    fn simpson(h: &dyn Fn(f64) -> f64, pts: [(f64, f64); 3], tol: f64, depth: u32) -> f64 {
        let [(a, fa), (m, fm), (b, fb)] = pts;
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (h(lm), h(rm));
        let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        if depth == 0 || (left + right - whole).abs() <= 15.0 * tol {
            return left + right + (left + right - whole) / 15.0;
        }
        simpson(h, [(a, fa), (lm, flm), (m, fm)], tol / 2.0, depth - 1)
            + simpson(h, [(m, fm), (rm, frm), (b, fb)], tol / 2.0, depth - 1)
    }
    let (a, b) = (0.0, std::f64::consts::FRAC_PI_2);
    let m = 0.5 * (a + b);
    simpson(&h, [(a, h(a)), (m, h(m)), (b, h(b))], tol, 40)
}

#[test]
fn thermal_noise_integrates_to_equipartition() {
    // ⟨x²⟩ = ∫ S_x df = k_B T / k_eff: at rest with viscous damping k_eff = k;
    // spinning subcritically with rotating damping only, the rotating
    // frame's thermal state has k_eff = k − m ω² (the centrifugal softening).
    let model = rotor::bundled_model("jeffcott").expect("jeffcott");
    let m = model.as_ref();
    let temperature = 300.0;
    for (nu, q, c_nr) in [(0.0, 100.0, 2000.0), (12.0, 20.0, 0.0)] {
        let p = params(m, &[("Q", q), ("c_nr", c_nr)]);
        let pl = plant(m, &p, nu, &["F_x"], &["r"]);
        let (mass, k) = (p[0], p[1]);
        let k_eff = k - mass * omega_of_hz(nu).powi(2);
        let kt = m
            .info()
            .units
            .expect("jeffcott declares its units")
            .boltzmann()
            * temperature;
        let want = kt / k_eff;
        let mut ws = Workspace::default();
        let s = |f: f64| pl.thermal_noise(f, kt, 0, &mut ws).expect("noise").psd;
        let cell = std::cell::RefCell::new(s);
        let g = |f: f64| (cell.borrow_mut())(f);
        let f0 = (k / mass).sqrt() / TAU;
        let got = integral(&g, f0, want * 1e-9);
        assert!(
            ((got - want) / want).abs() < 1e-6,
            "ν_s = {nu}: ∫S_x df = {got:e}, equipartition k_B T/k_eff = {want:e}"
        );
    }
}

#[test]
fn noise_terms_split_the_damping_and_add_up() {
    let model = rotor::bundled_model("ggg-tilt").expect("ggg-tilt");
    let m = model.as_ref();
    let p = params(m, &[("Gamma_NR", 50.0)]);
    let pl = plant(m, &p, 2.0, &["d_x"], &["dR_io"]);
    assert_eq!(
        pl.damping.iter().map(|d| d.0.as_str()).collect::<Vec<_>>(),
        ["F_NR", "D_R"]
    );
    // The parts add up to B1.
    let n = pl.n();
    for e in 0..n * n {
        let sum: f64 = pl.damping.iter().map(|d| d.1[e]).sum();
        let b1 = pl.matrices.b1[e];
        assert!(
            (sum - b1).abs() <= 1e-12 * b1.abs().max(1e-300),
            "entry {e}: parts add to {sum}, B1 is {b1}"
        );
    }
    let mut ws = Workspace::default();
    let pt = pl.thermal_noise(2.0, KT_300, 0, &mut ws).expect("noise");
    assert!(pt.terms.iter().all(|t| *t > 0.0), "{:?}", pt.terms);
    assert_eq!(pt.psd, pt.terms.iter().sum::<f64>());
}

/// The state deviation's output pair (rows of C) read in the non-rotating frame.
fn inertial_pair(pl: &Plant, x: &[f64], rows: (usize, usize), t: f64, nu: f64) -> [f64; 2] {
    let n = pl.n();
    let y = |r: usize| (0..n).map(|j| pl.c[r * n + j] * x[2 * j]).sum::<f64>();
    let (xr, yr) = (y(rows.0), y(rows.1));
    let (s, c) = (omega_of_hz(nu) * t).sin_cos();
    [xr * c - yr * s, xr * s + yr * c]
}

#[test]
fn an_input_fixed_in_the_non_rotating_frame_matches_the_propagators_steady_state() {
    // ggg-tilt (anisotropic, Λ = 2.6), a common-mode acceleration fixed in
    // the non-rotating frame at f = ν_s/2 (the rotor then meets −ν_s/2 and
    // 3ν_s/2 in its frame, both periodic over T = 2/ν_s). The periodic steady
    // state of the exact propagator, x(0) = (I − Φ_T)⁻¹ x_T|_{x(0)=0}, read in
    // the non-rotating frame, is the sum of the three terms.
    let model = rotor::bundled_model("ggg-tilt").expect("ggg-tilt");
    let m = model.as_ref();
    let nu = 0.6;
    let f = nu / 2.0;
    let p = params(m, &[]);
    let q0 = equilibrium(m, &p, nu);
    let info = m.info();
    let pl = {
        let ins = input_indices(info, &["a_x", "a_y"]).expect("inputs");
        let outs = output_rows(info, &["dR_io"]).expect("outputs");
        Plant::new(m, &q0, nu, &p, &ins, &outs).expect("plant")
    };
    let resp = pl.inertial(f, (0, 1), (0, 1)).expect("inertial");
    assert_eq!(resp.terms.len(), 3);

    let sys = rotor_sim::linear_system(m, &q0, nu, &p, &Default::default()).expect("system");
    let (ax, ay) = (
        info.param_index("a_x").expect("a_x"),
        info.param_index("a_y").expect("a_y"),
    );
    // u' = ½[cos ν₁t, sin ν₁t] + ½[cos ν₂t, −sin ν₂t], ν₁ = Ω − ω, ν₂ = Ω + ω.
    let forcing = |big_w: f64, sign: f64| {
        let mut fc = Forcing::none(p.len());
        fc.omega = big_w;
        fc.u_cos[ax] = 0.5;
        fc.u_sin[ay] = 0.5 * sign;
        fc
    };
    let period = 2.0 / nu;
    let dim = 2 * pl.n();
    let phi = (sys.a.clone() * period).exp();
    let steps = 64;
    let mut total = vec![vec![0.0; dim]; steps + 1];
    for fc in [forcing(TAU * (f - nu), 1.0), forcing(TAU * (f + nu), -1.0)] {
        let from_rest = sys.simulate(&vec![0.0; dim], &fc, period, 1).expect("sim");
        let b = nalgebra::DVector::from_column_slice(&from_rest.x[1]);
        let lhs = nalgebra::DMatrix::identity(dim, dim) - &phi;
        let x0 = lhs.lu().solve(&b).expect("I − Φ_T regular");
        let run = sys
            .simulate(x0.as_slice(), &fc, period / steps as f64, steps)
            .expect("sim");
        for (acc, x) in total.iter_mut().zip(&run.x) {
            for (a, v) in acc.iter_mut().zip(x) {
                *a += v;
            }
        }
    }
    let size = resp
        .terms
        .iter()
        .map(|t| t.h[0].norm() + t.h[1].norm())
        .sum::<f64>();
    for (kstep, x) in total.iter().enumerate() {
        let t = kstep as f64 * period / steps as f64;
        let sim = inertial_pair(&pl, x, (0, 1), t, nu);
        let freq = resp.at(t);
        for c in 0..2 {
            assert!(
                (sim[c] - freq[c]).abs() <= 1e-9 * size,
                "t = {t}: component {c}: propagator {} vs frequency response {}",
                sim[c],
                freq[c]
            );
        }
    }
}

#[test]
fn the_interpreted_models_give_the_same_response_and_noise() {
    for name in ["ggg-tilt", "jeffcott"] {
        let generated = rotor::bundled_model(name).expect("bundled");
        let path = format!("{}/models/{name}.rotor", env!("CARGO_MANIFEST_DIR"));
        let interp = rotor::interp::InterpretedModel::from_file(std::path::Path::new(&path))
            .expect("interpreted");
        assert_eq!(generated.info().inputs, interp.info().inputs);
        assert_eq!(generated.info().damping, interp.info().damping);
        let p = params(generated.as_ref(), &[]);
        let ins = generated.info().inputs.clone();
        let ins: Vec<&str> = ins.iter().map(String::as_str).collect();
        let out = generated.info().reports[0].name.clone();
        let a = plant(generated.as_ref(), &p, 1.3, &ins, &[&out]);
        let b = plant(&interp, &p, 1.3, &ins, &[&out]);
        for f in [0.0, 0.4, 1.3, 2.9] {
            let (ha, hb) = (a.transfer(f).expect("H"), b.transfer(f).expect("H"));
            for (x, y) in ha.iter().zip(&hb) {
                assert!(
                    (x - y).norm() <= 1e-12 * x.norm().max(1e-300),
                    "{name} f {f}"
                );
            }
            let mut ws = Workspace::default();
            let na = a.thermal_noise(f, KT_300, 0, &mut ws).expect("noise");
            let nb = b.thermal_noise(f, KT_300, 0, &mut ws).expect("noise");
            for (x, y) in na.terms.iter().zip(&nb.terms) {
                assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-300), "{name} f {f}");
            }
        }
    }
}

#[test]
fn ggg_rotor_fixed_cmrr_minima_are_where_the_derivative_changes_sign() {
    let model = rotor::bundled_model("ggg-tilt").expect("ggg-tilt");
    let m = model.as_ref();
    let info = m.info();
    let p = params(m, &[]);
    let ins = input_indices(info, &["a_x", "d_x"]).expect("inputs");
    let outputs: Vec<_> = output_rows(info, &["dR_io"]).expect("outputs")[..2].to_vec();
    let setup = rotor_sim::CmrrSetup {
        common: ins[0],
        differential: ins[1],
        outputs,
        signal: rotor_sim::CmrrSignal::Rotor { f_rot_hz: None },
    };
    let spins: Vec<f64> = (0..400).map(|k| 0.05 + 0.01 * k as f64).collect();
    let sweep = rotor_sim::cmrr::cmrr_sweep(m, &p, &setup, &spins);
    assert!(sweep.iter().all(Result::is_ok));
    let minima = rotor_sim::cmrr::cmrr_minima(m, &p, &setup, &sweep, 1e-7);
    let (found, skipped): (Vec<_>, Vec<_>) = minima.iter().partition(|m| m.is_ok());
    assert!(
        found.len() >= 2,
        "the GGG rotor-fixed CMRR has sharp minima below 1 Hz: {minima:?}"
    );
    // A grid minimum that is not refined sits where the equilibrium jumps to
    // another branch (a critical speed): x_a changes sign across it.
    for s in &skipped {
        let s = s.as_ref().expect_err("skipped");
        let x_a = |spin: f64| {
            sweep
                .iter()
                .flatten()
                .find(|pt| pt.spin_hz == spin)
                .map(|pt| pt.equilibrium[0])
                .expect("grid point")
        };
        assert!(
            x_a(s.between.0) * x_a(s.between.1) < 0.0,
            "skipped {s:?}, yet the equilibrium does not jump there"
        );
    }
    for min in found {
        let min = min.as_ref().expect("refined");
        let at = |spin: f64| {
            let q0 = rotor_sim::solve_equilibrium(
                m,
                spin,
                &p,
                &min.equilibrium,
                &EquilibriumOptions::default(),
            )
            .expect("equilibrium")
            .q;
            rotor_sim::cmrr::cmrr_at(m, &p, &setup, spin, &q0)
                .expect("cmrr")
                .cmrr
        };
        let d = 1e-5;
        let (left, mid, right) = (at(min.spin_hz - d), at(min.spin_hz), at(min.spin_hz + d));
        assert!(
            left > mid && right > mid,
            "minimum at {} Hz: CMRR {left:e} | {mid:e} | {right:e}: the derivative must change sign",
            min.spin_hz
        );
        let grid_best = sweep
            .iter()
            .flatten()
            .filter(|pt| (pt.spin_hz - min.spin_hz).abs() <= 0.01)
            .map(|pt| pt.cmrr)
            .fold(f64::INFINITY, f64::min);
        assert!(min.cmrr <= grid_best, "refined below the grid");
    }
}

#[test]
fn ggg_lab_static_cmrr_is_flat_in_spin_away_from_the_critical_speeds() {
    // The lab-static rejection (docs/results.md): 2.40e-3 within 0.4 % from
    // 0.2 to 4 Hz, except within 0.02 Hz of the spins where a common mode's
    // laboratory frequency passes through zero (0.4553, 0.6346 Hz) and of
    // the equilibrium's branch changes (0.911, 1.268 Hz).
    let model = rotor::bundled_model("ggg-tilt").expect("ggg-tilt");
    let m = model.as_ref();
    let info = m.info();
    let p = params(m, &[]);
    let ins = input_indices(info, &["a_x", "d_x", "a_y", "d_y"]).expect("inputs");
    let outputs: Vec<_> = output_rows(info, &["dR_io"]).expect("outputs")[..2].to_vec();
    let setup = rotor_sim::CmrrSetup {
        common: ins[0],
        differential: ins[1],
        outputs,
        signal: rotor_sim::CmrrSignal::Lab {
            common_y: ins[2],
            differential_y: ins[3],
            f_lab_hz: 0.0,
        },
    };
    let spins: Vec<f64> = (0..=760).map(|k| 0.2 + 0.005 * k as f64).collect();
    let sweep = rotor_sim::cmrr::cmrr_sweep(m, &p, &setup, &spins);
    let special = [0.4553, 0.6346, 0.911, 1.268];
    let mut checked = 0;
    for (pt, spin) in sweep.iter().zip(&spins) {
        if special.iter().any(|s| (spin - s).abs() < 0.02) {
            continue;
        }
        let c = pt.as_ref().expect("cmrr").cmrr;
        assert!(
            (c / 2.4046e-3 - 1.0).abs() < 4e-3,
            "ν_s = {spin} Hz: lab-static CMRR {c:e}"
        );
        checked += 1;
    }
    assert!(checked > 600);
}

/// An `active` force (a feedback damper) has no thermal noise: the how-to's
/// control force, at two points in one statement, is one source, left out
/// of the budget; the same law without `active` is a passive dashpot and
/// counts.
#[test]
fn an_active_force_has_no_thermal_noise_and_a_force_pair_is_one_source() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/howto/ggg-force.rotor");
    let text = std::fs::read_to_string(&path).expect("how-to model");
    assert!(text.contains("at R_o = -F_ctl active"));
    let passive_text = text.replace("at R_o = -F_ctl active", "at R_o = -F_ctl");
    let active = rotor::interp::InterpretedModel::from_file(&path).expect("compiles");
    let passive = rotor::interp::InterpretedModel::new(
        rotor_gen::compile_str("passive", "passive.rotor", &passive_text).expect("compiles"),
    );
    for m in [&active, &passive] {
        let d = &m.info().damping;
        assert_eq!(
            d.iter().filter(|d| d.as_str() == "control").count(),
            1,
            "{d:?}"
        );
    }
    assert_eq!(active.info().active, ["control"]);
    assert!(passive.info().active.is_empty());
    let noise = |m: &dyn Model| {
        let p = params(m, &[("c_l", 100.0)]);
        let pl = plant(m, &p, 2.0, &[], &["dR_io"]);
        let mut ws = Workspace::default();
        let pt = pl.thermal_noise(2.0, KT_300, 0, &mut ws).expect("noise");
        let names: Vec<String> = pl.thermal_sources().map(|d| d.0.clone()).collect();
        (names, pt)
    };
    let (na, a) = noise(&active);
    let (np, p) = (noise(&passive).0, noise(&passive).1);
    assert!(!na.contains(&"control".to_string()), "{na:?}");
    let k = np
        .iter()
        .position(|n| n == "control")
        .expect("passive: a source");
    assert!(p.terms[k] > 100.0 * a.psd, "{} vs {}", p.terms[k], a.psd);
    // Without the control force the rest is the same, source by source.
    let rest: Vec<f64> = (0..np.len())
        .filter(|&j| j != k)
        .map(|j| p.terms[j])
        .collect();
    assert_eq!(rest.len(), a.terms.len());
    for (x, y) in rest.iter().zip(&a.terms) {
        assert!((x - y).abs() <= 1e-12 * y.abs().max(1e-300), "{x} vs {y}");
    }
}

/// `frequency_response` (four frequencies side by side) gives, at every
/// frequency, the bits of `transfer` at that frequency alone, also for a
/// count of frequencies that leaves the last four partly empty; with no
/// outputs it still has one (empty) block per frequency.
#[test]
fn frequency_response_is_transfer_at_each_frequency_to_the_bit() {
    let m = rotor::bundled_model("ggg-tilt").expect("ggg-tilt");
    let p = m.info().default_params();
    let pl = plant(m.as_ref(), &p, 2.0, &["a_x", "d_x"], &["dR_io"]);
    let freqs: Vec<f64> = (0..7).map(|k| 0.03 * 2f64.powi(k)).collect();
    let h = pl.frequency_response(&freqs).expect("H");
    assert_eq!((h.len(), h.width()), (freqs.len(), 3 * 2));
    let bits = |v: &[c64]| -> Vec<(u64, u64)> {
        v.iter().map(|z| (z.re.to_bits(), z.im.to_bits())).collect()
    };
    for (k, f) in freqs.iter().enumerate() {
        let one = pl.transfer(*f).expect("H at one frequency");
        assert_eq!(bits(h.at(k)), bits(&one), "f = {f}");
    }
    let none = plant(m.as_ref(), &p, 2.0, &["a_x"], &[]);
    let h = none.frequency_response(&freqs).expect("H");
    assert_eq!((h.len(), h.width()), (freqs.len(), 0));
    assert!(h.iter().all(|b| b.is_empty()) && h.iter().count() == freqs.len());
}
