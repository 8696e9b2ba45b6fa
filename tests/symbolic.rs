//! `rotor symbolic`: every printed entry, pasted back into its model file
//! as a `report` and compiled, equals the generated numbers at random
//! parameters; for one-cylinder-tilt at rest with ε = 0 the entries are the
//! closed forms worked out by hand; errors name the option and what is
//! valid.

#![allow(clippy::needless_range_loop)] // matrix index arithmetic reads best as loops

mod common;

use common::cli::{json, rotor, scratch, stderr};
use common::{Rng, interpreted, model_path};
use rotor_sim::{Matrices, Model};
use serde_json::Value;

/// `rotor symbolic --model NAME --what WHAT --json ARGS…`.
fn symbolic(name: &str, what: &str, args: &[&str]) -> Value {
    let d = scratch(&format!("symbolic-{name}-{what}"));
    let mut all = vec!["symbolic", "--model", name, "--what", what, "--json"];
    all.extend_from_slice(args);
    json(&rotor(&all, &d))
}

/// The entries of a JSON result, row-major.
fn entries(v: &Value) -> Vec<String> {
    v["entries"]
        .as_array()
        .expect("entries")
        .iter()
        .flat_map(|r| r.as_array().expect("row").iter())
        .map(|e| e.as_str().expect("string").to_string())
        .collect()
}

/// The values of `exprs` (model-file expressions in the names of model
/// `name`) at `(q, ω, p)`: each pasted into the model file as a `report`
/// and the file compiled by rotor-gen.
fn evaluate(name: &str, exprs: &[String], q: &[f64], omega: f64, p: &[f64]) -> Vec<f64> {
    let mut src = std::fs::read_to_string(model_path(name)).expect("model file");
    for (i, e) in exprs.iter().enumerate() {
        src.push_str(&format!("\nreport sym_probe_{i} = {e}\n"));
    }
    let c = rotor_gen::compile_str(name, "probe.rotor", &src)
        .unwrap_or_else(|e| panic!("the printed entries do not compile:\n{}", e.render()));
    let mut inputs = q.to_vec();
    inputs.push(omega);
    inputs.extend_from_slice(p);
    let out = c.report.eval_vec(&inputs);
    (0..exprs.len())
        .map(|i| out[c.meta.report_offset(&format!("sym_probe_{i}")).unwrap().0])
        .collect()
}

/// A random point: coordinates in ±0.2, the spin in [1, 40] rad/s, each
/// parameter its default scaled by a factor in [0.7, 1.3] (or in [0.5, 2]
/// where the default is 0, so that damping and forces are on); the
/// substituted names of the result `v` take their values.
fn point(name: &str, v: &Value, rng: &mut Rng) -> (Vec<f64>, f64, Vec<f64>) {
    let m = interpreted(name);
    let info = m.info();
    let fixed = |n: &str| {
        v["at"].get(n).and_then(Value::as_f64).or_else(|| {
            v["nonfinite"].get(n).map(|s| match s.as_str() {
                Some("inf") => f64::INFINITY,
                _ => f64::NEG_INFINITY,
            })
        })
    };
    let q = info
        .coordinates
        .iter()
        .map(|c| fixed(c).unwrap_or_else(|| rng.range(-0.2, 0.2)))
        .collect();
    let omega = fixed(&info.spin).unwrap_or_else(|| rng.range(1.0, 40.0));
    let p = info
        .params
        .iter()
        .map(|pi| {
            fixed(&pi.name).unwrap_or_else(|| {
                if pi.default == 0.0 {
                    rng.range(0.5, 2.0)
                } else {
                    pi.default * rng.range(0.7, 1.3)
                }
            })
        })
        .collect();
    (q, omega, p)
}

