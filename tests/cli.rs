//! The `rotor` binary end to end: machine-readable outputs, errors that name
//! the option and what is valid, and no partial or clobbered files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn rotor(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run rotor")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("valid JSON")
}

#[test]
fn modes_json_has_the_documented_shape() {
    let d = scratch("modes");
    let v = json(&rotor(
        &["modes", "--model", "ggg", "--spin", "2.0", "--json"],
        &d,
    ));
    let keys: Vec<&str> = v
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    for k in [
        "model",
        "spin_hz",
        "coordinates",
        "params",
        "equilibrium",
        "residual_norm",
        "modes",
    ] {
        assert!(keys.contains(&k), "missing {k} in {keys:?}");
    }
    assert_eq!(v["model"], "ggg");
    assert_eq!(v["coordinates"].as_array().map(Vec::len), Some(6));
    assert_eq!(v["params"]["Q"], 510.0);
    let modes = v["modes"].as_array().expect("modes");
    assert_eq!(modes.len(), 12);
    for m in modes {
        let (im, f_rot, f) = (
            m["im"].as_f64().unwrap(),
            m["freq_rot_hz"].as_f64().unwrap(),
            m["freq_hz"].as_f64().unwrap(),
        );
        assert!(
            (f_rot - im / (2.0 * std::f64::consts::PI)).abs() < 1e-12
                && (f - (f_rot + 2.0)).abs() < 1e-12
        );
        assert!(["forward", "backward", "static"].contains(&m["whirl"].as_str().unwrap()));
    }
    assert!(v["residual_norm"].as_f64().unwrap() < 1e-6);
}

#[test]
fn matrices_json_has_the_five_matrices_and_the_state_matrix() {
    let d = scratch("matrices");
    let v = json(&rotor(
        &["matrices", "--model", "ggg-tilt", "--spin", "2.0", "--json"],
        &d,
    ));
    for k in ["M", "A2", "C2", "A1", "B1"] {
        let m = v[k].as_array().expect(k);
        assert_eq!(m.len(), 6, "{k}");
        assert!(m.iter().all(|r| r.as_array().map(Vec::len) == Some(6)));
    }
    let a = v["A"].as_array().expect("A");
    assert_eq!(a.len(), 12);
    // Odd rows (1-based) are the identity links X_{2j-1}' = X_{2j}.
    assert_eq!(a[0][1], 1.0);
    assert_eq!(a[0][0], 0.0);
    let m = &v["M"];
    for i in 0..6 {
        for j in 0..6 {
            assert!(
                (m[i][j].as_f64().unwrap() - m[j][i].as_f64().unwrap()).abs()
                    <= 1e-9 * m[i][i].as_f64().unwrap()
            );
        }
    }
}

#[test]
fn zero_spin_in_paper_coordinates_names_the_singular_coordinates_and_suggests_tilt() {
    let d = scratch("spin0");
    let o = rotor(&["modes", "--model", "ggg", "--spin", "0"], &d);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("phi_a") && e.contains("phi_o") && e.contains("phi_i"),
        "{e}"
    );
    assert!(e.contains("ggg-tilt"), "{e}");
    assert!(o.stdout.is_empty());
}

#[test]
fn bad_parameters_are_clear_errors() {
    let d = scratch("params");
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["--set", "q=1"],
            &["--set q=1", "not a parameter", "m_a", "Gamma_NR"],
        ),
        (&["--set", "Q=abc"], &["--set Q=abc", "not a number"]),
        (&["--set", "K=1"], &["derived", "K_c*(l/L_a)^2"]),
        (&["--set", "m_i=-10000"], &["m_i", "mass", "positive"]),
        (&["--set", "Q"], &["NAME=VALUE"]),
    ];
    for (extra, want) in cases {
        let mut args = vec!["modes", "--spin", "1"];
        args.extend_from_slice(extra);
        let o = rotor(&args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        let e = stderr(&o);
        for w in want {
            assert!(e.contains(w), "{args:?}: {e}");
        }
    }
    let o = rotor(&["modes", "--model", "nope", "--spin", "1"], &d);
    assert!(stderr(&o).contains("ggg-tilt") && !o.status.success());
    // Q = inf is valid and turns rotating damping off.
    let v = json(&rotor(
        &["modes", "--spin", "2", "--set", "Q=inf", "--json"],
        &d,
    ));
    assert_eq!(v["params"]["Q"], "inf");
    assert!(
        v["modes"]
            .as_array()
            .unwrap()
            .iter()
            .all(|m| m["re"].as_f64().unwrap().abs() < 1e-9)
    );
}

