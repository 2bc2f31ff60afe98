//! Leg dynamics of Eq. 5: H(q)·q̈ + c(q, q̇) + g(q) = τ + J_Hᵀ·F_RH + J_Fᵀ·F_RF
//! (docs/MODEL.md §5–6), per leg, with q = [x_H, y_H, θ1, θ2].
//!
//! The hip segment has mass m_h = M_b/6; the links are uniform rods (centre at
//! mid-length, I_j = M_j·L_j²/12); M = m_h + M1 + M2, a = L1, b = L2.

use nalgebra::{Matrix4, Vector2, Vector4};

use super::{G, N_LEGS};
use crate::model::params::Params;

/// The mass properties of one leg with its hip segment: the derived
/// constants every backend consumes (the reference here, the CPU engine's
/// `BlockParams`, the GPU engine's `GpuParams`), computed in one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegInertia {
    /// a = L1, the thigh length, m.
    pub a: f64,
    /// b = L2, the shank length, m.
    pub b: f64,
    /// M1, the thigh's mass, kg.
    pub m1: f64,
    /// M2, the shank's mass, kg.
    pub m2: f64,
    /// m_h + M1 + M2
    pub(crate) m_total: f64,
    pub(crate) i1: f64,
    pub(crate) i2: f64,
}

impl LegInertia {
    /// The constants of `p`'s legs: M = M_b/6 + M1 + M2 and the rods' I_j = M_j·L_j²/12.
    pub fn new(p: &Params) -> Self {
        let mh = p.body_mass / N_LEGS as f64;
        LegInertia {
            a: p.l1,
            b: p.l2,
            m1: p.m1,
            m2: p.m2,
            m_total: mh + p.m1 + p.m2,
            i1: p.m1 * p.l1 * p.l1 / 12.0,
            i2: p.m2 * p.l2 * p.l2 / 12.0,
        }
    }
}

/// The inertia matrix H(q) (symmetric).
pub fn mass_matrix(l: &LegInertia, q: &Vector4<f64>) -> Matrix4<f64> {
    let (a, b, m1, m2) = (l.a, l.b, l.m1, l.m2);
    let (s1, c1) = q[2].sin_cos();
    let (s12, c12) = (q[2] + q[3]).sin_cos();
    let c2 = q[3].cos();
    let hx1 = m1 * (a / 2.0) * c1 + m2 * (a * c1 + (b / 2.0) * c12);
    let hx2 = m2 * (b / 2.0) * c12;
    let hy1 = m1 * (a / 2.0) * s1 + m2 * (a * s1 + (b / 2.0) * s12);
    let hy2 = m2 * (b / 2.0) * s12;
    let h11 = l.i1 + m1 * a * a / 4.0 + l.i2 + m2 * (a * a + b * b / 4.0 + a * b * c2);
    let h12 = l.i2 + m2 * (b * b / 4.0 + (a * b / 2.0) * c2);
    let h22 = l.i2 + m2 * b * b / 4.0;
    let m = l.m_total;
    Matrix4::new(
        m, 0.0, hx1, hx2, //
        0.0, m, hy1, hy2, //
        hx1, hy1, h11, h12, //
        hx2, hy2, h12, h22,
    )
}

/// The centrifugal/Coriolis vector c(q, q̇).
pub fn coriolis(l: &LegInertia, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vector4<f64> {
    let (a, b, m1, m2) = (l.a, l.b, l.m1, l.m2);
    let (s1, c1) = q[2].sin_cos();
    let (s12, c12) = (q[2] + q[3]).sin_cos();
    let s2 = q[3].sin();
    let (w1, w2) = (qd[2], qd[3]);
    let om = w1 + w2;
    Vector4::new(
        -m1 * (a / 2.0) * s1 * w1 * w1 - m2 * (a * s1 * w1 * w1 + (b / 2.0) * s12 * om * om),
        m1 * (a / 2.0) * c1 * w1 * w1 + m2 * (a * c1 * w1 * w1 + (b / 2.0) * c12 * om * om),
        -m2 * (a * b / 2.0) * s2 * (2.0 * w1 * w2 + w2 * w2),
        m2 * (a * b / 2.0) * s2 * w1 * w1,
    )
}

/// The gravity vector g(q).
pub(crate) fn gravity(l: &LegInertia, q: &Vector4<f64>) -> Vector4<f64> {
    let (a, b, m1, m2) = (l.a, l.b, l.m1, l.m2);
    let s1 = q[2].sin();
    let s12 = (q[2] + q[3]).sin();
    Vector4::new(
        0.0,
        l.m_total * G,
        G * (m1 * (a / 2.0) * s1 + m2 * (a * s1 + (b / 2.0) * s12)),
        G * m2 * (b / 2.0) * s12,
    )
}

/// The leg step "accelerations": q̈ = H(q)⁻¹·(τ + J_Hᵀ·F_RH + J_Fᵀ·F_RF −
/// c(q, q̇) − g(q)) (docs/MODEL.md §8, item 5), H solved by Cholesky (NaN
/// when H is not positive definite). `tau` is τ_m of the two joints.
pub(crate) fn accelerations(
    l: &LegInertia,
    q: &Vector4<f64>,
    qd: &Vector4<f64>,
    tau: Vector2<f64>,
    f_body: Vector2<f64>,
    f_ground: Vector2<f64>,
) -> Vector4<f64> {
    let h = mass_matrix(l, q);
    let jf = super::kinematics::foot_jacobian(l.a, l.b, q);
    let tau = Vector4::new(0.0, 0.0, tau.x, tau.y);
    let f_hip = Vector4::new(f_body.x, f_body.y, 0.0, 0.0);
    let rhs = tau + f_hip + jf.transpose() * f_ground - coriolis(l, q, qd) - gravity(l, q);
    h.cholesky()
        .map(|c| c.solve(&rhs))
        .unwrap_or_else(|| Vector4::repeat(f64::NAN))
}

/// The leg step "integrate": semi-implicit Euler, q̇ += Δt·q̈, then
/// q += Δt·q̇ with the new q̇ (docs/MODEL.md §8, item 5).
pub(crate) fn integrate(q: &mut Vector4<f64>, qd: &mut Vector4<f64>, qdd: &Vector4<f64>, dt: f64) {
    *qd += qdd * dt;
    *q += *qd * dt;
}

/// Kinetic energy ½·q̇ᵀ·H·q̇ (for the energy tests).
pub fn kinetic_energy(l: &LegInertia, q: &Vector4<f64>, qd: &Vector4<f64>) -> f64 {
    0.5 * qd.dot(&(mass_matrix(l, q) * qd))
}

/// Gravitational potential energy, whose gradient is g(q):
/// g·(M·y_H − M1·(a/2)·c1 − M2·(a·c1 + (b/2)·c12)).
pub fn potential_energy(l: &LegInertia, q: &Vector4<f64>) -> f64 {
    let (a, b, m1, m2) = (l.a, l.b, l.m1, l.m2);
    let c1 = q[2].cos();
    let c12 = (q[2] + q[3]).cos();
    G * (l.m_total * q[1] - m1 * (a / 2.0) * c1 - m2 * (a * c1 + (b / 2.0) * c12))
}
