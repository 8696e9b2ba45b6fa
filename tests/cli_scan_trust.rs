//! What `rotor scan --resume` and `rotor scan-merge` read back is checked:
//! parts are regular files of bounded size, a grid's size is checked before
//! anything is allocated, every row is the point its index says (in its
//! shard, in order, with the grid's values, finite values and a well-formed
//! status), the fingerprint changes with the model file, any model name
//! keeps to its field of the definition line, and grid parameters cannot
//! take a column's name.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::cli::{fails_saying, ok, read, rotor, scratch, stderr};

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).expect("write");
}

/// The bundled Jeffcott rotor's model file.
fn jeffcott() -> String {
    read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models/jeffcott.rotor"))
}

/// `rotor ARGS` in `dir`, which must end within `secs` seconds (else it is
/// killed and the test fails: a read that hangs).
fn rotor_within(args: &[&str], dir: &Path, secs: u64) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rotor"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run rotor");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("rotor {args:?} did not end within {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// `text` with its line `n` (1-based) replaced by `line`.
fn with_line(text: &str, n: usize, line: &str) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    lines[n - 1] = line;
    let mut out = lines.join("\n");
    out.push('\n');
    out
}

/// Line `n` (1-based) of `text`.
fn line(text: &str, n: usize) -> &str {
    text.lines().nth(n - 1).expect("line")
}

/// The first `n` lines of `text`, each with its newline.
fn head(text: &str, n: usize) -> String {
    text.lines().take(n).map(|l| format!("{l}\n")).collect()
}

/// A Jeffcott scan at 1 Hz over a 200-point grid (shard `shard`, if any).
fn jeffcott_scan(dir: &Path, model: &[&str], csv: &str, shard: Option<&str>) -> Output {
    let mut args = vec!["scan", "--spin", "1", "--csv", csv];
    args.extend(model);
    args.extend(["--grid", "k=1e7:4e7:100", "--grid", "m=500,700"]);
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    rotor(&args, dir)
}

const JEFFCOTT: [&str; 2] = ["--model", "jeffcott"];

#[test]
fn parts_and_resume_files_are_regular_files_of_bounded_size() {
    let dir = scratch("trust-regular");
    let fifo = dir.join("fifo.csv");
    ok(&Command::new("mkfifo").arg(&fifo).output().expect("mkfifo"));
    fails_saying(
        &rotor_within(&["scan-merge", "fifo.csv", "-o", "m.csv"], &dir, 30),
        "part fifo.csv: is a FIFO (named pipe); give a regular file",
    );
    fails_saying(
        &rotor_within(&["scan-merge", "/dev/zero", "-o", "m.csv"], &dir, 30),
        "part /dev/zero: is a character device; give a regular file",
    );
    // A file past the limit is refused by its size, unread (it is sparse).
    let big = std::fs::File::create(dir.join("big.csv")).expect("create");
    big.set_len((1 << 30) + 1).expect("grow");
    fails_saying(
        &rotor_within(&["scan-merge", "big.csv", "-o", "m.csv"], &dir, 30),
        "part big.csv is larger than 1073741824 bytes (the parts of a scan have at most 1 GiB \
         together)",
    );
    assert!(!dir.join("m.csv").exists());
    // The same for the partial file --resume continues.
    ok(&Command::new("mkfifo")
        .arg(dir.join("r.csv.part"))
        .output()
        .expect("mkfifo"));
    let args = [
        "scan",
        "--model",
        "jeffcott",
        "--spin",
        "1",
        "--grid",
        "k=1e7:4e7:3",
        "--resume",
    ];
    let mut a = args.to_vec();
    a.extend(["--csv", "r.csv"]);
    fails_saying(
        &rotor_within(&a, &dir, 30),
        "--resume: r.csv.part is not a regular file but a FIFO",
    );
    std::fs::rename(dir.join("big.csv"), dir.join("b.csv.part")).expect("rename");
    let mut a = args.to_vec();
    a.extend(["--csv", "b.csv"]);
    fails_saying(
        &rotor_within(&a, &dir, 30),
        "--resume: b.csv.part is larger than 1073741824 bytes",
    );
}

