//! The results of docs/physics.md §8 and the analytic rotor benchmarks
//! (Jeffcott rotor, one cylinder), each computed by the generated models and
//! checked against the paper's numbers, its closed forms, a linearization by
//! hand, or a second coordinate choice.

mod common;

use common::{equilibrium, modes, params, rel};

use std::f64::consts::PI;

use rotor_sim::{Matrices, Model, Modes, omega_of_hz};

fn model(name: &str) -> Box<dyn Model> {
    rotor::bundled_model(name).expect("bundled model")
}

/// Positive rotating-frame frequencies (Hz), sorted.
fn rot_freqs(ms: &Modes) -> Vec<f64> {
    let mut f: Vec<f64> = ms
        .modes
        .iter()
        .map(|m| m.freq_rot_hz)
        .filter(|f| *f > 0.0)
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// The zero-spin lines of the GGG rotor from a linearization done by hand
/// (Hz, sorted): at ν_s = 0 the rest state is L̂_λ = −Ẑ' for every body
/// (gravity does not see ε), and with L̂_λ ≈ (x_λ, y_λ, −1 + (x_λ² + y_λ²)/2)
/// the energies of docs/physics.md §2 are, to second order, decoupled
/// between the X' and Y' motions:
///
/// - T = ½ q̇ᵀ M q̇ with q = (x_a, x_o, x_i), M_aa = m_a ΔL²/4 +
///   m_o (L_a + ΔL)² + m_i L_a² + I_aξ, M_oo = m_o L_o² + I_oξ,
///   M_ii = m_i L_i² + I_iξ, M_ao = −m_o (L_a + ΔL) L_o, M_ai = m_i L_a L_i;
/// - U = ½ qᵀ K q with the gravity terms g Σ m c (c the coefficient of L̂ in
///   the centre of mass), the two suspensions K_λ l² on x_a − x_λ and the
///   central one K_X' L_a² (K_Y' = Λ K_X' for y).
///
/// The frequencies are √eig(K, M)/2π, solved by nalgebra's symmetric
/// eigensolver after a Cholesky split of M: a path that shares nothing with
/// the model file, the generator or rotor-sim's eigensolver.
fn ggg_zero_spin_lines_by_hand(get: impl Fn(&str) -> f64) -> Vec<f64> {
    use nalgebra::{Matrix3, SymmetricEigen};
    let (g, l, la, dl, li) = (get("g"), get("l"), get("L_a"), get("dL"), get("L_i"));
    let (ma, mo, mi) = (get("m_a"), get("m_o"), get("m_i"));
    let lo = 2.0 * la + li + dl;
    let ix = |m: f64, ri: f64, re: f64, h: f64| m * (3.0 * ri * ri + 3.0 * re * re + h * h) / 12.0;
    let ixa = ix(ma, get("R_aI"), get("R_aE"), 2.0 * la + dl);
    let ixo = ix(mo, get("R_oI"), get("R_oE"), get("R_oH"));
    let ixi = ix(mi, get("R_iI"), get("R_iE"), get("R_iH"));
    let mass = Matrix3::new(
        ma * dl * dl / 4.0 + mo * (la + dl).powi(2) + mi * la * la + ixa,
        -mo * (la + dl) * lo,
        mi * la * li,
        -mo * (la + dl) * lo,
        mo * lo * lo + ixo,
        0.0,
        mi * la * li,
        0.0,
        mi * li * li + ixi,
    );
    let (ko, ki) = (get("K_o") * l * l, get("K_i") * l * l);
    let k_x = get("K_c") * (l / la).powi(2);
    let stiffness = |k_central: f64| {
        Matrix3::new(
            g * (-ma * dl / 2.0 - mo * (la + dl) + mi * la) + ko + ki + k_central * la * la,
            -ko,
            -ki,
            -ko,
            mo * g * lo + ko,
            0.0,
            -ki,
            0.0,
            mi * g * li + ki,
        )
    };
    let chol = mass.cholesky().expect("M is positive definite");
    let l_inv = chol.l().try_inverse().expect("Cholesky factor");
    let mut f = Vec::new();
    for k_central in [k_x, get("Lambda") * k_x] {
        let a = l_inv * stiffness(k_central) * l_inv.transpose();
        let sym = 0.5 * (a + a.transpose());
        for w2 in SymmetricEigen::new(sym).eigenvalues.iter() {
            f.push(w2.sqrt() / (2.0 * PI));
        }
    }
    f.sort_by(f64::total_cmp);
    f
}

#[test]
fn ggg_zero_spin_frequencies_and_differential_period() {
    // Regular coordinates at rest, ν_s = 0 exactly.
    let m = model("ggg-tilt");
    let p = params(m.as_ref(), &[]);
    let ms = modes(m.as_ref(), &p, 0.0);
    let f = rot_freqs(&ms);
    assert_eq!(f.len(), 6, "{f:?}");
    let info = m.info();
    let g = |n: &str| p[info.param_index(n).expect("param")];
    // The six lines against the hand linearization. Both solve the same
    // linear problem exactly, so they differ only by rounding: backward
    // errors of ~1e-16 of the spectral radius (8 rad/s) are ~1e-15 of the
    // smallest line (0.54 rad/s); they agree to 5e-15, and 1e-12 leaves a
    // margin for other compilers and CPUs. A missing or wrong term (an
    // inertia, a lever, the unbalance) moves a line by far more.
    let want = ggg_zero_spin_lines_by_hand(g);
    for (k, (got, want)) in f.iter().zip(&want).enumerate() {
        assert!(
            rel(*got, *want) < 1e-12,
            "line {k}: {got} Hz, by hand {want} Hz"
        );
    }
    // The paper's values (docs/physics.md §8), to the digits it prints:
    // ν_D ≈ 0.09 Hz split by the anisotropy (X' and Y'), ν_C1 ≈ 0.91 Hz,
    // ν_C2 ≈ 1.26–1.27 Hz.
    assert!(
        (f[0] - 0.09).abs() < 0.005 && (f[1] - 0.09).abs() < 0.005,
        "{f:?}"
    );
    assert!(
        (f[2] - 0.91).abs() < 0.005 && (f[3] - 0.91).abs() < 0.005,
        "{f:?}"
    );
    assert!(
        (1.26..1.275).contains(&f[4]) && (1.26..1.275).contains(&f[5]),
        "{f:?}"
    );
    let splits = [f[1] - f[0], f[3] - f[2], f[5] - f[4]];
    assert!(
        splits[0] > splits[1] && splits[0] > splits[2],
        "differential split is the largest: {splits:?}"
    );
    // T_D: 11.7 s (X') and 10.7–10.8 s (Y'), and the paper's simple formula.
    let (tx, ty) = (1.0 / f[0], 1.0 / f[1]);
    assert!(
        (tx - 11.7).abs() < 0.05 && (10.65..10.85).contains(&ty),
        "T_D = {tx} s, {ty} s"
    );
    let (l, la, dl) = (g("l"), g("L_a"), g("dL"));
    let k = g("K_c") * (l / la).powi(2);
    let t_formula = |kc: f64| {
        2.0 * PI
            / ((kc * la * la + (g("K_i") + g("K_o")) * l * l) / ((g("m_i") + g("m_o")) * la * la)
                - g("g") / (2.0 * la) * dl / la)
                .sqrt()
    };
    // "K l² read as each suspension's angular stiffness (central: K L_a²)".
    let (fx, fy) = (t_formula(k), t_formula(g("Lambda") * k));
    assert!(
        (fx - 11.7).abs() < 0.05 && (fy - 10.7).abs() < 0.05,
        "formula: {fx} s, {fy} s"
    );
    // The formula treats the cylinders as point masses at the arm's ends
    // whose beams stay vertical, and drops the arm's inertia: 0.2 % off.
    assert!(
        rel(tx, fx) < 3e-3 && rel(ty, fy) < 3e-3,
        "model {tx}/{ty} vs formula {fx}/{fy}"
    );

    // The paper's polar coordinates at a small spin agree with the zero-spin lines.
    let mp = model("ggg");
    let fp = rot_freqs(&modes(
        mp.as_ref(),
        &params(mp.as_ref(), &[("Q", f64::INFINITY)]),
        1e-4,
    ));
    let inertial: Vec<f64> = {
        let ms = modes(
            mp.as_ref(),
            &params(mp.as_ref(), &[("Q", f64::INFINITY)]),
            1e-4,
        );
        let mut v: Vec<f64> = ms.modes.iter().map(|m| m.freq_hz.abs()).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-3);
        v
    };
    assert_eq!(fp.len(), 6);
    for want in &f {
        assert!(
            inertial.iter().any(|x| (x - want).abs() < 2e-3),
            "{want} Hz not among {inertial:?}"
        );
    }
}