/// The generated numbers of `what` at `(q, ω, p)` (rates from `at` for L,
/// T, U), row-major.
fn generated(name: &str, what: &str, at: &Value, q: &[f64], omega: f64, p: &[f64]) -> Vec<f64> {
    let g = rotor::bundled_model(name).expect("bundled");
    let info = g.info().clone();
    let n = info.n();
    let mut mats = Matrices::zeros(n);
    g.matrices(q, omega, p, &mut mats);
    match what {
        "M" => mats.m,
        "A2" => mats.a2,
        "C2" => mats.c2,
        "A1" => mats.a1,
        "B1" => mats.b1,
        "residual" => {
            let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
            g.residual(q, omega, p, &mut r, &mut jac);
            r
        }
        "B" => {
            let np = p.len();
            let mut rp = vec![0.0; n * np];
            g.residual_params(q, omega, p, &mut rp);
            let cols: Vec<usize> = info
                .inputs
                .iter()
                .map(|u| info.param_index(u).expect("input"))
                .collect();
            (0..n)
                .flat_map(|j| cols.iter().map(move |&k| (j, k)))
                .map(|(j, k)| rp[j * np + k])
                .collect()
        }
        "C" => {
            let len = info.report_len();
            let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * n]);
            g.report(q, omega, p, &mut val, &mut jac);
            jac
        }
        "T" | "U" | "L" => {
            // The interpreted Lagrangian tape (held to the generated code
            // by tests/generated_vs_interpreted.rs): [T, U, L, …].
            let m = interpreted(name);
            let u: Vec<f64> = info
                .rates
                .iter()
                .map(|r| at[r].as_f64().expect("rates substituted"))
                .collect();
            let mut inputs = q.to_vec();
            inputs.extend(u);
            inputs.push(omega);
            inputs.extend_from_slice(p);
            let out = m.compiled().lagrangian.eval_vec(&inputs);
            vec![
                out[["T", "U", "L"]
                    .iter()
                    .position(|w| *w == what)
                    .expect("T, U or L")],
            ]
        }
        _ => panic!("unknown quantity {what}"),
    }
}

/// Print `what`, paste every entry back, and compare with the generated
/// numbers at three random points. The tolerance is 1e-12 relative to the
/// largest entry of the quantity at that point (entries that cancel to
/// zero are held to the scale of the matrix they belong to).
fn round_trip(name: &str, what: &str, args: &[&str]) {
    let v = symbolic(name, what, args);
    let printed = entries(&v);
    let at = &v["at"];
    let mut rng = Rng(0x5eed + printed.len() as u64);
    for _ in 0..3 {
        let (q, omega, p) = point(name, &v, &mut rng);
        let want = generated(name, what, at, &q, omega, &p);
        assert_eq!(want.len(), printed.len(), "{name} {what}: entry count");
        let got = evaluate(name, &printed, &q, omega, &p);
        let scale = want.iter().fold(f64::MIN_POSITIVE, |s, x| s.max(x.abs()));
        for i in 0..want.len() {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * scale,
                "{name} {what} {args:?} entry {i}: printed {} = {} but generated {} (scale {scale:e})",
                printed[i],
                got[i],
                want[i]
            );
        }
    }
}

const ALL: &[&str] = &["residual", "M", "A2", "C2", "A1", "B1", "B", "C"];

#[test]
fn one_cylinder_tilt_entries_read_back_to_the_generated_numbers() {
    for what in ALL {
        round_trip("one-cylinder-tilt", what, &["--at-rest", "--set", "eps=0"]);
        round_trip("one-cylinder-tilt", what, &[]);
    }
    for what in ["L", "T", "U"] {
        round_trip(
            "one-cylinder-tilt",
            what,
            &["--at", "dx=0.3", "--at", "dy=-0.2"],
        );
    }
}

#[test]
fn ggg_entries_read_back_to_the_generated_numbers() {
    for what in ALL {
        round_trip("ggg", what, &[]);
    }
    let rates = [
        "--at",
        "dtheta_a=0.1",
        "--at",
        "dphi_a=-0.2",
        "--at",
        "dtheta_o=0.3",
        "--at",
        "dphi_o=0.05",
        "--at",
        "dtheta_i=-0.1",
        "--at",
        "dphi_i=0.2",
    ];
    for what in ["L", "T", "U"] {
        round_trip("ggg", what, &rates);
    }
}

#[test]
fn other_models_entries_read_back_to_the_generated_numbers() {
    for what in ALL {
        round_trip("ggg-tilt", what, &["--at-rest"]);
        round_trip("jeffcott", what, &[]);
        round_trip("one-cylinder", what, &["--set", "Q=inf", "--at", "w=3"]);
    }
}

/// A printed expression as a canonical string, term by term: the terms of
/// each sum (at any depth of parentheses) sorted, and the factors of each
/// term sorted, so that two expressions compare equal exactly when they
/// have the same terms with the same factors, in any order.
fn canonical(s: &str) -> String {
    let s = s.trim();
    let mut terms = Vec::new();
    let (mut depth, mut start, mut sign) = (0, 0, '+');
    let b = s.as_bytes();
    for i in 0..=b.len() {
        let c = if i < b.len() { b[i] } else { b'+' };
        match c {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b'+' | b'-' if depth == 0 && (i == b.len() || i > 0) => {
                let t = s[start..i].trim();
                if !t.is_empty() {
                    terms.push(format!("{sign}{}", canonical_term(t)));
                }
                sign = c as char;
                start = i + 1;
            }
            b'-' if depth == 0 && i == 0 => {
                sign = '-';
                start = 1;
            }
            _ => {}
        }
    }
    terms.sort();
    terms.join(" ")
}