#[test]
fn a_grid_too_large_is_refused_before_anything_is_allocated() {
    let dir = scratch("trust-grid-size");
    // (`--jobs 0` fails after the grid is made: a grid let through fails
    // at once, without being computed.)
    for (grid, says) in [
        (
            vec!["--grid", "k=1e7:4e7:1000000000"],
            "--grid k=1e7:4e7:1000000000: COUNT 1000000000 is more than the 10000000 points a \
             scan takes",
        ),
        (
            vec!["--grid", "k=1e7:4e7:9000000", "--grid", "m=1:2:9000000"],
            "--grid: the grid has 9000000×9000000 points, more than the 10000000 a scan takes",
        ),
        // Within the points a scan takes, but each row costs: 9 values.
        (
            vec!["--grid", "k=1e7:4e7:4000000"],
            "--grid: the grid's 4000000 points make a CSV of up to 1332000000 bytes (9 values a \
             row, up to 333 bytes), more than the 1073741824 bytes (1 GiB)",
        ),
    ] {
        for resume in [false, true] {
            let mut a = vec![
                "scan", "--model", "jeffcott", "--spin", "1", "--jobs", "0", "--csv", "x.csv",
            ];
            a.extend(&grid);
            if resume {
                a.push("--resume");
            }
            let o = rotor_within(&a, &dir, 60);
            assert_eq!(o.status.code(), Some(1), "{a:?}: {}", stderr(&o));
            fails_saying(&o, says);
        }
    }
    // A definition line edited to a grid of 1e18 points, or of a size
    // other than its points=, is refused before the grid is made.
    ok(&rotor(
        &[
            "scan",
            "--model",
            "jeffcott",
            "--spin",
            "1",
            "--grid",
            "k=1e7:4e7:3",
            "--grid",
            "m=500,700",
            "--csv",
            "s.csv",
        ],
        &dir,
    ));
    let s = read(&dir.join("s.csv"));
    for (grid, says) in [
        (
            "grid=k=1e7:4e7:1000000000000000000;m=500,700",
            "e.csv:1: grid=k=1e7:4e7:1000000000000000000;m=500,700: the axis k has \
             1000000000000000000 points, more than the 10000000 a scan takes",
        ),
        (
            "grid=k=1e7:4e7:5000000;m=1:2:5000000",
            "e.csv:1: the grid's axes make 5000000×5000000 points, more than the 10000000 a scan \
             takes",
        ),
        (
            "grid=k=1e7:4e7:4;m=500,700",
            "e.csv:1: points=6, but the grid's axes make 8 points (4×2)",
        ),
    ] {
        let edited = s.replacen("grid=k=1e7:4e7:3;m=500,700", grid, 1);
        assert_ne!(edited, s);
        write(&dir.join("e.csv"), &edited);
        let o = rotor_within(
            &[
                "scan-merge",
                "e.csv",
                "-o",
                "m.csv",
                "--plot",
                "m.png",
                "--color",
                "nu_1",
            ],
            &dir,
            60,
        );
        assert_eq!(o.status.code(), Some(1), "{grid}: {}", stderr(&o));
        fails_saying(&o, says);
    }
    // (Its rows, of two grid values, are dropped: the header has one.)
    let many = head(&s, 3)
        .replacen("grid=k=1e7:4e7:3;m=500,700", "grid=k=1e7:4e7:4000000", 1)
        .replacen("points=6", "points=4000000", 1)
        .replacen("index,k,m,", "index,k,", 1);
    write(&dir.join("e.csv"), &many);
    fails_saying(
        &rotor_within(&["scan-merge", "e.csv", "-o", "m.csv"], &dir, 60),
        "e.csv:1: the grid's 4000000 points make a CSV of up to 1332000000 bytes",
    );
    assert!(!dir.join("m.csv").exists());
}

