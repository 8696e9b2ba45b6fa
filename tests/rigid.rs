//! The exact rigid-body models (docs/physics.md §2b): `one-cylinder-rigid`
//! and `ggg-rigid`. Each body co-rotates with the shaft, its orientation built
//! from twist-free rotations, its rotational energy ½ W·I W. Checked against
//! the classic gyroscopic split of one cylinder, against the paper's model at
//! zero spin (where the two coincide), and compared with the paper's model
//! (s_cor = −1) at spin, which is what docs/rigid.md records.

mod common;

use common::{equilibrium, modes, params, rel};

use std::f64::consts::PI;

use rotor_sim::{Matrices, Model, Modes, omega_of_hz};

fn model(name: &str) -> Box<dyn Model> {
    rotor::bundled_model(name).expect("bundled model")
}

fn param(m: &dyn Model, p: &[f64], name: &str) -> f64 {
    p[m.info().param_index(name).expect("param")]
}

/// The signed inertial whirl frequencies (Hz) of the physical modes, sorted:
/// each conjugate pair of eigenvalues is one physical mode and gives the same
/// `whirl_hz` twice, kept once.
fn whirls(ms: &Modes) -> Vec<f64> {
    let mut w: Vec<f64> = ms.modes.iter().map(|m| m.whirl_hz).collect();
    w.sort_by(f64::total_cmp);
    assert!(w.len() % 2 == 0);
    let once: Vec<f64> = w.chunks_exact(2).map(|c| c[0]).collect();
    for c in w.chunks_exact(2) {
        assert!(
            (c[0] - c[1]).abs() <= 1e-9 * c[0].abs().max(1e-3),
            "conjugate twins disagree: {w:?}"
        );
    }
    once
}

/// Hollow-cylinder moments (I_ξ, I_ζ).
fn moments(m: f64, ri: f64, re: f64, rh: f64) -> (f64, f64) {
    (
        m * (3.0 * ri * ri + 3.0 * re * re + rh * rh) / 12.0,
        m * (ri * ri + re * re) / 2.0,
    )
}

#[test]
fn rotations_carry_the_reference_axis_onto_the_beams_and_are_orthogonal() {
    // The model files with extra reports appended: Rot (−Z') − L̂ and
    // Rotᵀ Rot e − e for the three unit vectors e, at a few tilted states.
    let root = env!("CARGO_MANIFEST_DIR");
    let checks = [
        (
            "one-cylinder-rigid",
            "report axis = Rot*down - Lhat\n\
             report ox = transpose(Rot)*Rot*X - X\n\
             report oz = transpose(Rot)*Rot*Z - Z\n\
             report oy = transpose(Rot)*Rot*[0, 1, 0] - [0, 1, 0]\n",
        ),
        (
            "ggg-rigid",
            "report axis_a = Rot_a*down - Lhat_a\n\
             report axis_o = Rot_o*down - Lhat_o\n\
             report axis_i = Rot_i*down - Lhat_i\n\
             report arm_o = S_o*Lhat_a - Lhat_o\n\
             report arm_i = S_i*Lhat_a - Lhat_i\n\
             report ox = transpose(Rot_o)*Rot_o*X - X\n\
             report oy = transpose(Rot_i)*Rot_i*Y - Y\n\
             report oz = transpose(Rot_a)*Rot_a*Z - Z\n",
        ),
    ];
    for (name, extra) in checks {
        let path = format!("{root}/models/{name}.rotor");
        let src = std::fs::read_to_string(&path).expect("model file");
        let src = format!("{src}\n{extra}");
        let compiled =
            rotor_gen::compile_str(name, &path, &src).unwrap_or_else(|e| panic!("{}", e.render()));
        let m = rotor::interp::InterpretedModel::new(compiled);
        let info = m.info();
        let p = info.default_params();
        let n = info.coordinates.len();
        let len = info.report_len();
        let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * n]);
        let first = if name == "ggg-rigid" {
            "axis_a"
        } else {
            "axis"
        };
        let (base, _) = info.report_offset(first).expect("check report");
        for q in [
            vec![0.3, -0.2, 0.1, 0.4, -0.5, 0.05],
            vec![-0.7, 0.1, 0.6, -0.3, 0.2, 0.8],
            vec![1e-3, 0.0, -2e-3, 1e-4, 0.0, 0.0],
        ] {
            m.report(&q[..n], 3.0, &p, &mut val, &mut jac);
            for (k, v) in val[base..].iter().enumerate() {
                assert!(v.abs() < 1e-14, "{name} q = {q:?}: check entry {k} = {v:e}");
            }
        }
    }
}

