//! The claims of the documentation, as tests: every how-to model of
//! `tests/howto/` compiles and gives the physics `docs/howto.md` states, the
//! binary runs a how-to model file, and `docs/cli.md` matches the real
//! `--help` of every subcommand (re-bless with `BLESS=1 cargo test --test docs`).

mod common;

use common::cli::{Csv, rotor, scratch, stdout};
use common::{equilibrium, modes, params, rel};

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use rotor::interp::InterpretedModel;
use rotor_sim::{Model, Modes, omega_of_hz};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn howto(name: &str) -> InterpretedModel {
    let path = root().join("tests/howto").join(name);
    InterpretedModel::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Positive rotating-frame frequencies (Hz), sorted, with their Re s.
fn positive(ms: &Modes) -> Vec<(f64, f64)> {
    let mut f: Vec<(f64, f64)> = ms
        .modes
        .iter()
        .filter(|m| m.freq_rot_hz > 0.0)
        .map(|m| (m.freq_rot_hz, m.re))
        .collect();
    f.sort_by(|a, b| a.0.total_cmp(&b.0));
    f
}

/// A vector report's value at the equilibrium.
fn report(m: &dyn Model, p: &[f64], eq: &rotor_sim::Equilibrium, name: &str) -> Vec<f64> {
    let info = m.info();
    let len = info.report_len();
    let (mut val, mut jac) = (vec![0.0; len], vec![0.0; len * info.n()]);
    m.report(&eq.q, omega_of_hz(eq.spin_hz), p, &mut val, &mut jac);
    let (off, n) = info.report_offset(name).expect("report");
    val[off..off + n].to_vec()
}

// ---- How-to 1: a fourth body ------------------------------------------------

#[test]
fn howto_ring_adds_two_modes_at_the_pendulum_frequency_of_the_ring() {
    let ring = howto("ggg-ring.rotor");
    assert_eq!(ring.info().n(), 8);
    let p = params(&ring, &[]);
    let ms = modes(&ring, &p, 0.0);
    assert_eq!(ms.modes.len(), 16, "8 coordinates → 16 eigenvalues");
    let f = positive(&ms);
    assert_eq!(f.len(), 8);

    // The two highest lines are the ring swinging on its own suspension:
    // ν_r = √((m g L_r + K_r l²)/(m L_r² + I_ξ))/2π with the arm held still
    // (2.620 Hz); the arm yields a little, so the tool's value is 0.35 % higher.
    let (m, g, lr, kr, l) = (100.0, 981.0, 2.0, 1e4, 0.5);
    let ix = m * (3.0 * 2.0f64.powi(2) + 3.0 * 3.0f64.powi(2) + 1.0) / 12.0;
    let j = m * lr * lr + ix;
    let nu_r = ((m * g * lr + kr * l * l) / j).sqrt() / (2.0 * PI);
    for &(nu, _) in &f[6..8] {
        assert!(rel(nu, nu_r) < 5e-3, "ring line {nu} Hz vs {nu_r} Hz");
    }
    assert!((f[6].0 - 2.629).abs() < 1e-3 && (f[7].0 - 2.629).abs() < 1e-3);

    // The 100 g ring at the arm's bottom end unbalances the nearly balanced
    // arm: the differential lines rise from 0.0855/0.0933 Hz to 0.1170/0.1226 Hz;
    // the common modes move by less than 0.1 %.
    let base = common::interpreted("ggg-tilt");
    let fb = positive(&modes(&base, &params(&base, &[]), 0.0));
    assert!((fb[0].0 - 0.08553).abs() < 1e-4 && (fb[1].0 - 0.09328).abs() < 1e-4);
    assert!((f[0].0 - 0.11696).abs() < 1e-4 && (f[1].0 - 0.12264).abs() < 1e-4);
    for k in 2..6 {
        assert!(rel(f[k].0, fb[k].0) < 1e-3, "common line {k}");
    }

    // A ring of vanishing mass (and stiffness) decouples: the 12 lines of the
    // GGG rotor come back.
    let pt = params(&ring, &[("m_r", 1e-3), ("K_r", 0.1)]);
    let ft = positive(&modes(&ring, &pt, 0.0));
    for k in 0..6 {
        assert!(
            rel(ft[k].0, fb[k].0) < 3e-5,
            "line {k}: {} vs {}",
            ft[k].0,
            fb[k].0
        );
    }
}

// ---- How-to 3: a dissipation term --------------------------------------------

#[test]
fn howto_ring_damper_decays_the_ring_modes_at_gamma_over_2j() {
    let ring = howto("ggg-ring.rotor");
    let gamma = 1e3;
    let f = positive(&modes(&ring, &params(&ring, &[("Gamma_r", gamma)]), 0.0));
    let m = 100.0;
    let j = m * 2.0 * 2.0 + m * (3.0 * 4.0 + 3.0 * 9.0 + 1.0) / 12.0;
    let expect = -gamma / (2.0 * j); // −0.682 1/s
    for &(_, re) in &f[6..8] {
        assert!(rel(re, expect) < 0.02, "ring decay {re} vs {expect}");
    }
    // The other modes decay too (the damper couples to the arm), all far slower.
    for &(_, re) in &f[..6] {
        assert!(re < 0.0 && re > 1e-3 * expect, "{re}");
    }
}

#[test]
fn howto_ring_damper_is_a_rotating_damper_that_drives_the_differential_whirl_at_2_hz() {
    let ring = howto("ggg-ring.rotor");
    // Rates by lab whirl (signed, Hz) of the eigenvalues with ν_rot < 0
    // (each motion once), at 2 Hz.
    let at_2_hz = |set: &[(&str, f64)]| -> Vec<(f64, f64)> {
        let ms = modes(&ring, &params(&ring, set), 2.0);
        let mut w: Vec<(f64, f64)> = ms
            .modes
            .iter()
            .filter(|m| m.freq_rot_hz < 0.0)
            .map(|m| (m.whirl_hz, m.re))
            .collect();
        w.sort_by(|a, b| a.0.total_cmp(&b.0));
        w
    };
    let rate = |w: &[(f64, f64)], nu: f64| -> f64 {
        w.iter()
            .find(|(f, _)| (f - nu).abs() < 2e-3)
            .unwrap_or_else(|| panic!("no whirl at {nu} Hz: {w:?}"))
            .1
    };
    // Γ_r alone (Q = ∞): the ring's whirls decay at Γ_r/2J times
    // f_rot/ν (its rotating-frame over its lab frequency), the forward
    // differential whirl, below the spin, grows.
    let gamma = at_2_hz(&[("Q", f64::INFINITY), ("Gamma_r", 1000.0)]);
    assert!(rel(rate(&gamma, -2.6281), -1.210945) < 1e-4, "{gamma:?}");
    assert!(rel(rate(&gamma, 2.6281), -0.1643354) < 1e-4, "{gamma:?}");
    assert!(rel(rate(&gamma, 0.11984), 1.001454e-3) < 1e-4, "{gamma:?}");
    assert!(
        rel(rate(&gamma, -0.11985), -1.128038e-3) < 1e-4,
        "{gamma:?}"
    );
    // At rest the same damper decays the differential modes at −6.4·10⁻⁵ 1/s:
    // at 2 Hz that rate times (1 − ν_s/ν_w) is the growth above.
    let rest = positive(&modes(
        &ring,
        &params(&ring, &[("Q", f64::INFINITY), ("Gamma_r", 1000.0)]),
        0.0,
    ));
    let factor = 1.0 - 2.0 / 0.11984;
    assert!(rel(rest[0].1 * factor, rate(&gamma, 0.11984)) < 0.01);
    // The suspensions' own loss (Q = 510, the ring's D_R_r with it) is zero at
    // rest and at 2 Hz damps the ring's whirls while the differential one grows.
    let q = at_2_hz(&[]);
    assert!(rel(rate(&q, -2.6290), -4.728171e-4) < 1e-4, "{q:?}");
    assert!(rel(rate(&q, 2.6290), -6.425009e-5) < 1e-4, "{q:?}");
    assert!(rel(rate(&q, 0.11983), 1.561456e-4) < 1e-4, "{q:?}");
    assert!(
        positive(&modes(&ring, &params(&ring, &[]), 0.0))
            .iter()
            .all(|&(_, re)| re == 0.0)
    );
    // A damper on the lab velocity (Γ_NR on the inner cylinder) damps the
    // differential whirls at 2 Hz at its rate at rest, and wins over Γ_r.
    let nr = at_2_hz(&[("Q", f64::INFINITY), ("Gamma_NR", 100.0)]);
    let nr_rest = positive(&modes(
        &ring,
        &params(&ring, &[("Q", f64::INFINITY), ("Gamma_NR", 100.0)]),
        0.0,
    ));
    for nu in [-0.11983, 0.11983] {
        assert!(rel(rate(&nr, nu), -2.444465e-3) < 1e-4, "{nr:?}");
        assert!(rel(rate(&nr, nu), nr_rest[0].1) < 0.01, "{nr_rest:?}");
    }
    let both = at_2_hz(&[
        ("Q", f64::INFINITY),
        ("Gamma_r", 1000.0),
        ("Gamma_NR", 100.0),
    ]);
    assert!(rel(rate(&both, 0.11984), -1.442962e-3) < 1e-4, "{both:?}");
}

// ---- How-to 2: an external force and a control force --------------------------

#[test]
fn howto_external_force_moves_the_inner_cylinder_by_f_over_the_differential_stiffness() {
    let model = howto("ggg-force.rotor");
    let p0 = params(&model, &[]);
    let fx = 1000.0; // dyne, about one gram-weight
    let p1 = params(&model, &[("F_x", fx)]);
    let (e0, e1) = (equilibrium(&model, &p0, 0.0), equilibrium(&model, &p1, 0.0));
    let (r0, r1) = (
        report(&model, &p0, &e0, "R_i"),
        report(&model, &p1, &e1, "R_i"),
    );
    let dx = r1[0] - r0[0];
    // The soft direction is the differential mode along X' (ν_D,X = 0.0855 Hz):
    // the arm turns, the two 10 kg cylinders move equally and oppositely, so the
    // stiffness seen at R_i is (m_i + m_o)(2π ν_D,X)² ≈ 5776 dyne/cm.
    let nu_dx = positive(&modes(&model, &p0, 0.0))[0].0;
    let k = 20000.0 * (2.0 * PI * nu_dx).powi(2);
    assert!(
        rel(dx, fx / k) < 5e-3,
        "ΔX_i = {dx} cm vs F/k = {} cm",
        fx / k
    );
    assert!((dx - 0.1732).abs() < 5e-4, "ΔX_i = {dx}");
    assert!((r1[1] - r0[1]).abs() < 1e-12, "no motion along Y'");
    // Linear in F: half the force, half the displacement.
    let ph = params(&model, &[("F_x", fx / 2.0)]);
    let eh = equilibrium(&model, &ph, 0.0);
    let dh = report(&model, &ph, &eh, "R_i")[0] - r0[0];
    assert!(rel(2.0 * dh, dx) < 1e-3, "{dh} vs {dx}/2");
}

#[test]
fn howto_control_spring_stiffens_only_the_differential_mode() {
    let model = howto("ggg-force.rotor");
    let f0 = positive(&modes(&model, &params(&model, &[]), 0.0));
    let kc = 1e5;
    let f1 = positive(&modes(&model, &params(&model, &[("k_c", kc)]), 0.0));
    // The separation R_i − R_o is 2 L_a per radian of arm tilt: the spring adds
    // 4 k_c/(m_i + m_o) to ω_D², 0.0855 Hz → 0.717 Hz.
    let add = 4.0 * kc / 20000.0 / (2.0 * PI).powi(2);
    for k in 0..2 {
        let expect = (f0[k].0.powi(2) + add).sqrt();
        assert!(rel(f1[k].0, expect) < 5e-3, "{} vs {expect}", f1[k].0);
    }
    // The common modes (both cylinders together) do not see it.
    for k in 2..6 {
        assert!(rel(f1[k].0, f0[k].0) < 1e-5, "common line {k}");
    }
    // The damper of the pair decays the differential mode at 2 c_c/(m_i + m_o).
    let cc = 100.0;
    let f2 = positive(&modes(&model, &params(&model, &[("c_c", cc)]), 0.0));
    for &(_, re) in &f2[..2] {
        assert!(rel(re, -2.0 * cc / 20000.0) < 0.02, "{re}");
    }
    // In rotation the rotating-frame damper drives the forward differential
    // whirl (a rotating damper above the critical speed); the same damper on
    // the lab velocity damps both whirls at about the rate it has at rest.
    let differential = |set: &[(&str, f64)]| -> Vec<(f64, f64)> {
        let ms = modes(&model, &params(&model, set), 2.0);
        let mut d: Vec<(f64, f64)> = ms
            .modes
            .iter()
            .filter(|m| m.freq_hz.abs() < 0.2)
            .map(|m| (m.freq_hz, m.re))
            .collect();
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        d
    };
    let rotating = differential(&[("c_c", cc)]);
    assert_eq!(rotating.len(), 2);
    assert!(rel(rotating[1].1, 0.1987228) < 1e-4, "{rotating:?}");
    let lab = differential(&[("c_l", cc)]);
    assert!(lab.iter().all(|&(_, re)| re < -0.009), "{lab:?}");
    // At rest the two are one damper.
    let at_rest = |c: &str| positive(&modes(&model, &params(&model, &[(c, cc)]), 0.0));
    for (a, b) in at_rest("c_c").iter().zip(at_rest("c_l")) {
        assert!(rel(a.1, b.1) < 1e-9, "{a:?} vs {b:?}");
    }
}

// ---- results.md: self-centering of an exact rigid cylinder --------------------

#[test]
fn self_centering_of_an_exact_rigid_cylinder_uses_the_exact_effective_length() {
    let model = common::interpreted("one-cylinder-rigid");
    let p = params(&model, &[("R_H", 60.0), ("Q", f64::INFINITY)]);
    let (m, ri, re, rh, len): (f64, f64, f64, f64, f64) = (1e4, 8.0, 10.9, 60.0, 4.5);
    let (k, l, g, eps): (f64, f64, f64, f64) = (1e6, 0.5, 981.0, 2e-3);
    let ix = m * (3.0 * ri * ri + 3.0 * re * re + rh * rh) / 12.0;
    let iz = m * (ri * ri + re * re) / 2.0;
    // The rigid body's L'² = L² + (I_ξ − I_ζ)/m (the appendix has I_ξ − 2 I_ζ).
    let lp2 = len * len + (ix - iz) / m;
    let wn2 = g / len + k * l * l / (m * len * len);
    let nu_n = wn2.sqrt() / (2.0 * PI);
    let pole = nu_n * len / lp2.sqrt();
    let zero = len * nu_n / (lp2 - len * len).sqrt();
    let limit = eps * (1.0 - len * len / lp2);
    // The row of results.md.
    assert!((lp2.sqrt() - 16.569).abs() < 5e-4, "L' = {}", lp2.sqrt());
    assert!((lp2 / len - 61.01).abs() < 5e-3, "L~ = {}", lp2 / len);
    assert!((pole - 0.640).abs() < 5e-4, "pole {pole}");
    assert!((zero - 0.665).abs() < 5e-4, "zero {zero}");
    assert!((limit * 1e4 - 18.52).abs() < 5e-3, "limit {limit}");
    let dx = |nu: f64| {
        let eq = equilibrium(&model, &p, nu);
        report(&model, &p, &eq, "R")[0]
    };
    for nu in [0.2, 0.5, 0.8, 1.0, 2.0, 10.0] {
        let want = eps - eps / (lp2 / (len * len) - wn2 / omega_of_hz(nu).powi(2));
        assert!(
            rel(dx(nu), want) < 1e-5,
            "ν_s = {nu}: ΔX = {:e}, closed form {want:e}",
            dx(nu)
        );
    }
    assert!(
        dx(0.99 * zero) * dx(1.01 * zero) < 0.0,
        "ΔX changes sign at {zero}"
    );
    assert!(
        (dx(10.0) * 1e4 - 18.519).abs() < 1e-3,
        "{} µm",
        dx(10.0) * 1e4
    );
}

// ---- How-to 4: change coordinates ---------------------------------------------

#[test]
fn howto_polar_and_tilt_coordinates_give_the_same_modes_at_2_hz() {
    let (a, b) = (common::interpreted("ggg"), common::interpreted("ggg-tilt"));
    let (ma, mb) = (
        modes(&a, &params(&a, &[]), 2.0),
        modes(&b, &params(&b, &[]), 2.0),
    );
    assert_eq!(ma.modes.len(), mb.modes.len());
    for (x, y) in ma.modes.iter().zip(&mb.modes) {
        assert!(
            (x.s - y.s).norm() < 1e-9 * ma.spectral_radius,
            "{} vs {}",
            x.s,
            y.s
        );
    }
}

// ---- The binary on a how-to model file ---------------------------------------

#[test]
fn binary_runs_the_ring_model_file() {
    let out = Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args([
            "modes",
            "--model-file",
            "tests/howto/ggg-ring.rotor",
            "--spin",
            "2",
            "--json",
        ])
        .current_dir(root())
        .output()
        .expect("run rotor");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["spin_hz"], 2.0);
    let coords: Vec<&str> = v["coordinates"]
        .as_array()
        .expect("coordinates")
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(coords.len(), 8);
    assert_eq!(&coords[6..], ["x_r", "y_r"]);
    assert_eq!(v["params"]["m_r"], 100.0);
    assert!(v["residual_norm"].as_f64().unwrap() < 1e-6);
    let modes = v["modes"].as_array().expect("modes");
    assert_eq!(modes.len(), 16);
    for m in modes {
        let (fr, f) = (
            m["freq_rot_hz"].as_f64().unwrap(),
            m["freq_hz"].as_f64().unwrap(),
        );
        assert!((f - fr - 2.0).abs() < 1e-9, "ν = ν_rot + ν_s: {m}");
        assert!(["forward", "backward", "static", "image"].contains(&m["whirl"].as_str().unwrap()));
    }
}

