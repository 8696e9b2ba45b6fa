//! The GGG rotor Lagrangian (shared/docs/physics.md §1, §2, §7) written directly
//! against the symlag API, and the linearisation pipeline of §4 on it.
//!
//! Shared by the integration tests and the `ggg` bench (through `#[path]`).
//! Parameters are numeric constants; the spin ν_s is a symbol, as it is an
//! input of the generated model code.

use std::collections::HashMap;
use std::f64::consts::PI;

use symlag::{Ctx, Id, Tape, Vec3};

/// Number of generalized coordinates.
pub const N: usize = 6;

/// Coordinate names, q = (θ_a, φ_a, θ_o, φ_o, θ_i, φ_i).
pub const COORDS: [&str; N] = ["theta_a", "phi_a", "theta_o", "phi_o", "theta_i", "phi_i"];

/// Model parameters in cgs units (docs/physics.md §7). Bodies are indexed
/// `0 = a` (arm), `1 = o` (outer), `2 = i` (inner).
#[derive(Clone, Debug)]
pub struct Params {
    /// Masses m_λ (g).
    pub m: [f64; 3],
    /// Inner radii R_λI (cm).
    pub r_in: [f64; 3],
    /// Outer radii R_λE (cm).
    pub r_out: [f64; 3],
    /// Heights of the outer and inner cylinders R_oH, R_iH (cm); the arm's is
    /// derived, 2 L_a + ΔL.
    pub r_oh: f64,
    pub r_ih: f64,
    /// Arm length L_a and offset ΔL (cm).
    pub l_a: f64,
    pub dl: f64,
    /// Inner beam length L_i (cm); L_o = 2 L_a + L_i + ΔL is derived.
    pub l_i: f64,
    /// Suspension length l (cm).
    pub l: f64,
    /// Suspension stiffnesses K_o, K_i (dyne/cm).
    pub k_o: f64,
    pub k_i: f64,
    /// Scale of the central stiffness: K = k_central · (l/L_a)².
    pub k_central: f64,
    /// Anisotropy Λ: K_Y' = Λ K.
    pub lambda: f64,
    /// Mounting offset ε (cm).
    pub eps: f64,
    /// Gravity (cm/s²).
    pub g: f64,
    /// Sign of U_Cor.
    pub s_cor: f64,
}

impl Params {
    /// The paper's GGG rotor.
    pub fn ggg() -> Params {
        Params {
            m: [300.0, 10000.0, 10000.0],
            r_in: [3.3, 12.1, 8.0],
            r_out: [3.5, 13.1, 10.9],
            r_oh: 29.8,
            r_ih: 21.0,
            l_a: 19.0,
            dl: -0.1353,
            l_i: 4.5,
            l: 0.5,
            k_o: 1e6,
            k_i: 1e6,
            k_central: 1e6,
            lambda: 2.6,
            eps: 2e-3,
            g: 981.0,
            s_cor: -1.0,
        }
    }

    /// L_o = 2 L_a + L_i + ΔL.
    pub fn l_o(&self) -> f64 {
        2.0 * self.l_a + self.l_i + self.dl
    }

    /// Heights R_λH.
    pub fn heights(&self) -> [f64; 3] {
        [2.0 * self.l_a + self.dl, self.r_oh, self.r_ih]
    }

    /// Central stiffnesses (K_X', K_Y').
    pub fn k_xy(&self) -> (f64, f64) {
        let k = self.k_central * (self.l / self.l_a).powi(2);
        (k, self.lambda * k)
    }

    /// Principal moments (I_ξ, I_ζ) of each hollow cylinder.
    pub fn moments(&self) -> ([f64; 3], [f64; 3]) {
        let h = self.heights();
        let xi = [0, 1, 2].map(|b| {
            let (ri, re) = (self.r_in[b], self.r_out[b]);
            self.m[b] * (3.0 * ri * ri + 3.0 * re * re + h[b] * h[b]) / 12.0
        });
        let zeta = [0, 1, 2].map(|b| {
            let (ri, re) = (self.r_in[b], self.r_out[b]);
            self.m[b] * (ri * ri + re * re) / 2.0
        });
        (xi, zeta)
    }
}

/// The symbols and the Lagrangian.
pub struct Ggg {
    /// Coordinates.
    pub q: [Id; N],
    /// Their rates.
    pub qd: [Id; N],
    /// Spin frequency ν_s (Hz); ω_s = 2π ν_s.
    pub nu_s: Id,
    /// L = T − U.
    pub lagrangian: Id,
}

