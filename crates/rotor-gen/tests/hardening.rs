//! Hostile or unusual inputs: special files, floods of errors, byte-order
//! marks and line endings, numbers out of range, terms of the wrong kind,
//! huge operation counts, and the registry a downstream build includes.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;

use rotor_gen::{MAX_ERRORS, compile_str};

const BASE: &str = "model \"m\"\nparam m = 1\nparam k = 2\nspin w\ncoord x rate dx\n\
                    kinetic T = 0.5*m*dx^2\npotential U = 0.5*(k - m*w^2)*x^2\n";

fn with(extra: &str) -> String {
    format!("{BASE}{extra}\n")
}

fn codes(src: &str) -> Vec<&'static str> {
    match compile_str("h", "h.rotor", src) {
        Ok(_) => Vec::new(),
        Err(e) => e.diags.iter().map(|d| d.code).collect(),
    }
}

/// Run `f` on its own thread; fail if it does not return within 20 s.
fn within_20s<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(20))
        .expect("did not return within 20 s")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rotor-gen-hardening-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[cfg(unix)]
#[test]
fn dev_zero_is_refused_unread() {
    let e = within_20s(|| {
        rotor_gen::compile_file(std::path::Path::new("/dev/zero")).expect_err("refused")
    });
    let text = e.render();
    assert!(
        text.contains("a character device, not a regular file"),
        "{text}"
    );
}

#[cfg(unix)]
#[test]
fn a_fifo_without_a_writer_is_refused_without_hanging() {
    let fifo = scratch("pipe.rotor");
    let _ = std::fs::remove_file(&fifo);
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mkfifo unavailable; skipped");
        return;
    }
    let p = fifo.clone();
    let e = within_20s(move || rotor_gen::compile_file(&p).expect_err("refused"));
    assert!(e.render().contains("FIFO"), "{}", e.render());
    let p = fifo.clone();
    let r = within_20s(move || rotor_gen::read_model_file(&p));
    assert!(matches!(r, Err(rotor_gen::ReadError::NotRegular(_))));
    let _ = std::fs::remove_file(&fifo);
}

#[test]
fn directories_and_oversized_files_are_refused() {
    let dir = std::env::temp_dir();
    let e = rotor_gen::compile_file(&dir).expect_err("a directory");
    assert!(e.render().contains("a directory"), "{}", e.render());
    // A sparse file far over the limit: refused by its size, not read.
    let big = scratch("big.rotor");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(8 << 30).unwrap();
    drop(f);
    let p = big.clone();
    let e = within_20s(move || rotor_gen::compile_file(&p).expect_err("too large"));
    assert_eq!(e.diags[0].code, "E0006");
    assert!(e.render().contains("8589934592 bytes"), "{}", e.render());
    let _ = std::fs::remove_file(&big);
}

#[test]
fn a_flood_of_unclosed_brackets_is_capped() {
    let src = with(&format!("potential V = {}x", "(".repeat(10_000)));
    let e = compile_str("h", "h.rotor", &src).expect_err("broken");
    let text = e.render();
    assert!(e.diags.len() <= MAX_ERRORS, "{} diagnostics", e.diags.len());
    assert!(e.truncated);
    assert!(
        text.contains(&format!("aborting after {} errors", e.diags.len())),
        "{}",
        &text[text.len().saturating_sub(500)..]
    );
    assert!(text.len() < 200_000, "{} bytes of diagnostics", text.len());
    // The summary stays the last line.
    assert!(
        text.trim_end()
            .ends_with(&format!("{} errors in h.rotor", e.diags.len()))
    );
}