/// The `text` block of how-to section `heading` (its first).
fn howto_block(heading: &str) -> String {
    let doc = std::fs::read_to_string(root().join("docs/howto.md")).expect("howto.md");
    let section = doc.split(heading).nth(1).expect("section");
    let block = section.split("```text\n").nth(1).expect("a text block");
    block.split("```").next().expect("closed").to_string()
}

#[test]
fn howto_sensitivity_table_is_what_the_tool_prints() {
    let block = howto_block("## 9. Which parameter moves which GGG mode");
    let printed = stdout(&rotor(
        &[
            "sensitivity",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--top",
            "4",
        ],
        &root(),
    ));
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        assert!(printed.lines().any(|p| p == line), "not printed: {line}");
    }
}

#[test]
fn howto_scan_gives_the_differential_frequencies_quoted() {
    let dir = scratch("howto-scan");
    stdout(&rotor(
        &[
            "scan",
            "--model",
            "ggg-tilt",
            "--grid",
            "Lambda=1:4:31",
            "--grid",
            "dL=-0.2:0:41",
            "--analysis",
            "zero-spin",
            "--csv",
            "d.csv",
        ],
        &dir,
    ));
    let csv = Csv::read(&dir.join("d.csv"));
    let (lambdas, dls) = (csv.values("Lambda"), csv.values("dL"));
    let (nu7, nu8) = (csv.values("nu_7"), csv.values("nu_8"));
    assert_eq!(csv.rows.len(), 31 * 41);
    // (Λ, ΔL, ν_8 as quoted, ν_7 at Λ = 1 and at Λ = 4 equal: X′ only).
    for (index, lambda, dl, want) in [
        (0, 1.0, -0.2, 0.0979),
        (1230, 4.0, -0.2, 0.1103),
        (40, 1.0, 0.0, 0.0510),
        (1270, 4.0, 0.0, 0.0721),
    ] {
        assert_eq!((lambdas[index], dls[index]), (lambda, dl));
        assert!(
            (nu8[index] - want).abs() < 5e-5,
            "ν_8 at Λ = {lambda}, ΔL = {dl}: {}",
            nu8[index]
        );
    }
    for k in 0..41 {
        assert!(rel(nu7[k], nu7[1230 + k]) < 1e-9, "ν_7 depends on ΔL alone");
    }
}

