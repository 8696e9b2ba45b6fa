//! The `rotor` binary end to end: machine-readable outputs, errors that name
//! the option and what is valid, and no partial or clobbered files.

mod common;

use common::cli::{Csv, fails_saying, json, names_in, read, rotor, scratch, stderr, stdout};
use std::path::Path;
use std::process::Command;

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
        let (whirl, weight) = (
            m["whirl"].as_str().unwrap(),
            m["nr_weight"].as_f64().unwrap(),
        );
        assert!((0.0..=1.0).contains(&weight), "{m}");
        assert_eq!(whirl == "image", weight < 1e-3, "{m}");
        assert!(["forward", "backward", "static", "image"].contains(&whirl));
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
        (
            &["--set", "m_i=-10000"],
            &["m_i", "valid range", "(0, inf)"],
        ),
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
    assert_eq!(v["params"]["Q"], serde_json::Value::Null);
    assert_eq!(v["nonfinite"]["Q"], "inf");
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
    // ν_s = 0 is singular in the paper's polar angles: the sweep starts at
    // the next spin, saying so in one line, with no warning.
    let e = stderr(&o);
    assert!(
        e.contains("note: ν_s = 0 Hz is singular")
            && e.contains("0.1 Hz")
            && !e.contains("warning"),
        "{e}"
    );
    let csv = Csv::read(&d.join("c.csv"));
    let header: Vec<&str> = csv.header.iter().map(String::as_str).collect();
    assert_eq!(header.len(), 37);
    assert_eq!(
        (header[0], header[1], header[12], header[13], header[24]),
        ("nu_s", "nu_1", "nu_12", "re_1", "re_12")
    );
    assert_eq!((header[25], header[36]), ("w_1", "w_12"));
    assert_eq!(csv.rows.len(), 30);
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
    // Shaft damping alone: the threshold is ν_n exactly.
    assert!(
        (r["from_hz"].as_f64().unwrap() - nu_n).abs() < 1e-9 * nu_n,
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
    // Each diagnostic says `error[E…]` once, with no `error: ` before it.
    assert!(
        e.starts_with("error[") && !e.contains("error: error"),
        "{e}"
    );
    let o = rotor(&["check", "bad.rotor"], &d);
    assert!(
        !o.status.success() && stderr(&o).starts_with("error["),
        "{}",
        stderr(&o)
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
fn a_root_outside_the_models_chart_is_an_error() {
    // A 1e5 km offset pulls Newton's method to a root of ggg's equations
    // where every polar angle is wound by about 1592 turns (θ ≈ 1.0e4 rad):
    // ggg declares its angles in [-pi, pi], so that root is refused.
    let d = scratch("far-root");
    let args = [
        "modes", "--model", "ggg", "--spin", "1", "--set", "eps=1e10",
    ];
    let o = rotor(&args, &d);
    assert!(!o.status.success());
    let e = stderr(&o);
    for w in [
        "theta_a = 1.000126",
        "e4",
        "outside the range [-3.14159",
        "far root",
    ] {
        assert!(e.contains(w), "{e}");
    }
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let o = rotor(&with_json, &d);
    assert!(!o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a JSON error");
    assert!(v["error"].as_str().unwrap().contains("theta_a"), "{v}");
    // Every spin of a sweep fails the same way: the sweep fails.
    let o = rotor(
        &[
            "campbell", "--model", "ggg", "--set", "eps=1e10", "--points", "5", "--plot", "none",
            "--csv", "c.csv",
        ],
        &d,
    );
    assert!(!o.status.success() && stderr(&o).contains("outside the range"));
    assert!(!d.join("c.csv").exists());
    // A translation declares no range: the Jeffcott rotor's root at the
    // same offset is a point of its chart (x ≈ 1e7 cm at 1 Hz).
    let v = json(&rotor(
        &[
            "modes", "--model", "jeffcott", "--spin", "1", "--set", "eps=1e10", "--json",
        ],
        &d,
    ));
    assert!(v["equilibrium"][0].as_f64().unwrap() > 1e6, "{v}");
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

fn no_temporary_files(d: &Path) {
    let tmp: Vec<String> = names_in(d)
        .into_iter()
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
}

#[test]
fn special_files_are_refused_symlinks_followed_and_permissions_kept() {
    use std::os::unix::fs::{FileTypeExt, PermissionsExt};
    let d = scratch("special");
    let fast = [
        "campbell", "--model", "jeffcott", "--from", "1", "--to", "60",
    ];
    let run = |extra: &[&str]| {
        let mut args = fast.to_vec();
        args.extend_from_slice(&["--points", "5"]);
        args.extend_from_slice(extra);
        rotor(&args, &d)
    };
    // A FIFO, and (as root) a character device: refused, left as they are.
    assert!(
        Command::new("mkfifo")
            .arg(d.join("fifo.csv"))
            .status()
            .expect("mkfifo")
            .success()
    );
    let o = run(&["--csv", "fifo.csv", "--plot", "none"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--csv fifo.csv") && stderr(&o).contains("FIFO"),
        "{}",
        stderr(&o)
    );
    let meta = std::fs::symlink_metadata(d.join("fifo.csv")).expect("fifo");
    assert!(meta.file_type().is_fifo());
    let made_device = Command::new("mknod")
        .arg(d.join("null.csv"))
        .args(["c", "1", "3"])
        .status()
        .is_ok_and(|s| s.success());
    if made_device {
        let o = run(&["--csv", "null.csv", "--plot", "none"]);
        assert!(
            !o.status.success() && stderr(&o).contains("character device"),
            "{}",
            stderr(&o)
        );
        let meta = std::fs::symlink_metadata(d.join("null.csv")).expect("device");
        assert!(meta.file_type().is_char_device());
        std::fs::remove_file(d.join("null.csv")).expect("rm");
    }
    // A symbolic link: its target is replaced, the link stays a link.
    std::fs::create_dir(d.join("real")).expect("dir");
    std::fs::write(d.join("real/target.csv"), "old").expect("write");
    std::os::unix::fs::symlink("real/target.csv", d.join("link.csv")).expect("symlink");
    // A dangling one: its target is created.
    std::os::unix::fs::symlink("real/new.png", d.join("dangling.png")).expect("symlink");
    let o = run(&["--csv", "link.csv", "--plot", "dangling.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(d.join("link.csv"))
            .expect("link")
            .file_type()
            .is_symlink()
    );
    let csv = std::fs::read_to_string(d.join("real/target.csv")).expect("target");
    assert!(csv.starts_with("nu_s,"), "{csv}");
    let png = std::fs::read(d.join("real/new.png")).expect("png");
    assert_eq!(&png[..4], b"\x89PNG");
    // Permissions of a replaced file are kept.
    std::fs::write(d.join("private.csv"), "old").expect("write");
    std::fs::set_permissions(
        d.join("private.csv"),
        std::fs::Permissions::from_mode(0o600),
    )
    .expect("chmod");
    let o = run(&["--csv", "private.csv", "--plot", "none"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let meta = std::fs::metadata(d.join("private.csv")).expect("meta");
    assert_eq!(meta.permissions().mode() & 0o777, 0o600);
    assert!(
        std::fs::read_to_string(d.join("private.csv"))
            .expect("read")
            .starts_with("nu_s")
    );
    // A read-only file is not replaced (as `cp` would not), even by root.
    std::fs::write(d.join("frozen.csv"), "old").expect("write");
    std::fs::set_permissions(d.join("frozen.csv"), std::fs::Permissions::from_mode(0o444))
        .expect("chmod");
    let o = run(&["--csv", "frozen.csv", "--plot", "none"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--csv frozen.csv: is read-only"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("frozen.csv")).expect("read"),
        "old"
    );
    no_temporary_files(&d);
    no_temporary_files(&d.join("real"));
}

#[test]
fn a_failed_run_replaces_none_of_its_outputs() {
    let d = scratch("allornone");
    std::fs::create_dir(d.join("isdir.csv")).expect("dir");
    let keep = |name: &str| std::fs::write(d.join(name), "precious").expect("write");
    let runs: [&[&str]; 3] = [
        &[
            "campbell",
            "--model",
            "jeffcott",
            "--from",
            "1",
            "--to",
            "60",
            "--points",
            "5",
            "--csv",
            "isdir.csv",
            "--plot",
            "keep.png",
        ],
        &[
            "selfcenter",
            "--model",
            "one-cylinder",
            "--from",
            "0.1",
            "--to",
            "10",
            "--points",
            "5",
            "--csv",
            "isdir.csv",
            "--plot",
            "keep.png",
        ],
        &[
            "simulate",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--duration",
            "0.1",
            "--csv",
            "isdir.csv",
            "--plot",
            "keep.png",
        ],
    ];
    for args in runs {
        keep("keep.png");
        keep("keep-time.png");
        let o = rotor(args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(
            stderr(&o).contains("--csv isdir.csv") && stderr(&o).contains("directory"),
            "{args:?}: {}",
            stderr(&o)
        );
        for f in ["keep.png", "keep-time.png"] {
            assert_eq!(
                std::fs::read_to_string(d.join(f)).expect("read"),
                "precious",
                "{args:?} replaced {f}"
            );
        }
        no_temporary_files(&d);
    }
}

#[test]
fn outputs_that_name_the_same_file_are_refused() {
    let d = scratch("collide");
    std::fs::create_dir(d.join("sub")).expect("dir");
    std::os::unix::fs::symlink("x.svg", d.join("alias.svg")).expect("symlink");
    let cases: [&[&str]; 4] = [
        &["campbell", "--csv", "same.png", "--plot", "same.png"],
        &["campbell", "--csv", "x.svg", "--plot", "sub/../x.svg"],
        &["campbell", "--csv", "alias.svg", "--plot", "x.svg"],
        &[
            "simulate",
            "--spin",
            "1",
            "--duration",
            "1",
            "--csv",
            "o-time.svg",
            "--plot",
            "o.svg",
        ],
    ];
    for args in cases {
        let o = rotor(args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(
            stderr(&o).contains("the same file"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    assert_eq!(names_in(&d), ["alias.svg", "sub"]);
}

#[test]
fn termination_signals_remove_the_temporary_files() {
    // A long time response: its CSV is staged while the plots are drawn.
    let d = scratch("signals");
    for sig in ["TERM", "INT", "HUP"] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rotor"))
            .args([
                "simulate",
                "--model",
                "jeffcott",
                "--spin",
                "1",
                "--duration",
                "200",
                "--dt",
                "1e-4",
            ])
            .current_dir(&d)
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        let t0 = std::time::Instant::now();
        let mut seen = false;
        while t0.elapsed() < std::time::Duration::from_secs(120) {
            if names_in(&d).iter().any(|n| n.contains(".tmp")) {
                seen = true;
                break;
            }
            if child.try_wait().expect("wait").is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert!(seen, "no temporary file appeared");
        let pid = child.id().to_string();
        assert!(
            Command::new("kill")
                .args([&format!("-{sig}"), &pid])
                .status()
                .expect("kill")
                .success()
        );
        let status = child.wait().expect("wait");
        let want = match sig {
            "INT" => 130,
            "TERM" => 143,
            _ => 129,
        };
        assert_eq!(status.code(), Some(want), "SIG{sig}: {status:?}");
        no_temporary_files(&d);
        assert!(names_in(&d).is_empty(), "{:?}", names_in(&d));
    }
}

#[test]
fn sweep_sizes_and_ranges_are_checked_before_any_work() {
    let d = scratch("limits");
    let o = rotor(&["campbell", "--points", "10000000"], &d);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("--points 10000000") && e.contains("at most 100000 "),
        "{e}"
    );
    // A range whose width overflows: an error naming the options, no panic.
    for cmd in ["campbell", "selfcenter"] {
        let o = rotor(
            &[
                cmd,
                "--model",
                "ggg-tilt",
                "--from=-1e308",
                "--to",
                "1e308",
                "--points",
                "5",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(1), "{cmd}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--from -1e308 --to 1e308"),
            "{}",
            stderr(&o)
        );
    }
    let o = rotor(
        &[
            "instability",
            "--model",
            "ggg-tilt",
            "--from=-1e308",
            "--to",
            "1e308",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--from -1e308 --to 1e308"),
        "{}",
        stderr(&o)
    );
    for (opt, v) in [("--from", "inf"), ("--to", "nan")] {
        let o = rotor(&["campbell", opt, v], &d);
        assert!(!o.status.success());
        let e = stderr(&o).to_lowercase();
        assert!(e.contains(&format!("{opt} {v}")), "{e}");
    }
    assert!(names_in(&d).is_empty(), "{:?}", names_in(&d));
}

#[test]
fn negative_numbers_are_values() {
    let d = scratch("negative");
    let v = json(&rotor(
        &["modes", "--model", "ggg-tilt", "--spin", "-1", "--json"],
        &d,
    ));
    assert_eq!(v["spin_hz"], -1.0);
    // The counter-rotating spin gives the mirrored frequencies.
    let w = json(&rotor(
        &["modes", "--model", "ggg-tilt", "--spin", "1", "--json"],
        &d,
    ));
    let freqs = |v: &serde_json::Value| {
        let mut f: Vec<f64> = v["modes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["freq_hz"].as_f64().unwrap().abs())
            .collect();
        f.sort_by(f64::total_cmp);
        f
    };
    for (a, b) in freqs(&v).iter().zip(freqs(&w)) {
        assert!((a - b).abs() < 1e-9 * b.max(1.0), "{a} vs {b}");
    }
    let o = rotor(
        &["instability", "--from", "-1", "--to", "1", "--step", "-1"],
        &d,
    );
    assert!(
        !o.status.success() && stderr(&o).contains("--step -1"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn numbers_beyond_an_f64_are_errors_both_ways() {
    // 1e400 would be read as inf and 1e-400 as 0: both are refused, naming
    // the option and the value, for plain options and for --set alike.
    let d = scratch("f64-range");
    for (args, want) in [
        (vec!["modes", "--spin", "1e-400"], "too small"),
        (vec!["modes", "--spin", "1e400"], "too large"),
        (
            vec!["campbell", "--to=-1e-400", "--plot", "none"],
            "too small",
        ),
        (
            vec!["modes", "--spin", "1", "--set", "eps=1e-400"],
            "too small",
        ),
        (
            vec!["modes", "--spin", "1", "--set", "eps=1e400"],
            "too large",
        ),
    ] {
        let o = rotor(&args, &d);
        let e = stderr(&o);
        assert!(!o.status.success(), "{args:?}");
        let value = args
            .iter()
            .find(|a| a.contains("e400") || a.contains("e-400"))
            .unwrap();
        let value = value.rsplit(['=', ' ']).next().unwrap();
        assert!(e.contains(want) && e.contains(value), "{args:?}: {e}");
    }
    // The smallest subnormal is still a number.
    let o = rotor(
        &[
            "modes",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--set",
            "eps=5e-324",
            "--json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!d.join("campbell.csv").exists());
}

#[test]
fn a_sweep_where_every_point_fails_is_an_error_and_some_failing_is_said() {
    let d = scratch("failures");
    // eps = 1e308: the centrifugal forces overflow, no equilibrium anywhere
    // above rest.
    let o = rotor(
        &[
            "instability",
            "--model",
            "ggg-tilt",
            "--from",
            "1",
            "--to",
            "2",
            "--step",
            "0.5",
            "--set",
            "eps=1e308",
        ],
        &d,
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("every spin failed"), "{}", stderr(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("region"));
    for cmd in ["campbell", "selfcenter"] {
        let o = rotor(
            &[
                cmd,
                "--model",
                "ggg-tilt",
                "--from",
                "0.5",
                "--to",
                "2",
                "--points",
                "5",
                "--set",
                "eps=1e308",
            ],
            &d,
        );
        assert!(!o.status.success(), "{cmd}");
        assert!(
            stderr(&o).contains("every spin failed (5 of 5)"),
            "{}",
            stderr(&o)
        );
    }
    assert!(names_in(&d).is_empty(), "{:?}", names_in(&d));
    // One bad spin in the middle (a model whose inertia vanishes at 1 Hz):
    // said on stderr, a NaN row in the CSV; --strict fails.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/massless-at-1hz.rotor");
    let model = model.to_str().expect("UTF-8 path");
    let args = [
        "campbell",
        "--model-file",
        model,
        "--from",
        "0.5",
        "--to",
        "1.5",
        "--points",
        "5",
        "--plot",
        "none",
    ];
    let o = rotor(&args, &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("1 spin(s) failed") && e.contains("ν_s = 1 Hz: singular mass"),
        "{e}"
    );
    let csv = std::fs::read_to_string(d.join("campbell.csv")).expect("csv");
    assert_eq!(
        csv.lines().nth(3),
        Some("1,NaN,NaN,NaN,NaN,NaN,NaN"),
        "{csv}"
    );
    std::fs::remove_file(d.join("campbell.csv")).expect("rm");
    let mut strict = args.to_vec();
    strict.push("--strict");
    let o = rotor(&strict, &d);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--strict"), "{}", stderr(&o));
    assert!(names_in(&d).is_empty(), "{:?}", names_in(&d));
}

#[test]
fn a_failed_json_run_prints_a_json_error() {
    let d = scratch("jsonerr");
    let cases: [&[&str]; 3] = [
        &["modes", "--spin", "1", "--set", "q=1", "--json"],
        &[
            "instability",
            "--model",
            "ggg-tilt",
            "--from",
            "1",
            "--to",
            "2",
            "--step",
            "0.5",
            "--set",
            "g=inf",
            "--json",
        ],
        &["matrices", "--spin", "x", "--json"],
    ];
    for args in cases {
        let o = rotor(args, &d);
        assert!(!o.status.success(), "{args:?}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
        let msg = v["error"].as_str().expect("error string");
        assert!(!msg.is_empty() && stderr(&o).contains(msg.lines().next().unwrap()));
    }
}

#[test]
fn csv_numbers_are_short_and_read_back_exactly() {
    let d = scratch("csvnum");
    let (from, to, n) = (0.3f64, 7.1f64, 41usize);
    let o = rotor(
        &[
            "campbell", "--model", "ggg-tilt", "--from", "0.3", "--to", "7.1", "--points", "41",
            "--plot", "none",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = read(&d.join("campbell.csv"));
    for (k, fields) in Csv::parse(&text).rows.iter().enumerate() {
        // The spins, computed here the way the sweep does, bit for bit.
        let nu: f64 = fields[0].parse().expect("number");
        let want = from + (to - from) * k as f64 / (n - 1) as f64;
        assert_eq!(nu.to_bits(), want.to_bits(), "{} vs {want}", fields[0]);
        for f in fields {
            let v: f64 = f.parse().expect("number");
            let (plain, sci) = (format!("{v}"), format!("{v:e}"));
            assert!(f.len() <= plain.len().min(sci.len()), "{f}");
            assert!(*f == plain || *f == sci, "{f}: neither {plain} nor {sci}");
        }
    }
    // Tiny growth rates carry an exponent instead of 16 leading zeros.
    assert!(!text.contains("0.0000000"), "{}", &text[..400]);
}

#[test]
fn plot_none_writes_only_the_csv() {
    let d = scratch("plotnone");
    let o = rotor(
        &[
            "campbell", "--model", "jeffcott", "--from", "1", "--to", "60", "--points", "5",
            "--plot", "none",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = rotor(
        &[
            "simulate",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--duration",
            "0.1",
            "--plot",
            "none",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names_in(&d), ["campbell.csv", "simulate.csv"]);
}

#[test]
fn models_lists_each_parameter_with_its_range_and_unit() {
    let d = scratch("models");
    let o = rotor(&["models"], &d);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let line = |name: &str| {
        out.lines()
            .find(|l| l.trim_start().starts_with(&format!("{name} ")))
            .unwrap_or_else(|| panic!("no line for {name}: {out}"))
            .to_string()
    };
    assert!(
        line("m_a").contains("= 300") && line("m_a").ends_with(" g"),
        "{}",
        line("m_a")
    );
    assert!(
        line("L_a").contains("cm, half length of the arm"),
        "{}",
        line("L_a")
    );
    assert!(line("k").contains("= 4e7") && line("k").contains("dyne/cm"));
    // Each parameter's valid range, in the model file's notation.
    assert!(
        line("Q").contains("= 510 ") && line("Q").contains(" (0, inf] "),
        "{}",
        line("Q")
    );
    assert!(line("eps").contains("(-inf, inf)"), "{}", line("eps"));
}

#[test]
fn the_readme_first_command_runs_clean() {
    // `cargo run --release -- campbell`: the default sweep says in one line
    // that it starts past the singular ν_s = 0, and warns of nothing.
    let d = scratch("firstrun");
    let o = rotor(&["campbell"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(!e.contains("warning") && !e.contains("error"), "{e}");
    assert_eq!(
        e.lines().filter(|l| l.starts_with("note:")).count(),
        1,
        "{e}"
    );
    let csv = std::fs::read_to_string(d.join("campbell.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 400);
    assert!(!csv.contains("NaN"));
    assert_eq!(names_in(&d), ["campbell.csv", "campbell.png"]);
}

#[test]
fn undamped_never_reports_damping_off_while_a_source_damps() {
    let d = scratch("undamped");
    let base = [
        "instability",
        "--model",
        "jeffcott",
        "--from",
        "0",
        "--to",
        "100",
        "--step",
        "1",
        "--undamped",
    ];
    // The non-rotating damper's coefficient is not named Q or Gamma….
    let mut a = base.to_vec();
    a.extend(["--set", "c_nr=5"]);
    fails_saying(
        &rotor(&a, &d),
        "the damping source(s) F_nr of jeffcott still damp",
    );
    // --set of a parameter --undamped switches is a conflict, not dropped.
    let mut a = base.to_vec();
    a.extend(["--set", "Q=5"]);
    fails_saying(
        &rotor(&a, &d),
        "--undamped sets Q=inf, and --set Q=5 sets it too",
    );
    let o = rotor(&base, &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("0 instability region(s) in 0..100 Hz, damping off (Q=inf)"));
}

#[test]
fn options_that_would_be_ignored_or_meaningless_are_refused() {
    let d = scratch("conflicts");
    let cmrr = ["cmrr", "--model", "ggg-tilt", "--output", "x"];
    let mut a = cmrr.to_vec();
    a.extend(["--common", "d_x", "--differential", "d_x"]);
    fails_saying(
        &rotor(&a, &d),
        "--common d_x --differential d_x: the same input",
    );
    let mut a = cmrr.to_vec();
    a.extend([
        "--common",
        "a_x",
        "--differential",
        "d_x",
        "--spins",
        "1",
        "--from",
        "3",
    ]);
    fails_saying(&rotor(&a, &d), "cannot be used with '--from <HZ>'");
    let o = rotor(&["campbell", "--zoom", "20", "--fmax", "10"], &d);
    fails_saying(&o, "--zoom 20 --fmax 10: the low-frequency panel");
    // Against the default frequency axis too (about 3.4 Hz up to 1 Hz spin).
    let o = rotor(
        &["campbell", "--to", "1", "--zoom", "5", "--plot", "z.png"],
        &d,
    );
    fails_saying(&o, "--zoom 5: the frequency axis reaches only");
    assert!(!d.join("z.png").exists() && !d.join("campbell.csv").exists());
    let sim = [
        "simulate",
        "--model",
        "jeffcott",
        "--spin",
        "5",
        "--duration",
        "1",
        "--plot",
        "none",
        "--csv",
        "s.csv",
    ];
    for (extra, says) in [
        (
            &["--offset", "x=1e-4", "--offset", "x=3e-4"][..],
            "--offset x=3e-4: --offset x=1e-4 gives that start already",
        ),
        (
            &["--offset", "x=1e-4", "--at", "x=2e-4"][..],
            "--at x=2e-4: --offset x=1e-4 gives that start already",
        ),
        (
            &["--dt", "2"][..],
            "--dt 2 --duration 1: the step is longer than the run",
        ),
        (
            &["--inertial-force", "F_x,F_x=1"][..],
            "PX and PY must be two parameters",
        ),
    ] {
        let mut a = sim.to_vec();
        a.extend(extra);
        fails_saying(&rotor(&a, &d), says);
    }
    assert!(!d.join("s.csv").exists());
}
