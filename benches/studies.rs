//! The design studies on the bundled (generated) `ggg-tilt` model, one
//! core: a 10,000-point `modes` scan (Λ × ΔL, 100 × 100, at ν_s = 2 Hz;
//! target ≤ 0.1 s) and all parameter sensitivities of all modes at one
//! spin (target ≤ 1 ms); and `rotor symbolic` on ggg (the model file read,
//! lowered, the quantity derived, simplified and printed; target ≤ 50 ms).
//!
//! `cargo bench --bench studies`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rotor_sim::scan::{Analysis, Axis, Grid, scan};
use rotor_sim::{EquilibriumOptions, ModeOptions};

fn bench(c: &mut Criterion) {
    let model = rotor::bundled_model("ggg-tilt").expect("bundled ggg-tilt");
    let model = model.as_ref();
    let info = model.info();
    let p = info.default_params();
    let spin = 2.0;
    let axis = |name: &str, from: f64, to: f64| {
        let k = info.param_index(name).expect("param");
        Axis::range(k, name, from, to, 100, false).expect("axis")
    };
    let grid = Grid {
        axes: vec![axis("Lambda", 1.0, 4.0), axis("dL", -0.2, 0.0)],
    };
    let analysis = Analysis::Modes { spin_hz: spin };

    let mut g = c.benchmark_group("studies ggg-tilt");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("modes scan, 10000 points, one core", |b| {
        b.iter(|| {
            scan(
                model,
                &p,
                &grid,
                black_box(&analysis),
                0..10_000,
                1,
                &|_| {},
            )
            .len()
        })
    });
    let eq = rotor_sim::solve_equilibrium(
        model,
        spin,
        &p,
        &info.initial_guess,
        &EquilibriumOptions::default(),
    )
    .expect("equilibrium");
    let modes =
        rotor_sim::modes::modes(model, &eq.q, spin, &p, &ModeOptions::default()).expect("modes");
    let all: Vec<usize> = (0..p.len()).collect();
    g.sample_size(50).measurement_time(Duration::from_secs(3));
    g.bench_function("sensitivities, all parameters and modes", |b| {
        b.iter(|| {
            rotor_sim::sensitivities(model, &eq.q, black_box(spin), &p, &modes, &all)
                .expect("sensitivities")
                .modes
                .len()
        })
    });
    let ggg = format!("{}/models/ggg.rotor", env!("CARGO_MANIFEST_DIR"));
    g.sample_size(20).measurement_time(Duration::from_secs(5));
    for what in ["M", "A2", "B1"] {
        g.bench_function(format!("symbolic ggg {what}"), |b| {
            b.iter(|| {
                rotor_cli::symbolic(&["--model-file", &ggg, "--what", black_box(what)])
                    .expect("symbolic")
                    .len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