// ---- docs/cli.md is the real --help ------------------------------------------

const BEGIN: &str = "<!-- BEGIN GENERATED: rotor --help (BLESS=1 cargo test --test docs) -->";
const END: &str = "<!-- END GENERATED -->";

fn help(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(args)
        .env("COLUMNS", "100")
        .env_remove("TERM")
        .output()
        .expect("run rotor");
    assert!(out.status.success(), "rotor {args:?} failed");
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

/// The generated block: `rotor --help`, then `rotor <sub> --help` for every
/// subcommand listed there (so a new subcommand appears on its own).
fn generated_help() -> String {
    let top = help(&["--help"]);
    let subs: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter(|l| l.starts_with("  ") && !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|s| s != "help")
        .collect();
    assert!(subs.len() >= 5, "subcommands from --help: {subs:?}");
    let mut s = String::new();
    s.push_str("## `rotor --help`\n\n```text\n");
    s.push_str(top.trim_end());
    s.push_str("\n```\n");
    for sub in &subs {
        s.push_str(&format!("\n## `rotor {sub}`\n\n```text\n"));
        s.push_str(help(&[sub, "--help"]).trim_end());
        s.push_str("\n```\n");
    }
    s
}

fn splice(doc: &str, generated: &str) -> Option<String> {
    let b = doc.find(BEGIN)? + BEGIN.len();
    let e = doc[b..].find(END)? + b;
    Some(format!("{}\n\n{}\n{}", &doc[..b], generated, &doc[e..]))
}

#[test]
fn cli_reference_matches_the_real_help() {
    let path: &Path = &root().join("docs/cli.md");
    let doc = std::fs::read_to_string(path).expect("docs/cli.md");
    let want = splice(&doc, &generated_help())
        .unwrap_or_else(|| panic!("docs/cli.md lacks the markers {BEGIN} … {END}"));
    if want == doc {
        return;
    }
    if std::env::var_os("BLESS").is_some() {
        std::fs::write(path, &want).expect("write docs/cli.md");
        return;
    }
    let first = doc
        .lines()
        .zip(want.lines())
        .position(|(a, b)| a != b)
        .unwrap_or(doc.lines().count().min(want.lines().count()));
    panic!(
        "docs/cli.md is out of date with `rotor --help` (first difference at line {}: {:?} vs {:?}); \
         re-bless with `BLESS=1 cargo test --test docs cli_reference`",
        first + 1,
        doc.lines().nth(first),
        want.lines().nth(first)
    );
}

// ---- docs/physics.md: its sections and the links to them -------------------

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces as `-`.
fn anchor(heading: &str) -> String {
    heading
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .flat_map(char::to_lowercase)
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn headings(doc: &str) -> Vec<String> {
    doc.lines()
        .filter_map(|l| l.strip_prefix('#'))
        .map(|l| l.trim_start_matches('#').trim().to_string())
        .collect()
}

/// The section numbers of physics.md (`## 2b. …` → `2b`), in order.
fn physics_sections() -> Vec<String> {
    let doc = std::fs::read_to_string(root().join("docs/physics.md")).expect("docs/physics.md");
    doc.lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|h| h.split_once(". ").map(|(n, _)| n.to_string()))
        .collect()
}

#[test]
fn physics_page_keeps_the_section_numbers_the_code_cites() {
    let want = ["1", "2", "2b", "3", "4", "5", "6", "7", "8", "9", "10"];
    assert_eq!(physics_sections(), want);
}

/// Files of the repository that may cite the physics page (not target/, .git/).
fn repo_text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("read dir").flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            if !name.starts_with('.') && name != "target" {
                repo_text_files(&p, out);
            }
        } else if [".rs", ".md", ".rotor", ".toml"]
            .iter()
            .any(|x| name.ends_with(x))
        {
            out.push(p);
        }
    }
}