#[test]
fn resume_keeps_only_the_shards_rows_in_order() {
    let dir = scratch("trust-resume-rows");
    ok(&jeffcott_scan(&dir, &JEFFCOTT, "full.csv", None));
    let full = read(&dir.join("full.csv"));
    let rows: Vec<&str> = full.lines().skip(3).collect();
    assert_eq!(rows.len(), 200);
    // Each row once, in order, and a torn last line: resumed to the same
    // file.
    let mut part = head(&full, 3 + 100);
    part.push_str(&rows[100][..8]);
    write(&dir.join("good.csv.part"), &part);
    ok(&jeffcott_scan(
        &dir,
        &[JEFFCOTT[0], JEFFCOTT[1], "--resume"],
        "good.csv",
        None,
    ));
    assert_eq!(read(&dir.join("good.csv")), full);
    let resume = |name: &str, text: &str, shard: Option<&str>| {
        write(&dir.join(format!("{name}.part")), text);
        jeffcott_scan(&dir, &[JEFFCOTT[0], JEFFCOTT[1], "--resume"], name, shard)
    };
    // The first 128 rows twice: 256 rows for 200 points.
    let mut twice = head(&full, 3 + 128);
    for r in &rows[..128] {
        twice.push_str(r);
        twice.push('\n');
    }
    fails_saying(
        &resume("twice.csv", &twice, None),
        "--resume: twice.csv.part:132: the row is grid point 0, but the shard's rows are its \
         indices 0..200 in order, so this one is 128",
    );
    assert!(!dir.join("twice.csv").exists());
    // Two rows swapped.
    let swapped = with_line(&with_line(&head(&full, 3 + 70), 9, rows[6]), 10, rows[5]);
    fails_saying(
        &resume("swapped.csv", &swapped, None),
        "--resume: swapped.csv.part:9: the row is grid point 6",
    );
    // A row of the other shard in shard 1/2 (indices 0..128).
    ok(&jeffcott_scan(&dir, &JEFFCOTT, "s1.csv", Some("1/2")));
    let s1 = read(&dir.join("s1.csv"));
    let outside = with_line(&head(&s1, 3 + 70), 14, rows[150]);
    fails_saying(
        &resume("outside.csv", &outside, Some("1/2")),
        "--resume: outside.csv.part:14: grid index 150 is not one of this shard's indices 0..128",
    );
    // A row that is not the point of its index.
    let moved = rows[10].replacen(",500,", ",700,", 1);
    fails_saying(
        &resume(
            "moved.csv",
            &with_line(&head(&full, 3 + 70), 14, &moved),
            None,
        ),
        "--resume: moved.csv.part:14: m is `700` where grid point 10 has m = 500",
    );
}

#[test]
fn the_fingerprint_changes_with_a_force_of_the_model_file() {
    let dir = scratch("trust-fingerprint");
    let source = jeffcott();
    let edited = source.replacen("[F_x, F_y, 0]", "[3*F_x, F_y, 0]", 1);
    assert_ne!(edited, source);
    let model = ["--model-file", "m.rotor"];
    write(&dir.join("m.rotor"), &source);
    ok(&jeffcott_scan(&dir, &model, "p1.csv", Some("1/2")));
    ok(&jeffcott_scan(&dir, &model, "full.csv", None));
    let full = read(&dir.join("full.csv"));
    write(&dir.join("m.rotor"), &edited);
    ok(&jeffcott_scan(&dir, &model, "p2.csv", Some("2/2")));
    fails_saying(
        &rotor(&["scan-merge", "p1.csv", "p2.csv", "-o", "m.csv"], &dir),
        "p2.csv is from another scan than p1.csv",
    );
    assert!(!dir.join("m.csv").exists());
    // --resume does not continue the old model's rows with the new one's.
    write(&dir.join("r.csv.part"), &head(&full, 3 + 70));
    let mut args = model.to_vec();
    args.push("--resume");
    fails_saying(
        &jeffcott_scan(&dir, &args, "r.csv", None),
        "--resume: r.csv.part is not this scan's partial file",
    );
    // The same file again is the same scan.
    write(&dir.join("m.rotor"), &source);
    ok(&jeffcott_scan(&dir, &model, "p2.csv", Some("2/2")));
    ok(&rotor(
        &["scan-merge", "p1.csv", "p2.csv", "-o", "m.csv"],
        &dir,
    ));
    assert_eq!(read(&dir.join("m.csv")), full);
}

