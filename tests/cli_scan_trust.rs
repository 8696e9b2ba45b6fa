//! What `rotor scan --resume` and `rotor scan-merge` read back is checked:
//! parts and partial files are regular files of bounded size, a grid's size
//! is checked before anything is allocated, the fingerprint changes with the
//! model file, and any model name keeps to its field of the definition line.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::cli::{fails_saying, rotor, scratch, stderr};

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).expect("read")
}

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

/// A successful run.
fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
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

#[test]
fn parts_and_resume_files_are_regular_files_of_bounded_size() {
    let dir = scratch("trust-regular");
    let fifo = dir.join("fifo.csv");
    ok(&Command::new("mkfifo").arg(&fifo).output().expect("mkfifo"));
    fails_saying(
        &rotor_within(&["scan-merge", "fifo.csv", "-o", "m.csv"], &dir, 30),
        "part fifo.csv is not a regular file but a FIFO (named pipe); a scan CSV is a regular \
         file that `rotor scan` wrote",
    );
    fails_saying(
        &rotor_within(&["scan-merge", "/dev/zero", "-o", "m.csv"], &dir, 30),
        "part /dev/zero is not a regular file but a character device",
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