#[test]
fn floods_of_other_errors_are_capped_and_short() {
    // One unknown name used 10,000 times on one line.
    let src = with(&format!(
        "potential V = {}",
        vec!["zz*x"; 10_000].join(" + ")
    ));
    let e = compile_str("h", "h.rotor", &src).expect_err("broken");
    let text = e.render();
    assert_eq!(e.diags.len(), 1);
    assert!(
        text.contains("unknown name `zz` (used 10000 times)"),
        "{text}"
    );
    assert!(text.len() < 10_000, "{} bytes", text.len());
    // 100,000 lines of junk, and a line of 100,000 stray brackets.
    for src in [
        with(&"junk 1 2 3\n".repeat(100_000)),
        with(&format!("let v = x {}", ")".repeat(100_000))),
    ] {
        let e = compile_str("h", "h.rotor", &src).expect_err("broken");
        let text = e.render();
        assert_eq!(e.diags.len(), MAX_ERRORS);
        assert!(e.truncated && text.contains("aborting after 50 errors"));
        assert!(text.len() < 200_000, "{} bytes", text.len());
    }
}

#[test]
fn a_byte_order_mark_is_accepted() {
    let src = format!("\u{feff}{BASE}");
    let m = compile_str("h", "h.rotor", &src).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.meta.title, "m");
}

#[test]
fn cr_only_line_endings_are_named() {
    let src = BASE.replace('\n', "\r");
    let e = compile_str("h", "h.rotor", &src).expect_err("CR only");
    assert_eq!(e.diags.len(), 1);
    assert_eq!(e.diags[0].code, "E0008");
    assert!(e.render().contains("line endings"), "{}", e.render());
    // CR LF is fine.
    assert!(compile_str("h", "h.rotor", &BASE.replace('\n', "\r\n")).is_ok());
}

#[test]
fn numbers_that_underflow_are_out_of_range_like_those_that_overflow() {
    for (num, word) in [
        ("1e400", "too large"),
        ("1e-400", "too small"),
        ("2.5e-999", "too small"),
    ] {
        let e = compile_str("h", "h.rotor", &with(&format!("param a = {num}"))).expect_err(num);
        assert_eq!(e.diags[0].code, "E0004", "{num}");
        assert!(
            e.render().contains(&format!("number `{num}` is {word}")),
            "{}",
            e.render()
        );
    }
    // Zero in any spelling, and subnormal numbers, are numbers.
    for ok in ["0e-400", "0.000", "1e-310", "4.9e-324"] {
        assert_eq!(
            codes(&with(&format!("param a = {ok}"))),
            Vec::<&str>::new(),
            "{ok}"
        );
    }
}

#[test]
fn rates_in_a_potential_are_an_error() {
    let e = compile_str("h", "h.rotor", &with("potential V = 0.5*m*dx^2"))
        .expect_err("rate in potential");
    assert_eq!(e.diags.len(), 1);
    assert_eq!(e.diags[0].code, "E0116");
    assert!(
        e.render().contains("depends on the rate `dx`"),
        "{}",
        e.render()
    );
}

