//! Hostile inputs, second round: work bounded up front, no wrong numbers
//! with exit 0, clear words for negative values and ignored options.

mod common;

use common::cli::{NOISE, fails_saying, json, rotor, rotor_with, scratch, stderr, stdout};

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
    assert!(
        stderr(&o)
            .contains("more than the 1258291 a scan of 6 coordinates keeps in memory (1.5 GiB)")
    );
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

/// The bundled Jeffcott model's file with `edit` applied.
fn jeffcott_with(dir: &std::path::Path, name: &str, edit: impl Fn(String) -> String) -> String {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(root.join("models/jeffcott.rotor")).expect("jeffcott");
    let path = dir.join(name);
    std::fs::write(&path, edit(src)).expect("write model");
    path.display().to_string()
}

#[test]
fn noise_refuses_a_damping_source_that_is_not_dissipative() {
    let d = scratch("trust-negative-damping");
    let negative_force = jeffcott_with(&d, "neg-force.rotor", |s| {
        s.replace("param c_nr = 0 in [0, inf)", "param c_nr = -50")
    });
    let negative_term = jeffcott_with(&d, "neg-term.rotor", |s| {
        s.replace("dissipation D_R = ", "dissipation D_R = -")
    });
    for (file, source) in [(&negative_force, "F_nr"), (&negative_term, "D_R")] {
        let o = rotor(
            &[
                "noise",
                "--model-file",
                file,
                "--spin",
                "2",
                "--output",
                "r",
                "--freq",
                "1,2",
                "--json",
            ],
            &d,
        );
        fails_saying(
            &o,
            &format!("the damping source `{source}` is not dissipative at the equilibrium"),
        );
        assert!(
            stderr(&o).contains("has the eigenvalue -"),
            "{}",
            stderr(&o)
        );
    }
    // The bundled model, positive damping, is accepted.
    stdout(&rotor(
        &[
            "noise", "--model", "jeffcott", "--spin", "2", "--output", "r", "--freq", "2",
        ],
        &d,
    ));
}

#[test]
fn noise_referred_to_an_input_that_does_not_reach_the_output_says_so() {
    let d = scratch("trust-refer-unreachable");
    for signal in ["lab", "rotor"] {
        fails_saying(
            &rotor(
                &[
                    "noise",
                    "--model",
                    "jeffcott",
                    "--spin",
                    "2",
                    "--output",
                    "r",
                    "--component",
                    "z",
                    "--freq",
                    "1,2",
                    "--refer-to",
                    "F_x",
                    "--signal",
                    signal,
                ],
                &d,
            ),
            "--refer-to F_x: F_x does not reach r.z",
        );
    }
}

