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

/// Run `rotor BASE EXTRA` in `dir`: a common invocation with more options.
pub fn rotor_with(base: &[&str], extra: &[&str], dir: &Path) -> Output {
    let args: Vec<&str> = base.iter().chain(extra).copied().collect();
    rotor(&args, dir)
}

/// `rotor response` of the GGG tilt model's `dR_io` to `a_x` at 2 Hz (the
/// frequencies and outputs to be added).
pub const RESPONSE: [&str; 9] = [
    "response", "--model", "ggg-tilt", "--spin", "2", "--input", "a_x", "--output", "dR_io",
];

/// `rotor cmrr` of the GGG tilt model's `dR_io` for `a_x` against `d_x`
/// (the spins to be added).
pub const CMRR: [&str; 9] = [
    "cmrr",
    "--model",
    "ggg-tilt",
    "--common",
    "a_x",
    "--differential",
    "d_x",
    "--output",
    "dR_io",
];

/// `rotor noise` of the GGG tilt model's `dR_io` at 2 Hz (the frequencies
/// to be added).
pub const NOISE: [&str; 7] = [
    "noise", "--model", "ggg-tilt", "--spin", "2", "--output", "dR_io",
];

/// A run that succeeded (else its stderr is the failure).
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// A file's text.
pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// The names in a folder, sorted.
pub fn names_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The keys of a JSON object, sorted.
pub fn keys(v: &serde_json::Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
    k.sort();
    k
}

/// A CSV file the CLI wrote, as text: the header's names and each data
/// row's fields (a scan's `#` comment lines are skipped).
pub struct Csv {
    /// The header's names.
    pub header: Vec<String>,
    /// The data rows, each a list of fields.
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    /// The CSV file at `path`.
    pub fn read(path: &Path) -> Csv {
        Csv::parse(&read(path))
    }

    /// The CSV text `text`.
    pub fn parse(text: &str) -> Csv {
        let fields = |l: &str| -> Vec<String> { l.split(',').map(String::from).collect() };
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let header = fields(lines.next().expect("a header line"));
        Csv {
            header,
            rows: lines.map(fields).collect(),
        }
    }

    /// The position of the column `name`.
    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// Every column by its name, as text.
    pub fn columns(&self) -> std::collections::HashMap<String, Vec<String>> {
        self.header
            .iter()
            .enumerate()
            .map(|(k, h)| (h.clone(), self.rows.iter().map(|r| r[k].clone()).collect()))
            .collect()
    }

    /// The column `name`, each field a number.
    pub fn values(&self, name: &str) -> Vec<f64> {
        let k = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                r[k].parse()
                    .unwrap_or_else(|_| panic!("{name}: {} is not a number", r[k]))
            })
            .collect()
    }

    /// Every row, each field a number.
    pub fn numbers(&self) -> Vec<Vec<f64>> {
        self.rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|x| x.parse().unwrap_or_else(|_| panic!("{x}: not a number")))
                    .collect()
            })
            .collect()
    }
}