#[test]
fn ggg_campbell_scissors_six_flat_six_slope_two() {
    // With s_cor = −1 the spin has no gyroscopic effect: 6 lines constant, 6
    // rising at slope 2 (docs/physics.md §2, §8). Undamped, in the polar coordinates.
    let m = model("ggg");
    let p = params(m.as_ref(), &[("Q", f64::INFINITY)]);
    let (a, b) = (6.0, 8.0);
    let fa = modes(m.as_ref(), &p, a);
    let fb = modes(m.as_ref(), &p, b);
    let mut flat = 0;
    let mut slope2 = 0;
    for ma in &fa.modes {
        // Match by the branch each belongs to: |ν| either stays or moves by 2Δν_s.
        let na = ma.freq_hz.abs();
        if fb
            .modes
            .iter()
            .any(|mb| (mb.freq_hz.abs() - na).abs() < 1e-3)
        {
            flat += 1;
        } else if fb
            .modes
            .iter()
            .any(|mb| (mb.freq_hz.abs() - na - 2.0 * (b - a)).abs() < 1e-3)
        {
            slope2 += 1;
        }
    }
    assert_eq!((flat, slope2), (6, 6), "flat {flat}, slope-2 {slope2}");
}

/// Each column of the default Campbell sweep (the README's `rotor campbell`:
/// 400 spins over 0–10 Hz) follows one eigenvalue: its `s` is where the
/// linear extrapolation from the column's two previous points puts it, to a
/// fraction of the change of a slope-one line per step (2π Δν_s). This pins
/// down the crossing at ν_s ≈ 1.27 Hz, where a mode of constant inertial
/// frequency (1.2694 Hz) has its rotating-frame eigenvalue
/// s = 2πi(1.2694 − ν_s) pass through zero across its own conjugate: a
/// tracking that swapped the two columns there was off by 0.11–0.20 rad/s.
#[test]
fn ggg_campbell_columns_follow_continuous_eigenvalues() {
    let m = model("ggg");
    let p = m.info().default_params();
    let spins: Vec<f64> = (0..400).map(|k| 10.0 * k as f64 / 399.0).collect();
    let c = rotor_sim::campbell(
        m.as_ref(),
        &p,
        &spins,
        &m.info().initial_guess,
        &Default::default(),
    );
    let step = 2.0 * PI * (spins[1] - spins[0]);
    let s_at = |col: &rotor_sim::TrackedMode, k: usize| {
        let im = 2.0 * PI * (col.freq_hz[k] - spins[k]);
        (col.re[k].is_finite() && im.is_finite()).then(|| (col.re[k], im))
    };
    let (mut worst, mut at) = (0.0f64, (0.0, 0));
    let mut checked = 0;
    for (j, col) in c.modes.iter().enumerate() {
        for (k, &nu) in spins.iter().enumerate().skip(2) {
            let (Some(a), Some(b), Some(x)) = (s_at(col, k - 2), s_at(col, k - 1), s_at(col, k))
            else {
                continue;
            };
            let pred = (2.0 * b.0 - a.0, 2.0 * b.1 - a.1);
            let err = (x.0 - pred.0).hypot(x.1 - pred.1);
            checked += 1;
            if err > worst {
                (worst, at) = (err, (nu, j));
            }
        }
    }
    assert!(checked > 12 * 390, "{checked} points checked");
    assert!(
        worst <= 0.3 * step,
        "column {} at {} Hz is {worst} rad/s off its prediction (step {step})",
        at.1,
        at.0
    );
}

