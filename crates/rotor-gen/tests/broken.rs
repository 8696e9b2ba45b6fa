//! Snapshot tests of the diagnostics for a corpus of deliberately broken
//! model files (`tests/broken/NAME.rotor` → `tests/broken/NAME.stderr`).
//!
//! Every file starts with a `#` comment saying what is broken and a line
//! `# expect: E0101, E0201` listing exactly the diagnostic codes the file
//! must produce (in any order, each at least once). The rendered diagnostics
//! are compared with the `.stderr` snapshot; run with `BLESS=1` to rewrite
//! the snapshots after reviewing the change.

use std::collections::BTreeSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/broken")
}

fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("tests/broken exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "rotor"))
        .collect();
    files.sort();
    files
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

/// Read a model file exactly as `rotor_gen::compile_file` does.
fn read_source(p: &Path) -> String {
    String::from_utf8_lossy(&std::fs::read(p).expect("readable model")).into_owned()
}

/// Compile with the machine-independent display name, asserting no panic.
fn render(p: &Path) -> Result<(rotor_gen::ModelError, String), String> {
    let name = stem(p);
    let display = format!("tests/broken/{name}.rotor");
    let source = read_source(p);
    let result = catch_unwind(AssertUnwindSafe(|| {
        rotor_gen::compile_str(&name, &display, &source)
    }));
    match result {
        Err(_) => Err(format!("{name}: compile_str panicked")),
        Ok(Ok(_)) => Err(format!("{name}: compiled without errors")),
        Ok(Err(e)) => match catch_unwind(AssertUnwindSafe(|| e.render())) {
            Ok(text) => Ok((e, text)),
            Err(_) => Err(format!("{name}: render() panicked")),
        },
    }
}

/// The codes listed on the file's `# expect:` line. The one empty file of
/// the corpus (zero bytes, so no room for a comment) expects "no coordinates".
fn expected_codes(source: &str) -> Option<BTreeSet<String>> {
    if source.is_empty() {
        return Some(BTreeSet::from(["E0108".to_string()]));
    }
    source.lines().find_map(|l| {
        l.strip_prefix("# expect:").map(|rest| {
            rest.split(|c: char| c == ',' || c.is_whitespace())
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect()
        })
    })
}

/// A line diff (longest common subsequence) in the `-expected`/`+actual` style.
fn diff(expected: &str, actual: &str) -> String {
    let a: Vec<&str> = expected.lines().collect();
    let b: Vec<&str> = actual.lines().collect();
    let mut lcs = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for i in (0..a.len()).rev() {
        for j in (0..b.len()).rev() {
            lcs[i][j] = if a[i] == b[j] {
                lcs[i + 1][j + 1] + 1
            } else {
                lcs[i + 1][j].max(lcs[i][j + 1])
            };
        }
    }
    let mut out = String::new();
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if i < a.len() && j < b.len() && a[i] == b[j] {
            out.push_str(&format!("  {}\n", a[i]));
            i += 1;
            j += 1;
        } else if j < b.len() && (i == a.len() || lcs[i][j + 1] >= lcs[i + 1][j]) {
            out.push_str(&format!("+ {}\n", b[j]));
            j += 1;
        } else {
            out.push_str(&format!("- {}\n", a[i]));
            i += 1;
        }
    }
    out
}

/// Lines like `┌─ tests/broken/NAME.rotor:12:5`.
fn location_lines<'a>(text: &'a str, display: &str) -> Vec<&'a str> {
    text.lines()
        .filter(|l| {
            let l = l.trim_start();
            let Some(rest) = l
                .strip_prefix("┌─ ")
                .or_else(|| l.strip_prefix("--> "))
                .and_then(|r| r.strip_prefix(display))
                .and_then(|r| r.strip_prefix(':'))
            else {
                return false;
            };
            let mut parts = rest.split(':');
            let line = parts.next().and_then(|s| s.parse::<usize>().ok());
            let col = parts.next().and_then(|s| s.parse::<usize>().ok());
            line.is_some() && col.is_some() && parts.next().is_none()
        })
        .collect()
}

#[test]
fn corpus_is_large_and_documented() {
    let files = corpus();
    assert!(
        files.len() >= 35,
        "only {} broken models in tests/broken",
        files.len()
    );
    for f in &files {
        let src = read_source(f);
        assert!(
            src.is_empty() || src.starts_with('#'),
            "{} must start with a `#` comment saying what is broken",
            stem(f)
        );
        assert!(
            expected_codes(&src).is_some_and(|c| !c.is_empty()),
            "{} has no `# expect: CODES` line",
            stem(f)
        );
    }
}

