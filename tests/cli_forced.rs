//! The forced-response commands end to end: `statespace`, `response`, `cmrr`
//! and `noise` print the documented JSON, agree with the library and with
//! each other, and refuse bad options by name.

use std::process::Command;

use serde_json::Value;

mod common;

use common::cli::{CMRR, Csv, NOISE, RESPONSE, json, keys, ok, rotor, rotor_with, scratch, stderr};

fn c(v: &Value) -> (f64, f64) {
    (v[0].as_f64().expect("re"), v[1].as_f64().expect("im"))
}

/// `H = C (iΩ − A)⁻¹ B` at `f_hz` from `statespace --json`'s matrices, by a
/// real 2n × 2n solve of [[−A, −Ω], [Ω, −A]] [x_re; x_im] = [B; 0]: the
/// phasor `(re, im)` of each output for each input, `h[output][input]`.
fn state_space_h(ss: &Value, f_hz: f64) -> Vec<Vec<(f64, f64)>> {
    let mat = |k: &str| -> nalgebra::DMatrix<f64> {
        let rows: Vec<Vec<f64>> = ss[k]
            .as_array()
            .expect("matrix")
            .iter()
            .map(|r| {
                r.as_array()
                    .expect("row")
                    .iter()
                    .map(|x| x.as_f64().expect("f64"))
                    .collect()
            })
            .collect();
        nalgebra::DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    };
    let (a, b, cm) = (mat("A"), mat("B"), mat("C"));
    let nx = a.nrows();
    let w = std::f64::consts::TAU * f_hz;
    let mut big = nalgebra::DMatrix::<f64>::zeros(2 * nx, 2 * nx);
    big.view_mut((0, 0), (nx, nx)).copy_from(&(-&a));
    big.view_mut((nx, nx), (nx, nx)).copy_from(&(-&a));
    for i in 0..nx {
        big[(i, nx + i)] = -w;
        big[(nx + i, i)] = w;
    }
    let lu = big.lu();
    let x: Vec<nalgebra::DVector<f64>> = (0..b.ncols())
        .map(|k| {
            let mut rhs = nalgebra::DVector::<f64>::zeros(2 * nx);
            rhs.rows_mut(0, nx).copy_from(&b.column(k));
            lu.solve(&rhs).expect("regular")
        })
        .collect();
    (0..cm.nrows())
        .map(|r| {
            x.iter()
                .map(|x| {
                    let re: f64 = (0..nx).map(|j| cm[(r, j)] * x[j]).sum();
                    let im: f64 = (0..nx).map(|j| cm[(r, j)] * x[nx + j]).sum();
                    (re, im)
                })
                .collect()
        })
        .collect()
}

#[test]
fn models_list_inputs_damping_and_outputs() {
    let d = scratch("forced-models");
    let o = rotor(&["models"], &d);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("inputs:      F_x, F_y, a_x, a_y, d_x, d_y"),
        "{text}"
    );
    assert!(text.contains("damping:     F_NR, D_R"), "{text}");
    let o = rotor(
        &[
            "check",
            &format!("{}/models/jeffcott.rotor", env!("CARGO_MANIFEST_DIR")),
        ],
        &d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("inputs:  F_x, F_y"), "{text}");
}