#[test]
fn polar_and_tilt_coordinates_agree_where_both_are_regular() {
    let (mp, mt) = (model("ggg"), model("ggg-tilt"));
    let (pp, pt) = (params(mp.as_ref(), &[]), params(mt.as_ref(), &[]));
    for nu in [0.3, 0.7, 1.5, 2.0, 3.9, 6.0, 10.0] {
        let (a, b) = (modes(mp.as_ref(), &pp, nu), modes(mt.as_ref(), &pt, nu));
        assert_eq!(a.modes.len(), b.modes.len());
        for (x, y) in a.modes.iter().zip(&b.modes) {
            let scale = a.spectral_radius;
            assert!(
                (x.s - y.s).norm() < 1e-9 * scale,
                "ν_s = {nu}: {:?} vs {:?}",
                x.s,
                y.s
            );
            assert_eq!(x.whirl, y.whirl, "ν_s = {nu}: whirl of {:?}", x.s);
        }
        // The same centres of mass at equilibrium.
        let (ea, eb) = (
            equilibrium(mp.as_ref(), &pp, nu),
            equilibrium(mt.as_ref(), &pt, nu),
        );
        let len = mp.info().report_len();
        let (mut va, mut vb, mut ja, mut jb) = (
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len * 6],
            vec![0.0; len * 6],
        );
        mp.report(&ea.q, omega_of_hz(nu), &pp, &mut va, &mut ja);
        mt.report(&eb.q, omega_of_hz(nu), &pt, &mut vb, &mut jb);
        for (x, y) in va.iter().zip(&vb) {
            assert!(
                (x - y).abs() < 1e-12 * 50.0,
                "ν_s = {nu}: report {x} vs {y}"
            );
        }
    }
}

