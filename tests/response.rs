//! Time response at constant spin by the exact propagator exp(A Δt):
//! Appendix C's spiral, energy conservation, agreement with an
//! independent ODE integration, frame transforms, and the paper's last point
//! (a force fixed in the non-rotating frame is not reduced by self-centering).

use rotor_sim::{EquilibriumOptions, Forcing, LinearSystem, Model, omega_of_hz};

fn setup(name: &str, set: &[(&str, f64)], nu: f64) -> (Box<dyn Model>, Vec<f64>, LinearSystem) {
    let m = rotor::bundled_model(name).expect("bundled");
    let info = m.info().clone();
    let mut p = info.default_params();
    for (n, v) in set {
        p[info.param_index(n).expect("param")] = *v;
    }
    let eq = rotor_sim::solve_equilibrium(
        m.as_ref(),
        nu,
        &p,
        &info.initial_guess,
        &EquilibriumOptions::default(),
    )
    .expect("equilibrium");
    let sys = rotor_sim::linear_system(m.as_ref(), &eq.q, nu, &p, &Default::default())
        .expect("linear system");
    (m, p, sys)
}

/// Position of the first vector report, linearized about the equilibrium.
fn position(m: &dyn Model, p: &[f64], sys: &LinearSystem, x: &[f64]) -> [f64; 3] {
    let n = sys.n();
    let len = m.info().report_len();
    let (mut v, mut j) = (vec![0.0; len], vec![0.0; len * n]);
    m.report(&sys.q0, omega_of_hz(sys.spin_hz), p, &mut v, &mut j);
    [0, 1, 2].map(|c| v[c] + (0..n).map(|k| j[c * n + k] * x[2 * k]).sum::<f64>())
}

#[test]
fn appendix_c_one_cylinder_spirals_in_to_its_equilibrium() {
    // ν_s = 5 Hz, non-rotating damping, the cylinder released hanging straight
    // (centre of mass at the offset ε): it spirals in, in the rotating frame,
    // to the equilibrium much closer to the axis.
    let (m, p, sys) = setup(
        "one-cylinder-tilt",
        &[("R_H", 60.0), ("Gamma_NR", 2e4), ("Q", f64::INFINITY)],
        5.0,
    );
    let n = sys.n();
    let mut x0 = vec![0.0; 2 * n];
    x0[0] = -sys.q0[0]; // x = 0: hanging straight
    x0[2] = -sys.q0[1];
    let r = sys
        .simulate(&x0, &Forcing::none(p.len()), 0.01, 10_000)
        .expect("simulate");
    let start = position(m.as_ref(), &p, &sys, &r.x[0]);
    let eps = p[m.info().param_index("eps").expect("eps")];
    assert!(
        (start[0] - eps).abs() < 1e-12 && start[1].abs() < 1e-12,
        "starts at the offset: {start:?}"
    );
    let eq = position(m.as_ref(), &p, &sys, &vec![0.0; 2 * n]);
    assert!(
        eq[0] < eps && eq[0] > 0.0,
        "equilibrium closer to the axis: {} vs ε = {eps}",
        eq[0]
    );
    let end = position(m.as_ref(), &p, &sys, r.x.last().expect("samples"));
    let d0 = (start[0] - eq[0]).hypot(start[1] - eq[1]);
    let d1 = (end[0] - eq[0]).hypot(end[1] - eq[1]);
    // Slowest decay rate here: Re s = −0.0553 1/s, so e^(−5.5) ≈ 4e-3 after 100 s.
    assert!(
        d1 < 6e-3 * d0,
        "after 100 s the distance to equilibrium is {d1:e} (from {d0:e})"
    );
    let at = |k: usize| {
        let q = position(m.as_ref(), &p, &sys, &r.x[k]);
        (q[0] - eq[0]).hypot(q[1] - eq[1])
    };
    let envelope = |a: usize, b: usize| (a..b).map(at).fold(0.0, f64::max);
    assert!(
        envelope(4000, 5000) < envelope(1000, 2000)
            && envelope(9000, 10_000) < envelope(4000, 5000)
    );
    // It spirals: it leaves the X' axis on the way in.
    let ymax =
        r.x.iter()
            .map(|x| position(m.as_ref(), &p, &sys, x)[1].abs())
            .fold(0.0, f64::max);
    assert!(ymax > 0.3 * d0, "max |Y'| = {ymax:e}");
}

#[test]
fn undamped_stable_response_conserves_the_quadratic_energy() {
    let (_, p, sys) = setup("ggg-tilt", &[("Q", f64::INFINITY)], 2.0);
    let n = sys.n();
    let mut x0 = vec![0.0; 2 * n];
    for (j, v) in [3e-5, -1e-5, 2e-5, 4e-5, -3e-5, 1e-5].iter().enumerate() {
        x0[2 * j] = *v;
    }
    x0[5] = 1e-5;
    let r = sys
        .simulate(&x0, &Forcing::none(p.len()), 0.02, 5000)
        .expect("simulate");
    let e0 = sys.energy(&r.x[0]);
    let worst =
        r.x.iter()
            .map(|x| (sys.energy(x) - e0).abs())
            .fold(0.0, f64::max);
    assert!(worst < 1e-9 * e0.abs(), "energy drift {worst:e} of {e0:e}");
}

