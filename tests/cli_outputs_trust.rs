//! Output files that cannot be written, or that would destroy what the run
//! reads, are refused by name before any work; the partial scan file is
//! never written through a link; long names work; and file errors are said
//! in words.

use std::path::Path;
use std::process::Output;

mod common;

use common::cli::{fails_saying, names_in, read, rotor, rotor_with, scratch, stderr};

const CAMPBELL: [&str; 9] = [
    "campbell", "--model", "jeffcott", "--from", "1", "--to", "60", "--points", "5",
];

fn campbell(dir: &Path, extra: &[&str]) -> Output {
    rotor_with(&CAMPBELL, extra, dir)
}

/// A small 2-D scan of the Jeffcott rotor (144 points, two blocks).
fn scan(dir: &Path, extra: &[&str]) -> Output {
    let args = [
        "scan",
        "--model",
        "jeffcott",
        "--spin",
        "1",
        "--grid",
        "k=1:2:12",
        "--grid",
        "eps=0.1:0.2:12",
    ];
    rotor_with(&args, extra, dir)
}

/// A failed run whose message names `option` and `path`, in words.
fn refused(o: &Output, option: &str, path: &str) {
    assert!(
        !o.status.success(),
        "succeeded; expected {option} {path} refused"
    );
    let e = stderr(o);
    assert!(
        e.contains(&format!("{option} {path}")),
        "{option} {path}: {e}"
    );
    in_words(o);
}

/// No error number or debug formatting in the message.
fn in_words(o: &Output) {
    let e = stderr(o);
    for bad in ["os error", "Os {", "kind:", "code:"] {
        assert!(!e.contains(bad), "{bad:?} in: {e}");
    }
}

#[test]
fn an_output_that_names_a_directory_or_lies_under_a_file_is_refused_before_any_work() {
    let d = scratch("trust-dirname");
    std::fs::create_dir(d.join("sub")).expect("mkdir");
    std::fs::write(d.join("file.txt"), "x").expect("write");
    // A link to a name with a trailing slash names a directory too.
    std::os::unix::fs::symlink("nowhere/", d.join("link.png")).expect("symlink");
    let keep = || std::fs::write(d.join("out.csv"), "precious").expect("write");
    let dir_names = ["out.png/", "sub/.", "sub/..", "sub/", ".", "link.png"];
    for bad in dir_names {
        keep();
        let o = campbell(&d, &["--csv", "out.csv", "--plot", bad]);
        refused(&o, "--plot", bad);
        let o = campbell(&d, &["--csv", bad, "--plot", "none"]);
        refused(&o, "--csv", bad);
        assert_eq!(read(&d.join("out.csv")), "precious", "--plot {bad}");
        // The scan: no CSV, no partial file.
        let o = scan(&d, &["--csv", "o.csv", "--plot", bad, "--color", "nu_1"]);
        refused(&o, "--plot", bad);
        let o = scan(&d, &["--csv", bad]);
        refused(&o, "--csv", bad);
        assert_eq!(
            names_in(&d),
            ["file.txt", "link.png", "out.csv", "sub"],
            "{bad}"
        );
        assert!(names_in(&d.join("sub")).is_empty());
    }
    // A folder on the way that is a file.
    let o = campbell(&d, &["--csv", "file.txt/x.csv", "--plot", "none"]);
    refused(&o, "--csv", "file.txt/x.csv");
    assert!(
        stderr(&o).contains("file.txt is not a directory"),
        "{}",
        stderr(&o)
    );
    let o = campbell(&d, &["--csv", "out.csv", "--plot", "file.txt/a/b.png"]);
    refused(&o, "--plot", "file.txt/a/b.png");
    assert!(
        stderr(&o).contains("file.txt is not a directory"),
        "{}",
        stderr(&o)
    );
    assert_eq!(read(&d.join("out.csv")), "precious");
    assert_eq!(names_in(&d), ["file.txt", "link.png", "out.csv", "sub"]);
}

#[test]
fn long_output_names_work() {
    let d = scratch("trust-long");
    // 250 bytes each: legal names, whatever the temporary files are called.
    let csv = format!("{}.csv", "c".repeat(246));
    let png = format!("{}.png", "p".repeat(246));
    let o = campbell(&d, &["--csv", &csv, "--plot", &png]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join(&csv).is_file() && d.join(&png).is_file());
    // A scan's partial file is the CSV's name and `.part`: 255 bytes fit.
    let scan_csv = format!("{}.csv", "s".repeat(246));
    let o = scan(&d, &["--csv", &scan_csv]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join(&scan_csv).is_file());
    assert_eq!(names_in(&d), [csv, png, scan_csv]);
}