#[test]
fn one_cylinder_rigid_obeys_the_classic_gyroscopic_split() {
    // ε → 0, Q = ∞: J W² − I_ζ ω_s W − k = 0, J = m L² + I_ξ, k = m g L + K l².
    let m = model("one-cylinder-rigid");
    for eps in [0.0, 1e-12] {
        let p = params(m.as_ref(), &[("Q", f64::INFINITY), ("eps", eps)]);
        let g = |n: &str| param(m.as_ref(), &p, n);
        let (mass, len) = (g("m"), g("L"));
        let (i_xi, i_zeta) = moments(mass, g("R_I"), g("R_E"), g("R_H"));
        let j = mass * len * len + i_xi;
        let k = mass * g("g") * len + g("K") * g("l").powi(2);
        for nu in [0.5, 2.0, 5.0, 10.0] {
            let ws = omega_of_hz(nu);
            let d = ((i_zeta * ws).powi(2) + 4.0 * j * k).sqrt();
            let fwd = (i_zeta * ws + d) / (2.0 * j) / (2.0 * PI);
            let bwd = (i_zeta * ws - d) / (2.0 * j) / (2.0 * PI);
            let ms = modes(m.as_ref(), &p, nu);
            assert_eq!(ms.modes.len(), 4);
            let w = whirls(&ms);
            assert!(
                rel(w[0], bwd) < 1e-9 && rel(w[1], fwd) < 1e-9,
                "ε = {eps}, ν_s = {nu}: whirl {w:?} vs roots [{bwd}, {fwd}]"
            );
            // The same numbers in the eigenvalues: each root is a rotating-frame
            // frequency W/2π − ν_s, so |ν| lists W and its twin 2ν_s − W.
            let mut abs: Vec<f64> = ms.modes.iter().map(|m| m.freq_hz.abs()).collect();
            abs.sort_by(f64::total_cmp);
            let mut want = vec![
                fwd.abs(),
                bwd.abs(),
                (2.0 * nu - fwd).abs(),
                (2.0 * nu - bwd).abs(),
            ];
            want.sort_by(f64::total_cmp);
            for (a, b) in abs.iter().zip(&want) {
                assert!(rel(*a, *b) < 1e-9, "ν_s = {nu}: |ν| {abs:?} vs {want:?}");
            }
            // And the whirl direction: the W > 0 root whirls forward; the
            // twins 2ν_s − W carry no lab motion (axisymmetric: weight 0).
            for md in &ms.modes {
                let want = if md.nr_weight < 1e-12 {
                    rotor_sim::Whirl::Image
                } else if md.whirl_hz > 0.0 {
                    rotor_sim::Whirl::Forward
                } else {
                    rotor_sim::Whirl::Backward
                };
                assert_eq!(md.whirl, want, "ν_s = {nu}: {md:?}");
                if want != rotor_sim::Whirl::Image {
                    assert!(md.nr_weight > 1.0 - 1e-12, "ν_s = {nu}: {md:?}");
                    assert_eq!(md.whirl_hz, md.freq_hz);
                }
            }
        }
    }
}

#[test]
fn one_cylinder_rigid_at_zero_spin_is_the_compound_pendulum() {
    let m = model("one-cylinder-rigid");
    let p = params(m.as_ref(), &[("Q", f64::INFINITY)]);
    let g = |n: &str| param(m.as_ref(), &p, n);
    let (mass, len) = (g("m"), g("L"));
    let (i_xi, _) = moments(mass, g("R_I"), g("R_E"), g("R_H"));
    let want = ((mass * g("g") * len + g("K") * g("l").powi(2)) / (mass * len * len + i_xi)).sqrt()
        / (2.0 * PI);
    let ms = modes(m.as_ref(), &p, 0.0);
    for md in &ms.modes {
        assert!(
            rel(md.freq_hz.abs(), want) < 1e-12,
            "{} vs {want}",
            md.freq_hz
        );
    }
}