fn canonical_term(t: &str) -> String {
    let mut factors = Vec::new();
    let (mut depth, mut start, mut op) = (0, 0, '*');
    let b = t.as_bytes();
    for i in 0..=b.len() {
        let c = if i < b.len() { b[i] } else { b'*' };
        match c {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b'*' | b'/' if depth == 0 => {
                let f = t[start..i].trim();
                let f = match f.strip_prefix('(') {
                    Some(inner) => match inner.rfind(')') {
                        Some(end) => format!("[{}]{}", canonical(&inner[..end]), &inner[end + 1..]),
                        None => f.to_string(),
                    },
                    None => f.to_string(),
                };
                factors.push(if op == '/' { format!("/{f}") } else { f });
                op = c as char;
                start = i + 1;
            }
            _ => {}
        }
    }
    factors.sort();
    factors.join("*")
}

#[test]
fn one_cylinder_tilt_at_rest_prints_the_closed_forms_by_hand() {
    // The closed forms, worked out by hand from models/one-cylinder-tilt.rotor
    // at x = y = 0, ε = 0 (R = L·L̂, V = L·dL̂/dt, L̂ = [x, y, −√(1 − x² − y²)],
    // so |dL̂/dt|² = ẋ² + ẏ² at rest, and L̂_z = −1 + (x² + y²)/2 + …):
    //
    // Mass: T_kin = ½ m |V|² + ½ I_ξ |dL̂/dt|² = ½ (m L² + I_ξ)(ẋ² + ẏ²).
    let mass = "m*L^2 + I_xi";
    // Stiffness −A2 = ∂²U/∂q² at rest, term by term:
    //   U_g = m g L L̂_z                  → m g L
    //   U_el = ½ K l² (x² + y²)          → K l²
    //   −s_cor I_ζ w² c_t, c_t = −L̂_z    → +s_cor I_ζ w²
    //   −½ m |ω × R|² = −½ m w² L²(x² + y²) → −m L² w²
    //   −½ w² (I_ξ (x² + y²) + I_ζ (1 − x² − y²)) → −(I_ξ − I_ζ) w²
    // and T is quadratic or linear in the rates, so adds nothing at q̇ = 0.
    // A2 = −(m g L + K l²) + w² (m L² + I_ξ − I_ζ − s_cor I_ζ).
    let a2 = "w^2*(m*L^2 + I_xi - I_zeta - s_cor*I_zeta) - (m*g*L + K*l^2)";
    // Coriolis: T_Cor = m V·(ω × R) + I_ξ ω·(L̂ × dL̂/dt)
    //   = (m L² + I_ξ) w (x ẏ − y ẋ), so C_xy = ∂²L/∂x∂ẏ = (m L² + I_ξ) w,
    //   C_yx = −(m L² + I_ξ) w, and C2 = C − Cᵀ has C2_xy = 2 w (m L² + I_ξ).
    let c2 = "2*w*(m*L^2 + I_xi)";
    // The model's own definitions of the moments of inertia.
    let i_xi = "m*(3*R_I^2 + 3*R_E^2 + R_H^2)/12";
    let i_zeta = "m*(R_I^2 + R_E^2)/2";

    let args = ["--at-rest", "--set", "eps=0"];
    let expect = [
        ("M", [mass, "0", "0", mass]),
        ("A2", [a2, "0", "0", a2]),
        ("C2", ["0", c2, &format!("-{c2}"), "0"]),
    ];
    let mut rng = Rng(7);
    for (what, hand) in expect {
        let v = symbolic("one-cylinder-tilt", what, &args);
        let printed = entries(&v);
        for (got, want) in printed.iter().zip(hand) {
            assert_eq!(
                canonical(got),
                canonical(want),
                "{what}: printed `{got}`, by hand `{want}`"
            );
            assert!(got.len() <= 80, "{what}: `{got}` does not fit on a line");
        }
        let defs = v["definitions"].as_object().expect("definitions");
        for (name, formula) in [("I_xi", i_xi), ("I_zeta", i_zeta)] {
            if let Some(f) = defs.get(name) {
                assert_eq!(canonical(f.as_str().expect("string")), canonical(formula));
            }
        }
        assert!(defs.contains_key("I_xi"), "{what}: I_xi is defined");
        // And numerically, against the generated code.
        let (q, omega, p) = point("one-cylinder-tilt", &v, &mut rng);
        let want = generated("one-cylinder-tilt", what, &v["at"], &q, omega, &p);
        let hand: Vec<String> = hand.iter().map(|s| s.to_string()).collect();
        let got = evaluate("one-cylinder-tilt", &hand, &q, omega, &p);
        let scale = want.iter().fold(f64::MIN_POSITIVE, |s, x| s.max(x.abs()));
        for i in 0..4 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * scale,
                "{what}[{i}] by hand {} = {}, generated {}",
                hand[i],
                got[i],
                want[i]
            );
        }
    }
}