#[test]
fn quality_factor_510_barely_shifts_frequencies() {
    let m = model("ggg");
    let (damped, undamped) = (
        params(m.as_ref(), &[]),
        params(m.as_ref(), &[("Q", f64::INFINITY)]),
    );
    // Spins outside the undamped instability regions (where Re s ≠ 0 without damping).
    for nu in [0.3, 2.0, 5.0] {
        let (a, b) = (
            modes(m.as_ref(), &damped, nu),
            modes(m.as_ref(), &undamped, nu),
        );
        for (x, y) in a.modes.iter().zip(&b.modes) {
            assert!(
                (x.freq_hz - y.freq_hz).abs() < 1e-4 * (1.0 + y.freq_hz.abs()),
                "{} vs {}",
                x.freq_hz,
                y.freq_hz
            );
            assert!(
                y.re.abs() < 1e-9 * b.spectral_radius,
                "undamped Re s = {}",
                y.re
            );
        }
        assert!(
            a.modes.iter().any(|x| x.re.abs() > 1e-6),
            "damping must show in Re s"
        );
    }
}

/// One cylinder with R_H = 60 (L'² > L²), s_cor = +1, the Appendix B/C setup.
struct OneCyl {
    m: Box<dyn Model>,
    p: Vec<f64>,
    mass: f64,
    len: f64,
    i_xi: f64,
    i_zeta: f64,
    eps: f64,
    wn2: f64,
    lp2: f64,
}

fn one_cylinder(set: &[(&str, f64)]) -> OneCyl {
    let m = model("one-cylinder");
    let mut all = vec![("R_H", 60.0)];
    all.extend_from_slice(set);
    let p = params(m.as_ref(), &all);
    let info = m.info();
    let g = |n: &str| p[info.param_index(n).expect("param")];
    assert_eq!(g("s_cor"), 1.0);
    let (mass, len) = (g("m"), g("L"));
    let i_xi = mass * (3.0 * g("R_I").powi(2) + 3.0 * g("R_E").powi(2) + g("R_H").powi(2)) / 12.0;
    let i_zeta = mass * (g("R_I").powi(2) + g("R_E").powi(2)) / 2.0;
    let wn2 = g("g") / len + g("K") * g("l").powi(2) / (mass * len * len);
    let lp2 = len * len + (i_xi - 2.0 * i_zeta) / mass;
    let eps = g("eps");
    OneCyl {
        m,
        p,
        mass,
        len,
        i_xi,
        i_zeta,
        eps,
        wn2,
        lp2,
    }
}

