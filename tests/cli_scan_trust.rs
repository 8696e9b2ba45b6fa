//! What `rotor scan --resume` and `rotor scan-merge` read back is checked:
//! parts and partial files are regular files of bounded size.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::cli::{fails_saying, scratch, stderr};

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
