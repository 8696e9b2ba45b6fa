//! The forced response of the bundled (generated) `ggg-tilt` model on one
//! core: the rotating-frame transfer function dR_io / a_x at ν_s = 2 Hz at
//! 1000 frequencies (log-spaced 0.01..10 Hz; target ≤ 1 ms) one by one and
//! four side by side (`Plant::frequency_response`, as `rotor response`), the plant
//! itself (equilibrium excluded), the thermal noise at the same 1000
//! frequencies, and a 1000-spin CMRR sweep (a_x against d_x, 0.05..4 Hz,
//! equilibria by continuation; target ≤ 5 ms).
//!
//! `cargo bench --bench forced`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rotor_sim::forced::{Workspace, input_indices, output_rows};
use rotor_sim::{CmrrSetup, CmrrSignal, EquilibriumOptions, Plant, cmrr_sweep};

fn bench(c: &mut Criterion) {
    let model = rotor::bundled_model("ggg-tilt").expect("bundled ggg-tilt");
    let model = model.as_ref();
    let info = model.info();
    let p = info.default_params();
    let spin = 2.0;
    let eq = rotor_sim::solve_equilibrium(
        model,
        spin,
        &p,
        &info.initial_guess,
        &EquilibriumOptions::default(),
    )
    .expect("equilibrium");
    let ins = input_indices(info, &["a_x"]).expect("a_x");
    let outs = output_rows(info, &["dR_io"]).expect("dR_io");
    let plant = Plant::new(model, &eq.q, spin, &p, &ins, &outs).expect("plant");
    let freqs: Vec<f64> = (0..1000)
        .map(|k| 10f64.powf(-2.0 + 3.0 * k as f64 / 999.0))
        .collect();

    let mut g = c.benchmark_group("forced ggg-tilt");
    g.sample_size(50).measurement_time(Duration::from_secs(3));
    g.bench_function("transfer function, 1000 frequencies", |b| {
        let mut ws = Workspace::default();
        let mut h = Vec::new();
        b.iter(|| {
            for &f in &freqs {
                plant
                    .transfer_into(black_box(f), &mut ws, &mut h)
                    .expect("H");
            }
            h.len()
        })
    });
    g.bench_function(
        "frequency response (four side by side), 1000 frequencies",
        |b| {
            b.iter(|| {
                plant
                    .frequency_response(black_box(&freqs))
                    .expect("H")
                    .len()
            })
        },
    );
    g.bench_function("plant at one equilibrium", |b| {
        b.iter(|| Plant::new(model, black_box(&eq.q), spin, &p, &ins, &outs).expect("plant"))
    });
    g.bench_function("thermal noise, 1000 frequencies", |b| {
        let mut ws = Workspace::default();
        b.iter(|| {
            freqs
                .iter()
                .map(|&f| {
                    plant
                        .thermal_noise(f, 1.380649e-16 * 300.0, 0, &mut ws)
                        .expect("noise")
                        .psd
                })
                .sum::<f64>()
        })
    });
    let ins = input_indices(info, &["a_x", "d_x", "a_y", "d_y"]).expect("inputs");
    let setup = CmrrSetup {
        common: ins[0],
        differential: ins[1],
        outputs: outs[..2].to_vec(),
        signal: CmrrSignal::Lab {
            common_y: ins[2],
            differential_y: ins[3],
            f_lab_hz: 0.0,
        },
    };
    let spins: Vec<f64> = (0..1000).map(|k| 0.05 + 3.95 * k as f64 / 999.0).collect();
    g.bench_function("CMRR sweep's equilibrium path alone, 1000 spins", |b| {
        b.iter(|| {
            rotor_sim::solve_equilibrium_path(model, black_box(&p), &spins, &info.initial_guess)
                .len()
        })
    });
    g.bench_function("CMRR sweep, 1000 spins", |b| {
        b.iter(|| cmrr_sweep(model, black_box(&p), &setup, &spins).len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
