//! Output files that cannot be written, or that would destroy what the run
//! reads, are refused by name before any work; the partial scan file is
//! never written through a link; long names work; and file errors are said
//! in words.

use std::path::Path;
use std::process::Output;

mod common;

use common::cli::{rotor, scratch, stderr};

const CAMPBELL: [&str; 9] = [
    "campbell", "--model", "jeffcott", "--from", "1", "--to", "60", "--points", "5",
];

fn campbell(dir: &Path, extra: &[&str]) -> Output {
    let mut args = CAMPBELL.to_vec();
    args.extend_from_slice(extra);
    rotor(&args, dir)
}

/// A small 2-D scan of the Jeffcott rotor (144 points, two blocks).
fn scan(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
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
    args.extend_from_slice(extra);
    rotor(&args, dir)
}

fn names_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).expect("read")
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
