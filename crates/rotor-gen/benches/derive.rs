//! Time the compilation of `models/ggg.rotor`: `compile_str` (parse,
//! validate, lower, derive, CSE), then `generate_source` (emission to a
//! `syn` tree + prettyplease), and the two halves of that separately.
//! Target: all stages under 20 ms together. Prints the op count of the
//! five-matrix tape once (CasADi's is 2,034).
//!
//! `cargo bench -p rotor-gen --bench derive`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};

const SOURCE: &str = include_str!("../../../models/ggg.rotor");

fn bench(c: &mut Criterion) {
    let compiled = rotor_gen::compile_str("ggg", "models/ggg.rotor", SOURCE).expect("ggg compiles");
    let t = compiled.timings;
    eprintln!(
        "ggg five-matrix tape: {}; one compile: lower {:?}, derive {:?}, cse {:?}",
        compiled.matrices.counts, t.lower, t.derive, t.cse
    );
    let mut g = c.benchmark_group("ggg.rotor");
    g.sample_size(20);
    g.bench_function("compile_str", |b| {
        b.iter(|| rotor_gen::compile_str("ggg", "models/ggg.rotor", black_box(SOURCE)).unwrap())
    });
    g.bench_function("generate_source", |b| {
        b.iter(|| rotor_gen::generate_source(black_box(&compiled), "models/ggg.rotor", SOURCE))
    });
    g.bench_function("emit_file (syn tree)", |b| {
        b.iter(|| rotor_gen::emit::emit_file(black_box(&compiled)))
    });
    let file = rotor_gen::emit::emit_file(&compiled);
    g.bench_function("format_file (prettyplease)", |b| {
        b.iter(|| rotor_gen::emit::format_file(black_box(&file)))
    });
    g.bench_function("compile_str + generate_source", |b| {
        b.iter(|| {
            let m = rotor_gen::compile_str("ggg", "models/ggg.rotor", black_box(SOURCE)).unwrap();
            rotor_gen::generate_source(&m, "models/ggg.rotor", SOURCE)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
