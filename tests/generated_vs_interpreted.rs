//! The generated Rust and the interpreted tape of every bundled model agree
//! to 1e-12 relative at random states, spins and parameters.

mod common;

use common::{Rng, TraitDefaults, interpreted, max_rel_diff};
use rotor_sim::{Matrices, Model};

fn compare(name: &str) {
    let gen_model = rotor::bundled_model(name).expect("bundled");
    let int_model = interpreted(name);
    assert_eq!(
        gen_model.info(),
        int_model.info(),
        "{name}: descriptions differ"
    );
    let info = gen_model.info().clone();
    let (n, nr) = (info.n(), info.report_len());
    let mut rng = Rng(0x5eed ^ n as u64);
    for trial in 0..20 {
        let q: Vec<f64> = (0..n).map(|_| rng.range(-0.3, 0.3)).collect();
        let omega = rng.range(0.0, 60.0);
        let p: Vec<f64> = info
            .default_params()
            .iter()
            .map(|&d| d * rng.range(0.9, 1.1))
            .collect();
        let (mut r1, mut j1, mut r2, mut j2) = (
            vec![0.0; n],
            vec![0.0; n * n],
            vec![0.0; n],
            vec![0.0; n * n],
        );
        gen_model.residual(&q, omega, &p, &mut r1, &mut j1);
        int_model.residual(&q, omega, &p, &mut r2, &mut j2);
        let nd = info.derived.len();
        let (mut d1, mut d2) = (vec![0.0; nd], vec![0.0; nd]);
        gen_model.derived(&p, &mut d1);
        int_model.derived(&p, &mut d2);
        assert_eq!(d1, d2, "{name}: derived parameters differ");
        assert!(d1.iter().all(|v| v.is_finite()), "{name}: derived {d1:?}");
        let (mut m1, mut m2) = (Matrices::zeros(n), Matrices::zeros(n));
        gen_model.matrices(&q, omega, &p, &mut m1);
        int_model.matrices(&q, omega, &p, &mut m2);
        let (mut v1, mut vj1, mut v2, mut vj2) = (
            vec![0.0; nr],
            vec![0.0; nr * n],
            vec![0.0; nr],
            vec![0.0; nr * n],
        );
        gen_model.report(&q, omega, &p, &mut v1, &mut vj1);
        int_model.report(&q, omega, &p, &mut v2, &mut vj2);
        // The residual alone is the residual's first part, to the bit, in
        // both (the equilibrium's last evaluation relies on it); and the
        // trait's default (residual with a Jacobian buffer) gives it too.
        let default = TraitDefaults(gen_model.as_ref());
        let models: [(&str, &dyn Model, &Vec<f64>); 3] = [
            ("generated", gen_model.as_ref(), &r1),
            ("interpreted", &int_model, &r2),
            ("trait default", &default, &r1),
        ];
        for (kind, model, r) in models {
            let mut rv = vec![f64::NAN; n];
            model.residual_value(&q, omega, &p, &mut rv);
            assert_eq!(
                rv.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                r.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{name} trial {trial}: {kind} residual_value differs from residual"
            );
        }
        let np = p.len();
        let (mut s1, mut s2) = (vec![0.0; n * np], vec![0.0; n * np]);
        gen_model.residual_params(&q, omega, &p, &mut s1);
        int_model.residual_params(&q, omega, &p, &mut s2);
        let pairs = [
            ("residual_params", &s1, &s2),
            ("residual", &r1, &r2),
            ("jacobian", &j1, &j2),
            ("M", &m1.m, &m2.m),
            ("A2", &m1.a2, &m2.a2),
            ("C2", &m1.c2, &m2.c2),
            ("A1", &m1.a1, &m2.a1),
            ("B1", &m1.b1, &m2.b1),
            ("report", &v1, &v2),
            ("report jacobian", &vj1, &vj2),
        ];
        for (what, a, b) in pairs {
            assert!(
                a.iter().all(|x| x.is_finite()),
                "{name} trial {trial}: {what} not finite: {a:?}"
            );
            let (d, i) = max_rel_diff(a, b);
            assert!(
                d <= 1e-12,
                "{name} trial {trial}: {what}[{i}] generated {} vs interpreted {} (rel {d:e})",
                a[i],
                b[i]
            );
        }
    }
}

#[test]
fn every_bundled_model_generated_equals_interpreted() {
    let names = rotor::bundled_names();
    assert!(
        names.contains(&"ggg") && names.contains(&"ggg-tilt") && names.contains(&"one-cylinder"),
        "{names:?}"
    );
    for name in names {
        compare(name);
    }
}
