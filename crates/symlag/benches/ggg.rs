//! Time the GGG rotor pipeline of shared/docs/physics.md §4 in a fresh arena: build
//! L, take M = ∂²L/∂q̇∂q̇, A2 = ∂²L/∂q∂q, C2 = C − Cᵀ with C = ∂²L/∂q∂q̇, all
//! at q̇ = 0 (by `subs`), the residual ∂L/∂q at q̇ = 0 and its Jacobian, and
//! build one CSE tape over all 150 outputs. Target: under 20 ms. Also the
//! same outputs with the rates zeroed before differentiating by q, L alone,
//! and one evaluation of the tape.
//!
//! `cargo bench -p symlag --bench ggg`

use std::collections::HashMap;
use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use symlag::{Ctx, Tape};

#[path = "../tests/common/ggg.rs"]
#[allow(dead_code)]
mod ggg;

fn report(p: &ggg::Params) {
    let (cx, g, lin, tape) = ggg::pipeline(p);
    let mut inputs = g.q.to_vec();
    inputs.extend(g.qd);
    inputs.push(g.nu_s);
    let l = Tape::build(&cx, &inputs, &[g.lagrangian]).expect("bound");
    eprintln!("GGG L alone: {}", l.counts);
    eprintln!(
        "GGG linearisation ({} outputs): {}; arena {} nodes",
        lin.outputs().len(),
        tape.counts,
        cx.len()
    );
    let (cx, _, _, tape) = ggg::pipeline_with(p, ggg::linearise_subs_early);
    eprintln!(
        "GGG linearisation, rates zeroed early: {}; arena {} nodes",
        tape.counts,
        cx.len()
    );
}

/// Where the pipeline's time goes: the median over a few runs of each stage
/// of [`ggg::linearise`], repeated here step by step.
fn stages(p: &ggg::Params) {
    let names = [
        "build L",
        "d2L/dqd dqd (M)",
        "d2L/dq dq (A2)",
        "d2L/dq dqd (C)",
        "subs qd = 0 (M, A2, C)",
        "C2, residual, Jacobian",
        "Tape::build",
    ];
    let mut times = vec![Vec::new(); names.len()];
    for _ in 0..31 {
        let mut t = Instant::now();
        let mut lap = |k: usize| {
            times[k].push(t.elapsed().as_secs_f64() * 1e6);
            t = Instant::now();
        };
        let cx = Ctx::new();
        let g = ggg::build(&cx, p);
        lap(0);
        let l = g.lagrangian;
        let m = cx.hessian_block(l, &g.qd, &g.qd);
        lap(1);
        let a2 = cx.hessian_block(l, &g.q, &g.q);
        lap(2);
        let c = cx.hessian_block(l, &g.q, &g.qd);
        lap(3);
        let zero = cx.zero();
        let rates: HashMap<_, _> = g.qd.iter().map(|&r| (r, zero)).collect();
        let mut memo = HashMap::new();
        let mut all = m;
        all.extend(a2);
        all.extend(c);
        let all = cx.subs_many(&all, &rates, &mut memo);
        lap(4);
        let n = ggg::N;
        let c = &all[2 * n * n..];
        let mut outs = all[..2 * n * n].to_vec();
        outs.extend((0..n * n).map(|jk| cx.sub(c[jk], c[(jk % n) * n + jk / n])));
        let res = cx.gradient(l, &g.q);
        let res = cx.subs_many(&res, &rates, &mut memo);
        outs.extend(res.iter().flat_map(|&r| cx.gradient(r, &g.q)));
        outs.extend(res);
        lap(5);
        black_box(Tape::build(&cx, &ggg::tape_inputs(&g), &outs).expect("bound"));
        lap(6);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let meds: Vec<f64> = times.iter_mut().map(median).collect();
    let total: f64 = meds.iter().sum();
    eprintln!("GGG pipeline stages (median of 31 runs, µs):");
    for (n, t) in names.iter().zip(&meds) {
        eprintln!("  {n:<24} {t:>8.0}  {:>4.0}%", 100.0 * t / total);
    }
    eprintln!("  {:<24} {total:>8.0}", "sum");
}

fn bench(c: &mut Criterion) {
    let p = ggg::Params::ggg();
    report(&p);
    stages(&p);
    let mut group = c.benchmark_group("ggg");
    group.bench_function("build L", |b| {
        b.iter(|| {
            let cx = Ctx::new();
            black_box(ggg::build(&cx, black_box(&p)).lagrangian)
        })
    });
    group.bench_function("pipeline", |b| {
        b.iter(|| black_box(ggg::pipeline(black_box(&p))).3.ops.len())
    });
    group.bench_function("pipeline, rates zeroed early", |b| {
        b.iter(|| {
            let r = ggg::pipeline_with(black_box(&p), ggg::linearise_subs_early);
            black_box(r).3.ops.len()
        })
    });
    let (_, _, _, tape) = ggg::pipeline(&p);
    let x = [0.01, 0.2, -0.02, 0.1, 0.015, -0.3, 1.3];
    let mut work = vec![0.0; tape.work_len()];
    let mut out = vec![0.0; tape.outputs.len()];
    group.bench_function("tape eval", |b| {
        b.iter(|| {
            tape.eval(black_box(&x), &mut work, &mut out);
            black_box(out[0])
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