/// Build L for `p` in `cx`, term by term as docs/physics.md §2 writes it.
pub fn build(cx: &Ctx, p: &Params) -> Ggg {
    let q = COORDS.map(|n| cx.symbol(n));
    let qd = COORDS.map(|n| cx.symbol(&format!("{n}_dot")));
    let nu_s = cx.symbol("nu_s");
    let coords: Vec<(Id, Id)> = q.iter().copied().zip(qd.iter().copied()).collect();
    let c = |x: f64| cx.constant(x);
    let (i_xi, i_zeta) = p.moments();
    let (k_x, k_y) = p.k_xy();

    let w_s = cx.mul(c(2.0 * PI), nu_s);
    let omega = cx.vec3(cx.zero(), cx.zero(), w_s);
    let (theta, phi, theta_dot, phi_dot) = (
        [q[0], q[2], q[4]],
        [q[1], q[3], q[5]],
        [qd[0], qd[2], qd[4]],
        [qd[1], qd[3], qd[5]],
    );
    // Beam directions L̂_λ = (sin θ cos φ, sin θ sin φ, −cos θ).
    let lhat: [Vec3; 3] = [0, 1, 2].map(|b| {
        let (st, ct) = (cx.sin(theta[b]), cx.cos(theta[b]));
        let (sp, cp) = (cx.sin(phi[b]), cx.cos(phi[b]));
        cx.vec3(cx.mul(st, cp), cx.mul(st, sp), cx.neg(ct))
    });
    let eps = cx.vconst([p.eps, 0.0, 0.0]);
    let r = [
        cx.vsub(eps, cx.vscale(c(0.5 * p.dl), lhat[0])),
        cx.vadd(
            cx.vsub(eps, cx.vscale(c(p.l_a + p.dl), lhat[0])),
            cx.vscale(c(p.l_o()), lhat[1]),
        ),
        cx.vadd(
            cx.vadd(eps, cx.vscale(c(p.l_a), lhat[0])),
            cx.vscale(c(p.l_i), lhat[2]),
        ),
    ];
    let v = r.map(|r| cx.vtime_derivative(r, &coords));
    let sin2 = theta.map(|t| cx.powi(cx.sin(t), 2));
    let cos2 = theta.map(|t| cx.powi(cx.cos(t), 2));
    let half = c(0.5);

    let mut t_kin = Vec::new();
    let mut t_cor = Vec::new();
    let mut u_g = Vec::new();
    let mut u_cor = Vec::new();
    let mut u_c = Vec::new();
    for b in 0..3 {
        let (m, ixi, izeta) = (c(p.m[b]), c(i_xi[b]), c(i_zeta[b]));
        let w_x_r = cx.cross(omega, r[b]);
        // ½ [m |V|² + I_ξ (φ̇² sin²θ + θ̇²)]
        let spin = cx.add(
            cx.mul(cx.powi(phi_dot[b], 2), sin2[b]),
            cx.powi(theta_dot[b], 2),
        );
        let kin = cx.add(cx.mul(m, cx.norm2(v[b])), cx.mul(ixi, spin));
        t_kin.push(cx.mul(half, kin));
        // m V·(ω × R) + I_ξ ω_s φ̇ sin²θ
        t_cor.push(cx.mul(m, cx.dot(v[b], w_x_r)));
        t_cor.push(cx.mul(cx.mul(ixi, w_s), cx.mul(phi_dot[b], sin2[b])));
        // m g R·Ẑ'
        u_g.push(cx.mul(cx.mul(m, c(p.g)), r[b].0[2]));
        // s_cor I_ζ ω_s² cos θ
        u_cor.push(cx.mul(
            cx.mul(c(p.s_cor), izeta),
            cx.mul(cx.powi(w_s, 2), cx.cos(theta[b])),
        ));
        // ½ m |ω × R|² + ½ (I_ξ sin²θ + I_ζ cos²θ) ω_s²
        u_c.push(cx.mul(half, cx.mul(m, cx.norm2(w_x_r))));
        let rot = cx.add(cx.mul(ixi, sin2[b]), cx.mul(izeta, cos2[b]));
        u_c.push(cx.mul(half, cx.mul(rot, cx.powi(w_s, 2))));
    }
    // ½ K_λ l² |L̂_a × L̂_λ|² for λ = o, i, and the central suspension.
    let mut u_el = Vec::new();
    for (b, k) in [(1, p.k_o), (2, p.k_i)] {
        let bend = cx.norm2(cx.cross(lhat[0], lhat[b]));
        u_el.push(cx.mul(c(0.5 * k * p.l * p.l), bend));
    }
    let ex = cx.vconst([1.0, 0.0, 0.0]);
    let ey = cx.vconst([0.0, 1.0, 0.0]);
    let central = cx.add(
        cx.mul(c(k_x), cx.powi(cx.dot(lhat[0], ex), 2)),
        cx.mul(c(k_y), cx.powi(cx.dot(lhat[0], ey), 2)),
    );
    u_el.push(cx.mul(c(0.5 * p.l_a * p.l_a), central));

    let t = cx.add(cx.sum(t_kin), cx.sum(t_cor));
    let u = cx.sub(
        cx.add(cx.sum(u_g), cx.sum(u_el)),
        cx.add(cx.sum(u_cor), cx.sum(u_c)),
    );
    Ggg {
        q,
        qd,
        nu_s,
        lagrangian: cx.sub(t, u),
    }
}