#[test]
fn ggg_rigid_equals_the_paper_model_at_zero_spin() {
    let (r, t) = (model("ggg-rigid"), model("ggg-tilt"));
    let (pr, pt) = (
        params(r.as_ref(), &[("Q", f64::INFINITY)]),
        params(t.as_ref(), &[("Q", f64::INFINITY)]),
    );
    // The paper model's parameters (with the same defaults), apart from s_cor.
    let (ri, ti) = (r.info(), t.info());
    for tp in &ti.params {
        if tp.name == "s_cor" {
            assert!(ri.param_index("s_cor").is_none());
            continue;
        }
        let k = ri
            .param_index(&tp.name)
            .unwrap_or_else(|| panic!("ggg-rigid lacks {}", tp.name));
        assert_eq!(ri.params[k].default, tp.default, "{}", tp.name);
    }
    let (er, et) = (
        equilibrium(r.as_ref(), &pr, 0.0),
        equilibrium(t.as_ref(), &pt, 0.0),
    );
    for (a, b) in er.q.iter().zip(&et.q) {
        assert!((a - b).abs() < 1e-15, "q⁰ {:?} vs {:?}", er.q, et.q);
    }
    // The linearization itself coincides.
    let (mut mr, mut mt) = (Matrices::zeros(6), Matrices::zeros(6));
    r.matrices(&er.q, 0.0, &pr, &mut mr);
    t.matrices(&et.q, 0.0, &pt, &mut mt);
    let scale = |v: &[f64]| v.iter().fold(0.0_f64, |s, x| s.max(x.abs()));
    for (what, a, b) in [
        ("M", &mr.m, &mt.m),
        ("A2", &mr.a2, &mt.a2),
        ("C2", &mr.c2, &mt.c2),
    ] {
        let s = scale(a).max(scale(b)).max(1.0);
        for (x, y) in a.iter().zip(b.iter()) {
            assert!((x - y).abs() <= 1e-12 * s, "{what}: {a:?} vs {b:?}");
        }
    }
    let freqs = |ms: &Modes| {
        let mut f: Vec<f64> = ms.modes.iter().map(|m| m.freq_hz).collect();
        f.sort_by(f64::total_cmp);
        f
    };
    let (fr, ft) = (
        freqs(&modes(r.as_ref(), &pr, 0.0)),
        freqs(&modes(t.as_ref(), &pt, 0.0)),
    );
    assert_eq!(fr.len(), 12);
    for (a, b) in fr.iter().zip(&ft) {
        assert!(rel(*a, *b) < 1e-9, "{fr:?} vs {ft:?}");
    }
}

#[test]
fn ggg_rigid_vs_paper_campbell() {
    // The paper's model (ggg-tilt: ggg's physics in regular coordinates,
    // s_cor = −1) against the exact rigid bodies, Q = ∞. Printed as the
    // tables of docs/rigid.md (`cargo test --release --test rigid -- --nocapture`).
    let (r, t) = (model("ggg-rigid"), model("ggg-tilt"));
    let (pr, pt) = (
        params(r.as_ref(), &[("Q", f64::INFINITY)]),
        params(t.as_ref(), &[("Q", f64::INFINITY)]),
    );
    let mut zero: Vec<f64> = modes(t.as_ref(), &pt, 0.0)
        .modes
        .iter()
        .map(|m| m.freq_hz)
        .filter(|f| *f > 0.0)
        .collect();
    zero.sort_by(f64::total_cmp);
    println!("zero spin (both models, planar modes): {zero:?}");
    let ff = |x: f64| {
        if x.is_nan() {
            "-".to_string()
        } else {
            format!("{x:.2}")
        }
    };
    for nu in [0.5, 1.0, 2.0, 5.0, 10.0] {
        println!("\nν_s = {nu} Hz");
        println!("| model | ν_rot (Hz) | whirl ν (Hz) | forward fraction | Re s (1/s) |");
        println!("|---|---|---|---|---|");
        let mut inertial = Vec::new();
        for (name, m, p) in [("ggg", t.as_ref(), &pt), ("ggg-rigid", r.as_ref(), &pr)] {
            let ms = modes(m, p, nu);
            let mut rows: Vec<&rotor_sim::Mode> =
                ms.modes.iter().filter(|m| m.freq_rot_hz > 0.0).collect();
            rows.sort_by(|a, b| a.whirl_hz.total_cmp(&b.whirl_hz));
            assert_eq!(rows.len(), 6, "{name} ν_s = {nu}");
            for md in &rows {
                println!(
                    "| {name} | {:.4} | {:+.4} | {} | {:.1e} |",
                    md.freq_rot_hz,
                    md.whirl_hz,
                    ff(md.nr_weight),
                    md.re
                );
            }
            inertial.push(rows.iter().map(|m| m.whirl_hz).collect::<Vec<f64>>());
        }
        // The exact model has no unstable coalescence at these spins, and
        // its whirls are three backward and three forward.
        let ms = modes(r.as_ref(), &pr, nu);
        assert!(
            ms.modes.iter().all(|m| m.re.abs() < 1e-9),
            "ν_s = {nu}: ggg-rigid unstable"
        );
        let w = &inertial[1];
        assert_eq!(
            w.iter().filter(|x| **x < 0.0).count(),
            3,
            "ν_s = {nu}: {w:?}"
        );
        // The gyroscopic terms the paper's model leaves out move the lines
        // by a large fraction of a hertz already at these spins.
        let shift = inertial[0]
            .iter()
            .zip(w)
            .fold(0.0_f64, |s, (a, b)| s.max((a - b).abs()));
        assert!(shift > 0.1, "ν_s = {nu}: {:?} vs {w:?}", inertial[0]);
    }
}