#[test]
fn response_json_has_exactly_the_documented_keys_and_matches_statespace() {
    let d = scratch("forced-response");
    let v = json(&rotor_with(&RESPONSE, &["--freq", "0.3,1.7", "--json"], &d));
    assert_eq!(
        keys(&v),
        [
            "components",
            "frame",
            "input",
            "model",
            "output",
            "points",
            "spin_hz"
        ]
    );
    assert_eq!(v["frame"], "rotating");
    assert_eq!(v["components"], serde_json::json!(["x", "y", "z"]));
    let pts = v["points"].as_array().expect("points");
    assert_eq!(pts.len(), 2);
    assert_eq!(keys(&pts[0]), ["H", "f_hz"]);

    // The same H from the state-space form: C (iΩ − A)⁻¹ B, here by a
    // real 2n × 2n solve of [[−A, −Ω], [Ω, −A]] [x_re; x_im] = [B; 0].
    let ss = json(&rotor(
        &[
            "statespace",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--inputs",
            "a_x",
            "--outputs",
            "dR_io",
            "--json",
        ],
        &d,
    ));
    assert_eq!(ss["A"].as_array().map(Vec::len), Some(12));
    assert_eq!(ss["states"].as_array().map(Vec::len), Some(12));
    for (pt, f) in pts.iter().zip([0.3, 1.7]) {
        let want = state_space_h(&ss, f);
        for (r, h) in pt["H"].as_array().expect("H").iter().enumerate() {
            let (re, im) = c(h);
            let (want_re, want_im) = want[r][0];
            let size = want_re.hypot(want_im);
            assert!(
                (re - want_re).hypot(im - want_im) <= 1e-9 * size,
                "f {f} row {r}: ({re}, {im}) vs state space ({want_re}, {want_im})"
            );
        }
    }
}