/// The linearisation of docs/physics.md §4 at q̇ = 0, as expressions: each matrix
/// row-major N×N.
pub struct Linearised {
    /// M = ∂²L/∂q̇∂q̇.
    pub m: Vec<Id>,
    /// A2 = ∂²L/∂q∂q.
    pub a2: Vec<Id>,
    /// C2 = C − Cᵀ, C_jk = ∂²L/∂q_j∂q̇_k.
    pub c2: Vec<Id>,
    /// Equilibrium residual ∂L/∂q.
    pub residual: Vec<Id>,
    /// Its Jacobian ∂(∂L/∂q_j)/∂q_k (equal to A2).
    pub jacobian: Vec<Id>,
}

impl Linearised {
    /// All outputs in order: M, A2, C2, residual, Jacobian.
    pub fn outputs(&self) -> Vec<Id> {
        [&self.m, &self.a2, &self.c2, &self.residual, &self.jacobian]
            .into_iter()
            .flatten()
            .copied()
            .collect()
    }
}

/// Differentiate as the brief says: second derivatives of L, then set the
/// rates to zero with `subs`; the residual at q̇ = 0 and its Jacobian.
pub fn linearise(cx: &Ctx, g: &Ggg) -> Linearised {
    let zero = cx.zero();
    let rates: HashMap<Id, Id> = g.qd.iter().map(|&r| (r, zero)).collect();
    let mut memo = HashMap::new();
    let l = g.lagrangian;
    let m = cx.hessian_block(l, &g.qd, &g.qd);
    let m = cx.subs_many(&m, &rates, &mut memo);
    let a2 = cx.hessian_block(l, &g.q, &g.q);
    let a2 = cx.subs_many(&a2, &rates, &mut memo);
    let c = cx.hessian_block(l, &g.q, &g.qd);
    let c = cx.subs_many(&c, &rates, &mut memo);
    let c2 = (0..N * N)
        .map(|jk| {
            let (j, k) = (jk / N, jk % N);
            cx.sub(c[j * N + k], c[k * N + j])
        })
        .collect();
    let residual = cx.gradient(l, &g.q);
    let residual = cx.subs_many(&residual, &rates, &mut memo);
    let jacobian = residual
        .iter()
        .flat_map(|&r| cx.gradient(r, &g.q))
        .collect();
    Linearised {
        m,
        a2,
        c2,
        residual,
        jacobian,
    }
}

/// The same outputs, setting the rates to zero as early as possible: the
/// residual is ∇_q(L|q̇=0) and A2 its Jacobian; C differentiates
/// (∂L/∂q̇)|q̇=0 by q; only M differentiates L twice by the rates.
pub fn linearise_subs_early(cx: &Ctx, g: &Ggg) -> Linearised {
    let zero = cx.zero();
    let rates: HashMap<Id, Id> = g.qd.iter().map(|&r| (r, zero)).collect();
    let mut memo = HashMap::new();
    let l = g.lagrangian;
    let p = cx.gradient(l, &g.qd);
    let m: Vec<Id> = p.iter().flat_map(|&pj| cx.gradient(pj, &g.qd)).collect();
    let m = cx.subs_many(&m, &rates, &mut memo);
    let p0 = cx.subs_many(&p, &rates, &mut memo);
    // C_jk = ∂p0_k/∂q_j
    let c: Vec<Id> = (0..N * N)
        .map(|jk| cx.diff(p0[jk % N], g.q[jk / N]))
        .collect();
    let c2 = (0..N * N)
        .map(|jk| cx.sub(c[jk], c[(jk % N) * N + jk / N]))
        .collect();
    let l0 = cx.subs_many(&[l], &rates, &mut memo)[0];
    let residual = cx.gradient(l0, &g.q);
    let jacobian: Vec<Id> = residual
        .iter()
        .flat_map(|&r| cx.gradient(r, &g.q))
        .collect();
    Linearised {
        m,
        a2: jacobian.clone(),
        c2,
        residual,
        jacobian,
    }
}

/// Inputs of the linearisation tape: the coordinates, then ν_s.
pub fn tape_inputs(g: &Ggg) -> Vec<Id> {
    let mut v = g.q.to_vec();
    v.push(g.nu_s);
    v
}

/// The whole pipeline in a fresh arena: build L, linearise, tape all outputs.
pub fn pipeline(p: &Params) -> (Ctx, Ggg, Linearised, Tape) {
    pipeline_with(p, linearise)
}

/// [`pipeline`] with another linearisation.
pub fn pipeline_with(
    p: &Params,
    linearise: impl Fn(&Ctx, &Ggg) -> Linearised,
) -> (Ctx, Ggg, Linearised, Tape) {
    let cx = Ctx::new();
    let g = build(&cx, p);
    let lin = linearise(&cx, &g);
    let tape = Tape::build(&cx, &tape_inputs(&g), &lin.outputs()).expect("all symbols bound");
    (cx, g, lin, tape)
}
