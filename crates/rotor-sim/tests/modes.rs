//! State matrix, eigenpairs, frequencies and whirl on models with analytic
//! spectra; mass-matrix and NaN diagnostics.
mod common;

use common::*;
use rotor_sim::eigen::{eigen, eigen_residual};
use rotor_sim::linear::{LinearOptions, check_mass, linearize, state_matrix};
use rotor_sim::modes::{ModeOptions, modes};
use rotor_sim::{Matrices, Model, SimError, Whirl, solve_equilibrium};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Interleaved layout: odd rows (1-based) identity links, even rows M⁻¹S.
#[test]
fn state_matrix_layout() {
    let info = info("two", &["a", "b"], &[], &[]);
    let mut mats = Matrices::zeros(2);
    mats.m = vec![2.0, 0.0, 0.0, 4.0];
    mats.a2 = vec![1.0, 2.0, 2.0, 3.0];
    mats.a1 = vec![0.5, 0.0, 0.0, 0.0];
    mats.c2 = vec![0.0, 6.0, -6.0, 0.0];
    mats.b1 = vec![-1.0, 0.0, 0.0, -2.0];
    let a = state_matrix(&info, &mats, 0.0, &LinearOptions::default()).unwrap();
    #[rustfmt::skip]
    let expect = [
        0.0,   1.0,  0.0,  0.0,
        0.75, -0.5,  1.0,  3.0,
        0.0,   0.0,  0.0,  1.0,
        0.5,  -1.5,  0.75, -0.5,
    ];
    for i in 0..4 {
        for j in 0..4 {
            assert!(
                close(a[(i, j)], expect[i * 4 + j], 1e-15),
                "A[{i},{j}] = {}",
                a[(i, j)]
            );
        }
    }
}

fn jeffcott_modes(p: &[f64], nu: f64) -> rotor_sim::Modes {
    let model = Jeffcott::new();
    let eq = solve_equilibrium(&model, nu, p, &[p[EPS], 0.0], &Default::default()).unwrap();
    modes(&model, &eq.q, nu, p, &ModeOptions::default()).unwrap()
}

/// Isotropic, undamped: s = ±i(ω_n − ω_s), ±i(ω_n + ω_s) in the rotating
/// frame; inertial (whirl) frequencies ±ν_n; the +ν_n pair is forward.
#[test]
fn jeffcott_spectrum_and_whirl() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let nun = 1.0;
    for nu in [0.0, 0.37, 0.8, 1.6, 4.2] {
        let m = jeffcott_modes(&p, nu);
        assert_eq!(m.modes.len(), 4);
        let tol = 1e-12 * (1.0 + nu);
        let mut rot: Vec<f64> = m.modes.iter().map(|md| md.freq_rot_hz).collect();
        rot.sort_by(f64::total_cmp);
        let mut expect = vec![nun - nu, -(nun - nu), nun + nu, -(nun + nu)];
        expect.sort_by(f64::total_cmp);
        for (a, b) in rot.iter().zip(&expect) {
            assert!(close(*a, *b, tol), "ν = {nu}: {rot:?} vs {expect:?}");
        }
        for md in &m.modes {
            assert!(
                md.re.abs() <= 1e-12 * m.spectral_radius,
                "undamped: re {}",
                md.re
            );
            assert!(close(md.freq_hz, md.freq_rot_hz + nu, 1e-15 * (1.0 + nu)));
            assert!(md.residual <= 1e-13, "residual {}", md.residual);
            if nu == 0.0 {
                continue; // degenerate pairs: any planar mix is an eigenvector
            }
            // Each eigenvalue is one circular whirl at ±ν_n in the inertial frame.
            assert!(
                close(md.whirl_hz.abs(), nun, tol),
                "ν = {nu}: whirl_hz {}",
                md.whirl_hz
            );
            let fwd = md.whirl_hz > 0.0;
            // Forward whirl lines are ν_n (the motion) and 2ν_s − ν_n (its
            // image); backward −ν_n and 2ν_s + ν_n.
            let (line, image) = if fwd {
                (nun, 2.0 * nu - nun)
            } else {
                (-nun, 2.0 * nu + nun)
            };
            if md.nr_weight > 1.0 - 1e-12 {
                assert!(
                    close(md.freq_hz, line, tol),
                    "ν = {nu}: freq {}",
                    md.freq_hz
                );
                assert_eq!(md.whirl, if fwd { Whirl::Forward } else { Whirl::Backward });
            } else {
                assert!(md.nr_weight < 1e-12, "ν = {nu}: weight {}", md.nr_weight);
                assert!(
                    close(md.freq_hz, image, tol),
                    "ν = {nu}: freq {}",
                    md.freq_hz
                );
                assert_eq!(md.whirl, Whirl::Image);
            }
        }
        // Sorted by freq_hz.
        assert!(m.modes.windows(2).all(|w| w[0].freq_hz <= w[1].freq_hz));
        assert!(m.worst_residual <= 1e-13);
    }
}

