//! Valid ranges of parameters (`param Q = 510 in (0, inf]`): parsed with
//! open and closed, finite and infinite ends, carried into the compiled
//! model, and checked against the default with a located error.

use rotor_gen::{ParamRange, compile_str};

fn model(params: &str) -> String {
    format!("spin w\ncoord x rate dx\n{params}\nkinetic T = 0.5*m*dx^2\npotential U = 0.5*k*x^2\n")
}

fn ranges(params: &str) -> Vec<(String, Option<ParamRange>)> {
    let m = compile_str("r", "r.rotor", &model(params)).unwrap_or_else(|e| panic!("{e}"));
    m.meta
        .params
        .iter()
        .map(|p| (p.name.clone(), p.range))
        .collect()
}

fn codes(params: &str) -> (Vec<&'static str>, String) {
    let e = compile_str("r", "r.rotor", &model(params)).expect_err("must not compile");
    (e.diags.iter().map(|d| d.code).collect(), e.render())
}

const INF: f64 = f64::INFINITY;

fn range(lo: f64, lo_closed: bool, hi: f64, hi_closed: bool) -> Option<ParamRange> {
    Some(ParamRange {
        lo,
        lo_closed,
        hi,
        hi_closed,
    })
}

#[test]
fn ends_open_closed_and_infinite() {
    let got = ranges(
        "param m = 1 in (0, inf)  # g\nparam k = 2 in [0, inf]\nparam Q = 510 in (0, inf]\n\
         param a = -3 in [-inf, 0)\nparam b = 0.5 in [-pi, pi/2]\nparam c = 7 in (-inf, +inf)\nparam free = 1",
    );
    let want = vec![
        ("m", range(0.0, false, INF, false)),
        ("k", range(0.0, true, INF, true)),
        ("Q", range(0.0, false, INF, true)),
        ("a", range(-INF, true, 0.0, false)),
        (
            "b",
            range(
                -std::f64::consts::PI,
                true,
                std::f64::consts::FRAC_PI_2,
                true,
            ),
        ),
        ("c", range(-INF, false, INF, false)),
        ("free", None),
    ];
    let want: Vec<(String, Option<ParamRange>)> =
        want.into_iter().map(|(n, r)| (n.to_string(), r)).collect();
    assert_eq!(got, want);
}

#[test]
fn membership_follows_the_brackets() {
    let q = range(0.0, false, INF, true).unwrap();
    assert!(!q.contains(0.0));
    assert!(!q.contains(-5.0));
    assert!(!q.contains(-INF));
    assert!(!q.contains(f64::NAN));
    assert!(q.contains(1e-300));
    assert!(q.contains(INF));
    assert_eq!(q.to_string(), "(0, inf]");
    let r = range(-1.0, true, 1.0, false).unwrap();
    assert!(r.contains(-1.0) && !r.contains(1.0));
    assert_eq!(r.to_string(), "[-1, 1)");
    assert_eq!(
        range(1e7, true, 2.5e-9, true).unwrap().to_string(),
        "[1e7, 2.5e-9]"
    );
}

#[test]
fn the_unit_comment_is_still_the_unit() {
    let m = compile_str(
        "r",
        "r.rotor",
        &model("param m = 1 in (0, inf)   # g, the mass\nparam k = 2"),
    )
    .unwrap();
    assert_eq!(m.meta.params[0].unit, "g, the mass");
}

#[test]
fn a_range_may_span_lines_inside_its_brackets() {
    let got = ranges("param m = 1 in (0,\n    inf)\nparam k = 2");
    assert_eq!(got[0].1, range(0.0, false, INF, false));
}

#[test]
fn default_outside_its_range_names_the_line_and_column() {
    // Q = 0 would be infinite loss: (0, inf] excludes it.
    let (c, text) = codes("param m = 1\nparam k = 2\nparam Q = 0 in (0, inf]  # quality factor");
    assert_eq!(c, ["E0115"]);
    assert!(
        text.contains("the default of `Q`, 0, is outside its valid range (0, inf]"),
        "{text}"
    );
    // `param Q` is on line 5 of the file (after `spin` and `coord`), the
    // default at column 11.
    assert!(text.contains("r.rotor:5:11"), "{text}");
    let (c, _) = codes("param m = 1\nparam k = 2 in (2, 3]");
    assert_eq!(c, ["E0115"]);
    let (c, _) = codes("param m = 1\nparam k = 3 in [2, 3)");
    assert_eq!(c, ["E0115"]);
}