#[test]
fn inertial_response_json_has_the_direct_term_and_the_images() {
    let d = scratch("forced-inertial");
    let v = json(&rotor_with(
        &RESPONSE,
        &["--freq", "0,0.5", "--input-frame", "inertial", "--json"],
        &d,
    ));
    assert_eq!(v["frame"], "inertial");
    assert_eq!(v["input_pair"], serde_json::json!(["a_x", "a_y"]));
    let pts = v["points"].as_array().expect("points");
    // f = 0: the direct (static) term and one image at 2ν_s.
    let t0: Vec<(String, f64)> = pts[0]["terms"]
        .as_array()
        .expect("terms")
        .iter()
        .map(|t| {
            (
                t["kind"].as_str().expect("kind").to_string(),
                t["f_hz"].as_f64().expect("f"),
            )
        })
        .collect();
    assert_eq!(t0, [("direct".into(), 0.0), ("image_lower".into(), 4.0)]);
    let t1: Vec<f64> = pts[1]["terms"]
        .as_array()
        .expect("terms")
        .iter()
        .map(|t| t["f_hz"].as_f64().expect("f"))
        .collect();
    assert_eq!(t1, [0.5, 3.5, 4.5]);
    let o = rotor(
        &[
            "response",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--input",
            "d_y",
            "--output",
            "dR_io",
            "--freq",
            "0",
            "--input-frame",
            "inertial",
        ],
        &d,
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--input d_y --input-frame inertial"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_inputs_and_outputs_are_named_with_what_is_valid() {
    let d = scratch("forced-bad");
    for (args, want) in [
        (
            vec!["--input", "Q", "--output", "dR_io", "--freq", "1"],
            "--input: `Q` is a parameter but not an input of model `ggg-tilt`; its inputs (force amplitudes) are: F_x, F_y, a_x, a_y, d_x, d_y",
        ),
        (
            vec!["--input", "a_x", "--output", "nope", "--freq", "1"],
            "--output nope: not a report of model ggg-tilt; its reports are: R_a, R_o, R_i, dR_io",
        ),
        (
            vec![
                "--input", "a_x", "--output", "dR_io", "--from", "-1", "--to", "2",
            ],
            "--from -1: the frequency must be finite and ≥ 0 Hz",
        ),
        (
            vec!["--input", "a_x", "--output", "dR_io"],
            "give the frequencies: --from HZ --to HZ [--points N], or --freq F1,F2,…",
        ),
    ] {
        let mut full = vec!["response", "--model", "ggg-tilt", "--spin", "2"];
        full.extend(args.iter().copied());
        let o = rotor(&full, &d);
        assert!(!o.status.success(), "{full:?} succeeded");
        assert!(stderr(&o).contains(want), "{full:?}: {}", stderr(&o));
    }
    let o = rotor_with(&NOISE, &["--component", "w", "--freq", "1"], &d);
    assert!(stderr(&o).contains("--component w: output dR_io has the components x, y, z"));
    let o = rotor(
        &[
            "cmrr",
            "--model",
            "ggg-tilt",
            "--common",
            "a_x",
            "--differential",
            "m_i",
            "--output",
            "dR_io",
            "--spins",
            "1",
        ],
        &d,
    );
    assert!(stderr(&o).contains("--differential: `m_i` is a parameter but not an input"));
}

/// `rotor cmrr --json` on ggg-tilt over the spins `range` (`--from`,
/// `--to`, `--points`), with `extra` options.
fn cmrr_json(d: &std::path::Path, range: [&str; 3], extra: &[&str]) -> Value {
    let mut args = vec![
        "--from", range[0], "--to", range[1], "--points", range[2], "--json",
    ];
    args.extend(extra);
    json(&rotor_with(&CMRR, &args, d))
}

/// The 2-norm of a JSON vector of phasors `[[re, im], …]`.
fn phasor_norm(v: &Value) -> f64 {
    v.as_array()
        .expect("vector")
        .iter()
        .map(|z| {
            let (re, im) = c(z);
            re * re + im * im
        })
        .sum::<f64>()
        .sqrt()
}

#[test]
fn rotor_fixed_cmrr_json_and_its_minima() {
    let d = scratch("forced-cmrr");
    let v = cmrr_json(&d, ["0.2", "0.7", "101"], &["--signal", "rotor"]);
    assert_eq!(
        keys(&v),
        [
            "common",
            "differential",
            "f_lab_hz",
            "f_rot_hz",
            "minima",
            "model",
            "output",
            "points",
            "signal"
        ]
    );
    assert_eq!(v["signal"], "rotor");
    let pts = v["points"].as_array().expect("points");
    assert_eq!(pts.len(), 101);
    assert_eq!(
        keys(&pts[0]),
        ["cmrr", "common", "differential", "lines", "spin_hz"]
    );
    // The ratio is the ratio of the norms it is printed with.
    for p in pts {
        let r = p["cmrr"].as_f64().expect("cmrr");
        assert!(
            (r - phasor_norm(&p["common"]) / phasor_norm(&p["differential"])).abs() <= 1e-14 * r
        );
    }
    let minima: Vec<f64> = v["minima"]
        .as_array()
        .expect("minima")
        .iter()
        .map(|m| m.as_f64().expect("spin"))
        .collect();
    assert_eq!(minima.len(), 2, "{minima:?}");
    // The sweep of the library test (0.01 Hz grid) refines to the same spins.
    for (m, want) in minima.iter().zip([0.357445, 0.603023]) {
        assert!(
            (m - want).abs() < 2e-6,
            "minimum at {m}, expected near {want}"
        );
    }
}

/// `rotor response --json`'s H (one phasor per component of dR_io) of
/// ggg-tilt at `spin` and `f` for `input`, with `extra` options.
fn response_h(
    d: &std::path::Path,
    spin: f64,
    f: f64,
    input: &str,
    extra: &[&str],
) -> Vec<(f64, f64)> {
    let (spin, f) = (spin.to_string(), f.to_string());
    let mut args = vec![
        "response", "--model", "ggg-tilt", "--spin", &spin, "--input", input, "--output", "dR_io",
        "--freq", &f, "--json",
    ];
    args.extend(extra);
    let v = json(&rotor(&args, d));
    v["points"][0]["H"]
        .as_array()
        .expect("H")
        .iter()
        .map(c)
        .collect()
}

#[test]
fn rotor_fixed_cmrr_is_the_ratio_of_the_x_polarized_responses() {
    // Independent of the CMRR code: the norms over dR_io's x' and y' of
    // `response`'s H for a_x and d_x alone at f = ν_s.
    let d = scratch("forced-cmrr-rotor");
    let v = cmrr_json(&d, ["0.3", "3.3", "4"], &["--signal", "rotor"]);
    for p in v["points"].as_array().expect("points") {
        let spin = p["spin_hz"].as_f64().expect("spin");
        let norm = |input: &str| {
            let h = response_h(&d, spin, spin, input, &[]);
            h[..2]
                .iter()
                .map(|(re, im)| re * re + im * im)
                .sum::<f64>()
                .sqrt()
        };
        let want = norm("a_x") / norm("d_x");
        let got = p["cmrr"].as_f64().expect("cmrr");
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "ν_s {spin}: {got} vs {want}"
        );
    }
}