/// Rotating damping destabilizes the forward whirl above the critical speed;
/// non-rotating damping moves the threshold to ω_n (1 + c_n/c_r), where the
/// forward root is exactly s = i(ω_n − ω_s).
#[test]
fn jeffcott_supercritical_growth_sign() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[CR] = 0.3;
    let unstable = |p: &[f64], nu: f64| {
        let m = jeffcott_modes(p, nu);
        let g = m.max_growth().unwrap().clone();
        (g.re > 0.0, g)
    };
    for nu in [0.2, 0.9, 0.99] {
        assert!(!unstable(&p, nu).0, "subcritical ν = {nu} must be stable");
    }
    for nu in [1.01, 1.5, 3.0] {
        let (u, g) = unstable(&p, nu);
        assert!(
            u,
            "supercritical ν = {nu} must be unstable with rotating damping only"
        );
        let m = jeffcott_modes(&p, nu);
        assert_eq!(m.lab_line(&g).whirl, Whirl::Forward);
        assert!(
            close(g.whirl_hz, 1.0, 1e-2),
            "the unstable mode whirls forward at ~ν_n"
        );
        // First order in damping: Re s ≈ c_r (ω_s − ω_n) / (2 m ω_n).
        let approx = p[CR] * (nu - 1.0) / (2.0 * p[M]);
        assert!(
            (g.re - approx).abs() <= 0.05 * approx,
            "ν = {nu}: {} vs {approx}",
            g.re
        );
    }
    p[CN] = 0.15; // threshold 1.5 ν_n
    assert!(!unstable(&p, 1.45).0);
    assert!(unstable(&p, 1.55).0);
    let m = jeffcott_modes(&p, 1.5);
    let g = m.max_growth().unwrap();
    assert!(
        g.re.abs() <= 1e-12 * m.spectral_radius,
        "neutral at the threshold: {}",
        g.re
    );
    assert!(close(g.whirl_hz, 1.0, 1e-12));
}

/// The anisotropic rotor between its two natural frequencies has a real
/// positive eigenvalue (divergence in the rotating frame): a deflection
/// fixed in the rotor, which the laboratory sees turning with the spin. A
/// real eigenvalue is its own twin, so its one line has all the weight.
#[test]
fn anisotropic_divergence_turns_with_the_spin() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[EPS] = 0.0;
    p[KY] = (TAU * 1.3).powi(2);
    let m = modes(&model, &[0.0, 0.0], 1.15, &p, &ModeOptions::default()).unwrap();
    let g = m.max_growth().unwrap();
    assert!(g.re > 0.0 && g.im == 0.0);
    assert_eq!(g.whirl, Whirl::Forward);
    assert_eq!(g.nr_weight, 1.0);
    assert!(close(g.freq_hz, 1.15, 1e-12));
    // Outside, stable and whirling.
    let m = modes(&model, &[0.0, 0.0], 2.0, &p, &ModeOptions::default()).unwrap();
    assert!(
        m.modes
            .iter()
            .all(|md| md.re.abs() <= 1e-12 * m.spectral_radius)
    );
    assert!(m.modes.iter().all(|md| md.whirl != Whirl::Static));
}