#[test]
fn exact_propagator_matches_an_independent_rk4_integration() {
    // Damped, with a force fixed in the non-rotating frame (harmonic input).
    let (m, p, sys) = setup("ggg-tilt", &[], 2.0);
    let info = m.info();
    let (ix, iy) = (
        info.param_index("F_x").expect("F_x"),
        info.param_index("F_y").expect("F_y"),
    );
    let mut f = Forcing::none(p.len());
    f.omega = omega_of_hz(2.0);
    f.u_cos[ix] = 100.0;
    f.u_sin[iy] = -100.0;
    let n = sys.n();
    let mut x0 = vec![0.0; 2 * n];
    x0[0] = 1e-5;
    let (dt, steps) = (0.01, 100);
    let r = sys.simulate(&x0, &f, dt, steps).expect("simulate");
    // Classical RK4 with 200 sub-steps per output step.
    let sub = 200;
    let h = dt / sub as f64;
    let mut x = x0.clone();
    let mut t = 0.0;
    let add =
        |a: &[f64], b: &[f64], s: f64| a.iter().zip(b).map(|(x, y)| x + s * y).collect::<Vec<_>>();
    for k in 1..=steps {
        for _ in 0..sub {
            let k1 = sys.derivative(&x, &f, t);
            let k2 = sys.derivative(&add(&x, &k1, h / 2.0), &f, t + h / 2.0);
            let k3 = sys.derivative(&add(&x, &k2, h / 2.0), &f, t + h / 2.0);
            let k4 = sys.derivative(&add(&x, &k3, h), &f, t + h);
            for i in 0..x.len() {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += h;
        }
        let scale = r.x[k].iter().chain(&x).fold(0.0f64, |a, v| a.max(v.abs()));
        for (a, b) in r.x[k].iter().zip(&x) {
            assert!(
                (a - b).abs() < 1e-8 * scale,
                "t = {}: exp {a:e} vs RK4 {b:e}",
                r.t[k]
            );
        }
    }
}

#[test]
fn force_fixed_in_the_non_rotating_frame_is_not_reduced_by_self_centering() {
    // Jeffcott rotor at 5 ν_n with external damping: the mass offset ε
    // self-centers to ε ω_n²/|ω_n² − ω_s²| ≈ ε/24, but a constant force F
    // fixed in the non-rotating frame still displaces it by F/k there.
    let probe = rotor::bundled_model("jeffcott").expect("bundled");
    let info = probe.info().clone();
    let dp = info.default_params();
    let g = |n: &str| dp[info.param_index(n).expect("param")];
    let (k, mass, eps) = (g("k"), g("m"), g("eps"));
    let nu_n = (k / mass).sqrt() / (2.0 * std::f64::consts::PI);
    let nu = 5.0 * nu_n;
    let (m, p, sys) = setup("jeffcott", &[("Q", f64::INFINITY), ("c_nr", 4000.0)], nu);
    let eq = position(m.as_ref(), &p, &sys, &vec![0.0; 2 * sys.n()]);
    let centered = eq[0].hypot(eq[1]) / eps;
    // The external drag acts at rest too and shifts it by ~1e-5 relative.
    assert!((centered * 24.0 - 1.0).abs() < 1e-4, "|R|/ε = {centered}");
    let force = 1e3;
    let mut f = Forcing::none(p.len());
    f.omega = omega_of_hz(nu);
    f.u_cos[info.param_index("F_x").expect("F_x")] = force;
    f.u_sin[info.param_index("F_y").expect("F_y")] = -force;
    let r = sys
        .simulate(&vec![0.0; 2 * sys.n()], &f, 1e-3, 4000)
        .expect("simulate");
    // Steady state over the last 0.5 s: the displacement in the non-rotating
    // frame, (position − equilibrium) rotated by ω t.
    let w = omega_of_hz(nu);
    for (t, x) in r.t.iter().zip(&r.x).skip(3500) {
        let pos = position(m.as_ref(), &p, &sys, x);
        let (dx, dy) = (pos[0] - eq[0], pos[1] - eq[1]);
        let (c, s) = ((w * t).cos(), (w * t).sin());
        let (big_x, big_y) = (dx * c - dy * s, dx * s + dy * c);
        assert!(
            (big_x - force / k).abs() < 1e-3 * force / k && big_y.abs() < 1e-3 * force / k,
            "t = {t}: inertial displacement ({big_x:e}, {big_y:e}) vs F/k = {:e}",
            force / k
        );
    }
}
