//! Running the `rotor` binary from the tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run `rotor ARGS` in `dir`.
pub fn rotor(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run rotor")
}

/// A fresh, empty folder `cli-NAME` in the tests' scratch space.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// A run's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A run that failed, saying `text` on stderr.
pub fn fails_saying(o: &Output, text: &str) {
    assert!(
        !o.status.success(),
        "succeeded; expected an error saying {text:?}"
    );
    assert!(
        stderr(o).contains(text),
        "expected {text:?} in: {}",
        stderr(o)
    );
}

/// A successful run's stdout as text.
pub fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A successful run's stdout as JSON.
pub fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("valid JSON")
}
