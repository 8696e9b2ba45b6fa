//! A crate outside the workspace (tests/fixtures/downstream) generates its
//! own model with rotor-gen's builder from its build.rs, links rotor-sim,
//! builds and runs.

use std::path::{Path, PathBuf};
use std::process::Command;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read fixture") {
        let e = e.expect("entry");
        let dst = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).expect("copy");
        }
    }
}

#[test]
fn downstream_crate_generates_its_model_and_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let work = root.join("target/downstream-fixture");
    let _ = std::fs::remove_dir_all(&work);
    copy_dir(&root.join("tests/fixtures/downstream"), &work);
    let manifest = std::fs::read_to_string(work.join("Cargo.toml.in")).expect("manifest template");
    std::fs::write(
        work.join("Cargo.toml"),
        manifest.replace("@ROOT@", &root.display().to_string()),
    )
    .expect("manifest");
    // Same dependency versions as the workspace, and no network needed.
    std::fs::copy(root.join("Cargo.lock"), work.join("Cargo.lock")).expect("lock file");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["run", "--quiet", "--offline"])
        .current_dir(&work)
        .env("CARGO_TARGET_DIR", root.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("run cargo");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "downstream crate failed:\n{stdout}\n{stderr}"
    );
    assert!(
        stdout.contains("model=pendulum") && stdout.contains("AGREE"),
        "{stdout}"
    );

    // A broken model fails the build with every error, leaves the last good
    // generated file as it was, and gives the same diagnostics as `rotor check`.
    let generated = find_generated(&root.join("target/debug/build"));
    let good = std::fs::read_to_string(&generated).expect("generated file");
    let model = work.join("models/pendulum.rotor");
    let original = std::fs::read_to_string(&model).expect("model");
    let broken = original.replace(
        "potential U = m*g*dot(R, Z)",
        "potential U = m*gg*dot(R, Z)\nlet junk = 2 +",
    );
    assert_ne!(broken, original);
    std::fs::write(&model, &broken).expect("break the model");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(&cargo)
        .args(["build", "--quiet", "--offline"])
        .current_dir(&work)
        .env("CARGO_TARGET_DIR", root.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("run cargo");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "the broken model must fail the build"
    );
    assert!(stderr.contains("models/pendulum.rotor:"), "{stderr}");
    let check = Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(["check", "models/pendulum.rotor"])
        .current_dir(&work)
        .output()
        .expect("rotor check");
    let check_err = String::from_utf8_lossy(&check.stderr);
    assert!(!check.status.success());
    let diag_lines: Vec<&str> = check_err
        .lines()
        .filter(|l| l.contains("error[") || l.contains("┌─") || l.contains("= help"))
        .collect();
    assert!(
        diag_lines.len() >= 6,
        "two errors, each with location and help: {check_err}"
    );
    for l in &diag_lines {
        assert!(
            stderr.contains(l.trim_start_matches("error: ")),
            "build output lacks `{l}`:\n{stderr}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(&generated).expect("generated file"),
        good,
        "generated file untouched"
    );
    // Fixed again: it rebuilds cleanly and runs.
    std::fs::write(&model, &original).expect("restore");
    let out = Command::new(&cargo)
        .args(["run", "--quiet", "--offline"])
        .current_dir(&work)
        .env("CARGO_TARGET_DIR", root.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("run cargo");
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("AGREE"));
}

/// The fixture's generated pendulum model in its build-script output folder.
fn find_generated(build: &std::path::Path) -> PathBuf {
    let mut found: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(build)
        .expect("build dir")
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("downstream-fixture-")
        })
        .map(|e| e.path().join("out/rotor_models/pendulum.rs"))
        .filter(|p| p.exists())
        .filter_map(|p| {
            std::fs::metadata(&p)
                .and_then(|m| m.modified())
                .ok()
                .map(|t| (t, p))
        })
        .collect();
    found.sort();
    found.pop().expect("generated pendulum.rs").1
}
