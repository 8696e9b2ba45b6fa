//! The design-study commands end to end: `sensitivity` prints the documented
//! JSON in the order of `modes`, its derivatives agree with differences of
//! `modes` runs, and bad options are refused by name.

mod common;

use common::cli::{CMRR, Csv, fails_saying, json, keys, read, rotor, rotor_with, scratch, stderr};

/// The modes' non-rotating frequencies from `rotor modes --json`.
fn freqs(dir: &std::path::Path, set: &[String]) -> Vec<f64> {
    let mut args = vec!["modes", "--model", "ggg-tilt", "--spin", "2", "--json"];
    for s in set {
        args.extend(["--set", s.as_str()]);
    }
    let v = json(&rotor(&args, dir));
    v["modes"]
        .as_array()
        .expect("modes")
        .iter()
        .map(|m| m["freq_hz"].as_f64().expect("freq"))
        .collect()
}

#[test]
fn sensitivity_json_follows_modes_and_matches_differences_of_modes_runs() {
    let dir = scratch("sensitivity");
    let out = rotor(
        &[
            "sensitivity",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--params",
            "L_i,m_o",
            "--json",
        ],
        &dir,
    );
    let v = json(&out);
    assert_eq!(
        keys(&v),
        [
            "equilibrium",
            "model",
            "modes",
            "nonfinite",
            "params",
            "spin_hz"
        ]
    );
    assert_eq!(v["params"], serde_json::json!(["L_i", "m_o"]));
    assert_eq!(v["nonfinite"], serde_json::json!({}));
    // A parameter set to inf is named in `nonfinite`; its p·∂/∂p is null.
    let inf = json(&rotor(
        &[
            "sensitivity",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--set",
            "Q=inf",
            "--params",
            "Q,L_i",
            "--json",
        ],
        &dir,
    ));
    assert_eq!(inf["nonfinite"], serde_json::json!({"Q": "inf"}));
    assert!(inf["modes"][0]["p_d_freq_hz"]["Q"].is_null());
    assert!(inf["modes"][0]["p_d_freq_hz"]["L_i"].is_number());
    let modes = json(&rotor(
        &["modes", "--model", "ggg-tilt", "--spin", "2", "--json"],
        &dir,
    ));
    let (sm, mm) = (
        v["modes"].as_array().expect("modes"),
        modes["modes"].as_array().expect("modes"),
    );
    assert_eq!(sm.len(), mm.len());
    for (s, m) in sm.iter().zip(mm) {
        assert_eq!(
            keys(s),
            [
                "d_freq_hz",
                "d_re",
                "defective",
                "freq_hz",
                "im",
                "p_d_freq_hz",
                "p_d_re",
                "re"
            ]
        );
        for k in ["re", "im", "freq_hz"] {
            assert_eq!(s[k], m[k], "{k}");
        }
    }
    // ∂ν/∂L_i against differences of `modes` runs at L_i = 4.5 ± h and
    // ± h/2, Richardson-extrapolated.
    let (l, h) = (4.5, 1e-3);
    let at = |x: f64| freqs(&dir, &[format!("L_i={x:.17e}")]);
    let (up, down, up2, down2) = (at(l + h), at(l - h), at(l + h / 2.0), at(l - h / 2.0));
    let exact: Vec<f64> = sm
        .iter()
        .map(|s| s["d_freq_hz"]["L_i"].as_f64().expect("number"))
        .collect();
    let scale = exact.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(scale > 1e-3, "L_i moves the modes: {exact:?}");
    for k in 0..exact.len() {
        let d1 = (up[k] - down[k]) / (2.0 * h);
        let d2 = (up2[k] - down2[k]) / h;
        let fd = (4.0 * d2 - d1) / 3.0;
        assert!(
            (fd - exact[k]).abs() <= 1e-6 * scale,
            "mode {}: ∂ν/∂L_i = {} but differences of `modes` give {fd}",
            k + 1,
            exact[k]
        );
        let rel = sm[k]["p_d_freq_hz"]["L_i"].as_f64().expect("number");
        assert!((rel - l * exact[k]).abs() <= 1e-12 * scale * l);
    }
}

