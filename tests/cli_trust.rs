//! Hostile inputs, second round: work bounded up front, no wrong numbers
//! with exit 0, clear words for negative values and ignored options.

mod common;

use common::cli::{fails_saying, rotor, scratch, stderr, stdout};

#[test]
fn negative_values_are_taken_as_values() {
    let d = scratch("trust-negative");
    // Not clap's "unexpected argument '-i'": the value reaches the checks.
    fails_saying(
        &rotor(&["modes", "--spin", "-inf"], &d),
        "--spin -inf: the spin must be a finite number of Hz",
    );
    fails_saying(
        &rotor(
            &[
                "response", "--model", "jeffcott", "--spin", "1", "--input", "F_x", "--output",
                "r", "--freq", "-1,2",
            ],
            &d,
        ),
        "--freq -1: frequencies must be finite and ≥ 0 Hz",
    );
    let o = rotor(&["modes", "--model", "jeffcott", "--spin", "-2"], &d);
    assert!(stdout(&o).contains("at ν_s = -2 Hz"));
    // An option where a value belongs is a bad value, named.
    fails_saying(
        &rotor(&["modes", "--spin", "--json"], &d),
        "`--json` is not a number",
    );
}

#[test]
fn an_instability_scan_too_fine_for_memory_is_refused_before_any_work() {
    let d = scratch("trust-instability-step");
    let o = rotor(
        &[
            "instability",
            "--from",
            "0.001",
            "--to",
            "10",
            "--step",
            "1e-6",
        ],
        &d,
    );
    fails_saying(
        &o,
        "--step 1e-6: a scan of 1e-3..10 Hz in steps of 1e-6 Hz needs",
    );
    assert!(stderr(&o).contains("more than the 2000000 a scan keeps in memory"));
    assert!(o.stdout.is_empty());
    fails_saying(
        &rotor(
            &[
                "instability",
                "--from",
                "0",
                "--to",
                "1e300",
                "--step",
                "1e-300",
            ],
            &d,
        ),
        "--step 1e-300",
    );
}
