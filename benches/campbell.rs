//! A 1000-point Campbell sweep of the bundled (generated) `ggg` model on one
//! core, 0.01..10 Hz from `info().initial_guess` with default parameters, and
//! its split: the equilibrium path (Newton + continuation), the five matrices
//! at the equilibria, the state matrix, the eigenpairs (by continuation, as
//! the sweep gets them, and from scratch for comparison), the modes (eigen +
//! residuals + whirl + whitening, continued), and tracking. Then the same sweep
//! of the interpreted model (`models/ggg.rotor` through its tapes) for the
//! generated/interpreted ratio. Target for the generated sweep: 12 ms or
//! less. Then the command as `rotor campbell` runs it: the sweep on every
//! core, and its CSV and plot, which should cost less than the sweep.
//!
//! `cargo bench --bench campbell`

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rotor::interp::InterpretedModel;
use rotor_sim::campbell::campbell_serial;
use rotor_sim::eigen::{eigen, eigen_schur};
use rotor_sim::linear::state_matrix;
use rotor_sim::modes::{Hint, modes, modes_of_state_with_hint};
use rotor_sim::refine::{HISTORY, refine};
use rotor_sim::tracking::track;
use rotor_sim::{CampbellOptions, Equilibrium, Matrices, Model, omega_of_hz};

const POINTS: usize = 1000;

fn spins() -> Vec<f64> {
    let (a, b) = (0.01, 10.0);
    (0..POINTS)
        .map(|k| a + (b - a) * k as f64 / (POINTS - 1) as f64)
        .collect()
}

fn equilibria(model: &dyn Model, p: &[f64], spins: &[f64]) -> Vec<Equilibrium> {
    rotor_sim::solve_equilibrium_path(model, p, spins, &model.info().initial_guess)
        .into_iter()
        .map(|r| r.expect("equilibrium"))
        .collect()
}