#[test]
fn sensitivity_table_is_sorted_by_influence_and_bad_options_are_named() {
    let dir = scratch("sensitivity-table");
    let out = rotor(
        &[
            "sensitivity",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--top",
            "3",
        ],
        &dir,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    // Each mode's rows: the influence column (p·∂ν/∂p) falls in magnitude.
    let mut tables = 0;
    for block in text.split("\nmode ").skip(1) {
        let influence: Vec<f64> = block
            .lines()
            .skip(2)
            .take_while(|l| !l.trim_start().starts_with('…'))
            .map(|l| {
                let cols: Vec<&str> = l.split_whitespace().collect();
                cols[3].parse::<f64>().expect("p·∂ν/∂p").abs()
            })
            .collect();
        assert_eq!(influence.len(), 3, "{block}");
        assert!(influence.windows(2).all(|w| w[0] >= w[1]), "{block}");
        tables += 1;
    }
    assert_eq!(tables, 12);
    let bad = rotor(
        &[
            "sensitivity",
            "--model",
            "ggg-tilt",
            "--spin",
            "2",
            "--params",
            "L_i,nope",
        ],
        &dir,
    );
    assert!(!bad.status.success());
    let err = stderr(&bad);
    assert!(err.contains("--params nope") && err.contains("valid:") && err.contains("Lambda"));
}

const GRID: [&str; 4] = ["--grid", "Lambda=1:4:7", "--grid", "dL=-0.2:0:20"];

fn scan(dir: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["scan", "--model", "ggg-tilt", "--spin", "2"];
    args.extend(GRID);
    rotor_with(&args, extra, dir)
}

#[test]
fn scan_rows_are_the_modes_of_each_point_and_shards_merge_to_the_whole() {
    let dir = scratch("scan");
    let whole = scan(&dir, &["--csv", "whole.csv", "--jobs", "2"]);
    assert!(whole.status.success(), "{}", stderr(&whole));
    let text = read(&dir.join("whole.csv"));
    let Csv { header, rows: data } = Csv::parse(&text);
    assert_eq!(header[..3], ["index", "Lambda", "dL"]);
    assert_eq!(header[3], "nu_1");
    assert_eq!(header[15], "re_1");
    assert_eq!(*header.last().expect("status"), "status");
    assert_eq!(data.len(), 140);
    // A block's first point (index 0) and points continued from their
    // neighbours agree with `rotor modes` at the same parameters.
    // (Index 20 and 60 start lines of the last axis, 63 and 64 end and
    // start a continuation block.)
    for index in [0usize, 1, 20, 37, 60, 63, 64, 139] {
        let r = &data[index];
        assert_eq!(r[0], index.to_string());
        assert_eq!(r.last().expect("status"), "ok");
        let set = [format!("Lambda={}", r[1]), format!("dL={}", r[2])];
        let mut args = vec!["modes", "--model", "ggg-tilt", "--spin", "2", "--json"];
        for s in &set {
            args.extend(["--set", s.as_str()]);
        }
        let m = json(&rotor(&args, &dir));
        let modes = m["modes"].as_array().expect("modes");
        for (k, md) in modes.iter().enumerate() {
            let (nu, re) = (
                md["freq_hz"].as_f64().expect("nu"),
                md["re"].as_f64().expect("re"),
            );
            let (snu, sre): (f64, f64) = (
                r[3 + k].parse().expect("nu"),
                r[15 + k].parse().expect("re"),
            );
            assert!(
                (snu - nu).abs() <= 1e-12 * nu.abs().max(1.0),
                "point {index} nu_{}: {snu} vs {nu}",
                k + 1
            );
            // Re s to rounding of |s| (continued against from scratch).
            let abs_s = re.hypot(md["im"].as_f64().expect("im"));
            assert!(
                (sre - re).abs() <= 1e-12 * abs_s,
                "point {index} re_{}: {sre} vs {re}",
                k + 1
            );
        }
    }
    // Three shards, merged, are the whole scan to the byte.
    let mut parts = Vec::new();
    for k in 1..=3 {
        let name = format!("part{k}.csv");
        let shard = format!("{k}/3");
        let o = scan(&dir, &["--csv", &name, "--shard", &shard, "--jobs", "1"]);
        assert!(o.status.success(), "{}", stderr(&o));
        parts.push(name);
    }
    let mut args = vec!["scan-merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend(["-o", "merged.csv"]);
    let o = rotor(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&dir.join("merged.csv")), text);
    // A shard twice, or one missing, is refused and writes nothing.
    let twice = rotor(
        &[
            "scan-merge",
            "part1.csv",
            "part1.csv",
            "part2.csv",
            "part3.csv",
            "-o",
            "bad.csv",
        ],
        &dir,
    );
    fails_saying(&twice, "is in both");
    let missing = rotor(
        &["scan-merge", "part1.csv", "part3.csv", "-o", "bad.csv"],
        &dir,
    );
    fails_saying(&missing, "are in no part");
    assert!(!dir.join("bad.csv").exists());
}

#[test]
fn an_interrupted_scan_resumes_to_the_same_file() {
    let dir = scratch("scan-resume");
    let o = scan(&dir, &["--csv", "full.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let full = read(&dir.join("full.csv"));
    // What an interruption leaves: the first rows, and a torn last line
    // (the first 64-point block is kept, the second redone).
    let lines: Vec<&str> = full.lines().collect();
    let mut partial = lines[..3 + 100].join("\n");
    partial.push('\n');
    partial.push_str(&lines[103][..10]);
    std::fs::write(dir.join("again.csv.part"), partial).expect("write");
    let fresh = scan(&dir, &["--csv", "again.csv"]);
    assert!(!fresh.status.success(), "a partial scan is not overwritten");
    assert!(stderr(&fresh).contains("--resume"), "{}", stderr(&fresh));
    let resumed = scan(&dir, &["--csv", "again.csv", "--resume"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(read(&dir.join("again.csv")), full);
    assert!(!dir.join("again.csv.part").exists());
    // A partial file of another scan is refused.
    std::fs::write(
        dir.join("other.csv.part"),
        full.replace("dL=-0.2:0:20", "dL=-0.3:0:20"),
    )
    .expect("write");
    let other = scan(&dir, &["--csv", "other.csv", "--resume"]);
    fails_saying(&other, "not this scan's");
}

#[test]
fn failed_points_are_rows_with_their_reason_and_all_failed_fails() {
    let dir = scratch("scan-failures");
    // In ggg's polar chart the tilt vanishes with the offset eps: singular.
    let args = [
        "scan",
        "--model",
        "ggg",
        "--spin",
        "2",
        "--grid",
        "eps=0,2e-3",
        "--csv",
        "f.csv",
    ];
    let o = rotor(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 of 2 points failed"),
        "{}",
        stderr(&o)
    );
    let text = read(&dir.join("f.csv"));
    let lines: Vec<&str> = text.lines().skip(3).collect();
    assert_eq!(lines.len(), 2);
    // The failed point: its index and parameter, empty values, and the
    // reason quoted (it has commas).
    let empty = ",".repeat(24);
    assert!(
        lines[0].starts_with(&format!("0,0{empty},\"singular")),
        "{}",
        lines[0]
    );
    assert!(lines[0].ends_with('"'));
    assert!(
        lines[1].starts_with("1,2e-3,") && lines[1].ends_with(",ok"),
        "{}",
        lines[1]
    );
    let mut strict = args[..args.len() - 2].to_vec();
    strict.extend(["--csv", "s.csv", "--strict"]);
    fails_saying(&rotor(&strict, &dir), "--strict: point 0: singular");
    assert!(!dir.join("s.csv").exists());
    let all = rotor(
        &[
            "scan", "--model", "ggg", "--spin", "2", "--grid", "eps=0,0", "--csv", "a.csv",
        ],
        &dir,
    );
    fails_saying(&all, "every point failed");
    assert!(!dir.join("a.csv").exists());
    // An instability search whose spin range was computed only in part
    // (ν_s = 0 is singular in ggg's polar chart) is a row marked
    // incomplete, and with --strict a failure.
    let args = [
        "scan",
        "--model",
        "ggg",
        "--grid",
        "Q=510",
        "--analysis",
        "instability",
        "--from",
        "0",
        "--to",
        "0.2",
        "--csv",
        "i.csv",
    ];
    let o = rotor(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(read(&dir.join("i.csv")).contains(",\"incomplete: "));
    let mut strict = args[..args.len() - 2].to_vec();
    strict.extend(["--csv", "is.csv", "--strict"]);
    fails_saying(&rotor(&strict, &dir), "--strict: point 0: incomplete: ");
    assert!(!dir.join("is.csv").exists());
}

#[test]
fn scan_merge_refuses_an_output_over_a_part_and_rows_not_written_by_scan() {
    let dir = scratch("scan-merge-over");
    for k in 1..=2 {
        let shard = format!("{k}/2");
        let csv = format!("s{k}.csv");
        let o = scan(&dir, &["--shard", &shard, "--csv", &csv]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // A partial file that is not a file is named, not read.
    std::fs::create_dir(dir.join("d.csv.part")).expect("mkdir");
    fails_saying(
        &scan(&dir, &["--csv", "d.csv", "--resume"]),
        "--resume: d.csv.part is not a regular file",
    );
    let before = read(&dir.join("s1.csv"));
    let o = rotor(&["scan-merge", "-o", "s1.csv", "s1.csv", "s2.csv"], &dir);
    fails_saying(&o, "part s1.csv is also the output -o s1.csv");
    // A hard link to a part is the same file.
    std::fs::hard_link(dir.join("s2.csv"), dir.join("link.csv")).expect("link");
    let o = rotor(&["scan-merge", "-o", "link.csv", "s1.csv", "s2.csv"], &dir);
    fails_saying(&o, "is also the output -o link.csv");
    assert_eq!(read(&dir.join("s1.csv")), before);
    let o = rotor(&["scan-merge", "-o", "all.csv", "s1.csv", "s2.csv"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    // A part edited by hand: a field too many, a cell that is not a number.
    let s2 = read(&dir.join("s2.csv"));
    let fourth = s2.lines().nth(3).expect("a row").to_string();
    for (edited, says) in [
        (fourth.replacen(",ok", ",1,ok", 1), "s2x.csv:4: the row has"),
        (
            {
                let mut cells: Vec<&str> = fourth.split(',').collect();
                cells[3] = "abc";
                cells.join(",")
            },
            "s2x.csv:4: `abc` is not a number",
        ),
    ] {
        std::fs::write(dir.join("s2x.csv"), s2.replacen(&fourth, &edited, 1)).expect("write");
        let o = rotor(&["scan-merge", "-o", "bad.csv", "s1.csv", "s2x.csv"], &dir);
        fails_saying(&o, says);
        assert!(!dir.join("bad.csv").exists());
    }
}

#[test]
fn scan_heat_map_and_bad_options_are_named() {
    let dir = scratch("scan-options");
    let o = scan(
        &dir,
        &["--csv", "h.csv", "--plot", "h.png", "--color", "nu_2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(dir.join("h.png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    for (args, says) in [
        (vec!["--grid", "nope=1:2:3"], "valid:"),
        (vec!["--grid", "Q=-1,5"], "Q"),
        (vec!["--grid", "Lambda=1:2:0"], "at least 2"),
        (vec!["--shard", "0/3"], "--shard 0/3"),
        (vec!["--plot", "p.png", "--color", "nope"], "--color nope"),
        (
            vec!["--log", "Lambda", "--grid", "Lambda=-1:1:3"],
            "one sign",
        ),
        // One axis past the grid's limit is refused before it is built.
        (
            vec!["--grid", "Lambda=1:2:99999999999"],
            "COUNT 99999999999 is more than",
        ),
        (vec!["--jobs", "100000"], "--jobs 100000: give 1 to 1024"),
        // Options that would be ignored are refused.
        (
            vec!["--set", "Lambda=2"],
            "the grid gives Lambda its values",
        ),
        (
            vec!["--analysis", "zero-spin"],
            "--spin 2: the zero-spin analysis",
        ),
    ] {
        let mut a = vec![
            "scan", "--model", "ggg-tilt", "--spin", "2", "--csv", "x.csv",
        ];
        if !args.contains(&"--grid") {
            a.extend(GRID);
        }
        a.extend(args.iter());
        let o = rotor(&a, &dir);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    assert!(!dir.join("x.csv").exists());
}

/// The last data row of a one-point scan, as numbers (status dropped).
fn one_row(dir: &std::path::Path, args: &[&str]) -> Vec<f64> {
    let mut a = vec![
        "scan",
        "--model",
        "ggg-tilt",
        "--grid",
        "Lambda=2.6",
        "--csv",
        "one.csv",
    ];
    a.extend(args);
    let o = rotor(&a, dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = Csv::read(&dir.join("one.csv"));
    let row = csv.rows.last().expect("row");
    assert_eq!(row.last().map(String::as_str), Some("ok"), "{row:?}");
    row[2..row.len() - 1]
        .iter()
        .map(|c| c.parse().expect("number"))
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

#[test]
fn scan_analyses_agree_with_their_own_commands() {
    let dir = scratch("scan-analyses");
    // instability: the count, the widest region and the largest growth.
    let set = ["--set", "Q=inf", "--set", "eps=0"];
    let mut args = vec!["--analysis", "instability", "--from", "0.05", "--to", "4"];
    args.extend(set);
    let row = one_row(&dir, &args);
    let mut inst = vec![
        "instability",
        "--model",
        "ggg-tilt",
        "--from",
        "0.05",
        "--to",
        "4",
        "--json",
    ];
    inst.extend(set);
    let v = json(&rotor(&inst, &dir));
    let regions = v["regions"].as_array().expect("regions");
    assert_eq!(row[0], regions.len() as f64);
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64().expect(k);
    let widest = regions
        .iter()
        .max_by(|a, b| {
            (f(a, "to_hz") - f(a, "from_hz")).total_cmp(&(f(b, "to_hz") - f(b, "from_hz")))
        })
        .expect("a region");
    assert!(close(row[1], f(widest, "from_hz")) && close(row[2], f(widest, "to_hz")));
    let top = regions
        .iter()
        .map(|r| f(r, "max_growth"))
        .fold(0.0, f64::max);
    assert!(close(row[3], top));
    // cmrr at 2 Hz.
    let row = one_row(
        &dir,
        &[
            "--analysis",
            "cmrr",
            "--spin",
            "2",
            "--common",
            "a_x",
            "--differential",
            "d_x",
            "--output",
            "dR_io",
        ],
    );
    let v = json(&rotor_with(&CMRR, &["--spins", "2", "--json"], &dir));
    assert!(close(
        row[0],
        v["points"][0]["cmrr"].as_f64().expect("cmrr")
    ));
    // The same for a signal fixed in the rotor, which differs from the lab's.
    let cmrr_args = [
        "--common",
        "a_x",
        "--differential",
        "d_x",
        "--output",
        "dR_io",
        "--signal",
        "rotor",
    ];
    let mut args = vec!["--analysis", "cmrr", "--spin", "2"];
    args.extend(cmrr_args);
    let rotor_row = one_row(&dir, &args);
    let mut args = vec!["cmrr", "--model", "ggg-tilt", "--spins", "2", "--json"];
    args.extend(cmrr_args);
    let v = json(&rotor(&args, &dir));
    assert!(close(
        rotor_row[0],
        v["points"][0]["cmrr"].as_f64().expect("cmrr")
    ));
    assert!(!close(rotor_row[0], row[0]));
    // selfcenter at 2 Hz: one distance per vector report.
    let row = one_row(&dir, &["--analysis", "selfcenter", "--spin", "2"]);
    let o = rotor(
        &[
            "selfcenter",
            "--model",
            "ggg-tilt",
            "--from",
            "2",
            "--to",
            "3",
            "--points",
            "2",
            "--csv",
            "s.csv",
            "--plot",
            "none",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let at2 = Csv::read(&dir.join("s.csv")).numbers()[0][1..].to_vec();
    assert_eq!(row.len(), at2.len());
    assert!(
        row.iter().zip(&at2).all(|(a, b)| close(*a, *b)),
        "{row:?} vs {at2:?}"
    );
    // zero-spin: the modes at rest.
    let row = one_row(&dir, &["--analysis", "zero-spin"]);
    let v = json(&rotor(
        &["modes", "--model", "ggg-tilt", "--spin", "0", "--json"],
        &dir,
    ));
    let modes = v["modes"].as_array().expect("modes");
    for (k, m) in modes.iter().enumerate() {
        let nu = m["freq_hz"].as_f64().expect("nu");
        assert!(
            (row[k] - nu).abs() <= 1e-12 * nu.abs().max(1.0),
            "nu_{}: {} vs {nu}",
            k + 1,
            row[k]
        );
    }
}
