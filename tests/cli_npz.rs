//! `--npz`: the same data as the CSV, bit for bit, as arrays named like its
//! columns, read back with a zip reader and an independent `.npy` parser.

mod common;

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use common::cli::{
    Csv, RESPONSE, fails_saying, names_in, ok, read, rotor, rotor_with, scratch, stderr,
};
use npyz::NpyFile;

/// Every array of an `.npz` file, as its shape and its `.npy` bytes.
fn arrays(path: &Path) -> HashMap<String, Vec<u8>> {
    let file = std::fs::File::open(path).expect("npz written");
    let mut zip = zip::ZipArchive::new(file).expect("a zip archive");
    let mut out = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).expect("entry");
        let name = entry
            .name()
            .strip_suffix(".npy")
            .expect(".npy entry")
            .to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).expect("read entry");
        out.insert(name, bytes);
    }
    out
}

fn real(a: &HashMap<String, Vec<u8>>, name: &str) -> (Vec<u64>, Vec<f64>) {
    let npy = NpyFile::new(&a[name][..]).expect("npy");
    (npy.shape().to_vec(), npy.into_vec().expect("f8"))
}

fn complex(a: &HashMap<String, Vec<u8>>, name: &str) -> Vec<rotor_sim::c64> {
    NpyFile::new(&a[name][..])
        .expect("npy")
        .into_vec()
        .expect("c16")
}

fn words(a: &HashMap<String, Vec<u8>>, name: &str) -> Vec<String> {
    NpyFile::new(&a[name][..])
        .expect("npy")
        .into_vec()
        .expect("<U")
}

/// The CSV at `path` as columns of text, by header name.
fn csv_columns(path: &Path) -> HashMap<String, Vec<String>> {
    Csv::read(path).columns()
}