/// Residuals of faer's eigenpairs on deterministic pseudo-random matrices,
/// and conjugate pairing.
#[test]
fn eigen_residuals_on_random_matrices() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for n in [1, 2, 5, 12, 24] {
        for _ in 0..5 {
            let a = nalgebra::DMatrix::from_fn(n, n, |_, _| next() * 1e3);
            let (vals, vecs) = eigen(&a, 0.0).unwrap();
            assert_eq!(vals.len(), n);
            for (s, v) in vals.iter().zip(&vecs) {
                let r = eigen_residual(&a, *s, v);
                assert!(r <= 1e-13, "n = {n}: residual {r}");
                if s.im != 0.0 {
                    assert!(
                        vals.iter().any(|t| *t == s.conj()),
                        "conjugate of {s} missing"
                    );
                }
            }
        }
    }
}

#[test]
fn eigen_residual_tolerance_is_enforced() {
    let model = Jeffcott::new();
    let p = model.info().default_params();
    let opts = ModeOptions {
        residual_tol: 0.0,
        ..Default::default()
    };
    let q = [0.013, 0.0];
    let e = (0..20)
        .map(|k| modes(&model, &q, 0.31 + 0.1 * k as f64, &p, &opts))
        .find_map(Result::err)
        .expect("round-off makes some residual non-zero");
    assert!(
        matches!(e, SimError::EigenResidual { worst, .. } if worst > 0.0),
        "{e}"
    );
}

