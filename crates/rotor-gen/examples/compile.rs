//! Compile a model file and print what the generator produced: timings,
//! operation counts and (with `--emit`) the generated Rust.
//!
//! `cargo run --release -p rotor-gen --example compile -- models/ggg.rotor [--emit]`
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: compile MODEL_FILE [--emit]");
        std::process::exit(2);
    };
    let t0 = Instant::now();
    match rotor_gen::compile_file(Path::new(path)) {
        Ok(m) => {
            let t1 = Instant::now();
            let file = rotor_gen::emit::emit_file(&m);
            let ta = Instant::now();
            let _ = rotor_gen::emit::format_file(&file);
            let tb = Instant::now();
            println!("syn tree {:?}, prettyplease {:?}", ta - t1, tb - ta);
            let t1 = Instant::now();
            let src = std::fs::read_to_string(path).unwrap_or_default();
            let rust = rotor_gen::generate_source(&m, path, &src);
            let t2 = Instant::now();
            println!(
                "model {} ({} coordinates, {} parameters)",
                m.meta.name,
                m.n(),
                m.meta.params.len()
            );
            println!(
                "lower {:?}, derive {:?}, cse {:?}; emit {:?}; total {:?}",
                m.timings.lower,
                m.timings.derive,
                m.timings.cse,
                t2 - t1,
                t2 - t0
            );
            println!("residual+jacobian: {}", m.residual.counts);
            println!("five matrices:     {}", m.matrices.counts);
            println!("reports:           {}", m.report.counts);
            println!("generated Rust: {} lines", rust.lines().count());
            if args.iter().any(|a| a == "--emit") {
                println!("{rust}");
            }
        }
        Err(e) => {
            eprint!("{e}");
            std::process::exit(1);
        }
    }
}