#[test]
fn every_physics_citation_names_a_section_that_exists() {
    let sections = physics_sections();
    let mut files = Vec::new();
    repo_text_files(&root(), &mut files);
    let mut cited = 0;
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        for (at, _) in text.match_indices("physics.md §") {
            let rest = &text[at + "physics.md §".len()..];
            let n: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric())
                .collect();
            if !n.starts_with(|c: char| c.is_ascii_digit()) {
                continue; // `physics.md §N` as a pattern, not a citation
            }
            assert!(
                sections.contains(&n),
                "{}: cites physics.md §{n}, which does not exist (sections {sections:?})",
                f.display()
            );
            cited += 1;
        }
    }
    assert!(cited > 5, "{cited} citations found");
}

#[test]
fn links_between_doc_pages_point_to_headings_that_exist() {
    let dir = root().join("docs");
    let mut checked = 0;
    for e in std::fs::read_dir(&dir).expect("docs/").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.ends_with(".md") {
            continue;
        }
        let doc = std::fs::read_to_string(e.path()).expect("page");
        assert!(
            !doc.contains("MODEL.md"),
            "docs/{name} cites MODEL.md, which is not part of the repository"
        );
        for (at, _) in doc.match_indices("](") {
            let target: String = doc[at + 2..].chars().take_while(|c| *c != ')').collect();
            let Some((page, frag)) = target.split_once('#') else {
                continue;
            };
            if page.contains('/') || !page.ends_with(".md") {
                continue;
            }
            let page_text = if page.is_empty() {
                doc.clone()
            } else {
                std::fs::read_to_string(dir.join(page))
                    .unwrap_or_else(|_| panic!("docs/{name} links to a missing page {page}"))
            };
            let anchors: Vec<String> = headings(&page_text).iter().map(|h| anchor(h)).collect();
            assert!(
                anchors.iter().any(|a| a == frag),
                "docs/{name}: the link {target} has no heading (anchors: {anchors:?})"
            );
            checked += 1;
        }
    }
    assert!(checked > 5, "{checked} links checked");
}