fn numbers(col: &[String]) -> Vec<u64> {
    col.iter()
        .map(|v| v.parse::<f64>().expect("number").to_bits())
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn response_npz_holds_the_csv_numbers() {
    let d = scratch("npz-response");
    let args = [
        "response", "--model", "ggg-tilt", "--spin", "2", "--input", "F_x", "--output", "dR_io",
        "--from", "0.001", "--to", "10", "--points", "300", "--csv", "r.csv", "--npz", "r.npz",
    ];
    ok(&rotor(&args, &d));
    let a = arrays(&d.join("r.npz"));
    let c = csv_columns(&d.join("r.csv"));
    let mut names: Vec<&str> = a.keys().map(String::as_str).collect();
    names.sort();
    assert_eq!(names, ["f_hz", "x", "y", "z"]);
    let (shape, f) = real(&a, "f_hz");
    assert_eq!(shape, [300]);
    assert_eq!(bits(&f), numbers(&c["f_hz"]));
    for k in ["x", "y", "z"] {
        let h = complex(&a, k);
        let re: Vec<f64> = h.iter().map(|z| z.re).collect();
        let im: Vec<f64> = h.iter().map(|z| z.im).collect();
        assert_eq!(bits(&re), numbers(&c[&format!("{k}_re")]), "{k}");
        assert_eq!(bits(&im), numbers(&c[&format!("{k}_im")]), "{k}");
    }
}

#[test]
fn inertial_response_npz_has_one_row_per_term() {
    let d = scratch("npz-inertial");
    let args = [
        "--input-frame",
        "inertial",
        "--from",
        "0.01",
        "--to",
        "10",
        "--points",
        "40",
        "--csv",
        "r.csv",
        "--npz",
        "r.npz",
    ];
    ok(&rotor_with(&RESPONSE, &args, &d));
    let a = arrays(&d.join("r.npz"));
    let c = csv_columns(&d.join("r.csv"));
    assert_eq!(words(&a, "term"), c["term"]);
    assert_eq!(bits(&real(&a, "term_f_hz").1), numbers(&c["term_f_hz"]));
    let y = complex(&a, "Y");
    assert_eq!(
        bits(&y.iter().map(|z| z.im).collect::<Vec<_>>()),
        numbers(&c["Y_im"])
    );
}

#[test]
fn campbell_npz_holds_the_csv_and_the_modes_csv_and_replaces_the_default_csv() {
    let d = scratch("npz-campbell");
    let sweep = [
        "campbell", "--model", "ggg", "--from", "0.01", "--to", "5", "--points", "120", "--plot",
        "none",
    ];
    ok(&rotor_with(&sweep, &["--npz", "c.npz"], &d));
    assert_eq!(
        names_in(&d),
        ["c.npz"],
        "--npz alone writes no campbell.csv"
    );
    ok(&rotor_with(
        &sweep,
        &["--csv", "c.csv", "--modes-csv", "m.csv"],
        &d,
    ));
    let a = arrays(&d.join("c.npz"));
    let c = csv_columns(&d.join("c.csv"));
    let m = csv_columns(&d.join("m.csv"));
    let (shape, nu) = real(&a, "nu");
    let modes = shape[1] as usize;
    assert_eq!(shape, [120, 12]);
    assert_eq!(bits(&real(&a, "nu_s").1), numbers(&c["nu_s"]));
    let (whirl, label) = (words(&a, "whirl"), words(&a, "label"));
    for (name, data) in [("nu", nu), ("re", real(&a, "re").1), ("w", real(&a, "w").1)] {
        for k in 0..modes {
            let col: Vec<f64> = data.iter().skip(k).step_by(modes).copied().collect();
            assert_eq!(
                bits(&col),
                numbers(&c[&format!("{name}_{}", k + 1)]),
                "{name}_{}",
                k + 1
            );
        }
    }
    for k in 0..modes {
        let col =
            |w: &[String]| -> Vec<String> { w.iter().skip(k).step_by(modes).cloned().collect() };
        assert_eq!(col(&whirl), m[&format!("whirl_{}", k + 1)]);
        assert_eq!(col(&label), m[&format!("label_{}", k + 1)]);
    }
}

#[test]
fn noise_npz_holds_the_csv_columns() {
    let d = scratch("npz-noise");
    let args = [
        "noise",
        "--model",
        "ggg-tilt",
        "--spin",
        "2",
        "--output",
        "R_o",
        "--component",
        "x",
        "--from",
        "0.01",
        "--to",
        "10",
        "--points",
        "50",
        "--refer-to",
        "a_x",
        "--csv",
        "n.csv",
        "--npz",
        "n.npz",
    ];
    ok(&rotor(&args, &d));
    let a = arrays(&d.join("n.npz"));
    let c = csv_columns(&d.join("n.csv"));
    assert_eq!(a.len(), c.len());
    for (name, col) in &c {
        let (shape, v) = real(&a, name);
        assert_eq!(shape, [50]);
        assert_eq!(bits(&v), numbers(col), "{name}");
    }
}

#[test]
fn scan_npz_holds_the_csv_columns_numbered_ones_as_one_array() {
    let d = scratch("npz-scan");
    let args = [
        "scan",
        "--model",
        "ggg",
        "--grid",
        "Lambda=1:4:6",
        "--grid",
        "dL=-0.2:0:5",
        "--spin",
        "2",
        "--analysis",
        "modes",
        "--csv",
        "s.csv",
        "--npz",
        "s.npz",
    ];
    ok(&rotor(&args, &d));
    let a = arrays(&d.join("s.npz"));
    let c = csv_columns(&d.join("s.csv"));
    for name in ["index", "Lambda", "dL"] {
        assert_eq!(bits(&real(&a, name).1), numbers(&c[name]), "{name}");
    }
    for name in ["nu", "re"] {
        let (shape, v) = real(&a, name);
        assert_eq!(shape, [30, 12]);
        for k in 0..12 {
            let col: Vec<f64> = v.iter().skip(k).step_by(12).copied().collect();
            assert_eq!(bits(&col), numbers(&c[&format!("{name}_{}", k + 1)]));
        }
    }
    assert_eq!(words(&a, "status"), c["status"]);
    // Empty cells (no instability region) are NaN.
    let args = [
        "scan",
        "--model",
        "jeffcott",
        "--grid",
        "k=0:2:5",
        "--analysis",
        "instability",
        "--from",
        "0",
        "--to",
        "5",
        "--step",
        "0.1",
        "--csv",
        "i.csv",
        "--npz",
        "i.npz",
    ];
    ok(&rotor(&args, &d));
    let a = arrays(&d.join("i.npz"));
    let c = csv_columns(&d.join("i.csv"));
    for (name, col) in &c {
        if name == "status" {
            assert_eq!(&words(&a, name), col);
            continue;
        }
        let v = real(&a, name).1;
        for (x, cell) in v.iter().zip(col) {
            match cell.as_str() {
                "" => assert!(x.is_nan(), "{name}"),
                s => assert_eq!(x.to_bits(), s.parse::<f64>().unwrap().to_bits(), "{name}"),
            }
        }
    }
}

/// A scan asked only for `--npz` keeps its record in binary (`FILE.part`
/// as it goes) and writes no CSV; an interrupted one resumes from that
/// record to the same file, and a record that is not this scan's, or not
/// as `rotor scan` writes it, is refused.
#[test]
fn an_npz_scan_keeps_a_binary_record_that_resume_continues() {
    let d = scratch("npz-scan-record");
    // eps = 0 makes some points singular: failed rows, or with --strict
    // the end of the run (after the chunk that holds the first of them).
    let scan = |extra: &[&str]| {
        let base = [
            "scan",
            "--model",
            "ggg",
            "--spin",
            "2",
            "--grid",
            "eps=1e-3,0",
            "--grid",
            "dL=-0.2:0:100",
        ];
        rotor_with(&base, extra, &d)
    };
    ok(&scan(&["--npz", "full.npz"]));
    ok(&scan(&["--csv", "both.csv", "--npz", "both.npz"]));
    let full = std::fs::read(d.join("full.npz")).expect("full.npz");
    assert_eq!(full, std::fs::read(d.join("both.npz")).expect("both.npz"));
    assert!(!d.join("scan.csv").exists() && !d.join("full.npz.part").exists());
    // Interrupted: --strict stops the run; its rows are in the record.
    let o = scan(&["--npz", "r.npz", "--strict"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("the rows so far are in r.npz.part"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("r.npz").exists());
    let part = std::fs::read(d.join("r.npz.part")).expect("r.npz.part");
    ok(&scan(&["--npz", "r.npz", "--resume"]));
    assert_eq!(std::fs::read(d.join("r.npz")).expect("r.npz"), full);
    assert!(!d.join("r.npz.part").exists());
    // The first lines, then rows of 8 + 8 × 26 bytes, a status and a
    // CRC-32 (4 bytes).
    let body = part
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .nth(3)
        .expect("four first lines")
        .0
        + 1;
    let head = std::str::from_utf8(&part[..body]).expect("text lines");
    assert!(
        head.lines().nth(3).unwrap().starts_with("# rows in binary"),
        "{head}"
    );
    // A torn record: cut inside row 100.
    let mut at = body;
    for _ in 0..100 {
        at += 8 + 8 * 26;
        at += match part[at] {
            0 => 1,
            _ => 5 + u32::from_le_bytes(part[at + 1..at + 5].try_into().unwrap()) as usize,
        };
        at += 4;
    }
    std::fs::write(d.join("t.npz.part"), &part[..at + 20]).expect("write");
    ok(&scan(&["--npz", "t.npz", "--resume"]));
    assert_eq!(std::fs::read(d.join("t.npz")).expect("t.npz"), full);
    // Row 3 (its first rows are ok: 221 bytes each) damaged: one bit of its
    // dL (its third number).
    let row3 = body + 2 * (8 + 8 * 26 + 1 + 4);
    let mut bad = part.clone();
    bad[row3 + 16] ^= 4;
    std::fs::write(d.join("b.npz.part"), &bad).expect("write");
    fails_saying(
        &scan(&["--npz", "b.npz", "--resume"]),
        &format!(
            "--resume: b.npz.part:row 3 (byte {row3}): the row's CRC-32 is not that of its bytes"
        ),
    );
    assert!(!d.join("b.npz").exists());
    // A row whose CRC-32 holds but whose dL is not its point's.
    let dl = (row3 + 16)..(row3 + 24);
    bad[dl.clone()].copy_from_slice(&0.5f64.to_le_bytes());
    let crc = crc32fast::hash(&bad[row3..row3 + 217]);
    bad[row3 + 217..row3 + 221].copy_from_slice(&crc.to_le_bytes());
    std::fs::write(d.join("b.npz.part"), &bad).expect("write");
    fails_saying(
        &scan(&["--npz", "b.npz", "--resume"]),
        &format!(
            "--resume: b.npz.part:row 3 (byte {row3}): dL is 0.5 where grid point 2 has dL = -0.19"
        ),
    );
    // Row 1's status byte damaged (ok → a reason follows): refused, not
    // taken for a torn row and cut with all that follows.
    let mut bad = part.clone();
    bad[body + 216] = 1;
    std::fs::write(d.join("s.npz.part"), &bad).expect("write");
    let o = scan(&["--npz", "s.npz", "--resume"]);
    assert!(!o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("s.npz.part:row 1 (byte {body}): ")),
        "{}",
        stderr(&o)
    );
    // The record in the other form than the run's (one FILE given to --csv
    // in one run and to --npz alone in another): said which option wrote it.
    let csv = read(&d.join("both.csv"));
    std::fs::write(d.join("c.npz.part"), &csv).expect("write");
    fails_saying(
        &scan(&["--npz", "c.npz", "--resume"]),
        "--resume: c.npz.part is this scan's partial file as CSV text, from `--csv c.npz`: \
         resume it with --csv c.npz",
    );
    std::fs::write(d.join("p.part"), &part).expect("write");
    fails_saying(
        &scan(&["--csv", "p", "--resume"]),
        "--resume: p.part is this scan's partial file in binary, from `--npz p` alone: resume \
         it with --npz p and no --csv",
    );
    // Nor is it taken up, or left behind, by a resumed run with --csv.
    fails_saying(
        &scan(&["--npz", "p", "--csv", "p.csv", "--resume"]),
        "--resume: p.part is the partial scan of `--npz p` alone; resume it without --csv",
    );
    // scan-merge joins CSVs.
    fails_saying(
        &rotor(&["scan-merge", "p.part", "-o", "m.csv"], &d),
        "part p.part is a scan's partial file in binary (the record of `rotor scan --npz` \
         alone), not a scan CSV",
    );
}
