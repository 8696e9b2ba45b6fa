//! Hand-written models with analytic results, for the tests.
#![allow(dead_code, clippy::needless_range_loop)]

use rotor_sim::{Matrices, Model, ModelInfo, ParamInfo, ReportInfo};

pub fn info(
    name: &str,
    coords: &[&str],
    params: &[(&str, f64)],
    reports: &[(&str, usize)],
) -> ModelInfo {
    ModelInfo {
        name: name.into(),
        title: format!("test model {name}"),
        coordinates: coords.iter().map(|s| s.to_string()).collect(),
        rates: coords.iter().map(|s| format!("{s}_dot")).collect(),
        spin: "omega_s".into(),
        params: params
            .iter()
            .map(|(n, d)| ParamInfo {
                name: n.to_string(),
                default: *d,
                unit: String::new(),
                range: None,
            })
            .collect(),
        initial_guess: vec![0.0; coords.len()],
        reports: reports
            .iter()
            .map(|(n, d)| ReportInfo {
                name: n.to_string(),
                dim: *d,
            })
            .collect(),
        ..Default::default()
    }
}

pub const TAU: f64 = std::f64::consts::TAU;

/// Point mass `m` in the rotating frame on a spring centred at the offset
/// `ε X̂'`, with anisotropic stiffness (k_x, k_y), rotating damping c_r
/// (force −c_r V) and non-rotating damping c_n (force −c_n (V + ω × R)).
///
/// L = ½ m |V + ω×R|² − ½ k_x (x − ε)² − ½ k_y y²
///   = ½ m (ẋ² + ẏ²) + m ω (x ẏ − y ẋ) + ½ m ω² (x² + y²) − U.
///
/// Parameters: m, k_x, k_y, eps, c_r, c_n. Reports: scalar r² = x² + y²,
/// then the vector R = (x, y, 0).
pub struct Jeffcott {
    info: ModelInfo,
}

pub const M: usize = 0;
pub const KX: usize = 1;
pub const KY: usize = 2;
pub const EPS: usize = 3;
pub const CR: usize = 4;
pub const CN: usize = 5;

impl Jeffcott {
    /// Defaults: m = 1, ω_n = 2π (1 Hz) both ways, ε = 0.01, no damping.
    pub fn new() -> Self {
        Jeffcott {
            info: info(
                "jeffcott",
                &["x", "y"],
                &[
                    ("m", 1.0),
                    ("k_x", TAU * TAU),
                    ("k_y", TAU * TAU),
                    ("eps", 0.01),
                    ("c_r", 0.0),
                    ("c_n", 0.0),
                ],
                &[("r2", 1), ("R", 3)],
            ),
        }
    }
}

impl Model for Jeffcott {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn residual(&self, q: &[f64], w: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let (x, y) = (q[0], q[1]);
        let (m, kx, ky, eps, cn) = (p[M], p[KX], p[KY], p[EPS], p[CN]);
        r[0] = m * w * w * x - kx * (x - eps) + cn * w * y;
        r[1] = m * w * w * y - ky * y - cn * w * x;
        jac.copy_from_slice(&[m * w * w - kx, cn * w, -cn * w, m * w * w - ky]);
    }

    fn matrices(&self, _q: &[f64], w: f64, p: &[f64], out: &mut Matrices) {
        let (m, kx, ky, cr, cn) = (p[M], p[KX], p[KY], p[CR], p[CN]);
        out.m.copy_from_slice(&[m, 0.0, 0.0, m]);
        out.a2
            .copy_from_slice(&[m * w * w - kx, 0.0, 0.0, m * w * w - ky]);
        out.c2
            .copy_from_slice(&[0.0, 2.0 * m * w, -2.0 * m * w, 0.0]);
        out.a1.copy_from_slice(&[0.0, cn * w, -cn * w, 0.0]);
        out.b1.copy_from_slice(&[-(cr + cn), 0.0, 0.0, -(cr + cn)]);
    }