// ---- every output the docs show is what the tool prints ---------------------

/// `rotor`'s arguments in a documented command line (`cargo run --release
/// -- ARGS` or `rotor ARGS`, a trailing `# comment` dropped), if it is one.
fn rotor_args(line: &str) -> Option<Vec<String>> {
    let l = line.trim();
    let rest = l
        .strip_prefix("cargo run --release -- ")
        .or_else(|| l.strip_prefix("rotor "))?;
    let rest = rest.split(" #").next().unwrap_or(rest);
    Some(rest.split_whitespace().map(str::to_string).collect())
}

/// The outputs a doc page shows, each with the command that prints it:
/// a `text` block right after a `sh` block (nothing but blank lines
/// between) shows the output of its k-th command, the k-th such block;
/// a `text` block of `$ COMMAND` lines shows each command with the lines
/// after it.
fn shown_outputs(doc: &str) -> Vec<(Vec<String>, String)> {
    let mut out = Vec::new();
    let mut commands: Vec<Vec<String>> = Vec::new();
    let mut shown = 0;
    let mut rest = doc;
    while let Some(start) = rest.find("```") {
        let adjacent = rest[..start].trim().is_empty();
        let after = &rest[start + 3..];
        let (lang, body_start) = after.split_at(after.find('\n').unwrap_or(0));
        let body_start = &body_start[1..];
        let end = body_start.find("```").expect("closed block");
        let body = &body_start[..end];
        match lang.trim() {
            "sh" => {
                commands = body
                    .replace("\\\n", " ")
                    .lines()
                    .filter_map(rotor_args)
                    .collect();
                shown = 0;
            }
            "text" if body.starts_with("$ ") => {
                for part in body.split("$ ").filter(|p| !p.is_empty()) {
                    let (cmd, printed) = part.split_once('\n').unwrap_or((part, ""));
                    if let Some(args) = rotor_args(cmd) {
                        out.push((args, printed.to_string()));
                    }
                }
                commands.clear();
            }
            "text" if adjacent && shown < commands.len() => {
                out.push((commands[shown].clone(), body.to_string()));
                shown += 1;
            }
            _ => commands.clear(),
        }
        rest = &body_start[end + 3..];
    }
    out
}

