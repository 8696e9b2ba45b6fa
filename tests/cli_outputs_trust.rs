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