fn sweep(c: &mut Criterion, label: &str, model: &dyn Model) {
    let p = model.info().default_params();
    let spins = spins();
    let start = model.info().initial_guess.clone();
    let opts = CampbellOptions::default();
    let mut g = c.benchmark_group(label);
    g.sample_size(30).measurement_time(Duration::from_secs(4));
    g.bench_function("campbell_serial (1000 points)", |b| {
        b.iter(|| campbell_serial(model, black_box(&p), black_box(&spins), &start, &opts))
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let model = rotor::bundled_model("ggg").expect("bundled ggg");
    let model = model.as_ref();
    let info = model.info();
    let n = info.n();
    let p = info.default_params();
    let spins = spins();
    let start = info.initial_guess.clone();
    let opts = CampbellOptions::default();

    let c0 = campbell_serial(model, &p, &spins, &start, &opts);
    assert!(c0.failures.is_empty(), "failures: {:?}", c0.failures);
    eprintln!(
        "ggg generated: {} points, {} tracked modes, {} failures",
        spins.len(),
        c0.modes.len(),
        c0.failures.len()
    );
    sweep(c, "ggg generated", model);

    // The command as users run it: the sweep on every core, as `rotor
    // campbell` runs it, and the command's own output of it (the CSV is
    // formatted while the plot is drawn).
    let mut g = c.benchmark_group("ggg command (1000 points)");
    g.sample_size(30).measurement_time(Duration::from_secs(4));
    g.bench_function("analysis: campbell (all cores)", |b| {
        b.iter(|| rotor_sim::campbell(model, black_box(&p), &spins, &start, &opts))
    });
    for (label, plot) in [
        ("output: CSV", None),
        ("output: CSV + PNG", Some("png")),
        ("output: CSV + SVG", Some("svg")),
    ] {
        g.bench_function(label, |b| {
            b.iter(|| rotor_cli::campbell_outputs(black_box(&c0), info, plot).expect("outputs"))
        });
    }
    g.finish();

    let eqs = equilibria(model, &p, &spins);
    let iters: usize = eqs.iter().map(|e| e.iterations).sum();
    eprintln!("Newton iterations over the path: {iters}");
    let mut g = c.benchmark_group("ggg generated split (1000 points)");
    g.sample_size(30).measurement_time(Duration::from_secs(3));
    g.bench_function("equilibrium path", |b| {
        b.iter(|| rotor_sim::solve_equilibrium_path(model, black_box(&p), &spins, &start))
    });
    let mut mats = Matrices::zeros(n);
    g.bench_function("matrices", |b| {
        b.iter(|| {
            for eq in &eqs {
                model.matrices(&eq.q, omega_of_hz(eq.spin_hz), black_box(&p), &mut mats);
                black_box(&mats);
            }
        })
    });
    let all_mats: Vec<Matrices> = eqs
        .iter()
        .map(|eq| {
            let mut m = Matrices::zeros(n);
            model.matrices(&eq.q, omega_of_hz(eq.spin_hz), &p, &mut m);
            m
        })
        .collect();
    let lin = opts.modes.linear.clone();
    g.bench_function("state matrix (checks + solve)", |b| {
        b.iter(|| {
            for (eq, m) in eqs.iter().zip(&all_mats) {
                black_box(state_matrix(info, m, eq.spin_hz, &lin).unwrap());
            }
        })
    });
    let states: Vec<_> = eqs
        .iter()
        .zip(&all_mats)
        .map(|(eq, m)| state_matrix(info, m, eq.spin_hz, &lin).unwrap())
        .collect();
    g.bench_function(
        "eigen from scratch (Hessenberg QR + inverse iteration, residual checked)",
        |b| {
            b.iter(|| {
                for (eq, a) in eqs.iter().zip(&states) {
                    black_box(eigen(a, eq.spin_hz).unwrap());
                }
            })
        },
    );
    g.bench_function("eigen from scratch (real Schur, for comparison)", |b| {
        b.iter(|| {
            for a in &states {
                black_box(eigen_schur(a).unwrap());
            }
        })
    });
    let len = info.report_len();
    let reports: Vec<Vec<f64>> = eqs
        .iter()
        .map(|eq| {
            let (mut v, mut j) = (vec![0.0; len], vec![0.0; len * n]);
            model.report(&eq.q, omega_of_hz(eq.spin_hz), &p, &mut v, &mut j);
            j
        })
        .collect();
    // The sweep's path: each point continued from the ones before it in its
    // chunk, as `campbell` does.
    let continued = || {
        let mut got: Vec<rotor_sim::Modes> = Vec::with_capacity(eqs.len());
        for (k, ((eq, a), (jac, m))) in eqs
            .iter()
            .zip(&states)
            .zip(reports.iter().zip(&all_mats))
            .enumerate()
        {
            // As the sweep does: each chunk continued from its first point,
            // in the metric of its first point.
            let from = k - k % rotor_sim::campbell::CHUNK;
            let history: Vec<&rotor_sim::Modes> = got[from..].iter().rev().take(HISTORY).collect();
            let hint = (!history.is_empty()).then(|| Hint {
                history: &history,
                whitening: Some(&got[from].energy_whitening),
            });
            let md = modes_of_state_with_hint(info, a, jac, &m.m, eq.spin_hz, &opts.modes, hint)
                .expect("modes");
            got.push(md);
        }
        got
    };
    let sweep_modes = continued();
    // How the sweep's eigenpairs were obtained (continuation vs from scratch).
    let mut paths = std::collections::BTreeMap::new();
    for m in &sweep_modes {
        *paths.entry(format!("{:?}", m.eigen_path)).or_insert(0) += 1;
    }
    eprintln!("eigen paths over the sweep: {paths:?}");
    g.bench_function(
        "eigen by continuation (Newton refinement, the sweep's path)",
        |b| {
            b.iter(|| {
                for k in 1..eqs.len() {
                    let from = k - k % rotor_sim::campbell::CHUNK;
                    if from == k {
                        continue;
                    }
                    let history: Vec<&rotor_sim::Modes> =
                        sweep_modes[from..k].iter().rev().take(HISTORY).collect();
                    black_box(refine(&states[k], eqs[k].spin_hz, &history));
                }
            })
        },
    );
    g.bench_function(
        "modes with continuation (eigen + residuals + whirl + whitening)",
        |b| b.iter(|| black_box(continued())),
    );
    g.bench_function("modes (matrices + report + state + eigen)", |b| {
        b.iter(|| {
            for eq in &eqs {
                black_box(modes(model, &eq.q, eq.spin_hz, &p, &opts.modes).unwrap());
            }
        })
    });
    let refs: Vec<Option<&_>> = sweep_modes.iter().map(Some).collect();
    g.bench_function("tracking", |b| {
        b.iter(|| {
            track(
                &spins,
                black_box(&refs),
                opts.eigenvalue_weight,
                opts.metric,
            )
        })
    });
    g.finish();

    let interp = InterpretedModel::from_file(Path::new("models/ggg.rotor")).expect("ggg.rotor");
    let ci = campbell_serial(&interp, &p, &spins, &start, &opts);
    assert!(
        ci.failures.is_empty(),
        "interpreted failures: {:?}",
        ci.failures
    );
    sweep(c, "ggg interpreted", &interp);
    let mut g = c.benchmark_group("ggg interpreted split (1000 points)");
    g.sample_size(20).measurement_time(Duration::from_secs(3));
    g.bench_function("equilibrium path", |b| {
        b.iter(|| rotor_sim::solve_equilibrium_path(&interp, black_box(&p), &spins, &start))
    });
    g.bench_function("matrices", |b| {
        b.iter(|| {
            for eq in &eqs {
                interp.matrices(&eq.q, omega_of_hz(eq.spin_hz), black_box(&p), &mut mats);
                black_box(&mats);
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