    fn report(&self, q: &[f64], _w: f64, _p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        let (x, y) = (q[0], q[1]);
        val.copy_from_slice(&[x * x + y * y, x, y, 0.0]);
        jac.copy_from_slice(&[2.0 * x, 2.0 * y, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    }
}

/// A nonlinear residual with cgs-sized values: r₀ = K atan(u − c(ω)),
/// r₁ = K₂ (v − ½ sin u), root u = c₀ + c₁ ω², v = ½ sin u. Plain Newton
/// diverges on atan from far away; the line search must not.
/// Parameters: K, K2, c0, c1.
pub struct Atan {
    info: ModelInfo,
}

impl Atan {
    pub fn new() -> Self {
        Atan {
            info: info(
                "atan",
                &["u", "v"],
                &[("K", 3e7), ("K2", 2e8), ("c0", 0.7), ("c1", 0.0)],
                &[],
            ),
        }
    }

    pub fn root(p: &[f64], w: f64) -> [f64; 2] {
        let u = p[2] + p[3] * w * w;
        [u, 0.5 * u.sin()]
    }
}

impl Model for Atan {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn residual(&self, q: &[f64], w: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let c = p[2] + p[3] * w * w;
        let d = q[0] - c;
        r[0] = p[0] * d.atan();
        r[1] = p[1] * (q[1] - 0.5 * q[0].sin());
        jac.copy_from_slice(&[p[0] / (1.0 + d * d), 0.0, -0.5 * p[1] * q[0].cos(), p[1]]);
    }

    fn matrices(&self, _q: &[f64], _w: f64, _p: &[f64], out: &mut Matrices) {
        out.m.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
        out.a2.copy_from_slice(&[-1.0, 0.0, 0.0, -1.0]);
        out.c2.fill(0.0);
        out.a1.fill(0.0);
        out.b1.fill(0.0);
    }

    fn report(&self, _q: &[f64], _w: f64, _p: &[f64], _val: &mut [f64], _jac: &mut [f64]) {}
}

/// r = K exp(u): no root, Newton marches to −∞ one unit per step.
pub struct NoRoot {
    info: ModelInfo,
}

impl NoRoot {
    pub fn new() -> Self {
        NoRoot {
            info: info("noroot", &["u"], &[("K", 1e6)], &[]),
        }
    }
}

impl Model for NoRoot {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn residual(&self, q: &[f64], _w: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        r[0] = p[0] * q[0].exp();
        jac[0] = r[0];
    }
    fn matrices(&self, _q: &[f64], _w: f64, _p: &[f64], out: &mut Matrices) {
        out.m[0] = 1.0;
    }
    fn report(&self, _q: &[f64], _w: f64, _p: &[f64], _val: &mut [f64], _jac: &mut [f64]) {}
}

/// A tilt/azimuth pair like the paper's (θ, φ) plus a height z: the φ row of
/// M scales with sin²θ₀ (parameter `theta0`), so it is singular at θ₀ = 0.
/// Parameter `nan_b1` puts a NaN at B1[φ, θ] when non-zero; `c_tz` couples
/// θ and z in M (M is singular, in θ and z, at c_tz = √6).
pub struct Polar {
    info: ModelInfo,
}

impl Polar {
    pub fn new() -> Self {
        Polar {
            info: info(
                "polar",
                &["theta", "phi", "z"],
                &[("theta0", 0.1), ("nan_b1", 0.0), ("c_tz", 0.1)],
                &[("P", 3)],
            ),
        }
    }
}

impl Model for Polar {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn residual(&self, q: &[f64], _w: f64, _p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        for j in 0..3 {
            r[j] = -q[j];
        }
        jac.fill(0.0);
        for j in 0..3 {
            jac[j * 3 + j] = -1.0;
        }
    }
    fn matrices(&self, _q: &[f64], _w: f64, p: &[f64], out: &mut Matrices) {
        let s2 = p[0].sin().powi(2);
        let c = p[2];
        out.m
            .copy_from_slice(&[2.0, 0.0, c, 0.0, 2.0 * s2, 0.0, c, 0.0, 3.0]);
        out.a2.fill(0.0);
        for j in 0..3 {
            out.a2[j * 3 + j] = -1.0;
        }
        out.c2.fill(0.0);
        out.a1.fill(0.0);
        out.b1.fill(0.0);
        if p[1] != 0.0 {
            out.b1[3] = f64::NAN;
        }
    }
    fn report(&self, _q: &[f64], _w: f64, _p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        val.fill(0.0);
        jac.fill(0.0);
        jac[0] = 1.0;
        jac[3 + 1] = 1.0;
        jac[6 + 2] = 1.0;
    }
}

/// A tilt θ and an azimuth φ whose residual scales with sin²θ, like the
/// paper's coordinates at zero spin: r_θ = −K(θ + θ³) (root θ = 0, reached
/// by Newton only in the limit), r_φ = −K sin²θ (φ − 0.3).
pub struct Spherical {
    info: ModelInfo,
}

impl Spherical {
    pub fn new() -> Self {
        Spherical {
            info: info("spherical", &["theta", "phi"], &[("K", 1e7)], &[]),
        }
    }
}

impl Model for Spherical {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn residual(&self, q: &[f64], _w: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let (t, f, k) = (q[0], q[1], p[0]);
        let s2 = t.sin().powi(2);
        r[0] = -k * (t + t * t * t);
        r[1] = -k * s2 * (f - 0.3);
        jac.copy_from_slice(&[
            -k * (1.0 + 3.0 * t * t),
            0.0,
            -k * (2.0 * t).sin() * (f - 0.3),
            -k * s2,
        ]);
    }
    fn matrices(&self, q: &[f64], _w: f64, _p: &[f64], out: &mut Matrices) {
        let s2 = q[0].sin().powi(2);
        out.m.copy_from_slice(&[1.0, 0.0, 0.0, s2]);
        out.a2.copy_from_slice(&[-1.0, 0.0, 0.0, -s2]);
        out.c2.fill(0.0);
        out.a1.fill(0.0);
        out.b1.fill(0.0);
    }
    fn report(&self, _q: &[f64], _w: f64, _p: &[f64], _val: &mut [f64], _jac: &mut [f64]) {}
}

/// Any model seen through a linear change of coordinates `q = J q'`:
/// residual `Jᵀ r`, matrices `Jᵀ X J`, report Jacobian `R J`. The physics
/// (eigenvalues, motions, reported displacements) is unchanged.
pub struct Transformed<T: Model> {
    pub inner: T,
    pub j: Vec<f64>,
    info: ModelInfo,
}

impl<T: Model> Transformed<T> {
    pub fn new(inner: T, j: Vec<f64>) -> Self {
        let mut info = inner.info().clone();
        info.name = format!("{}-transformed", info.name);
        info.coordinates = info.coordinates.iter().map(|c| format!("{c}'")).collect();
        Transformed { inner, j, info }
    }

    fn n(&self) -> usize {
        self.info.n()
    }

    fn to_inner(&self, qp: &[f64]) -> Vec<f64> {
        let n = self.n();
        (0..n)
            .map(|i| (0..n).map(|k| self.j[i * n + k] * qp[k]).sum())
            .collect()
    }

    /// Jᵀ X J for a row-major n × n X.
    fn congruence(&self, x: &[f64], out: &mut [f64]) {
        let n = self.n();
        for a in 0..n {
            for b in 0..n {
                let mut acc = 0.0;
                for i in 0..n {
                    for k in 0..n {
                        acc += self.j[i * n + a] * x[i * n + k] * self.j[k * n + b];
                    }
                }
                out[a * n + b] = acc;
            }
        }
    }
}

impl<T: Model> Model for Transformed<T> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn residual(&self, qp: &[f64], w: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
        let n = self.n();
        let q = self.to_inner(qp);
        let (mut ri, mut ji) = (vec![0.0; n], vec![0.0; n * n]);
        self.inner.residual(&q, w, p, &mut ri, &mut ji);
        for a in 0..n {
            r[a] = (0..n).map(|i| self.j[i * n + a] * ri[i]).sum();
        }
        self.congruence(&ji, jac);
    }
    fn matrices(&self, qp: &[f64], w: f64, p: &[f64], out: &mut Matrices) {
        let n = self.n();
        let q = self.to_inner(qp);
        let mut mi = Matrices::zeros(n);
        self.inner.matrices(&q, w, p, &mut mi);
        self.congruence(&mi.m, &mut out.m);
        self.congruence(&mi.a2, &mut out.a2);
        self.congruence(&mi.c2, &mut out.c2);
        self.congruence(&mi.a1, &mut out.a1);
        self.congruence(&mi.b1, &mut out.b1);
    }
    fn report(&self, qp: &[f64], w: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]) {
        let n = self.n();
        let len = self.info.report_len();
        let q = self.to_inner(qp);
        let mut ji = vec![0.0; len * n];
        self.inner.report(&q, w, p, val, &mut ji);
        for row in 0..len {
            for b in 0..n {
                jac[row * n + b] = (0..n).map(|i| ji[row * n + i] * self.j[i * n + b]).sum();
            }
        }
    }
}