/// Whether a line the docs show is the printed line `p`: equal, or with
/// `…` standing for what the docs leave out of it.
fn shows(line: &str, p: &str) -> bool {
    let (line, p) = (line.trim_end(), p.trim_end());
    match line.split_once('…') {
        Some((head, tail)) => {
            p.len() >= head.len() + tail.len() && p.starts_with(head) && p.ends_with(tail)
        }
        None => line == p,
    }
}

#[test]
fn every_output_the_docs_show_is_printed_by_its_command() {
    let dir = scratch("docs-shown");
    let (mut checked, mut failures) = (0, Vec::new());
    for page in [
        "docs/howto.md",
        "docs/results.md",
        "docs/getting-started.md",
        "README.md",
    ] {
        let doc = std::fs::read_to_string(root().join(page)).expect(page);
        for (args, block) in shown_outputs(&doc) {
            // Paths of the repository (model files) from the scratch folder.
            let args: Vec<String> = args
                .iter()
                .map(|a| match root().join(a) {
                    p if a.ends_with(".rotor") && p.exists() => p.display().to_string(),
                    _ => a.clone(),
                })
                .collect();
            // Output paths in folders (`docs/img/x.png`) get their folders.
            for a in args
                .iter()
                .filter(|a| a.contains('/') && !a.starts_with('/'))
            {
                if let Some(parent) = Path::new(a).parent() {
                    std::fs::create_dir_all(dir.join(parent)).expect("folder");
                }
            }
            let refs: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = rotor(&refs, &dir);
            let printed = format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
            for line in block
                .lines()
                .filter(|l| !l.trim().is_empty() && l.trim() != "...")
            {
                if !printed.lines().any(|p| shows(line, p)) {
                    failures.push(format!(
                        "{page}: `rotor {}` does not print the line\n{line}",
                        args.join(" ")
                    ));
                }
            }
            checked += 1;
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(checked >= 10, "only {checked} shown outputs found");
}

/// `x` as the docs write it: `m·10ⁿ` with `digits` after the point.
fn sci(x: f64, digits: usize) -> String {
    let e = x.abs().log10().floor() as i32;
    let m = x / 10f64.powi(e);
    let sup: String = e
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => "⁰¹²³⁴⁵⁶⁷⁸⁹"
                .chars()
                .nth(d.to_digit(10).expect("digit") as usize)
                .expect("digit"),
        })
        .collect();
    format!("{m:.digits$}·10{sup}")
}