#[test]
fn the_canonical_comparison_tells_different_terms_apart() {
    assert_eq!(canonical("m*L^2 + I_xi"), canonical("I_xi + L^2*m"));
    assert_eq!(
        canonical("w^2*(a - b) - (c + d)"),
        canonical("-(d + c) + (-b + a)*w^2")
    );
    assert_ne!(canonical("m*L^2 + I_xi"), canonical("m*L^2 - I_xi"));
    assert_ne!(canonical("2*w*(a + b)"), canonical("2*w*a + b"));
    assert_ne!(canonical("m*L/12"), canonical("m*L*12"));
}

#[test]
fn json_has_the_documented_shape_and_latex_is_a_matrix() {
    let v = symbolic(
        "one-cylinder-tilt",
        "A2",
        &["--at-rest", "--set", "eps=0", "--format", "latex"],
    );
    for key in [
        "model",
        "what",
        "at",
        "entries",
        "rows",
        "columns",
        "definitions",
        "latex",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["model"], "one-cylinder-tilt");
    assert_eq!(v["what"], "A2");
    assert_eq!(v["at"]["eps"], 0.0);
    assert_eq!(v["at"]["x"], 0.0);
    assert_eq!(v["entries"].as_array().map(Vec::len), Some(2));
    let d = scratch("symbolic-latex");
    let o = rotor(
        &[
            "symbolic",
            "--model",
            "one-cylinder-tilt",
            "--what",
            "M",
            "--at-rest",
            "--format",
            "latex",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("M = \\begin{pmatrix}"), "{out}");
    assert!(out.contains("m L^{2} + I_{\\xi}"), "{out}");
    assert!(
        out.contains("I_{\\xi} = \\frac{m \\left(3 R_{I}^{2}"),
        "{out}"
    );
}

#[test]
fn expand_writes_the_definitions_out() {
    let v = symbolic(
        "one-cylinder-tilt",
        "M",
        &["--at-rest", "--set", "eps=0", "--expand"],
    );
    assert_eq!(
        canonical(&entries(&v)[0]),
        canonical("m*(12*L^2 + 3*R_I^2 + 3*R_E^2 + R_H^2)/12")
    );
    assert!(v["definitions"].as_object().expect("object").is_empty());
}

#[test]
fn user_errors_name_the_option_the_value_and_what_is_valid() {
    let d = scratch("symbolic-errors");
    let fail = |args: &[&str]| {
        let mut all = vec!["symbolic", "--model", "one-cylinder-tilt", "--what", "M"];
        all.extend_from_slice(args);
        let o = rotor(&all, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "{e}");
        e
    };
    let e = fail(&["--at", "z=1"]);
    assert!(
        e.contains("--at z=1") && e.contains("valid: x, y, dx, dy, w, m"),
        "{e}"
    );
    let e = fail(&["--set", "x=0"]);
    assert!(
        e.contains("--set x=0") && e.contains("not a parameter"),
        "{e}"
    );
    let e = fail(&["--set", "I_xi=3"]);
    assert!(e.contains("defined by the model"), "{e}");
    let e = fail(&["--at", "eps=abc"]);
    assert!(e.contains("`abc` is not a number"), "{e}");
    let e = fail(&["--set", "m=-1"]);
    assert!(e.contains("outside its valid range (0, inf)"), "{e}");
    let e = fail(&["--at-rest", "--at", "x=0.1"]);
    assert!(e.contains("--at-rest"), "{e}");
    let e = fail(&["--at", "eps=0", "--set", "eps=1"]);
    assert!(e.contains("already given"), "{e}");
    let e = fail(&["--at", "eps"]);
    assert!(e.contains("expected NAME=VALUE"), "{e}");
    // An infinite constant in the result would print as 1e999, which no
    // model file reads: refused, naming the entry and the values.
    let o = rotor(
        &[
            "symbolic",
            "--model",
            "one-cylinder-tilt",
            "--what",
            "A2",
            "--at",
            "w=inf",
        ],
        &d,
    );
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(
        e.contains("A2[x, x] of model one-cylinder-tilt holds an infinite")
            && e.contains("(w = inf)"),
        "{e}"
    );
    let o = rotor(&["symbolic", "--model", "nope", "--what", "M"], &d);
    assert!(
        stderr(&o).contains("no such bundled model"),
        "{}",
        stderr(&o)
    );
    let o = rotor(&["symbolic", "--model", "ggg", "--what", "Q"], &d);
    assert!(
        !o.status.success() && stderr(&o).contains("A2"),
        "{}",
        stderr(&o)
    );
}