#[test]
fn scan_merge_checks_each_row_against_the_definition() {
    let dir = scratch("trust-merge-rows");
    ok(&jeffcott_scan(&dir, &JEFFCOTT, "p1.csv", Some("1/2")));
    ok(&jeffcott_scan(&dir, &JEFFCOTT, "p2.csv", Some("2/2")));
    ok(&rotor(
        &["scan-merge", "p1.csv", "p2.csv", "-o", "m.csv"],
        &dir,
    ));
    let p1 = read(&dir.join("p1.csv"));
    let p2 = read(&dir.join("p2.csv"));
    // Line 9 is grid point 5: k = 1e7 + 2 · 3e7/99, m = 700.
    let row = line(&p1, 9);
    let cells: Vec<&str> = row.split(',').collect();
    assert_eq!((cells[0], cells[2]), ("5", "700"), "{row}");
    let with_cell = |k: usize, v: &str| {
        let mut c = cells.clone();
        c[k] = v;
        c.join(",")
    };
    let k_of_7 = line(&p1, 11).split(',').nth(1).expect("k").to_string();
    let values = cells[3..cells.len() - 1].join(",");
    let empty = ",".repeat(7);
    let p2_row = line(&p2, 4 + 150 - 128).to_string();
    for (edited, says) in [
        (
            with_cell(1, &k_of_7),
            format!(
                "p1x.csv:9: k is `{k_of_7}` where grid point 5 has k = {}",
                cells[1]
            ),
        ),
        (
            with_cell(3, "NaN"),
            "p1x.csv:9: nu_1 is `NaN` in a row of status ok, where a computed nu_1 is a finite \
             number"
                .into(),
        ),
        (
            with_cell(7, "inf"),
            "p1x.csv:9: re_1 is `inf` in a row of status ok".into(),
        ),
        (with_cell(4, ""), "p1x.csv:9: nu_2 is `` in a row".into()),
        (
            with_cell(0, "+5"),
            "p1x.csv:9: `+5` is not a grid index".into(),
        ),
        (
            with_cell(0, "05"),
            "p1x.csv:9: `05` is not a grid index".into(),
        ),
        (
            row.replacen(",ok", ",\"singular", 1),
            "p1x.csv:9: the status's quotes are unbalanced".into(),
        ),
        (
            format!("5,{},{},{empty},\"a\"b\"", cells[1], cells[2]),
            "p1x.csv:9: the status's quotes are unbalanced".into(),
        ),
        (
            format!("5,{},{},{values},\"singular\"", cells[1], cells[2]),
            "p1x.csv:9: a failed point's values are empty, but nu_1 is".into(),
        ),
        (
            p2_row.clone(),
            "p1x.csv:9: grid index 150 is not one of this shard's indices 0..128".into(),
        ),
    ] {
        write(&dir.join("p1x.csv"), &with_line(&p1, 9, &edited));
        let o = rotor(&["scan-merge", "p1x.csv", "p2.csv", "-o", "bad.csv"], &dir);
        fails_saying(&o, &says);
        assert!(!dir.join("bad.csv").exists());
    }
    // A shard line that is not the shard's.
    write(
        &dir.join("p1x.csv"),
        &with_line(&p1, 2, "# shard 1/2: indices 0..100"),
    );
    fails_saying(
        &rotor(&["scan-merge", "p1x.csv", "p2.csv", "-o", "bad.csv"], &dir),
        "p1x.csv:2: indices 0..100 are not shard 1/2 of the grid's 200 points (that is indices \
         0..128)",
    );
    // What the writer leaves empty is merged: failed points (ggg's polar
    // chart is singular at eps = 0) and an instability search that found
    // no region.
    ok(&rotor(
        &[
            "scan",
            "--model",
            "ggg",
            "--spin",
            "2",
            "--grid",
            "eps=0,2e-3",
            "--csv",
            "f.csv",
        ],
        &dir,
    ));
    assert!(read(&dir.join("f.csv")).contains(",\"singular"));
    ok(&rotor(&["scan-merge", "f.csv", "-o", "fm.csv"], &dir));
    ok(&rotor(
        &[
            "scan",
            "--model",
            "jeffcott",
            "--analysis",
            "instability",
            "--from",
            "1",
            "--to",
            "2",
            "--step",
            "0.5",
            "--grid",
            "k=1e7,2e7",
            "--csv",
            "i.csv",
        ],
        &dir,
    ));
    let i = read(&dir.join("i.csv"));
    assert!(line(&i, 4).starts_with("0,1e7,0,,,,,ok"), "{i}");
    ok(&rotor(&["scan-merge", "i.csv", "-o", "im.csv"], &dir));
    // ... but not a region count left empty.
    write(&dir.join("ix.csv"), &with_line(&i, 4, "0,1e7,,,,,,ok"));
    fails_saying(
        &rotor(&["scan-merge", "ix.csv", "-o", "bad.csv"], &dir),
        "ix.csv:4: regions is `` in a row of status ok",
    );
}