/// The `cmrr` column of `rotor scan --analysis cmrr` at 2 Hz over `grids`.
fn cmrr_scan(dir: &Path, grids: &[&str]) -> Vec<f64> {
    let mut args = vec!["scan", "--model", "ggg-tilt"];
    for g in grids {
        args.extend(["--grid", g]);
    }
    args.extend([
        "--analysis",
        "cmrr",
        "--spin",
        "2",
        "--common",
        "a_x",
        "--differential",
        "d_x",
        "--output",
        "dR_io",
        "--csv",
        "s.csv",
    ]);
    stdout(&rotor(&args, dir));
    Csv::read(&dir.join("s.csv")).values("cmrr")
}

#[test]
fn howto_rejection_tables_are_what_the_scans_give() {
    let dir = scratch("howto-cmrr-scans");
    let doc = std::fs::read_to_string(root().join("docs/howto.md")).expect("howto.md");
    let section = doc
        .split("## 6. ")
        .nth(1)
        .and_then(|s| s.split("## 7. ").next())
        .expect("section 6");
    let dl = cmrr_scan(&dir, &["dL=-1,-0.1353,0,1"]);
    for (label, v) in ["−1", "−0.1353 (default)", "0 (balanced arm)", "+1"]
        .iter()
        .zip(&dl)
    {
        let row = format!("| {label} | {} |", sci(*v, 4));
        assert!(section.contains(&row), "howto §6 lacks the row {row}");
    }
    let kc = cmrr_scan(&dir, &["K_c=5e5,1e6,2e6", "Lambda=1,2.6"]);
    for (k, label) in ["5·10⁵", "10⁶", "2·10⁶"].iter().enumerate() {
        let row = format!(
            "| {label} | {} | {} |",
            sci(kc[2 * k], 2),
            sci(kc[2 * k + 1], 2)
        );
        assert!(section.contains(&row), "howto §6 lacks the row {row}");
    }
}