/// (c) The azimuth of a tilt/azimuth pair is singular at zero tilt; the
/// error names it. A merely small tilt is a scale, not a singularity, once M
/// is equilibrated; the raw check (equilibrate_mass = false) rejects it.
#[test]
fn singular_mass_names_the_coordinate() {
    let model = Polar::new();
    let mut p = model.info().default_params();
    let lin = LinearOptions::default();
    let (mats, _) = linearize(&model, &[0.0; 3], 0.5, &p, &lin).unwrap();
    let ratio = check_mass(model.info(), &mats, 0.5, &lin).unwrap();
    assert!(ratio > 1e-3);

    p[0] = 0.0;
    let e = linearize(&model, &[0.0; 3], 0.5, &p, &lin).unwrap_err();
    match &e {
        SimError::SingularMass {
            spin_hz,
            coordinates,
            ratio,
        } => {
            assert_eq!(*spin_hz, 0.5);
            assert_eq!(coordinates, &vec!["phi".to_string()]);
            assert_eq!(*ratio, 0.0);
        }
        e => panic!("expected SingularMass, got {e}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("phi") && msg.contains("0.5 Hz"), "{msg}");
    // modes() goes through the same check.
    assert!(matches!(
        modes(&model, &[0.0; 3], 0.5, &p, &ModeOptions::default()),
        Err(SimError::SingularMass { .. })
    ));

    // Tiny tilt: fine when equilibrated, singular for the raw check.
    p[0] = 1e-7;
    assert!(linearize(&model, &[0.0; 3], 0.5, &p, &lin).is_ok());
    let raw = LinearOptions {
        equilibrate_mass: false,
        ..Default::default()
    };
    match linearize(&model, &[0.0; 3], 0.5, &p, &raw).unwrap_err() {
        SimError::SingularMass {
            coordinates, ratio, ..
        } => {
            assert_eq!(coordinates, vec!["phi".to_string()]);
            assert!(ratio < 1e-10);
        }
        e => panic!("expected SingularMass, got {e}"),
    }
}

/// Rank loss with non-zero diagonal (θ and z dependent): named from the
/// near-null eigenvector of the equilibrated M.
#[test]
fn singular_mass_from_dependent_coordinates() {
    let model = Polar::new();
    let mut p = model.info().default_params();
    p[2] = 6f64.sqrt();
    let e = linearize(&model, &[0.0; 3], 1.0, &p, &LinearOptions::default()).unwrap_err();
    match e {
        SimError::SingularMass {
            coordinates, ratio, ..
        } => {
            let mut c = coordinates.clone();
            c.sort();
            assert_eq!(c, vec!["theta".to_string(), "z".to_string()]);
            assert!(ratio < 1e-15);
        }
        e => panic!("expected SingularMass, got {e}"),
    }
}

#[test]
fn non_finite_matrix_entry_is_named() {
    let model = Polar::new();
    let mut p = model.info().default_params();
    p[1] = 1.0;
    let e = linearize(&model, &[0.0; 3], 2.0, &p, &LinearOptions::default()).unwrap_err();
    match &e {
        SimError::NonFiniteMatrix {
            spin_hz,
            matrix,
            row,
            col,
            row_name,
            col_name,
            value,
        } => {
            assert_eq!(*spin_hz, 2.0);
            assert_eq!(*matrix, "B1");
            assert_eq!((*row, *col), (1, 0));
            assert_eq!((row_name.as_str(), col_name.as_str()), ("phi", "theta"));
            assert!(value.is_nan());
        }
        e => panic!("expected NonFiniteMatrix, got {e}"),
    }
    assert!(e.to_string().contains("B1[phi, theta]"), "{e}");
}

/// A model without vector reports falls back to the sign of freq_hz.
#[test]
fn whirl_without_vector_reports_uses_freq_sign() {
    let model = Atan::new();
    let p = model.info().default_params();
    // M = I, A2 = −I: s = ±i (1 rad/s), doubled.
    let m = modes(&model, &[0.7, 0.0], 0.0, &p, &ModeOptions::default()).unwrap();
    for md in &m.modes {
        assert!(close(md.im.abs(), 1.0, 1e-14));
        let expect = if md.freq_hz > 0.0 {
            Whirl::Forward
        } else {
            Whirl::Backward
        };
        assert_eq!(md.whirl, expect);
        assert!(md.nr_weight.is_nan());
    }
    // At ν_s = 1/2π Hz the lines −1/2π + ν_s are static.
    let nu = 1.0 / TAU;
    let m = modes(&model, &[0.7, 0.0], nu, &p, &ModeOptions::default()).unwrap();
    assert_eq!(
        m.modes
            .iter()
            .filter(|md| md.whirl == Whirl::Static)
            .count(),
        2
    );
}

/// Badly scaled coordinates (a similarity D A D⁻¹ with D over 24 decades,
/// like an azimuth at tiny tilt) leave the balanced eigenvalues accurate.
#[test]
fn balancing_keeps_badly_scaled_spectra_accurate() {
    let model = Jeffcott::new();
    let mut p = model.info().default_params();
    p[KY] = (TAU * 1.3).powi(2);
    p[CR] = 0.2;
    let (_, a) = linearize(&model, &[0.0, 0.0], 0.7, &p, &LinearOptions::default()).unwrap();
    let d = [1.0, 1.0, 1e-12, 1e-12];
    let b = nalgebra::DMatrix::from_fn(4, 4, |i, j| d[i] * a[(i, j)] / d[j]);
    let (sa, _) = eigen(&a, 0.7).unwrap();
    let (sb, vb) = eigen(&b, 0.7).unwrap();
    let key = |s: &rotor_sim::c64| (s.im, s.re);
    let mut sa = sa.clone();
    let mut sbs = sb.clone();
    sa.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
    sbs.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
    let rho = sa.iter().map(|s| s.norm()).fold(0.0, f64::max);
    for (x, y) in sa.iter().zip(&sbs) {
        assert!((x - y).norm() <= 1e-13 * rho, "{x} vs {y}");
    }
    // Residuals against the unbalanced matrix stay small in the balanced scale.
    let (bal, dd) = rotor_sim::eigen::balance(&b);
    assert!(
        bal.norm() < 1e3 * a.norm(),
        "balancing must undo the scaling"
    );
    assert!(dd.iter().all(|x| x.log2().fract() == 0.0), "powers of two");
    for (s, v) in sb.iter().zip(&vb) {
        let w: Vec<rotor_sim::c64> = v.iter().zip(&dd).map(|(x, d)| x / d).collect();
        assert!(eigen_residual(&bal, *s, &w) <= 1e-13);
    }
}
