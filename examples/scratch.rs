use rotor_sim::{Matrices, Model};
fn newton(m: &dyn Model, w: f64, p: &[f64]) -> Vec<f64> {
    let n = m.info().n();
    let mut q = m.info().initial_guess.clone();
    let mut r = vec![0.0; n];
    let mut j = vec![0.0; n * n];
    for _ in 0..50 {
        m.residual(&q, w, p, &mut r, &mut j);
        let jm = nalgebra::DMatrix::from_row_slice(n, n, &j);
        let dx = jm
            .lu()
            .solve(&nalgebra::DVector::from_row_slice(&r))
            .unwrap();
        for k in 0..n {
            q[k] -= dx[k];
        }
        if dx.norm() < 1e-16 {
            break;
        }
    }
    q
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = &args[1];
    let nu: f64 = args[2].parse().unwrap();
    let m = rotor::bundled_model(name).unwrap();
    let p = m.info().default_params();
    let w = 2.0 * std::f64::consts::PI * nu;
    let q = newton(&*m, w, &p);
    println!("q0 = {:?}", q);
    let n = q.len();
    let mut mats = Matrices::zeros(n);
    m.matrices(&q, w, &p, &mut mats);
    let mm = nalgebra::DMatrix::from_row_slice(n, n, &mats.m);
    let s1 = nalgebra::DMatrix::from_row_slice(n, n, &mats.a2)
        + nalgebra::DMatrix::from_row_slice(n, n, &mats.a1);
    let s2 = nalgebra::DMatrix::from_row_slice(n, n, &mats.c2)
        + nalgebra::DMatrix::from_row_slice(n, n, &mats.b1);
    let mi = mm.clone().try_inverse().unwrap();
    let mut a = nalgebra::DMatrix::zeros(2 * n, 2 * n);
    let x1 = &mi * &s1;
    let x2 = &mi * &s2;
    for j in 0..n {
        a[(2 * j, 2 * j + 1)] = 1.0;
        for k in 0..n {
            a[(2 * j + 1, 2 * k)] = x1[(j, k)];
            a[(2 * j + 1, 2 * k + 1)] = x2[(j, k)];
        }
    }
    let ev = a.complex_eigenvalues();
    let mut v: Vec<_> = ev
        .iter()
        .map(|s| (s.im / (2.0 * std::f64::consts::PI) + nu, s.re))
        .collect();
    v.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    for (f, re) in v {
        println!(
            "nu = {f:+.6} Hz  re = {re:+.3e}  T = {:.3}",
            1.0 / (f - nu).abs()
        );
    }
}
