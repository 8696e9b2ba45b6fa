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
}
