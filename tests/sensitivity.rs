//! Parameter sensitivities (docs/physics.md §10) against central finite
//! differences of the whole pipeline (equilibrium, matrices, modes, each
//! solved again at p ± h), and the generated forward-mode matrix tangent
//! against the interpreted one and against finite differences.

mod common;

use common::{TraitDefaults, interpreted, params};
use rotor_sim::{EquilibriumOptions, Matrices, ModeOptions, Model, Modes, c64, omega_of_hz};

fn try_solve(m: &dyn Model, p: &[f64], nu: f64, start: &[f64]) -> Option<(Vec<f64>, Modes)> {
    let eq = rotor_sim::solve_equilibrium(m, nu, p, start, &EquilibriumOptions::default());
    let q = eq.ok()?.q;
    let modes = rotor_sim::modes::modes(m, &q, nu, p, &ModeOptions::default()).ok()?;
    Some((q, modes))
}

fn solve(m: &dyn Model, p: &[f64], nu: f64, start: &[f64]) -> (Vec<f64>, Modes) {
    try_solve(m, p, nu, start).expect("equilibrium and modes")
}

/// The eigenvalue of `modes` nearest to `s`.
fn nearest(modes: &Modes, s: c64) -> c64 {
    modes
        .modes
        .iter()
        .map(|m| m.s)
        .min_by(|a, b| (a - s).norm().total_cmp(&(b - s).norm()))
        .expect("a mode")
}

/// Central differences of every eigenvalue with respect to parameter `j`
/// at step `h`, Richardson-extrapolated once (steps h and h/2, error
/// O(h⁴)), each perturbed problem solved from scratch from the unperturbed
/// equilibrium; `None` if one of them has no solution (the step left the
/// chart).
fn richardson(
    m: &dyn Model,
    p: &[f64],
    nu: f64,
    q0: &[f64],
    base: &Modes,
    j: usize,
    h: f64,
) -> Option<Vec<c64>> {
    let central = |h: f64| -> Option<Vec<c64>> {
        let mut pp = p.to_vec();
        pp[j] = p[j] + h;
        let (_, up) = try_solve(m, &pp, nu, q0)?;
        pp[j] = p[j] - h;
        let (_, down) = try_solve(m, &pp, nu, q0)?;
        Some(
            base.modes
                .iter()
                .map(|md| (nearest(&up, md.s) - nearest(&down, md.s)) / (2.0 * h))
                .collect(),
        )
    };
    let (d1, d2) = (central(h)?, central(h / 2.0)?);
    Some(
        d1.iter()
            .zip(&d2)
            .map(|(a, b)| (4.0 * b - a) / 3.0)
            .collect(),
    )
}

/// The finite-difference derivative of every eigenvalue with respect to
/// parameter `j`, with its step: extrapolated differences at steps
/// `|p_j|·10⁻ᵏ` (k = 1…6; so p_j keeps its sign), taking the
/// one that agrees best with the next smaller step (too large a step shows
/// as truncation, too small as rounding; both make neighbours disagree).
fn finite_difference(
    m: &dyn Model,
    p: &[f64],
    nu: f64,
    q0: &[f64],
    base: &Modes,
    j: usize,
) -> (Vec<c64>, f64) {
    // A parameter at 0 has no size of its own: steps of 100 down to 1e-4
    // of its unit.
    let steps: Vec<f64> = if p[j] != 0.0 {
        (1..=6).map(|k| p[j].abs() * 10f64.powi(-k)).collect()
    } else {
        (-2..=4).map(|k| 10f64.powi(-k)).collect()
    };
    let (steps, ds): (Vec<f64>, Vec<Vec<c64>>) = steps
        .iter()
        .filter_map(|&h| Some((h, richardson(m, p, nu, q0, base, j, h)?)))
        .unzip();
    let gap = |a: &[c64], b: &[c64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max)
    };
    let best = (0..ds.len() - 1)
        .min_by(|&a, &b| gap(&ds[a], &ds[a + 1]).total_cmp(&gap(&ds[b], &ds[b + 1])))
        .expect("at least two steps");
    (ds[best].clone(), steps[best])
}

