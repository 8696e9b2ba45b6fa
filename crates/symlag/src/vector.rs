//! 3-vectors and 3×3 matrices of expressions, with the vector algebra a
//! model is written in.

use crate::expr::{Ctx, Id};

/// A 3-vector of expressions (components x, y, z).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Vec3(pub [Id; 3]);

/// A 3×3 matrix of expressions, row-major (`m.0[row][col]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Mat3(pub [[Id; 3]; 3]);

impl Ctx {
    /// The vector `(x, y, z)`.
    pub fn vec3(&self, x: Id, y: Id, z: Id) -> Vec3 {
        Vec3([x, y, z])
    }

    /// The vector of three constants.
    pub fn vconst(&self, c: [f64; 3]) -> Vec3 {
        Vec3(c.map(|x| self.constant(x)))
    }

    /// `a + b`.
    pub fn vadd(&self, a: Vec3, b: Vec3) -> Vec3 {
        Vec3([0, 1, 2].map(|i| self.add(a.0[i], b.0[i])))
    }

    /// `a − b`.
    pub fn vsub(&self, a: Vec3, b: Vec3) -> Vec3 {
        Vec3([0, 1, 2].map(|i| self.sub(a.0[i], b.0[i])))
    }

    /// `−a`.
    pub fn vneg(&self, a: Vec3) -> Vec3 {
        Vec3(a.0.map(|x| self.neg(x)))
    }

    /// `s · a`.
    pub fn vscale(&self, s: Id, a: Vec3) -> Vec3 {
        Vec3(a.0.map(|x| self.mul(s, x)))
    }

    /// `a · b`.
    pub fn dot(&self, a: Vec3, b: Vec3) -> Id {
        let t: Vec<Id> = (0..3).map(|i| self.mul(a.0[i], b.0[i])).collect();
        self.sum(t)
    }

    /// `a × b`.
    pub fn cross(&self, a: Vec3, b: Vec3) -> Vec3 {
        let [ax, ay, az] = a.0;
        let [bx, by, bz] = b.0;
        let c = |p: Id, q: Id, r: Id, s: Id| {
            let l = self.mul(p, q);
            let m = self.mul(r, s);
            self.sub(l, m)
        };
        Vec3([c(ay, bz, az, by), c(az, bx, ax, bz), c(ax, by, ay, bx)])
    }

    /// `|a|²`.
    pub fn norm2(&self, a: Vec3) -> Id {
        let t: Vec<Id> = a.0.iter().map(|&x| self.powi(x, 2)).collect();
        self.sum(t)
    }

    /// `|a|`.
    pub fn norm(&self, a: Vec3) -> Id {
        let n2 = self.norm2(a);
        self.sqrt(n2)
    }

    /// Matrix from rows.
    pub fn mat3(&self, rows: [[Id; 3]; 3]) -> Mat3 {
        Mat3(rows)
    }

    /// The identity matrix.
    pub fn identity3(&self) -> Mat3 {
        let (o, z) = (self.one(), self.zero());
        Mat3([[o, z, z], [z, o, z], [z, z, o]])
    }

    /// Diagonal matrix.
    pub fn diag3(&self, d: Vec3) -> Mat3 {
        let z = self.zero();
        let [a, b, c] = d.0;
        Mat3([[a, z, z], [z, b, z], [z, z, c]])
    }

    /// `m v`.
    pub fn matvec(&self, m: Mat3, v: Vec3) -> Vec3 {
        Vec3([0, 1, 2].map(|i| self.dot(Vec3(m.0[i]), v)))
    }

    /// `a b`.
    pub fn matmul(&self, a: Mat3, b: Mat3) -> Mat3 {
        let bt = self.transpose(b);
        Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| self.dot(Vec3(a.0[i]), Vec3(bt.0[j])))))
    }

    /// `mᵀ`.
    pub fn transpose(&self, m: Mat3) -> Mat3 {
        Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| m.0[j][i])))
    }

    /// `a + b`.
    pub fn madd(&self, a: Mat3, b: Mat3) -> Mat3 {
        Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| self.add(a.0[i][j], b.0[i][j]))))
    }

    /// `a − b`.
    pub fn msub(&self, a: Mat3, b: Mat3) -> Mat3 {
        Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| self.sub(a.0[i][j], b.0[i][j]))))
    }

    /// `s · m`.
    pub fn mscale(&self, s: Id, m: Mat3) -> Mat3 {
        Mat3(m.0.map(|r| r.map(|x| self.mul(s, x))))
    }

    /// The cross-product matrix `[v]×`, with `[v]× w = v × w`.
    pub fn skew(&self, v: Vec3) -> Mat3 {
        let z = self.zero();
        let [x, y, w] = v.0;
        let (nx, ny, nw) = (self.neg(x), self.neg(y), self.neg(w));
        Mat3([[z, nw, y], [w, z, nx], [ny, x, z]])
    }

    /// The axial vector of the antisymmetric part of `m`: for `m = [v]×`, `v`.
    pub fn vee(&self, m: Mat3) -> Vec3 {
        let h = self.constant(0.5);
        let c = |a: Id, b: Id| {
            let d = self.sub(a, b);
            self.mul(h, d)
        };
        Vec3([
            c(m.0[2][1], m.0[1][2]),
            c(m.0[0][2], m.0[2][0]),
            c(m.0[1][0], m.0[0][1]),
        ])
    }

    /// Outer product `a bᵀ`.
    pub fn outer(&self, a: Vec3, b: Vec3) -> Mat3 {
        Mat3([0, 1, 2].map(|i| [0, 1, 2].map(|j| self.mul(a.0[i], b.0[j]))))
    }

    /// Time derivative of each component (see [`Ctx::time_derivative`]).
    pub fn vtime_derivative(&self, v: Vec3, coords: &[(Id, Id)]) -> Vec3 {
        Vec3(v.0.map(|x| self.time_derivative(x, coords)))
    }

    /// Time derivative of each entry (see [`Ctx::time_derivative`]).
    pub fn mtime_derivative(&self, m: Mat3, coords: &[(Id, Id)]) -> Mat3 {
        Mat3(m.0.map(|r| r.map(|x| self.time_derivative(x, coords))))
    }

    /// `∂v/∂x` component-wise.
    pub fn vdiff(&self, v: Vec3, x: Id) -> Vec3 {
        Vec3(v.0.map(|c| self.diff(c, x)))
    }
}