#[test]
fn ggg_rigid_equals_the_literal_matrix_form() {
    // The bundled ggg-rigid writes W through the body axes (small generated
    // code); the literal docs/physics.md §2b form, W = ω + vee(dt(Rot) Rotᵀ) and
    // ½ W·(Rot I Rotᵀ) W, interpreted, gives the same matrices.
    let root = env!("CARGO_MANIFEST_DIR");
    let path = format!("{root}/models/ggg-rigid.rotor");
    let src = std::fs::read_to_string(&path).expect("model file");
    // The three bodies' kinetic statements, translation and rotation each.
    let start = src.find("kinetic T_a").expect("T_a");
    let end = start + src[start..].find("\n\n").expect("end of T_i");
    let literal = "let Wm_a = omega + vee(dt(Rot_a)*transpose(Rot_a))\n\
        let Wm_o = omega + vee(dt(Rot_o)*transpose(Rot_o))\n\
        let Wm_i = omega + vee(dt(Rot_i)*transpose(Rot_i))\n\
        kinetic T_a = (0.5*m_a*norm2(V_a + cross(omega, R_a))\n\
        + 0.5*dot(Wm_a, Rot_a*I_a*transpose(Rot_a)*Wm_a))\n\
        kinetic T_o = (0.5*m_o*norm2(V_o + cross(omega, R_o))\n\
        + 0.5*dot(Wm_o, Rot_o*I_o*transpose(Rot_o)*Wm_o))\n\
        kinetic T_i = (0.5*m_i*norm2(V_i + cross(omega, R_i))\n\
        + 0.5*dot(Wm_i, Rot_i*I_i*transpose(Rot_i)*Wm_i))";
    let src = format!("{}{literal}{}", &src[..start], &src[end..]);
    let lit = rotor::interp::InterpretedModel::new(
        rotor_gen::compile_str("ggg-rigid", &path, &src)
            .unwrap_or_else(|e| panic!("{}", e.render())),
    );
    let r = model("ggg-rigid");
    let p = params(r.as_ref(), &[("Gamma_NR", 3.0)]);
    for (nu, q) in [
        (0.0, vec![0.0; 6]),
        (0.7, vec![1e-3, -2e-4, 3e-4, 5e-4, -1e-3, 2e-4]),
        (3.0, vec![0.2, -0.1, -0.3, 0.25, 0.1, 0.35]),
    ] {
        let w = omega_of_hz(nu);
        let (mut a, mut b) = (Matrices::zeros(6), Matrices::zeros(6));
        r.matrices(&q, w, &p, &mut a);
        lit.matrices(&q, w, &p, &mut b);
        for (what, x, y) in [
            ("M", &a.m, &b.m),
            ("A2", &a.a2, &b.a2),
            ("C2", &a.c2, &b.c2),
            ("A1", &a.a1, &b.a1),
            ("B1", &a.b1, &b.b1),
        ] {
            let s = x
                .iter()
                .chain(y.iter())
                .fold(1.0_f64, |s, v| s.max(v.abs()));
            for (u, v) in x.iter().zip(y.iter()) {
                assert!(
                    (u - v).abs() <= 1e-12 * s,
                    "ν_s = {nu}, {what}: {x:?} vs {y:?}"
                );
            }
        }
        let (mut ra, mut ja) = (vec![0.0; 6], vec![0.0; 36]);
        let (mut rb, mut jb) = (vec![0.0; 6], vec![0.0; 36]);
        r.residual(&q, w, &p, &mut ra, &mut ja);
        lit.residual(&q, w, &p, &mut rb, &mut jb);
        let s = ra.iter().chain(&ja).fold(1.0_f64, |s, v| s.max(v.abs()));
        for (u, v) in ra.iter().chain(&ja).zip(rb.iter().chain(&jb)) {
            assert!(
                (u - v).abs() <= 1e-12 * s,
                "ν_s = {nu}: residual {ra:?} vs {rb:?}"
            );
        }
    }
}