#[test]
fn any_model_name_keeps_to_its_field_of_the_definition_line() {
    let dir = scratch("trust-names");
    let name = "q grid=b;c,d:e%f\"g\nh points=1 \\";
    let file = format!("{name}.rotor");
    write(&dir.join(&file), &jeffcott());
    let model = ["--model-file", file.as_str()];
    ok(&jeffcott_scan(&dir, &model, "p1.csv", Some("1/2")));
    ok(&jeffcott_scan(&dir, &model, "p2.csv", Some("2/2")));
    ok(&jeffcott_scan(&dir, &model, "full.csv", None));
    let full = read(&dir.join("full.csv"));
    assert_eq!(full.lines().count(), 3 + 200);
    assert!(line(&full, 2).starts_with("# shard 1/1: "), "{full}");
    ok(&rotor(
        &[
            "scan-merge",
            "p1.csv",
            "p2.csv",
            "-o",
            "m.csv",
            "--plot",
            "m.png",
            "--color",
            "nu_1",
        ],
        &dir,
    ));
    assert_eq!(read(&dir.join("m.csv")), full);
    let png = std::fs::read(dir.join("m.png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    // And --resume recognises its own definition line.
    write(&dir.join("r.csv.part"), &head(&full, 3 + 70));
    let mut args = model.to_vec();
    args.push("--resume");
    ok(&jeffcott_scan(&dir, &args, "r.csv", None));
    assert_eq!(read(&dir.join("r.csv")), full);
}

#[test]
fn grid_parameters_named_as_a_csv_column_are_refused() {
    let dir = scratch("trust-columns");
    let source = jeffcott().replacen(
        "param c_nr",
        "param index = 1 in (0, inf)\nparam status = 1 in (0, inf)\n\
         param nu_1 = 1 in (0, inf)\nparam dist_R = 1 in (0, inf)\nparam c_nr",
        1,
    );
    write(&dir.join("clash.rotor"), &source);
    for (grid, analysis, column) in [
        ("index=1,2", "modes", "`index` of its own (the grid index)"),
        (
            "status=1,2",
            "modes",
            "`status` of its own (each point's status)",
        ),
        (
            "nu_1=1,2",
            "modes",
            "`nu_1` of its own (a column of the modes analysis)",
        ),
        (
            "dist_R=1,2",
            "selfcenter",
            "`dist_R` of its own (a column of the selfcenter analysis)",
        ),
    ] {
        let o = rotor(
            &[
                "scan",
                "--model-file",
                "clash.rotor",
                "--spin",
                "1",
                "--analysis",
                analysis,
                "--grid",
                "k=1e7,2e7",
                "--grid",
                grid,
                "--csv",
                "c.csv",
            ],
            &dir,
        );
        let name = grid.split('=').next().expect("name");
        fails_saying(
            &o,
            &format!("--grid {name}=…: the scan's CSV has a column {column}"),
        );
        assert!(!dir.join("c.csv").exists());
    }
    // Not a column of this analysis: scanned.
    ok(&rotor(
        &[
            "scan",
            "--model-file",
            "clash.rotor",
            "--spin",
            "1",
            "--grid",
            "dist_R=1,2",
            "--csv",
            "c.csv",
        ],
        &dir,
    ));
    // A header edited to name a column twice is refused by scan-merge.
    let c = read(&dir.join("c.csv"));
    write(&dir.join("cx.csv"), &c.replacen(",nu_2,", ",nu_1,", 1));
    fails_saying(
        &rotor(&["scan-merge", "cx.csv", "-o", "m.csv"], &dir),
        "cx.csv:3: the header names `nu_1` twice",
    );
}