#[test]
fn a_plot_with_nothing_to_draw_does_not_lose_the_data() {
    let d = scratch("trust-empty-plot");
    let o = rotor(
        &[
            "noise",
            "--model",
            "jeffcott",
            "--spin",
            "2",
            "--output",
            "r",
            "--freq",
            "1,2",
            "--temperature",
            "0",
            "--plot",
            "n.png",
            "--csv",
            "n.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("n.csv")).expect("the CSV is written");
    assert_eq!(csv.lines().nth(1), Some("1,0,0,0,0"));
    assert!(std::fs::metadata(d.join("n.png")).expect("the plot").len() > 0);
    let o = rotor(
        &[
            "selfcenter",
            "--model",
            "ggg-tilt",
            "--set",
            "eps=0",
            "--points",
            "20",
            "--plot",
            "s.png",
            "--csv",
            "s.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("s.csv").exists() && d.join("s.png").exists());
}

#[test]
fn messages_name_coordinates_in_words_not_as_rust_lists() {
    let d = scratch("trust-words");
    // ggg at eps = 0 hangs straight: its azimuths are singular.
    let o = rotor(
        &[
            "selfcenter",
            "--set",
            "eps=0",
            "--points",
            "20",
            "--csv",
            "s.csv",
            "--plot",
            "none",
        ],
        &d,
    );
    let err = stderr(&o);
    assert!(
        err.contains("null direction mostly along phi_a, phi_o, phi_i"),
        "{err}"
    );
    for bad in ["[\"", "\"]", "os error", "non-finite the"] {
        assert!(!err.contains(bad), "{bad:?} in: {err}");
    }
    let out = stdout(&rotor(
        &["matrices", "--model", "jeffcott", "--spin", "1"],
        &d,
    ));
    assert!(
        out.lines().next().is_some_and(|l| l.contains("q0: x = ")),
        "{out}"
    );
}

#[test]
fn options_given_twice_or_empty_are_refused() {
    let d = scratch("trust-ignored-options");
    fails_saying(
        &rotor(
            &["modes", "--spin", "1", "--set", "Q=10", "--set", "Q=20"],
            &d,
        ),
        "--set Q=10 --set Q=20: `Q` is set twice; give it once",
    );
    for inputs in ["", "a_x,", ",a_x"] {
        fails_saying(
            &rotor(
                &[
                    "statespace",
                    "--model",
                    "ggg-tilt",
                    "--spin",
                    "1",
                    "--inputs",
                    inputs,
                ],
                &d,
            ),
            "--inputs",
        );
        let o = rotor(
            &[
                "statespace",
                "--model",
                "ggg-tilt",
                "--spin",
                "1",
                "--inputs",
                inputs,
            ],
            &d,
        );
        assert!(stderr(&o).contains("an empty name"), "{}", stderr(&o));
    }
}

#[test]
fn the_regular_coordinates_hint_follows_the_content_not_the_name() {
    let d = scratch("trust-twin-hint");
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let ggg = std::fs::read_to_string(root.join("models/ggg.rotor")).expect("ggg");
    // A copy of the bundled model keeps the hint; the same file under
    // another name, or an edited copy, does not get it.
    for (name, text, hinted) in [
        ("ggg.rotor", ggg.clone(), true),
        ("g.rotor", ggg.clone(), false),
        ("one.rotor", ggg.clone(), false),
        (
            "ggg.rotor",
            ggg.replace("param Q = 510", "param Q = 511"),
            false,
        ),
    ] {
        std::fs::write(d.join(name), &text).expect("write");
        let o = rotor(&["modes", "--model-file", name, "--spin", "0"], &d);
        assert!(!o.status.success());
        assert_eq!(
            stderr(&o).contains("hint: the same physics"),
            hinted,
            "{name}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn sensitivity_of_a_nearly_coalescing_pair_is_null_and_marked_defective() {
    // Jeffcott at k = 0: a free mass, whose laboratory modes sit at 0 in a
    // Jordan block: ∂ν/∂k = 1/(4π √(k m)) is infinite there. At k = 1 the
    // closed form ν = √(k/m)/2π (undamped: Q = inf) gives ∂ν/∂k = ν/(2k).
    let d = scratch("trust-defective");
    let run = |k: &str| {
        serde_json::from_str::<serde_json::Value>(&stdout(&rotor(
            &[
                "sensitivity",
                "--model",
                "jeffcott",
                "--spin",
                "2",
                "--set",
                k,
                "--set",
                "Q=inf",
                "--json",
            ],
            &d,
        )))
        .expect("json")
    };
    let v = run("k=0");
    for m in v["modes"].as_array().expect("modes") {
        assert_eq!(m["defective"], true, "{m}");
        assert!(m["d_freq_hz"]["k"].is_null(), "{m}");
    }
    let v = run("k=1");
    let nu = (1.0f64 / 1000.0).sqrt() / std::f64::consts::TAU;
    for m in v["modes"].as_array().expect("modes") {
        assert_eq!(m["defective"], false);
        let d = m["d_freq_hz"]["k"].as_f64().expect("finite");
        assert!(
            (d.abs() / (nu / 2.0) - 1.0).abs() < 1e-6,
            "{d} vs {}",
            nu / 2.0
        );
    }
}

#[test]
fn scan_options_the_analysis_would_ignore_are_refused() {
    let d = scratch("trust-scan-unused");
    let scan = |extra: &[&str]| {
        let mut a = vec![
            "scan",
            "--model",
            "jeffcott",
            "--grid",
            "k=1e7,2e7",
            "--csv",
            "s.csv",
        ];
        a.extend(extra);
        rotor(&a, &d)
    };
    fails_saying(
        &scan(&["--analysis", "instability", "--spin", "3"]),
        "--spin 3: the instability analysis scans --from … --to; drop --spin",
    );
    fails_saying(
        &scan(&["--analysis", "modes", "--spin", "1", "--step", "0.1"]),
        "--step 0.1: only the instability analysis takes a spin range",
    );
    fails_saying(
        &scan(&["--analysis", "selfcenter", "--spin", "1", "--output", "r"]),
        "--output: only --analysis cmrr takes it",
    );
    fails_saying(
        &scan(&["--spin", "1", "--shard", "-1/2"]),
        "--shard -1/2: expected K/N",
    );
    assert!(!d.join("s.csv").exists());
    fails_saying(
        &rotor(
            &["scan-merge", "a.csv", "--color", "nu_1", "-o", "m.csv"],
            &d,
        ),
        "--color nu_1: give --plot FILE",
    );
}

#[test]
fn a_closed_form_that_grows_exponentially_is_refused_as_it_is_built() {
    // Ten chained lets, each a sin and a cos of the one before: the printed
    // form doubles per line, while `modes` on the same file is instant.
    let d = scratch("trust-symbolic-size");
    let mut lines = vec![
        "model \"blow-up\"".to_string(),
        "param y = 0.5".into(),
        "spin w".into(),
        "coord x rate dx".into(),
        "let a0 = x".into(),
    ];
    for k in 1..=10 {
        lines.push(format!("let a{k} = sin(a{}) + cos(a{}*y)", k - 1, k - 1));
    }
    lines.push("kinetic T = 0.5*dx^2".into());
    lines.push("potential U = 0.5*a10^2 - 0.5*w^2*x^2".into());
    std::fs::write(d.join("blow.rotor"), lines.join("\n") + "\n").expect("write");
    let start = std::time::Instant::now();
    let o = rotor(
        &["symbolic", "--model-file", "blow.rotor", "--what", "A2"],
        &d,
    );
    fails_saying(&o, "--what A2: the closed form is too large to print");
    assert!(stderr(&o).contains("--at COORD=VALUE"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert!(start.elapsed().as_secs() < 20, "took {:?}", start.elapsed());
    // Three lines print.
    let small =
        lines[..8].join("\n") + "\nkinetic T = 0.5*dx^2\npotential U = 0.5*a3^2 - 0.5*w^2*x^2\n";
    std::fs::write(d.join("small.rotor"), small).expect("write");
    let out = stdout(&rotor(
        &["symbolic", "--model-file", "small.rotor", "--what", "A2"],
        &d,
    ));
    assert!(out.contains("sin("), "{out}");
}

#[test]
fn a_heat_map_with_no_finite_value_keeps_the_scan() {
    // No instability region below 0.5 Hz: the widest region's start is
    // empty at every point.
    let d = scratch("trust-empty-heat-map");
    let o = rotor(
        &[
            "scan",
            "--model",
            "jeffcott",
            "--grid",
            "k=1e7,2e7",
            "--grid",
            "m=1e3,2e3",
            "--analysis",
            "instability",
            "--from",
            "0.1",
            "--to",
            "0.5",
            "--step",
            "0.01",
            "--csv",
            "h.csv",
            "--plot",
            "h.png",
            "--color",
            "widest_from_hz",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("h.csv")).expect("the scan is written");
    assert_eq!(csv.lines().filter(|l| l.ends_with(",ok")).count(), 4);
    assert!(d.join("h.png").exists() && !d.join("h.csv.part").exists());
}

#[test]
fn check_warns_about_a_damping_source_that_feeds_energy_in() {
    let d = scratch("trust-check-dissipative");
    let file = jeffcott_with(&d, "neg.rotor", |s| {
        s.replace("param c_nr = 0 in [0, inf)", "param c_nr = -50")
    });
    let o = rotor(&["check", &file], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: the damping source `F_nr` is not dissipative"),
        "{}",
        stderr(&o)
    );
    let o = rotor(
        &["check", "models/jeffcott.rotor"],
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
    );
    assert!(!stderr(&o).contains("not dissipative"), "{}", stderr(&o));
}

#[test]
fn a_missing_model_file_is_said_in_words() {
    let d = scratch("trust-missing-model");
    for args in [
        vec!["check", "nope.rotor"],
        vec!["symbolic", "--model-file", "nope.rotor", "--what", "M"],
        vec!["modes", "--model-file", "nope.rotor", "--spin", "1"],
    ] {
        let o = rotor(&args, &d);
        assert!(!o.status.success());
        let err = stderr(&o);
        assert!(err.contains("no such file or directory"), "{args:?}: {err}");
        assert!(!err.contains("os error"), "{args:?}: {err}");
    }
}

#[test]
fn a_long_chain_of_definitions_is_refused_before_it_is_simplified() {
    // 1000 chained lets: the DAG is small (modes takes milliseconds), the
    // tree it stands for is astronomically large.
    let d = scratch("trust-symbolic-chain");
    let file = jeffcott_with(&d, "chain.rotor", |s| {
        let mut lets = String::from("let a0 = x\n");
        for k in 1..=1000 {
            lets.push_str(&format!("let a{k} = sin(a{0})*cos(a{0}) + a{0}\n", k - 1));
        }
        s.replace(
            "potential U_el = 0.5*k*norm2(r)",
            &format!("{lets}potential U_el = 0.5*k*norm2(r) + 1e-3*k*a1000^2"),
        )
    });
    let start = std::time::Instant::now();
    for what in ["A2", "residual"] {
        fails_saying(
            &rotor(&["symbolic", "--model-file", &file, "--what", what], &d),
            "the closed form is too large to print",
        );
    }
    assert!(start.elapsed().as_secs() < 20, "took {:?}", start.elapsed());
    stdout(&rotor(&["modes", "--model-file", &file, "--spin", "1"], &d));
}

#[test]
fn a_stream_that_cannot_be_written_is_an_error_not_a_panic() {
    let d = scratch("trust-dev-full");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(["modes", "--model", "jeffcott", "--spin", "1"])
        .current_dir(&d)
        .stdout(full)
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot write to the standard output"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn a_cmrr_whose_differential_input_does_not_reach_the_output_fails() {
    let d = scratch("trust-cmrr-unreached");
    let file = jeffcott_with(&d, "zc.rotor", |s| s + "report Zc = [0, 0, 1]\n");
    let o = rotor(
        &[
            "cmrr",
            "--model-file",
            &file,
            "--common",
            "F_x",
            "--differential",
            "F_y",
            "--signal",
            "rotor",
            "--output",
            "Zc",
            "--spins",
            "1,2",
            "--csv",
            "z.csv",
        ],
        &d,
    );
    fails_saying(&o, "the differential input does not reach the output");
    assert!(!d.join("z.csv").exists());
}

#[test]
fn what_the_user_typed_reaches_the_terminal_escaped() {
    let d = scratch("trust-escapes");
    let o = rotor(&["modes", "--model", "\u{1b}[2Jevil", "--spin", "1"], &d);
    let err = stderr(&o);
    assert!(!err.contains('\u{1b}'), "{err:?}");
    assert!(err.contains("<U+001B>[2Jevil"), "{err}");
    // Duplicates and a Y' component where an X' one is needed, named.
    fails_saying(
        &rotor(
            &[
                "statespace",
                "--model",
                "jeffcott",
                "--spin",
                "1",
                "--inputs",
                "F_x,F_x",
            ],
            &d,
        ),
        "--inputs F_x,F_x: `F_x` is named twice",
    );
    let o = rotor(
        &[
            "noise",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--output",
            "r",
            "--freq",
            "1",
            "--refer-to",
            "F_y",
        ],
        &d,
    );
    fails_saying(
        &o,
        "--refer-to F_y: a lab-fixed signal drives the X' component",
    );
    assert!(!stderr(&o).contains("F_y_y"), "{}", stderr(&o));
}

#[test]
fn plot_options_without_a_plot_are_refused() {
    let d = scratch("trust-campbell-plot-none");
    for opt in ["--zoom", "--fmax"] {
        fails_saying(
            &rotor(
                &[
                    "campbell", "--model", "jeffcott", opt, "1", "--plot", "none",
                ],
                &d,
            ),
            &format!("{opt} 1: it shapes the plot, and --plot none draws none"),
        );
    }
    assert!(!d.join("campbell.csv").exists());
}

/// A free mass (`--set k=0` on the Jeffcott rotor) is neutrally stable:
/// s = ±i ω_s twice, split by rounding into Re s of either sign. No region
/// may come of the rounding, and `modes` says the growth rate is rounding.
#[test]
fn a_free_mass_is_not_unstable_by_rounding() {
    let d = scratch("trust-free-mass");
    let o = rotor(
        &[
            "instability",
            "--model",
            "jeffcott",
            "--set",
            "k=0",
            "--json",
        ],
        &d,
    );
    let v = json(&o);
    assert_eq!(v["regions"], serde_json::json!([]), "{v}");
    let method = v["method"].as_str().expect("method");
    assert!(method.contains("multiple eigenvalue"), "{method}");
    assert_eq!(v["refined_points"], 0, "{method}");
    let o = rotor(
        &[
            "modes", "--model", "jeffcott", "--set", "k=0", "--spin", "3",
        ],
        &d,
    );
    let text = stdout(&o);
    assert!(!text.contains("UNSTABLE"), "{text}");
    assert!(
        text.contains("stable up to rounding: max Re s = "),
        "{text}"
    );
    let o = rotor(
        &[
            "modes", "--model", "jeffcott", "--set", "k=0", "--spin", "3", "--json",
        ],
        &d,
    );
    let v = json(&o);
    assert_eq!(v["stable"], true, "{v}");
    assert!(v["max_growth"].as_f64().unwrap() <= v["growth_threshold"].as_f64().unwrap());
    // The damped rotor above its critical speed (31.8 Hz) still grows.
    let o = rotor(&["modes", "--model", "jeffcott", "--spin", "40"], &d);
    assert!(stdout(&o).contains("UNSTABLE"), "{}", stdout(&o));
}

/// At rest without a spring (`--set k=0`) every point is an equilibrium:
/// the start is one, the modes there are right (s = 0), and the output
/// says the equilibrium is not isolated rather than proceeding silently.
#[test]
fn an_equilibrium_that_is_not_isolated_is_said_so() {
    let d = scratch("trust-not-isolated");
    let o = rotor(
        &[
            "modes", "--model", "jeffcott", "--set", "k=0", "--spin", "0",
        ],
        &d,
    );
    let text = stdout(&o);
    assert!(text.contains("0 Newton iterations"), "{text}");
    let err = stderr(&o);
    assert!(
        err.contains("note: the equilibrium at ν_s = 0 Hz is not isolated")
            && err.contains("null direction mostly along x, y")
            && err.contains("the results are at the point found, x = 1e-4, y = 0"),
        "{err}"
    );
    let o = rotor(
        &[
            "modes", "--model", "jeffcott", "--set", "k=0", "--spin", "0", "--json",
        ],
        &d,
    );
    assert_eq!(json(&o)["equilibrium_isolated"], false);
    // A regular equilibrium gets no note.
    let o = rotor(
        &["modes", "--model", "jeffcott", "--spin", "0.5", "--json"],
        &d,
    );
    assert_eq!(json(&o)["equilibrium_isolated"], true);
    assert!(!stderr(&o).contains("not isolated"), "{}", stderr(&o));
}

/// A run of more time steps than the limit names both options, the count
/// and the limit, whether or not the count fits an integer.
#[test]
fn a_simulation_with_too_many_steps_says_how_many_and_the_limit() {
    let d = scratch("trust-simulate-steps");
    let run = |duration: &str, dt: &str| {
        rotor(
            &[
                "simulate",
                "--model",
                "jeffcott",
                "--spin",
                "1",
                "--duration",
                duration,
                "--dt",
                dt,
            ],
            &d,
        )
    };
    let o = run("1e30", "1e-10");
    fails_saying(
        &o,
        "--duration 1e30 --dt 1e-10: 1e40 steps, more than the 5000000 a run may take; give a \
         longer --dt or a shorter --duration",
    );
    assert!(
        !stderr(&o).contains("18446744073709551615"),
        "{}",
        stderr(&o)
    );
    fails_saying(
        &run("1e300", "1e-300"),
        "--duration 1e300 --dt 1e-300: more steps than a number can hold, more than the 5000000",
    );
}

/// A grid axis whose span overflows says so (not "NaN is not a number");
/// a logarithmic axis with tiny ends of one sign is a logarithmic axis
/// (their product underflows to 0, which is not a sign); a shard count
/// above the blocks of a small grid is said in the singular.
#[test]
fn grid_axes_at_the_ends_of_the_numbers_are_said_right() {
    let d = scratch("trust-grid-ends");
    let scan = |grid: &str, more: &[&str]| {
        let mut args = vec![
            "scan",
            "--model",
            "jeffcott",
            "--analysis",
            "zero-spin",
            "--csv",
            "g.csv",
            "--grid",
            grid,
        ];
        args.extend_from_slice(more);
        rotor(&args, &d)
    };
    let o = scan("eps=-1.7e308:1.7e308:5", &[]);
    fails_saying(
        &o,
        "eps=-1.7e308:1.7e308:5: the span TO − FROM is larger than the largest number",
    );
    assert!(!stderr(&o).contains("NaN"), "{}", stderr(&o));
    let o = scan("eps=1e-320:1e-10:3", &["--log", "eps"]);
    assert!(
        stdout(&o).contains("scanned 3 points of 3"),
        "{}",
        stdout(&o)
    );
    let csv = std::fs::read_to_string(d.join("g.csv")).expect("g.csv");
    assert!(
        csv.lines()
            .nth(3)
            .is_some_and(|l| l.starts_with("0,1e-320,")),
        "{csv}"
    );
    fails_saying(
        &scan("eps=-1e-320:1e-10:3", &["--log", "eps"]),
        "a logarithmic axis needs ends of one sign, not zero",
    );
    let o = scan("eps=1:2:3", &["--shard", "1/2"]);
    fails_saying(
        &o,
        "shard 1/2: the grid's 3 points make 1 block of 64, so N can be at most 1",
    );
}

/// With `--strict`, a failed spin is the error that stops the run, said
/// once: no "left out" warning before it (nothing is left out, nothing is
/// written).
#[test]
fn strict_says_the_error_once_without_the_warning() {
    let d = scratch("trust-strict-order");
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/massless-at-1hz.rotor");
    let model = model.to_str().expect("UTF-8 path");
    let o = rotor(
        &[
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
            "--strict",
        ],
        &d,
    );
    fails_saying(
        &o,
        "error: 1 of 5 spin(s) failed and --strict is set, nothing was written:\n  ν_s = 1 Hz: \
         singular mass",
    );
    let err = stderr(&o);
    assert!(!err.contains("warning"), "{err}");
    assert_eq!(err.matches("ν_s = 1 Hz:").count(), 1, "{err}");
    assert!(!d.join("campbell.csv").exists());
}

/// An output path that is a stream of the process (`/dev/stdout`) is
/// refused in words: outputs are files, renamed into place.
#[test]
fn an_output_that_is_a_standard_stream_is_refused_in_words() {
    let d = scratch("trust-dev-stdout");
    for path in ["/dev/stdout", "/dev/stderr", "/dev/fd/1", "/proc/self/fd/1"] {
        let o = rotor(
            &[
                "campbell", "--model", "jeffcott", "--points", "3", "--plot", "none", "--csv", path,
            ],
            &d,
        );
        fails_saying(&o, &format!("--csv {path}: names the open file descriptor"));
        assert!(
            stderr(&o).contains("each must be a path to a regular file or a new name"),
            "{}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("cannot create a file in the folder"));
    }
}

/// A scan whose every point failed writes nothing, its `FILE.part`
/// included: the same command again fails for the same reason, not for a
/// leftover partial file.
#[test]
fn a_scan_where_every_point_failed_leaves_no_partial_file() {
    let d = scratch("trust-all-failed-part");
    let args = [
        "scan",
        "--model",
        "ggg",
        "--analysis",
        "zero-spin",
        "--grid",
        "Lambda=1:2:3",
        "--csv",
        "s.csv",
    ];
    for _ in 0..2 {
        let o = rotor(&args, &d);
        fails_saying(&o, "every point failed (3 points; the first: point 0: ");
        assert!(stderr(&o).contains("nothing was written"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("partial scan"), "{}", stderr(&o));
        assert!(!d.join("s.csv.part").exists());
        assert!(!d.join("s.csv").exists());
    }
}

/// In the sensitivity table, p·∂/∂p of a parameter set to inf has no value:
/// shown as `-` and said why (the JSON has null), never NaN.
#[test]
fn sensitivity_text_says_why_a_product_with_inf_has_no_value() {
    let d = scratch("trust-sensitivity-inf");
    let o = rotor(
        &[
            "sensitivity",
            "--model",
            "jeffcott",
            "--set",
            "Q=inf",
            "--spin",
            "2",
        ],
        &d,
    );
    let text = stdout(&o);
    assert!(!text.contains("NaN"), "{text}");
    assert!(
        text.contains(
            "(-: no p·∂/∂p for Q = inf: a change relative to an infinite value has no size"
        ),
        "{text}"
    );
    let q_row = text
        .lines()
        .find(|l| l.trim_start().starts_with("Q "))
        .expect("a row for Q");
    assert!(q_row.trim_end().ends_with('-'), "{q_row}");
}

/// With the standard output closed, nothing the run prints can be read:
/// an error, as a closed pipe is (not exit 0).
#[test]
fn a_closed_standard_output_is_an_error() {
    let d = scratch("trust-stdout-closed");
    let o = std::process::Command::new("sh")
        .args([
            "-c",
            "exec \"$0\" modes --model jeffcott --spin 1 >&-",
            env!("CARGO_BIN_EXE_rotor"),
        ])
        .current_dir(&d)
        .output()
        .expect("run sh");
    fails_saying(&o, "error: the standard output is closed");
    // Redirected to /dev/null it is open: the run succeeds.
    let o = std::process::Command::new("sh")
        .args([
            "-c",
            "exec \"$0\" modes --model jeffcott --spin 1 >/dev/null",
            env!("CARGO_BIN_EXE_rotor"),
        ])
        .current_dir(&d)
        .output()
        .expect("run sh");
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A stability scan keeps each point until its edges are refined, at a
/// cost that grows with the coordinates: the limit on its points does too,
/// so that a model of 60 coordinates cannot ask for 8 GB (a million points
/// were within the limit of two million for any model).
#[test]
fn an_instability_scan_is_bounded_by_the_memory_of_its_model() {
    let d = scratch("trust-instability-memory");
    let mut src = String::from("model \"sixty\"\nparam k = 1 in (0, inf)\nspin w\n");
    for i in 0..60 {
        src.push_str(&format!(
            "coord q{i} rate dq{i}\nkinetic T{i} = 0.5*dq{i}^2\npotential U{i} = 0.5*k*q{i}^2\n"
        ));
    }
    std::fs::write(d.join("sixty.rotor"), src).expect("write model");
    let o = rotor(
        &[
            "instability",
            "--model-file",
            "sixty.rotor",
            "--from",
            "0",
            "--to",
            "10",
            "--step",
            "1e-5",
        ],
        &d,
    );
    fails_saying(
        &o,
        "--step 1e-5: a scan of 0..10 Hz in steps of 1e-5 Hz needs 1000001 points, more than \
         the 196608 a scan of 60 coordinates keeps in memory (1.5 GiB)",
    );
}

/// A whole-number option given a negative or fractional value is a bad
/// value of that option, said in words: not clap's "unexpected argument
/// '-5'" (a value that starts with `-` is the option's value), nor Rust's
/// "invalid digit found in string".
#[test]
fn count_options_take_bad_values_as_values_and_say_why() {
    let d = scratch("trust-counts");
    let cases: [(&[&str], &str); 5] = [
        (
            &[
                "campbell", "--model", "jeffcott", "--plot", "none", "--points", "-5",
            ],
            "invalid value '-5' for '--points <N>': `-5` is not a count: write a whole number",
        ),
        (
            &[
                "campbell", "--model", "jeffcott", "--plot", "none", "--points", "1.5",
            ],
            "invalid value '1.5' for '--points <N>': `1.5` is not a count",
        ),
        (
            &[
                "sensitivity",
                "--model",
                "jeffcott",
                "--spin",
                "1",
                "--top",
                "-1",
            ],
            "invalid value '-1' for '--top <K>': `-1` is not a count",
        ),
        (
            &[
                "scan", "--model", "jeffcott", "--grid", "k=1,2", "--spin", "1", "--jobs", "-2",
            ],
            "invalid value '-2' for '--jobs <N>': `-2` is not a count",
        ),
        (
            &[
                "response", "--model", "jeffcott", "--spin", "1", "--input", "F_x", "--output",
                "r", "--from", "1", "--to", "2", "--points", "-3",
            ],
            "invalid value '-3' for '--points <N>': `-3` is not a count",
        ),
    ];
    for (args, text) in cases {
        let o = rotor(args, &d);
        fails_saying(&o, text);
        let err = stderr(&o);
        assert!(
            !err.contains("unexpected argument") && !err.contains("invalid digit"),
            "{err}"
        );
    }
}

/// An option's bad value is said before any note about the physics (the
/// unstable rotor), so the error is what the user reads first and alone.
#[test]
fn a_bad_noise_component_is_said_before_any_note() {
    let d = scratch("trust-noise-component");
    let o = rotor_with(&NOISE, &["--component", "q", "--freq", "1"], &d);
    fails_saying(&o, "--component q: output dR_io has the components x, y, z");
    assert!(!stderr(&o).contains("note:"), "{}", stderr(&o));
}

/// A model file's own default that is not a valid mass is named as the
/// default, not as a `--set` the user never typed.
#[test]
fn a_bad_default_mass_is_named_as_the_default() {
    let d = scratch("trust-default-mass");
    let file = jeffcott_with(&d, "j.rotor", |s| {
        s.replace("param m = 1000 in (0, inf)", "param m = 0")
    });
    let o = rotor(&["modes", "--model-file", &file, "--spin", "1"], &d);
    fails_saying(
        &o,
        "the default m=0: m is a mass (g) and must be positive and finite",
    );
    assert!(!stderr(&o).contains("--set"), "{}", stderr(&o));
    let o = rotor(
        &[
            "modes",
            "--model-file",
            &file,
            "--set",
            "m=-1",
            "--spin",
            "1",
        ],
        &d,
    );
    fails_saying(&o, "--set m=-1: m is a mass (g)");
}

/// Counts in messages agree with their nouns ("1 point", "1 step"), and a
/// repeatable option naming the same axis twice is refused like any
/// option given twice.
#[test]
fn one_point_and_one_step_are_singular_and_a_log_axis_is_named_once() {
    let d = scratch("trust-singular");
    let o = rotor(
        &[
            "scan", "--model", "jeffcott", "--grid", "k=1e7", "--spin", "1", "--csv", "s.csv",
        ],
        &d,
    );
    assert!(
        stdout(&o).starts_with("scanned 1 point of 1 (shard 1/1): wrote s.csv"),
        "{}",
        stdout(&o)
    );
    let o = rotor(
        &[
            "simulate",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--duration",
            "1",
            "--dt",
            "1",
            "--csv",
            "t.csv",
            "--plot",
            "none",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("wrote t.csv (1 step of 1 s)"),
        "{}",
        stderr(&o)
    );
    fails_saying(
        &rotor(
            &[
                "scan",
                "--model",
                "jeffcott",
                "--grid",
                "k=1e7:2e7:3",
                "--log",
                "k",
                "--log",
                "k",
                "--spin",
                "1",
                "--csv",
                "l.csv",
            ],
            &d,
        ),
        "--log k: given twice; give each axis's --log once",
    );
}