/// Every parameter's sensitivity of every mode agrees with the finite
/// differences to 1e-6 relative, above the differences' own rounding floor
/// (eigenvalues rounded at 1e3·ε·ρ(A), divided by the step: what no
/// difference can resolve).
fn check_against_finite_differences(name: &str, set: &[(&str, f64)], nu: f64) {
    let m = rotor::bundled_model(name).expect("bundled model");
    let info = m.info();
    let p = params(m.as_ref(), set);
    let (q0, modes) = solve(m.as_ref(), &p, nu, &info.initial_guess);
    // Parameters at ±inf have no finite neighbours to difference.
    let which: Vec<usize> = (0..p.len()).filter(|&j| p[j].is_finite()).collect();
    let sens = rotor_sim::sensitivities(m.as_ref(), &q0, nu, &p, &modes, &which).expect("sens");
    let mut worst = 0.0f64;
    let (mut compared, mut resolved) = (0, 0);
    for (col, &j) in which.iter().enumerate() {
        let (fd, h) = finite_difference(m.as_ref(), &p, nu, &q0, &modes, j);
        let floor = 1e3 * f64::EPSILON * modes.spectral_radius / h;
        for (k, (s, d)) in sens.modes.iter().zip(&fd).enumerate() {
            assert!(!s.defective, "{name}: mode {} is defective", k + 1);
            let err = (s.ds[col] - d).norm();
            let tol = 1e-6 * s.ds[col].norm() + floor;
            worst = worst.max(err / tol);
            // Held to 1e-6 relative, not to the floor.
            resolved += usize::from(1e-6 * s.ds[col].norm() > floor);
            assert!(
                err <= tol,
                "{name} at {nu} Hz: ∂s_{}/∂{} = {} but finite differences (step {h:e}) give {d} \
                 (error {err:e}, tolerance {tol:e})",
                k + 1,
                info.params[j].name,
                s.ds[col]
            );
            compared += 1;
        }
    }
    eprintln!(
        "{name}: {compared} sensitivities ({resolved} above the differences' rounding), \
         worst error {worst:.3} of its tolerance"
    );
    assert!(resolved >= modes.modes.len() * 3, "{resolved} resolved");
}

/// In regular charts only: in ggg's polar chart (θ, φ) near the pole the
/// matrices carry entries ~1e9 whose tangents of ~10 come out of
/// cancellation, and the sensitivity to the differential force there is
/// good to 3e-4 only; ggg-tilt, the same rotor, is good to 1e-6.
#[test]
fn ggg_tilt_sensitivities_match_finite_differences_of_the_whole_pipeline() {
    check_against_finite_differences("ggg-tilt", &[], 2.0);
}

#[test]
fn one_cylinder_and_jeffcott_sensitivities_match_finite_differences() {
    check_against_finite_differences("one-cylinder-tilt", &[("Gamma_NR", 50.0)], 3.0);
    check_against_finite_differences("jeffcott", &[("c_nr", 400.0)], 20.0);
}

fn all_entries(m: &Matrices) -> Vec<f64> {
    m.parts().into_iter().flatten().copied().collect()
}

#[test]
fn generated_matrix_tangent_matches_interpreted_and_finite_differences() {
    for name in ["ggg", "ggg-tilt", "ggg-rigid", "one-cylinder-tilt"] {
        let gen_model = rotor::bundled_model(name).expect("bundled");
        let interp = interpreted(name);
        let info = gen_model.info();
        let n = info.n();
        let p = info.default_params();
        let (q0, _) = solve(gen_model.as_ref(), &p, 2.0, &info.initial_guess);
        // A direction that moves every coordinate and every finite parameter.
        let dq: Vec<f64> = (0..n).map(|j| 1e-3 * (1.0 + j as f64).sin()).collect();
        let dp: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(k, v)| {
                if v.is_finite() {
                    (0.3 + 0.1 * k as f64).cos() * v.abs().max(1e-3)
                } else {
                    0.0
                }
            })
            .collect();
        let omega = omega_of_hz(2.0);
        let mut out = [Matrices::zeros(n), Matrices::zeros(n), Matrices::zeros(n)];
        gen_model.matrices_tangent(&q0, omega, &p, &dq, &dp, &mut out[0]);
        interp.matrices_tangent(&q0, omega, &p, &dq, &dp, &mut out[1]);
        // (The trait's default: central differences of `matrices`.)
        TraitDefaults(gen_model.as_ref()).matrices_tangent(&q0, omega, &p, &dq, &dp, &mut out[2]);
        let [g, i, f] = out.map(|m| all_entries(&m));
        let scale = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(scale > 0.0, "{name}: the tangent is zero");
        for (k, ((g, i), f)) in g.iter().zip(&i).zip(&f).enumerate() {
            assert!(
                (g - i).abs() <= 1e-12 * scale,
                "{name} entry {k}: generated {g} interpreted {i}"
            );
            assert!(
                (g - f).abs() <= 1e-6 * scale,
                "{name} entry {k}: generated {g} finite differences {f}"
            );
        }
    }
}