#[test]
fn one_cylinder_appendix_b_matrix_entries() {
    // The appendix expands about (θ⁰, φ⁰ = 0): the equilibrium without
    // non-rotating damping (whose drag at rest would turn φ⁰ slightly), the
    // matrices with it.
    let c = one_cylinder(&[("Q", f64::INFINITY)]);
    let damped = params(
        c.m.as_ref(),
        &[("R_H", 60.0), ("Q", f64::INFINITY), ("Gamma_NR", 7.0)],
    );
    let (m, l, e) = (c.mass, c.len, c.eps);
    for nu in [0.3, 2.0, 5.0] {
        let w = omega_of_hz(nu);
        let eq = equilibrium(c.m.as_ref(), &c.p, nu);
        let (th, ph) = (eq.q[0], eq.q[1]);
        assert!(ph.abs() < 1e-12, "φ⁰ = {ph}");
        let mut mats = Matrices::zeros(2);
        c.m.matrices(&eq.q, w, &damped, &mut mats);
        let close = |what: &str, got: f64, want: f64, scale: f64| {
            assert!(
                (got - want).abs() <= 1e-10 * scale,
                "ν_s = {nu}: {what} = {got:e}, Appendix B {want:e}"
            );
        };
        let j = m * l * l + c.i_xi;
        // 𝓛22, 𝓛44 exactly.
        close("M_θθ (𝓛22)", mats.m[0], j, j);
        close(
            "M_φφ (𝓛44)",
            mats.m[3],
            j * th.sin().powi(2),
            j * th.sin().powi(2),
        );
        // ℛ34 exactly (Γ_R = 0 here: Q = ∞).
        let r34 = -7.0 * l * l * th.sin().powi(2);
        close("B1_φφ (ℛ34)", mats.b1[3], r34, r34.abs());
        // 𝓛11 and 𝓛33 with ε → −ε (the paper's φ⁰ = π).
        let (w2, g, kl2) = (w * w, 981.0, 1e6 * 0.25);
        let l11 = m * w2 * l * (l * (2.0 * th).cos() - e * th.sin())
            - m * g * l * th.cos()
            - kl2 * (2.0 * th).cos()
            + (c.i_xi - c.i_zeta) * w2 * (2.0 * th).cos()
            - c.i_zeta * w2 * th.cos();
        let a2_scale = m * g * l + kl2 + m * w2 * l * l;
        close("A2_θθ (𝓛11, ε→−ε)", mats.a2[0], l11, a2_scale);
        close(
            "A2_φφ (𝓛33, ε→−ε)",
            mats.a2[3],
            -m * w2 * e * l * th.sin(),
            a2_scale,
        );
        // 𝓛14 − 𝓛23 with 𝓛14 corrected (I_ξ for I_ζ, ω_s for ω_s²) and ε → −ε:
        // (I_ξ + m L²) ω_s sin 2θ⁰.
        close(
            "C2_θφ (𝓛14 − 𝓛23)",
            mats.c2[1],
            j * w * (2.0 * th).sin(),
            j * w,
        );
    }
}