#[test]
fn campbell_writes_csv_and_plots_and_reports_failed_points() {
    let d = scratch("campbell");
    let o = rotor(
        &[
            "campbell", "--from", "0", "--to", "3", "--points", "31", "--csv", "c.csv", "--plot",
            "c.svg",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("ν_s = 0 Hz"),
        "the singular point at 0 Hz is reported: {}",
        stderr(&o)
    );
    let csv = std::fs::read_to_string(d.join("c.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 25);
    assert_eq!(
        (header[0], header[1], header[12], header[13], header[24]),
        ("nu_s", "nu_1", "nu_12", "re_1", "re_12")
    );
    assert_eq!(lines.count(), 31);
    let svg = std::fs::read_to_string(d.join("c.svg")).expect("svg");
    assert!(svg.starts_with("<svg") && svg.contains("spin frequency"));
    // The PNG default names.
    let o = rotor(
        &[
            "campbell", "--model", "jeffcott", "--from", "1", "--to", "60", "--points", "20",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(d.join("campbell.png")).expect("png");
    assert_eq!(&png[..4], b"\x89PNG");
    assert!(d.join("campbell.csv").exists());
}

#[test]
fn failed_runs_leave_no_partial_file_and_do_not_clobber() {
    let d = scratch("atomic");
    std::fs::write(d.join("keep.csv"), "precious").expect("write");
    // Meaningless parameters: fails before writing.
    let o = rotor(
        &[
            "campbell", "--points", "5", "--csv", "keep.csv", "--plot", "keep.png", "--set",
            "m_a=0",
        ],
        &d,
    );
    assert!(!o.status.success());
    // An unknown plot format: refused up front.
    let o2 = rotor(
        &[
            "campbell", "--points", "5", "--csv", "keep.csv", "--plot", "keep.bmp",
        ],
        &d,
    );
    assert!(
        !o2.status.success() && stderr(&o2).contains("--plot keep.bmp"),
        "{}",
        stderr(&o2)
    );
    // A folder that does not exist.
    let o3 = rotor(
        &[
            "campbell",
            "--points",
            "5",
            "--csv",
            "keep.csv",
            "--plot",
            "no/such/dir.png",
        ],
        &d,
    );
    assert!(
        !o3.status.success() && stderr(&o3).contains("does not exist"),
        "{}",
        stderr(&o3)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("keep.csv")).expect("read"),
        "precious"
    );
    let names: Vec<String> = std::fs::read_dir(&d)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        vec!["keep.csv".to_string()],
        "no stray or temporary files"
    );
}

#[test]
fn instability_json_on_the_jeffcott_rotor() {
    // Rotating damping destabilizes the supercritical Jeffcott rotor: one region
    // from ν_n = 31.83 Hz to the end of the range.
    let d = scratch("instability");
    let v = json(&rotor(
        &[
            "instability",
            "--model",
            "jeffcott",
            "--from",
            "1",
            "--to",
            "60",
            "--step",
            "0.05",
            "--json",
        ],
        &d,
    ));
    let regions = v["regions"].as_array().expect("regions");
    assert_eq!(regions.len(), 1, "{v}");
    let r = &regions[0];
    let nu_n = (4e7f64 / 1000.0).sqrt() / (2.0 * std::f64::consts::PI);
    // The threshold is ν_n to first order in 1/Q (here 1/Q = 0.01).
    assert!(
        (r["from_hz"].as_f64().unwrap() - nu_n).abs() < 1e-5 * nu_n,
        "{r}"
    );
    assert_eq!(r["to_hz"], 60.0);
    assert_eq!(r["kind"], "flutter");
    assert!(v["method"].as_str().unwrap().contains("bisect"));
    let v = json(&rotor(
        &[
            "instability",
            "--model",
            "jeffcott",
            "--from",
            "1",
            "--to",
            "60",
            "--step",
            "0.05",
            "--undamped",
            "--json",
        ],
        &d,
    ));
    assert_eq!(v["regions"].as_array().map(Vec::len), Some(0), "{v}");
}

#[test]
fn a_broken_model_file_is_reported_with_file_line_and_column() {
    let d = scratch("broken");
    std::fs::write(
        d.join("bad.rotor"),
        "param m = 1\ncoord x rate dx\nkinetic T = 0.5*m*dx^2 +\npotential U = 0.5*k*x^2\n",
    )
    .expect("write");
    let o = rotor(&["modes", "--model-file", "bad.rotor", "--spin", "1"], &d);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("bad.rotor:3:") && e.contains("bad.rotor:4:") && e.contains("help"),
        "{e}"
    );
}

#[test]
fn simulate_and_selfcenter_write_their_files() {
    let d = scratch("simulate");
    let o = rotor(
        &[
            "simulate",
            "--model",
            "one-cylinder-tilt",
            "--set",
            "R_H=60",
            "--set",
            "Gamma_NR=2e4",
            "--spin",
            "5",
            "--duration",
            "2",
            "--at",
            "x=0",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["simulate.csv", "simulate.png", "simulate-time.png"] {
        assert!(d.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(d.join("simulate.csv")).expect("csv");
    assert!(
        csv.starts_with("t,dx,dy,R_x',R_y',R_X,R_Y"),
        "{}",
        &csv[..80]
    );
    let o = rotor(
        &[
            "selfcenter",
            "--model",
            "one-cylinder",
            "--set",
            "R_H=60",
            "--from",
            "0.1",
            "--to",
            "10",
            "--points",
            "50",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("L~ = L'^2/L"));
    let sc = std::fs::read_to_string(d.join("selfcenter.csv")).expect("csv");
    assert!(sc.starts_with("nu_s,R_r,closed_form_r"));
    let o = rotor(
        &[
            "simulate",
            "--spin",
            "1",
            "--duration",
            "1",
            "--offset",
            "nope=1",
        ],
        &d,
    );
    assert!(
        !o.status.success() && stderr(&o).contains("theta_a"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn unbalanced_arm_is_reported_as_unstable_not_as_a_solver_failure() {
    // dL past its maximum 2(K L_a² + (K_i + K_o) l²)/((m_i + m_o) g) ≈ 0.0765 cm:
    // the differential mode's net stiffness is negative at rest.
    let d = scratch("unbalanced");
    let v = json(&rotor(
        &[
            "modes", "--model", "ggg-tilt", "--spin", "0", "--set", "dL=0.1", "--json",
        ],
        &d,
    ));
    assert_eq!(v["stable"], false);
    assert_eq!(v["instability"], "divergence");
    let v = json(&rotor(
        &[
            "modes", "--model", "ggg-tilt", "--spin", "0", "--set", "dL=0.05", "--json",
        ],
        &d,
    ));
    assert_eq!(v["stable"], true);
    assert_eq!(v["instability"], serde_json::Value::Null);
}