#[test]
fn lab_cmrr_is_that_of_the_circular_pair_from_the_state_space_form() {
    // (H_ax + i H_ay)(ν_s) / (H_dx + i H_dy)(ν_s), with H = C (iΩ − A)⁻¹ B
    // from `statespace`, by a real 2n × 2n solve.
    let d = scratch("forced-cmrr-lab");
    let v = cmrr_json(&d, ["0.3", "3.7", "5"], &[]);
    assert_eq!(v["signal"], "lab");
    assert_eq!(v["f_lab_hz"], 0.0);
    for p in v["points"].as_array().expect("points") {
        let spin = p["spin_hz"].as_f64().expect("spin");
        let spin_s = spin.to_string();
        let ss = json(&rotor(
            &[
                "statespace",
                "--model",
                "ggg-tilt",
                "--spin",
                &spin_s,
                "--inputs",
                "a_x,a_y,d_x,d_y",
                "--outputs",
                "dR_io",
                "--json",
            ],
            &d,
        ));
        // The response of the output rows x', y' to input column k.
        let hs = state_space_h(&ss, spin);
        let h = |k: usize| -> Vec<(f64, f64)> { hs[..2].iter().map(|row| row[k]).collect() };
        // x + i y for phasors x, y: (x.re − y.im, x.im + y.re).
        let pair = |kx: usize, ky: usize| -> f64 {
            let (hx, hy) = (h(kx), h(ky));
            hx.iter()
                .zip(&hy)
                .map(|(x, y)| (x.0 - y.1).powi(2) + (x.1 + y.0).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let want = pair(0, 1) / pair(2, 3);
        let got = p["cmrr"].as_f64().expect("cmrr");
        assert!(
            (got - want).abs() <= 1e-6 * want,
            "ν_s {spin}: {got} vs {want}"
        );
        // A lab-static signal appears at f = ν_s alone.
        let lines = p["lines"].as_array().expect("lines");
        assert_eq!(lines.len(), 1);
        assert_eq!(lines[0]["f_hz"].as_f64(), Some(spin));
    }
}

#[test]
fn lab_cmrr_matches_the_steady_state_of_a_simulated_static_lab_force() {
    // `simulate --inertial-force a_x,a_y=1` (a common acceleration fixed
    // along lab X) and likewise for d: after the transient, the rotating-
    // frame output is a tone at ν_s whose amplitudes, fitted over whole
    // periods, give the rejection. Non-rotating damping makes the rotor
    // stable and the transient short (slowest decay 0.066 1/s).
    let d = scratch("forced-cmrr-simulate");
    let (spin, damping) = ("2", "Gamma_NR=2e4");
    let amplitude = |pair: &str, csv: &str| -> f64 {
        let o = rotor(
            &[
                "simulate",
                "--model",
                "ggg-tilt",
                "--set",
                damping,
                "--spin",
                spin,
                "--duration",
                "400",
                "--dt",
                "0.01",
                "--inertial-force",
                pair,
                "--csv",
                csv,
                "--plot",
                "none",
            ],
            &d,
        );
        ok(&o);
        let csv = Csv::read(&d.join(csv));
        let (cx, cy) = (csv.col("dR_io_x'"), csv.col("dR_io_y'"));
        let rows = csv.numbers();
        // The last 100 s: 200 whole periods of ν_s = 2 Hz.
        let tail: Vec<&Vec<f64>> = rows
            .iter()
            .filter(|r| r[0] >= 300.0 - 1e-9)
            .skip(1)
            .collect();
        assert_eq!(tail.len(), 10_000);
        let w = std::f64::consts::TAU * 2.0;
        let mut total = 0.0;
        for c in [cx, cy] {
            // Least squares for y = a + b cos ωt + s sin ωt.
            let basis = nalgebra::DMatrix::from_fn(tail.len(), 3, |i, j| {
                let t = tail[i][0];
                [1.0, (w * t).cos(), (w * t).sin()][j]
            });
            let y = nalgebra::DVector::from_fn(tail.len(), |i, _| tail[i][c]);
            let coef = (basis.transpose() * &basis)
                .lu()
                .solve(&(basis.transpose() * y))
                .expect("regular");
            total += coef[1] * coef[1] + coef[2] * coef[2];
        }
        total.sqrt()
    };
    let simulated = amplitude("a_x,a_y=1", "a.csv") / amplitude("d_x,d_y=1", "d.csv");
    let v = json(&rotor_with(
        &CMRR,
        &["--set", damping, "--spins", spin, "--json"],
        &d,
    ));
    let cmrr = v["points"][0]["cmrr"].as_f64().expect("cmrr");
    assert!(
        (simulated - cmrr).abs() <= 1e-6 * cmrr,
        "simulated {simulated} vs cmrr {cmrr}"
    );
}

#[test]
fn lab_cmrr_of_a_harmonic_lab_signal_has_two_lines() {
    // a cos(2π f_lab t) X is half the pair (1, i) at ν_s + f_lab and half at
    // ν_s − f_lab: each line is ½ (H_x + i H_y) there. At ν_s = 0.3 Hz the
    // lower line is at −0.2 Hz, read at 0.2 Hz: with H(−f) = conj H(f) it
    // is ½ (H_x − i H_y)(0.2 Hz). H from `response`.
    let d = scratch("forced-cmrr-harmonic");
    let v = json(&rotor_with(
        &CMRR,
        &["--spins", "0.3,2", "--f-lab", "0.5", "--json"],
        &d,
    ));
    assert_eq!(v["f_lab_hz"], 0.5);
    for p in v["points"].as_array().expect("points") {
        let spin = p["spin_hz"].as_f64().expect("spin");
        let lines = p["lines"].as_array().expect("lines");
        assert_eq!(lines.len(), 2);
        let mut power = [0.0; 2];
        for (line, f) in lines.iter().zip([spin + 0.5, spin - 0.5]) {
            assert_eq!(line["f_hz"].as_f64(), Some(f.abs()));
            let sign = f.signum();
            for (k, (key, x, y)) in [("common", "a_x", "a_y"), ("differential", "d_x", "d_y")]
                .into_iter()
                .enumerate()
            {
                let hx = response_h(&d, spin, f.abs(), x, &[]);
                let hy = response_h(&d, spin, f.abs(), y, &[]);
                let got = line[key].as_array().expect("phasors");
                assert_eq!(got.len(), 2);
                for r in 0..2 {
                    // ½ (x ± i y) for phasors x, y.
                    let want = (
                        0.5 * (hx[r].0 - sign * hy[r].1),
                        0.5 * (hx[r].1 + sign * hy[r].0),
                    );
                    let (re, im) = c(&got[r]);
                    let size = want.0.hypot(want.1);
                    assert!(
                        (re - want.0).hypot(im - want.1) <= 1e-9 * size,
                        "ν_s {spin} f {f} {key} row {r}: ({re}, {im}) vs {want:?}"
                    );
                    power[k] += re * re + im * im;
                }
            }
        }
        // The two lines are at different frequencies: their powers add.
        let want = (power[0] / power[1]).sqrt();
        let got = p["cmrr"].as_f64().expect("cmrr");
        assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
    }
}

#[test]
fn noise_json_splits_by_source_and_refers_to_the_input() {
    let d = scratch("forced-noise");
    let noise = |signal: &str| {
        json(&rotor_with(
            &NOISE,
            &[
                "--component",
                "x",
                "--temperature",
                "300",
                "--freq",
                "1,2",
                "--set",
                "Gamma_NR=30",
                "--refer-to",
                "d_x",
                "--signal",
                signal,
                "--json",
            ],
            &d,
        ))
    };
    let (lab, fixed) = (noise("lab"), noise("rotor"));
    assert_eq!(lab["signal"], "lab");
    assert_eq!(fixed["signal"], "rotor");
    assert_eq!(lab["referred_unit"], "cm/s^2");
    for (p, q) in lab["points"]
        .as_array()
        .expect("points")
        .iter()
        .zip(fixed["points"].as_array().expect("points"))
    {
        let psd = p["psd"].as_f64().expect("psd");
        assert_eq!(q["psd"].as_f64(), Some(psd));
        let terms = p["terms"].as_object().expect("terms");
        // The sources in model-file order.
        assert_eq!(terms.keys().collect::<Vec<_>>(), ["F_NR", "D_R"]);
        let sum: f64 = terms.values().map(|t| t.as_f64().expect("term")).sum();
        assert!((sum - psd).abs() <= 1e-12 * psd);
        assert!((p["asd"].as_f64().expect("asd") - psd.sqrt()).abs() <= 1e-15 * psd.sqrt());
        // Referred to a rotor-fixed d_x: ASD / |H(dR_io.x ← d_x)|; to a
        // lab-fixed one: ASD / |H(dR_io.x ← d_x) + i H(dR_io.x ← d_y)|,
        // with H from `response`.
        let f = p["f_hz"].as_f64().expect("f");
        let set = ["--set", "Gamma_NR=30"];
        let (hx, hy) = (
            response_h(&d, 2.0, f, "d_x", &set)[0],
            response_h(&d, 2.0, f, "d_y", &set)[0],
        );
        for (got, want) in [
            (q, psd.sqrt() / hx.0.hypot(hx.1)),
            (p, psd.sqrt() / (hx.0 - hy.1).hypot(hx.1 + hy.0)),
        ] {
            let got = got["referred_asd"].as_f64().expect("referred");
            assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
        }
    }
}

#[test]
fn noise_referred_to_a_lab_fixed_differential_acceleration_at_the_spin() {
    // With the defaults at ν_s = f = 2 Hz: |(H_dx + i H_dy)_x| = 3.146 cm
    // per cm/s², twice the x-polarized 1.572, so the floor is 1.83e-11.
    let d = scratch("forced-noise-floor");
    let floor = |signal: &str| {
        let v = json(&rotor_with(
            &NOISE,
            &[
                "--freq",
                "2",
                "--refer-to",
                "d_x",
                "--signal",
                signal,
                "--json",
            ],
            &d,
        ));
        v["points"][0]["referred_asd"].as_f64().expect("referred")
    };
    let (lab, fixed) = (floor("lab"), floor("rotor"));
    assert!((lab / 1.834e-11 - 1.0).abs() < 1e-3, "{lab}");
    assert!((fixed / 3.670e-11 - 1.0).abs() < 1e-3, "{fixed}");
    let o = rotor_with(&NOISE, &["--freq", "2", "--refer-to", "F_y"], &d);
    assert!(
        stderr(&o).contains("--refer-to F_y: a lab-fixed signal drives the X' component"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn plots_and_csv_are_written_together() {
    let d = scratch("forced-files");
    let o = rotor(
        &[
            "response", "--model", "jeffcott", "--spin", "3", "--input", "F_x", "--output", "r",
            "--from", "1", "--to", "100", "--points", "200", "--csv", "r.csv", "--plot", "r.svg",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("r.csv")).expect("csv");
    assert!(
        csv.starts_with("f_hz,x_mag,x_phase_deg,x_re,x_im,y_mag"),
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 201);
    assert!(
        std::fs::read_to_string(d.join("r.svg"))
            .expect("svg")
            .contains("<svg")
    );
    for cmd in [
        vec![
            "noise", "--model", "jeffcott", "--spin", "3", "--output", "r", "--from", "1", "--to",
            "100", "--plot", "n.png", "--csv", "n.csv",
        ],
        [
            &CMRR[..],
            &[
                "--from", "0.2", "--to", "0.7", "--points", "50", "--plot", "c.png", "--csv",
                "c.csv",
            ],
        ]
        .concat(),
    ] {
        let o = rotor(&cmd, &d);
        assert!(o.status.success(), "{cmd:?}: {}", stderr(&o));
    }
    for f in ["n.png", "n.csv", "c.png", "c.csv"] {
        assert!(d.join(f).metadata().expect(f).len() > 100, "{f}");
    }
}

#[test]
fn inertial_response_is_the_steady_state_of_rotor_simulate() {
    // ggg-tilt at 2 Hz, damped by a non-rotating damper (slowest mode decays
    // at 0.066 1/s, so after 500 s the transient is e^-33 of its start), a
    // unit common-mode acceleration fixed along the laboratory's X from t = 0.
    let d = scratch("forced-steady");
    let set = ["--set", "Q=inf", "--set", "Gamma_NR=2e4"];
    let mut sim = vec![
        "simulate",
        "--model",
        "ggg-tilt",
        "--spin",
        "2",
        "--duration",
        "500",
        "--dt",
        "0.05",
        "--inertial-force",
        "a_x,a_y=1",
        "--csv",
        "sim.csv",
        "--plot",
        "none",
    ];
    sim.extend(set);
    ok(&rotor(&sim, &d));
    let csv = Csv::read(&d.join("sim.csv"));
    let rows = csv.numbers();
    let (cx, cy) = (csv.col("dR_io_x'"), csv.col("dR_io_y'"));
    let (cbx, cby) = (csv.col("dR_io_X"), csv.col("dR_io_Y"));
    // The equilibrium's separation, constant in the rotating frame.
    let (ex, ey) = (rows[0][cx], rows[0][cy]);

    let mut resp = vec!["--input-frame", "inertial", "--freq", "0", "--json"];
    resp.extend(set);
    let v = json(&rotor_with(&RESPONSE, &resp, &d));
    let terms = v["points"][0]["terms"].as_array().expect("terms").clone();
    let at = |t: f64| {
        let mut y = [0.0; 2];
        for term in &terms {
            let w = std::f64::consts::TAU * term["f_hz"].as_f64().expect("f");
            for (k, yk) in y.iter_mut().enumerate() {
                let (re, im) = c(&term["H"][k]);
                *yk += re * (w * t).cos() - im * (w * t).sin();
            }
        }
        y
    };
    let size = at(0.0)[0].abs();
    for row in &rows[rows.len() - 40..] {
        let t = row[0];
        let w = std::f64::consts::TAU * 2.0 * t;
        // Subtract the equilibrium, turning with the rotor.
        let fx = row[cbx] - (ex * w.cos() - ey * w.sin());
        let fy = row[cby] - (ex * w.sin() + ey * w.cos());
        let want = at(t);
        assert!(
            (fx - want[0]).abs() <= 1e-9 * size && (fy - want[1]).abs() <= 1e-9 * size,
            "t = {t}: simulate ({fx:e}, {fy:e}) vs response ({:e}, {:e})",
            want[0],
            want[1]
        );
    }
}

#[test]
fn campbell_modes_csv_has_a_whirl_and_a_label_per_tracked_mode() {
    let d = scratch("forced-modes-csv");
    let o = rotor(
        &[
            "campbell",
            "--model",
            "ggg-tilt",
            "--from",
            "1.5",
            "--to",
            "2.5",
            "--points",
            "5",
            "--csv",
            "c.csv",
            "--plot",
            "none",
            "--modes-csv",
            "m.csv",
        ],
        &d,
    );
    ok(&o);
    let csv = Csv::read(&d.join("m.csv"));
    let head = &csv.header;
    assert_eq!(head.len(), 1 + 2 * 12);
    assert_eq!((&*head[1], &*head[13]), ("whirl_1", "label_1"));
    for f in &csv.rows {
        let line = f.join(",");
        assert!(
            f[1..13]
                .iter()
                .all(|w| ["forward", "backward", "static", "image"].contains(&w.as_str()))
        );
        // Four of the twelve lines are the differential pair (and their mirrors).
        assert_eq!(
            f[13..].iter().filter(|l| **l == "differential").count(),
            4,
            "{line}"
        );
        assert_eq!(
            f[13..].iter().filter(|l| **l == "common").count(),
            8,
            "{line}"
        );
    }
}

#[test]
fn a_reader_that_stops_early_ends_the_run_quietly() {
    use std::io::Read;
    use std::process::Stdio;
    let d = scratch("forced-pipe");
    let mut child = Command::new(env!("CARGO_BIN_EXE_rotor"))
        // About 650 kB of JSON: more than a pipe holds, so rotor is still
        // writing when the reader is gone, however fast it runs.
        .args([
            "response", "--model", "ggg-tilt", "--spin", "2", "--input", "a_x", "--output",
            "dR_io", "--from", "0.01", "--to", "10", "--points", "2000", "--json",
        ])
        .current_dir(&d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Close our end of stdout.
    drop(child.stdout.take());
    let status = child.wait().expect("wait");
    let mut err = String::new();
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("read stderr");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(141), "{err}");
}

#[test]
fn the_unstable_note_names_the_growing_whirl_by_its_line_in_the_laboratory() {
    // At 2 Hz with Q = 510 the growing mode is the differential forward
    // whirl at 0.089491 Hz in the laboratory (`rotor modes`: mode 4); its
    // conjugate member, listed at 2ν_s − 0.089491 = 3.910509 Hz, is its
    // image and carries no motion there.
    let d = scratch("forced-unstable-note");
    let o = rotor_with(&NOISE, &["--freq", "2"], &d);
    let note = stderr(&o);
    assert!(
        note.contains("a forward whirl at 0.089491 Hz in the laboratory"),
        "{note}"
    );
    let modes = json(&rotor(
        &["modes", "--model", "ggg-tilt", "--spin", "2", "--json"],
        &d,
    ));
    let list = modes["modes"].as_array().expect("modes");
    let re = |m: &Value| m["re"].as_f64().expect("re");
    let top = list.iter().map(re).fold(f64::NEG_INFINITY, f64::max);
    let freqs: Vec<f64> = list
        .iter()
        .filter(|m| re(m) == top)
        .map(|m| m["freq_hz"].as_f64().expect("freq"))
        .collect();
    // Both members of the pair, listed at 0.089491 and 3.910509 Hz.
    assert_eq!(freqs.len(), 2, "{freqs:?}");
    assert!(
        freqs.iter().any(|f| (f - 0.089491).abs() < 1e-6),
        "{freqs:?}"
    );
    assert!(
        freqs.iter().any(|f| (f - 3.910509).abs() < 1e-6),
        "{freqs:?}"
    );
}

#[test]
fn plot_none_prints_the_table_and_writes_nothing() {
    let d = scratch("forced-plot-none");
    for args in [
        vec![
            "response", "--model", "jeffcott", "--spin", "3", "--input", "F_x", "--output", "r",
            "--freq", "1", "--plot", "none",
        ],
        vec![
            "noise", "--model", "jeffcott", "--spin", "3", "--output", "r", "--freq", "1",
            "--plot", "none",
        ],
        [&CMRR[..], &["--spins", "2", "--plot", "none"]].concat(),
    ] {
        let o = rotor(&args, &d);
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(out.lines().count() >= 3, "{args:?} printed {out:?}");
        assert!(!stderr(&o).contains("wrote"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read_dir(&d).expect("dir").count(), 0);
}