/// The `lang` block after `marker` in `page`.
fn block_after(page: &str, marker: &str, lang: &str) -> String {
    let doc = std::fs::read_to_string(root().join(page)).expect(page);
    let rest = doc
        .split(marker)
        .nth(1)
        .unwrap_or_else(|| panic!("{page}: no {marker:?}"));
    let open = format!("```{lang}\n");
    let body = rest.split(&open).nth(1).expect("a block");
    body.split("```").next().expect("closed").to_string()
}

/// The keys of a JSON object, sorted, without the docs' `"…"` placeholder.
fn json_keys(v: &serde_json::Value) -> Vec<String> {
    let mut k: Vec<String> = v
        .as_object()
        .expect("object")
        .keys()
        .filter(|k| *k != "…")
        .cloned()
        .collect();
    k.sort();
    k
}

#[test]
fn getting_started_shows_the_real_campbell_csv_and_modes_json() {
    let dir = scratch("docs-getting-started");
    // The first command of the page, and what it prints.
    let o = rotor(&["campbell"], &dir);
    let printed = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let shown = block_after(
        "docs/getting-started.md",
        "### `cargo run --release -- campbell`",
        "text",
    );
    for line in shown.lines().filter(|l| !l.trim().is_empty()) {
        assert!(
            printed.lines().any(|p| p == line),
            "campbell does not print: {line}"
        );
    }
    let csv = std::fs::read_to_string(dir.join("campbell.csv")).expect("csv");
    let shown = block_after("docs/getting-started.md", "each line's lab weight", "text");
    let shown: Vec<&str> = shown
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(shown.len(), 3);
    for (line, printed) in shown.iter().zip(csv.lines()) {
        assert!(
            shows(line, printed),
            "campbell.csv starts {printed:?}, the docs show {line:?}"
        );
    }
    let v: serde_json::Value = serde_json::from_str(&stdout(&rotor(
        &["modes", "--model", "ggg", "--spin", "2.0", "--json"],
        &dir,
    )))
    .expect("json");
    let shown: serde_json::Value = serde_json::from_str(&block_after(
        "docs/getting-started.md",
        "## One spin: `rotor modes`",
        "json",
    ))
    .expect("the docs' JSON parses");
    assert_eq!(json_keys(&shown), json_keys(&v));
    assert_eq!(json_keys(&shown["modes"][0]), json_keys(&v["modes"][0]));
    for key in [
        "spin_hz",
        "residual_norm",
        "max_growth",
        "newton_iterations",
    ] {
        assert_eq!(shown[key], v[key], "{key}");
    }
    assert_eq!(shown["instability"], v["instability"]);
    assert_eq!(shown["modes"][0]["freq_hz"], v["modes"][0]["freq_hz"]);
}