#[test]
fn snapshots() {
    let bless = std::env::var_os("BLESS").is_some_and(|v| v == "1");
    let mut failures = Vec::new();
    for f in corpus() {
        let name = stem(&f);
        let display = format!("tests/broken/{name}.rotor");
        let (err, text) = match render(&f) {
            Ok(r) => r,
            Err(msg) => {
                failures.push(msg);
                continue;
            }
        };
        // Shape of every report: each diagnostic has a location with
        // line:column and a help line; the summary line closes it.
        let n = err.diags.len();
        let locs = location_lines(&text, &display);
        if locs.len() < n {
            failures.push(format!(
                "{name}: {n} diagnostics but {} location lines `┌─ {display}:LINE:COL`",
                locs.len()
            ));
        }
        let helps = text.lines().filter(|l| l.contains("= help: ")).count();
        if helps < n {
            failures.push(format!("{name}: {n} diagnostics but {helps} help lines"));
        }
        let summary = format!("{n} error{} in {display}", if n == 1 { "" } else { "s" });
        if text.lines().last() != Some(summary.as_str()) {
            failures.push(format!("{name}: last line is not `{summary}`"));
        }
        let len = err.source.len();
        for d in &err.diags {
            let spans = std::iter::once(d.primary.0).chain(d.secondary.iter().map(|s| s.0));
            for s in spans {
                if s.start > s.end || s.end > len {
                    failures.push(format!("{name}: span {s:?} outside 0..{len} ({})", d.code));
                }
            }
        }
        // Codes: exactly the expected set.
        let src = read_source(&f);
        let want = expected_codes(&src).unwrap_or_default();
        let got: BTreeSet<String> = err.diags.iter().map(|d| d.code.to_string()).collect();
        if want != got {
            failures.push(format!(
                "{name}: expected codes {want:?}, got {got:?}\n{text}"
            ));
        }
        // Snapshot.
        let snap = f.with_extension("stderr");
        let old = std::fs::read_to_string(&snap).unwrap_or_default();
        if old != text {
            if bless {
                std::fs::write(&snap, &text).expect("write snapshot");
            } else {
                failures.push(format!(
                    "{name}: diagnostics differ from {name}.stderr (- snapshot, + now; re-bless with BLESS=1):\n{}",
                    diff(&old, &text)
                ));
            }
        }
    }
    // Snapshots without a model are leftovers of renamed files.
    for e in std::fs::read_dir(corpus_dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "stderr") && !p.with_extension("rotor").exists() {
            failures.push(format!("{}: snapshot without a model file", p.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} problems:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

/// One file with several independent mistakes: all of them are reported in
/// one run, each at its own line.
#[test]
fn multiple_errors_are_all_reported() {
    let f = corpus_dir().join("multiple_errors.rotor");
    let (err, text) = render(&f).unwrap();
    let want = [
        ("E0014", "unknown statement `parm`"),
        ("E0010", "expected an expression"),
        ("E0101", "unknown name `Lhatt`"),
        ("E0301", "unknown function `sinn`"),
        ("E0204", "cannot apply `*` to a vector and a vector"),
        ("E0106", "`T` is declared twice"),
    ];
    for (code, msg) in want {
        assert!(
            err.diags
                .iter()
                .any(|d| d.code == code && d.message.contains(msg)),
            "missing {code} `{msg}` in:\n{text}"
        );
    }
    let lines: BTreeSet<usize> = err
        .diags
        .iter()
        .map(|d| err.line_col(d.primary.0.start).0)
        .collect();
    assert_eq!(
        lines.len(),
        err.diags.len(),
        "one diagnostic per broken line:\n{text}"
    );
    assert!(text.ends_with(&format!(
        "{} errors in tests/broken/multiple_errors.rotor\n",
        want.len()
    )));
}

/// The binary file goes through the same lossy decoding as `compile_file`,
/// and `compile_file` itself agrees with the snapshot path.
#[test]
fn binary_garbage_through_compile_file() {
    let f = corpus_dir().join("binary_garbage.rotor");
    let bytes = std::fs::read(&f).unwrap();
    assert!(bytes.contains(&0), "the garbage file must contain NUL");
    assert!(
        std::str::from_utf8(&bytes).is_err(),
        "the garbage file must be invalid UTF-8"
    );
    let r = catch_unwind(|| rotor_gen::compile_file(&f));
    let err = r.expect("no panic").expect_err("garbage does not compile");
    let (snap_err, _) = render(&f).unwrap();
    assert_eq!(err.diags, snap_err.diags);
}

/// The base of the corpus compiles: every broken file is broken only by
/// what its comment says.
#[test]
fn base_model_compiles() {
    let src = std::fs::read_to_string(corpus_dir().join("base.rotor.txt")).unwrap();
    if let Err(e) = rotor_gen::compile_str("base", "base.rotor.txt", &src) {
        panic!("{}", e.render());
    }
}