#[test]
fn an_output_that_is_an_input_is_refused_naming_both() {
    let d = scratch("trust-input");
    let model = std::fs::read(common::model_path("jeffcott")).expect("model");
    std::fs::write(d.join("j.rotor"), &model).expect("write");
    std::fs::hard_link(d.join("j.rotor"), d.join("hard.rotor")).expect("link");
    std::os::unix::fs::symlink("j.rotor", d.join("soft.csv")).expect("symlink");
    std::fs::create_dir(d.join("sub")).expect("mkdir");
    let fast = ["--from", "1", "--to", "60", "--points", "5"];
    for out in [
        "j.rotor",
        "hard.rotor",
        "soft.csv",
        "sub/../j.rotor",
        "./j.rotor",
    ] {
        let mut args = vec!["campbell", "--model-file", "j.rotor", "--plot", "none"];
        args.extend(fast);
        args.extend(["--csv", out]);
        let o = rotor(&args, &d);
        refused(&o, "--csv", out);
        assert!(
            stderr(&o).contains("--model-file j.rotor"),
            "{}",
            stderr(&o)
        );
        let o = rotor(
            &[
                "simulate",
                "--model-file",
                "j.rotor",
                "--spin",
                "1",
                "--duration",
                "0.1",
                "--plot",
                "none",
                "--csv",
                out,
            ],
            &d,
        );
        refused(&o, "--csv", out);
        let o = rotor(
            &[
                "scan",
                "--model-file",
                "j.rotor",
                "--spin",
                "1",
                "--grid",
                "k=1:2:3",
                "--csv",
                out,
            ],
            &d,
        );
        refused(&o, "--csv", out);
        assert!(
            stderr(&o).contains("--model-file j.rotor"),
            "{}",
            stderr(&o)
        );
        assert_eq!(std::fs::read(d.join("j.rotor")).expect("read"), model);
    }
    assert_eq!(
        names_in(&d),
        ["hard.rotor", "j.rotor", "soft.csv", "sub"],
        "no stray files"
    );

    // scan-merge: the plot over a part, by its name or a hard link.
    for k in 1..=2 {
        let shard = format!("{k}/2");
        let csv = format!("s{k}.csv");
        let o = scan(&d, &["--shard", &shard, "--csv", &csv]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::fs::copy(d.join("s2.csv"), d.join("p.png")).expect("copy");
    std::fs::hard_link(d.join("s2.csv"), d.join("h.png")).expect("link");
    let part = read(&d.join("s2.csv"));
    for (plot, parts) in [
        ("p.png", ["s1.csv", "p.png"]),
        ("h.png", ["s1.csv", "s2.csv"]),
    ] {
        let mut args = vec![
            "scan-merge",
            "-o",
            "m.csv",
            "--plot",
            plot,
            "--color",
            "nu_1",
        ];
        args.extend(parts);
        let o = rotor(&args, &d);
        refused(&o, "--plot", plot);
        assert!(stderr(&o).contains("part "), "{}", stderr(&o));
        assert_eq!(read(&d.join(plot)), part, "{plot} was replaced");
        assert!(!d.join("m.csv").exists());
    }
}

#[test]
fn file_errors_are_said_in_words_with_the_path_and_option() {
    let d = scratch("trust-words");
    let model = std::fs::read(common::model_path("jeffcott")).expect("model");
    std::fs::write(d.join("j.rotor"), &model).expect("write");
    std::fs::create_dir(d.join("loop")).expect("mkdir");
    std::os::unix::fs::symlink("b", d.join("loop/a")).expect("symlink");
    std::os::unix::fs::symlink("a", d.join("loop/b")).expect("symlink");
    let huge = format!("{}.rotor", "h".repeat(300));
    let huge_csv = format!("{}.csv", "h".repeat(300));
    let fast = [
        "--from", "1", "--to", "60", "--points", "5", "--plot", "none",
    ];
    let with_model = |path: &str| {
        let mut args = vec!["campbell", "--model-file", path];
        args.extend(fast);
        rotor(&args, &d)
    };
    for (path, says) in [
        ("missing.rotor", "no such file"),
        ("nodir/j.rotor", "no such file"),
        ("j.rotor/x.rotor", "j.rotor is not a directory"),
        ("loop/a", "symbolic links"),
        (huge.as_str(), "too long"),
    ] {
        let o = with_model(path);
        refused(&o, "--model-file", path);
        fails_saying(&o, says);
    }
    for (path, says) in [
        ("loop/a", "symbolic links"),
        ("j.rotor/x.csv", "j.rotor is not a directory"),
        ("nodir/x.csv", "does not exist"),
        (huge_csv.as_str(), "too long"),
    ] {
        let o = campbell(&d, &["--csv", path, "--plot", "none"]);
        refused(&o, "--csv", path);
        fails_saying(&o, says);
    }
    // scan-merge's parts.
    for (path, says) in [
        ("missing.csv", "no such file"),
        ("j.rotor/s.csv", "j.rotor is not a directory"),
        ("loop/a", "symbolic links"),
    ] {
        let o = rotor(&["scan-merge", "-o", "m.csv", path], &d);
        refused(&o, "part", path);
        fails_saying(&o, says);
    }
    // Permission denied (not for root, whom permissions do not stop).
    let root = std::process::Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0"));
    if !root {
        use std::os::unix::fs::PermissionsExt;
        std::fs::create_dir(d.join("closed")).expect("mkdir");
        std::fs::write(d.join("closed/m.rotor"), &model).expect("write");
        let set = |mode| {
            std::fs::set_permissions(d.join("closed"), std::fs::Permissions::from_mode(mode))
                .expect("chmod")
        };
        set(0o000);
        let o = with_model("closed/m.rotor");
        let o2 = campbell(&d, &["--csv", "closed/x.csv", "--plot", "none"]);
        set(0o555);
        let o3 = campbell(&d, &["--csv", "closed/x.csv", "--plot", "none"]);
        set(0o755);
        refused(&o, "--model-file", "closed/m.rotor");
        fails_saying(&o, "permission denied");
        refused(&o2, "--csv", "closed/x.csv");
        fails_saying(&o2, "permission denied");
        refused(&o3, "--csv", "closed/x.csv");
        fails_saying(&o3, "permission denied");
    }
    assert_eq!(names_in(&d), ["j.rotor", "loop"]);
}

#[test]
fn the_partial_scan_file_is_never_written_through_a_link() {
    let d = scratch("trust-part-link");
    std::fs::create_dir(d.join("elsewhere")).expect("mkdir");
    // A dangling link: its target is not created.
    std::os::unix::fs::symlink("elsewhere/new.txt", d.join("o.csv.part")).expect("symlink");
    for resume in [false, true] {
        let mut args = vec!["--csv", "o.csv"];
        if resume {
            args.push("--resume");
        }
        let o = scan(&d, &args);
        refused(&o, "--csv", "o.csv");
        assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
        assert!(names_in(&d.join("elsewhere")).is_empty());
        assert!(!d.join("o.csv").exists());
    }
    // A link to a partial scan: neither resumed through nor cut.
    let o = scan(&d, &["--csv", "whole.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let head: String = read(&d.join("whole.csv"))
        .lines()
        .take(3)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("elsewhere/real.part"), &head).expect("write");
    std::os::unix::fs::symlink("elsewhere/real.part", d.join("l.csv.part")).expect("symlink");
    let o = scan(&d, &["--csv", "l.csv", "--resume"]);
    refused(&o, "--csv", "l.csv");
    assert_eq!(read(&d.join("elsewhere/real.part")), head);
    assert!(
        std::fs::symlink_metadata(d.join("l.csv.part"))
            .expect("link")
            .file_type()
            .is_symlink()
    );
    assert!(!d.join("l.csv").exists());
}

#[test]
fn a_partial_file_name_beyond_the_limit_is_refused_up_front() {
    let d = scratch("trust-part-long");
    // 252 bytes: the partial file's 257 do not fit.
    let long = format!("{}.csv", "x".repeat(248));
    let o = scan(&d, &["--csv", &long]);
    refused(&o, "--csv", &long);
    assert!(stderr(&o).contains("255 bytes"), "{}", stderr(&o));
    assert!(names_in(&d).is_empty());
}

#[test]
fn a_resumed_partial_file_is_not_an_output() {
    let d = scratch("trust-resumed");
    // A plot that is a hard or a symbolic link to the partial file to resume.
    let whole = {
        let o = scan(&d, &["--csv", "whole.csv"]);
        assert!(o.status.success(), "{}", stderr(&o));
        read(&d.join("whole.csv"))
    };
    let head: String = whole.lines().take(3).map(|l| format!("{l}\n")).collect();
    std::fs::write(d.join("r.csv.part"), &head).expect("write");
    std::fs::hard_link(d.join("r.csv.part"), d.join("hard.png")).expect("link");
    std::os::unix::fs::symlink("r.csv.part", d.join("soft.png")).expect("symlink");
    for plot in ["hard.png", "soft.png"] {
        let o = scan(
            &d,
            &[
                "--csv", "r.csv", "--resume", "--plot", plot, "--color", "nu_1",
            ],
        );
        refused(&o, "--plot", plot);
        assert!(stderr(&o).contains("--resume r.csv.part"), "{}", stderr(&o));
        assert_eq!(read(&d.join("r.csv.part")), head);
        assert!(!d.join("r.csv").exists());
    }
}