#[test]
fn malformed_ranges_are_errors() {
    for (bad, code) in [
        ("param k = 2 in 0, inf", "E0010"),
        ("param k = 2 in (0 inf)", "E0010"),
        ("param k = 2 in (0, inf", "E0003"),
        ("param k = 2 in (0, inf) 7", "E0011"),
        ("param k = 2 in (3, 1)", "E0114"),
        ("param k = 2 in (2, 2]", "E0114"),
        ("param k = 2 in (inf, inf]", "E0114"),
        ("param k = 2 in (0, 2*inf)", "E0101"),
        ("param k = 2 in (0, m)", "E0102"),
        ("param k = 2 in (0, 1/0)", "E0104"),
    ] {
        let (c, text) = codes(&format!("param m = 1\n{bad}"));
        assert!(
            c.contains(&code),
            "{bad}: expected {code}, got {c:?}\n{text}"
        );
        assert!(!text.contains("E0199"), "{bad}: internal error\n{text}");
    }
    // A single value is a valid (closed) range.
    assert_eq!(
        ranges("param m = 1\nparam k = 2 in [2, 2]")[1].1,
        range(2.0, true, 2.0, true)
    );
}

#[test]
fn every_bundled_model_declares_a_range_for_every_parameter() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "rotor") {
            continue;
        }
        let m = rotor_gen::compile_file(&p).unwrap_or_else(|e| panic!("{e}"));
        for param in &m.meta.params {
            let name = &param.name;
            let r =
                (param.range).unwrap_or_else(|| panic!("{}: `{name}` has no range", p.display()));
            assert!(r.contains(param.default), "{}: {name}", p.display());
            if name == "Q" {
                assert_eq!(r, range(0.0, false, INF, true).unwrap(), "{}", p.display());
            }
        }
        n += 1;
    }
    assert!(n >= 7);
}

/// The model of [`model`] with its coordinate line replaced by `coord`.
fn with_coord(coord: &str) -> String {
    model("param m = 1\nparam k = 2").replace("coord x rate dx", coord)
}

#[test]
fn a_coordinate_range_is_carried_into_the_model() {
    let m = compile_str(
        "r",
        "r.rotor",
        &with_coord("coord x rate dx start 0.5 in [-pi, pi]"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let pi = std::f64::consts::PI;
    assert_eq!(m.meta.coordinate_ranges, [range(-pi, true, pi, true)]);
    assert_eq!(m.meta.initial_guess, [0.5]);
    let free = compile_str("r", "r.rotor", &with_coord("coord x rate dx start 0.5")).unwrap();
    assert_eq!(free.meta.coordinate_ranges, [None]);
}

#[test]
fn a_start_outside_its_coordinate_range_names_the_line_and_column() {
    let e = compile_str(
        "r",
        "r.rotor",
        &with_coord("coord x rate dx start 2 in (-1, 1)"),
    )
    .expect_err("start outside");
    let text = e.render();
    assert_eq!(
        e.diags.iter().map(|d| d.code).collect::<Vec<_>>(),
        ["E0117"]
    );
    assert!(
        text.contains("the start of `x`, 2, is outside its valid range (-1, 1)"),
        "{text}"
    );
    assert!(text.contains("r.rotor:2:23"), "{text}");
    // Without `start` the search starts at 0, which must then be in range.
    let e = compile_str("r", "r.rotor", &with_coord("coord x rate dx in (0, 1)"))
        .expect_err("0 outside");
    assert!(
        e.render()
            .contains("the start of `x`, 0 (no `start` given), is outside"),
        "{}",
        e.render()
    );
    for (bad, code) in [
        ("coord x rate dx in (1, -1)", "E0114"),
        ("coord x rate dx start 0 in -1, 1", "E0010"),
        ("coord x rate dx in (0, m)", "E0102"),
    ] {
        let e = compile_str("r", "r.rotor", &with_coord(bad)).expect_err(bad);
        let c: Vec<_> = e.diags.iter().map(|d| d.code).collect();
        assert!(
            c.contains(&code),
            "{bad}: expected {code}, got {c:?}\n{}",
            e.render()
        );
    }
}