#[test]
fn a_kinetic_term_without_rates_is_a_warning() {
    let m = compile_str("h", "h.rotor", &with("kinetic T2 = 0.5*k*x^2"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.warnings.len(), 1);
    assert_eq!(m.warnings[0].code, "W0001");
    assert!(
        m.warnings_text.contains("warning[W0001]"),
        "{}",
        m.warnings_text
    );
    assert!(
        m.warnings_text.contains("h.rotor:8:14"),
        "{}",
        m.warnings_text
    );
    // No warning for an ordinary model; and an error elsewhere hides warnings.
    assert!(
        compile_str("h", "h.rotor", BASE)
            .unwrap()
            .warnings
            .is_empty()
    );
    let e = compile_str(
        "h",
        "h.rotor",
        &with("kinetic T2 = 0.5*k*x^2\nlet a = nope"),
    )
    .expect_err("unknown name");
    assert_eq!(e.diags.len(), 1);
}

#[test]
fn huge_tree_counts_are_shown_as_such() {
    // Each definition uses the one before twice: 2^80 operations as trees.
    let mut extra = String::from("let a0 = x");
    for k in 1..=80 {
        extra.push_str(&format!("\nlet a{k} = a{0}*a{0} + a{0}", k - 1));
    }
    extra.push_str("\npotential V = 1e-30*a80");
    let m = compile_str("h", "h.rotor", &with(&extra)).unwrap_or_else(|e| panic!("{e}"));
    let shown = m.residual.counts.to_string();
    assert!(!shown.contains("18446744073709551615"), "{shown}");
    assert!(
        shown.starts_with("more than 1.8e19 ops as trees"),
        "{shown}"
    );
}

#[test]
fn the_registry_does_not_make_a_downstream_crate_warn() {
    let out = scratch("registry");
    let model = scratch("tiny.rotor");
    std::fs::write(&model, BASE).unwrap();
    rotor_gen::Builder::new()
        .model(&model)
        .out_dir(&out)
        .compile()
        .expect("builds");
    let reg = std::fs::read_to_string(out.join("mod.rs")).unwrap();
    // A crate that names its models directly never calls `bundled()`.
    assert!(
        reg.contains("#[allow(dead_code)]\npub fn bundled()"),
        "{reg}"
    );
    assert!(
        reg.contains("#[allow(dead_code)]\npub type ModelCtor"),
        "{reg}"
    );
}

#[test]
fn a_dissipation_term_without_rates_is_a_warning_and_dropped() {
    let m = compile_str("h", "h.rotor", &with("dissipation D = 0.5*k*x^2"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.warnings.len(), 1, "{}", m.warnings_text);
    assert_eq!(m.warnings[0].code, "W0002");
    assert!(
        m.warnings_text.contains("it is dropped"),
        "{}",
        m.warnings_text
    );
}

#[test]
fn a_spin_no_energy_uses_is_a_warning_and_so_is_no_spin() {
    let unused = BASE.replace("0.5*(k - m*w^2)*x^2", "0.5*k*x^2");
    let m = compile_str("h", "h.rotor", &unused).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.warnings.len(), 1, "{}", m.warnings_text);
    assert_eq!(m.warnings[0].code, "W0003");
    assert!(
        m.warnings_text
            .contains("no energy, dissipation or force uses the spin `w`"),
        "{}",
        m.warnings_text
    );
    let none = unused.replace("spin w\n", "");
    let m = compile_str("h", "h.rotor", &none).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.warnings.len(), 1, "{}", m.warnings_text);
    assert!(
        m.warnings_text.contains("the model declares no `spin`"),
        "{}",
        m.warnings_text
    );
    // A spin used only by a force counts as used.
    let forced = unused.clone() + "force F at [x, 0, 0] = [w*dx, 0, 0]\n";
    let m = compile_str("h", "h.rotor", &forced).unwrap_or_else(|e| panic!("{e}"));
    assert!(m.warnings.is_empty(), "{}", m.warnings_text);
}

#[test]
fn a_report_of_a_rate_is_an_error() {
    for report in [
        "report v = dx",
        "report V = [dx, 0, 0]",
        "report r = x + 0*dx^2 + dx",
    ] {
        assert_eq!(codes(&with(report)), ["E0118"], "{report}");
    }
    // A report of the coordinates alone compiles.
    assert!(codes(&with("report R = [x, 0, 0]")).is_empty());
}

/// A model of many bodies, each statement about one coordinate (200 of
/// them): each statement's part of M and B1 costs its own size, and
/// putting the rates to 0 does not walk the rates per expression, so it
/// compiles in seconds (it took minutes, quartic in the coordinates).
#[test]
fn many_one_coordinate_statements_compile_in_bounded_time() {
    let mut src = String::from("model \"many\"\nparam k = 1 in (0, inf)\nspin w\n");
    for i in 0..200 {
        src.push_str(&format!(
            "coord q{i} rate dq{i}\nkinetic T{i} = 0.5*dq{i}^2\n\
             potential U{i} = 0.5*k*(1 + {i})*q{i}^2 + 0.01*w^2*q{i}^2\n\
             dissipation D{i} = 0.5*k*dq{i}^2\n"
        ));
    }
    let compiled = within_20s(move || compile_str("many", "many.rotor", &src).map(|c| c.n()));
    assert_eq!(compiled.expect("compiles"), 200);
}