#[test]
fn one_cylinder_equilibrium_and_self_centering_closed_forms() {
    let c = one_cylinder(&[("Q", f64::INFINITY)]);
    let ratio2 = c.lp2 / (c.len * c.len);
    let nu_n = c.wn2.sqrt() / (2.0 * PI);
    let dx_formula = |nu: f64| {
        let ws2 = omega_of_hz(nu).powi(2);
        c.eps - c.eps / (ratio2 - c.wn2 / ws2)
    };
    let dx_model = |nu: f64| {
        let eq = equilibrium(c.m.as_ref(), &c.p, nu);
        let (mut v, mut j) = (vec![0.0; 3], vec![0.0; 6]);
        c.m.report(&eq.q, omega_of_hz(nu), &c.p, &mut v, &mut j);
        (v[0], eq.q[0])
    };
    // θ⁰ ≈ −(ε/L) / ((L'/L)² − (ω_n/ω_s)²) and ΔX away from the pole.
    let pole = nu_n * c.len / c.lp2.sqrt();
    for nu in [0.2, 0.5, 1.5 * pole, 2.0, 5.0, 20.0] {
        let (dx, th) = dx_model(nu);
        let th_formula = -(c.eps / c.len) / (ratio2 - c.wn2 / omega_of_hz(nu).powi(2));
        assert!(
            rel(th, th_formula) < 1e-5,
            "ν_s = {nu}: θ⁰ = {th:e}, formula {th_formula:e}"
        );
        assert!(
            rel(dx, dx_formula(nu)) < 1e-5,
            "ν_s = {nu}: ΔX = {dx:e}, formula {:e}",
            dx_formula(nu)
        );
    }
    // Its zero at ν_s = L ν_n / √(L'² − L²): find the model's by bisection.
    let zero = c.len * nu_n / (c.lp2 - c.len * c.len).sqrt();
    let (mut lo, mut hi) = (zero * 0.97, zero * 1.03);
    assert!(lo > pole, "bracket clear of the pole");
    assert!(
        dx_model(lo).0 * dx_model(hi).0 < 0.0,
        "ΔX changes sign near {zero}"
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if dx_model(mid).0 * dx_model(lo).0 > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!(
        rel(0.5 * (lo + hi), zero) < 1e-5,
        "zero of ΔX at {} Hz, formula {zero} Hz",
        0.5 * (lo + hi)
    );
    // Its pole at ν_s = (L/L') ν_n: the offset grows without bound on approach.
    let near = [0.9, 0.97, 0.99, 0.999].map(|f| dx_model(f * pole).0.abs());
    assert!(
        near.windows(2).all(|w| w[0] < w[1]) && near[3] > 40.0 * c.eps,
        "{near:?}"
    );
    for f in [0.9, 0.99, 1.01, 1.1] {
        let (got, want) = (dx_model(f * pole).0, dx_formula(f * pole));
        assert!(
            rel(got, want) < 1e-3,
            "ΔX({f} × pole) = {got:e}, formula {want:e}"
        );
    }
    // Its limit ε (1 − (L/L')²) at high spin.
    let limit = c.eps * (1.0 - 1.0 / ratio2);
    assert!(
        rel(dx_model(300.0).0, limit) < 1e-4,
        "ΔX(300 Hz) = {}, limit {limit}",
        dx_model(300.0).0
    );
}

#[test]
fn one_cylinder_low_spin_limit_is_the_compound_pendulum() {
    // docs/physics.md §8: not the paper's ν̃⁰ L/L', but √((m g L + K l²)/(m L² + I_ξ)) / 2π.
    let c = one_cylinder(&[("Q", f64::INFINITY)]);
    let want = ((c.mass * 981.0 * c.len + 1e6 * 0.25) / (c.mass * c.len * c.len + c.i_xi)).sqrt()
        / (2.0 * PI);
    for nu in [1e-3, 1e-4] {
        let ms = modes(c.m.as_ref(), &c.p, nu);
        // The lines leave the limit with slopes ±2 (ν = ν_p ± 2ν_s to first order).
        for m in &ms.modes {
            let d = (m.freq_hz.abs() - want).abs();
            assert!(
                d <= 2.0 * nu * (1.0 + 1e-3),
                "ν_s = {nu}: |ν| = {} vs compound pendulum {want}",
                m.freq_hz.abs()
            );
        }
    }
}

#[test]
fn jeffcott_supercritical_whirl_growth_with_rotating_damping() {
    // Point mass, g = 0, hysteretic rotating damping with loss 1/Q at ω_s:
    // the forward whirl grows at (ω_n/2Q)(1 − ω_n/ω_s) to first order in 1/Q,
    // → π ν_n / Q at high spin.
    let m = model("jeffcott");
    let q = 1e5;
    let p = params(m.as_ref(), &[("Q", q)]);
    let info = m.info();
    let wn = (p[info.param_index("k").expect("k")] / p[info.param_index("m").expect("m")]).sqrt();
    let nu_n = wn / (2.0 * PI);
    for ratio in [2.0, 5.0, 100.0] {
        let nu = ratio * nu_n;
        let ms = modes(m.as_ref(), &p, nu);
        let g = ms.max_growth().expect("modes");
        let want = wn / (2.0 * q) * (1.0 - 1.0 / ratio);
        assert!(
            rel(g.re, want) < 1e-4,
            "ν_s = {ratio} ν_n: growth {} vs {want}",
            g.re
        );
        assert_eq!(ms.lab_line(g).whirl, rotor_sim::Whirl::Forward);
        assert!(
            (g.whirl_hz - nu_n).abs() < 1e-6 * nu_n,
            "grows as the forward whirl at ν_n: {}",
            g.whirl_hz
        );
    }
    let g = modes(m.as_ref(), &p, 100.0 * nu_n)
        .max_growth()
        .expect("modes")
        .re;
    assert!(
        rel(g, PI * nu_n / q) < 0.011,
        "high-spin growth {g} vs π ν_n / Q = {}",
        PI * nu_n / q
    );
    // Subcritical: stable.
    assert!(
        modes(m.as_ref(), &p, 0.5 * nu_n)
            .max_growth()
            .expect("modes")
            .re
            < 0.0
    );
}

#[test]
fn jeffcott_self_centering_without_damping() {
    let m = model("jeffcott");
    let p = params(m.as_ref(), &[("Q", f64::INFINITY)]);
    let info = m.info();
    let g = |n: &str| p[info.param_index(n).expect("param")];
    let wn2 = g("k") / g("m");
    for nu in [1.0, 10.0, 25.0, 40.0, 100.0, 1000.0] {
        let w = omega_of_hz(nu);
        let eq = equilibrium(m.as_ref(), &p, nu);
        let (mut v, mut j) = (vec![0.0; 6], vec![0.0; 12]);
        m.report(&eq.q, w, &p, &mut v, &mut j);
        let r = v[0].hypot(v[1]) / g("eps");
        let want = wn2 / (wn2 - w * w).abs();
        assert!(
            rel(r, want) < 1e-12,
            "ν_s = {nu}: |R|/ε = {r}, ω_n²/|ω_n² − ω_s²| = {want}"
        );
    }
}

#[test]
fn ggg_undamped_instability_regions_below_the_first_common_critical_speed() {
    // Rotating anisotropy (Λ = 2.6) makes the undamped rotor unstable where a
    // rotating-frame frequency meets another's mirror image, ν_s = (ν_j + ν_k)/2.
    // The differential pair: exactly between its two zero-spin lines.
    let m = model("ggg-tilt");
    let p = params(m.as_ref(), &[("Q", f64::INFINITY)]);
    let opts = rotor_sim::StabilityOptions {
        step_hz: 1e-3,
        ..Default::default()
    };
    let st =
        rotor_sim::instability_regions(m.as_ref(), &p, 0.05, 0.75, &m.info().initial_guess, &opts)
            .expect("scan");
    assert!(
        st.failures.is_empty(),
        "{:?}",
        st.failures.first().map(|f| &f.message)
    );
    let r: Vec<(f64, f64)> = st.regions.iter().map(|r| (r.from_hz, r.to_hz)).collect();
    assert_eq!(r.len(), 3, "{r:?}");
    let f0 = rot_freqs(&modes(m.as_ref(), &p, 0.0));
    // (The edges are where a line ν_k(ν_s) meets ν_s; the lines move by
    // ~1e-6 Hz between ν_s = 0 and 0.09 Hz.)
    assert!(
        (r[0].0 - f0[0]).abs() < 5e-6 && (r[0].1 - f0[1]).abs() < 5e-6,
        "{r:?} vs {f0:?}"
    );
    assert_eq!(st.regions[0].kind, rotor_sim::InstabilityKind::Divergence);
    for (k, (lo, hi)) in [(1, (0.498, 0.502)), (2, (0.677, 0.682))] {
        assert!(
            r[k].0 > lo && r[k].1 < hi && r[k].1 - r[k].0 > 5e-4,
            "region {k}: {:?}",
            r[k]
        );
        assert_eq!(st.regions[k].kind, rotor_sim::InstabilityKind::Flutter);
    }
}
