//! Golden test: the generated Rust for a small model, compared line by line.
//! Re-bless with `BLESS=1 cargo test -p rotor-gen --test golden`.

use std::path::Path;

fn check_golden(model: &str) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let src_path = dir.join(format!("{model}.rotor"));
    let source = std::fs::read_to_string(&src_path).expect("golden model file");
    let display = format!("tests/golden/{model}.rotor");
    let compiled =
        rotor_gen::compile_str(model, &display, &source).unwrap_or_else(|e| panic!("{e}"));
    let got = rotor_gen::generate_source(&compiled, &display, &source);
    let golden_path = dir.join(format!("{model}.rs.golden"));
    if std::env::var_os("BLESS").is_some() {
        std::fs::write(&golden_path, &got).expect("write golden");
        return;
    }
    let want = std::fs::read_to_string(&golden_path).unwrap_or_else(|_| {
        panic!(
            "missing {}; run with BLESS=1 to create it",
            golden_path.display()
        )
    });
    if got != want {
        let mut diff = String::new();
        let (g, w): (Vec<&str>, Vec<&str>) = (got.lines().collect(), want.lines().collect());
        for i in 0..g.len().max(w.len()) {
            let (a, b) = (w.get(i).copied(), g.get(i).copied());
            if a != b {
                diff.push_str(&format!(
                    "line {}:\n  - {}\n  + {}\n",
                    i + 1,
                    a.unwrap_or("<none>"),
                    b.unwrap_or("<none>")
                ));
                if diff.lines().count() > 60 {
                    diff.push_str("  ...\n");
                    break;
                }
            }
        }
        panic!(
            "generated Rust for {model} differs from {} (BLESS=1 to accept):\n{diff}",
            golden_path.display()
        );
    }
}

#[test]
fn pendulum_generated_rust_matches_golden() {
    check_golden("pendulum");
}

#[test]
fn generation_is_deterministic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/ggg.rotor");
    let source = std::fs::read_to_string(&dir).expect("ggg model");
    let a = rotor_gen::compile_str("ggg", "models/ggg.rotor", &source).expect("compiles");
    let b = rotor_gen::compile_str("ggg", "models/ggg.rotor", &source).expect("compiles");
    assert_eq!(
        rotor_gen::generate_source(&a, "models/ggg.rotor", &source),
        rotor_gen::generate_source(&b, "models/ggg.rotor", &source)
    );
}
