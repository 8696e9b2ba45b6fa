//! The two eigen paths (nalgebra real Schur + back-substitution, faer
//! `evd_real`) agree on random and on badly scaled state-like matrices:
//! same eigenvalues to 1e-10 relative, tiny residuals.
use nalgebra::DMatrix;
use rotor_sim::c64;
use rotor_sim::eigen::{eigen_faer, eigen_fast, eigen_residual, eigen_schur};

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Compare both paths; `scale` is the magnitude the eigenvalue errors are
/// relative to, `res_tol` the residual bound (against `a`, or against the
/// balanced matrix when `balanced` is set).
fn compare(a: &DMatrix<f64>, scale: f64, res_tol: f64, balanced: bool) -> bool {
    let n = a.nrows();
    let (vs, xs) = eigen_schur(a).expect("Schur converges");
    let (vf, _) = eigen_faer(a, 0.0).unwrap();
    assert_eq!(vs.len(), n);
    let mut used = vec![false; n];
    for s in &vs {
        let (k, d) = vf
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, f)| (k, (f - s).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap();
        used[k] = true;
        assert!(d <= 1e-10 * scale, "n = {n}: {s} vs {} ({d:e})", vf[k]);
        if s.im != 0.0 {
            assert!(vs.iter().any(|t| *t == s.conj()), "conjugate of {s}");
        }
    }
    let (bal, dd) = rotor_sim::eigen::balance(a);
    let mut pairs: Vec<(c64, Vec<c64>)> = vs.iter().cloned().zip(xs).collect();
    let mut fast = false;
    // The fast path: same eigenvalues, small residuals (or it declines).
    if let Some((vq, xq)) = eigen_fast(a) {
        assert_eq!(vq.len(), n);
        for (s, t) in vs.iter().zip(&vq) {
            let d = vs
                .iter()
                .map(|u| (u - t).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d <= 1e-10 * scale,
                "fast n = {n}: {t} ({d:e} from all of Schur's)"
            );
            assert!(
                vq.iter().any(|u| (u - s).norm() <= 1e-10 * scale),
                "fast misses {s}"
            );
        }
        pairs.extend(vq.into_iter().zip(xq));
        fast = true;
    } else {
        eprintln!("fast path declined a {n} × {n} case");
    }
    for (s, v) in &pairs {
        let r = if balanced {
            let w: Vec<c64> = v.iter().zip(&dd).map(|(x, d)| x / d).collect();
            eigen_residual(&bal, *s, &w)
        } else {
            eigen_residual(a, *s, v)
        };
        assert!(r <= res_tol, "n = {n}: residual {r:e} of {s}");
    }
    fast
}

#[test]
fn schur_matches_faer_on_random_matrices() {
    let mut next = rng(0x2545_f491_4f6c_dd1d);
    let (mut cases, mut fast) = (0, 0);
    for n in [1, 2, 3, 5, 8, 12, 24] {
        for _ in 0..10 {
            let a = DMatrix::from_fn(n, n, |_, _| next() * 1e3);
            let rho = eigen_faer(&a, 0.0)
                .unwrap()
                .0
                .iter()
                .map(|s| s.norm())
                .fold(0.0, f64::max);
            cases += 1;
            fast += compare(&a, rho.max(a.norm()), 1e-13, false) as usize;
        }
    }
    // Random matrices almost never have eigenvalue clusters.
    assert!(fast >= cases - 2, "fast path took {fast} of {cases}");
}

/// Interleaved state matrices `[0 1; −M⁻¹K −M⁻¹C]`-like of 6 coordinates,
/// then a diagonal similarity over ~20 decades (an azimuth at tiny tilt,
/// as in GGG's state matrices).
#[test]
fn schur_matches_faer_on_badly_scaled_state_matrices() {
    let mut next = rng(0x9e37_79b9_7f4a_7c15);
    let n = 6;
    let mut fast = 0;
    for case in 0..40 {
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(2 * i, 2 * i + 1)] = 1.0;
            for j in 0..n {
                let k = next() * 50.0 + if i == j { -400.0 } else { 0.0 };
                a[(2 * i + 1, 2 * j)] = k;
                a[(2 * i + 1, 2 * j + 1)] = next() * if case % 2 == 0 { 1.0 } else { 1e-3 };
            }
        }
        let rho = eigen_faer(&a, 0.0)
            .unwrap()
            .0
            .iter()
            .map(|s| s.norm())
            .fold(0.0, f64::max);
        fast += compare(&a, rho, 1e-12, false) as usize;
        let e = [
            0.0, 0.0, -10.0, -10.0, 0.0, 0.0, 6.0, 6.0, 0.0, 0.0, -4.0, -4.0,
        ];
        let b = DMatrix::from_fn(2 * n, 2 * n, |i, j| {
            10f64.powf(e[i]) * a[(i, j)] / 10f64.powf(e[j])
        });
        fast += compare(&b, rho, 1e-12, true) as usize;
    }
    assert!(fast >= 78, "fast path took {fast} of 80");
}
