//! Leg kinematics: forward kinematics, inverse kinematics with the forward
//! knee, and the Jacobians (docs/MODEL.md §2, §4 and §5).
//!
//! With u(φ) = [sin φ, −cos φ]: knee = hip + L1·u(θ1),
//! foot = knee + L2·u(θ1 + θ2).

use nalgebra::{Matrix2, Matrix2x4, Vector2, Vector4};

/// u(φ) = [sin φ, −cos φ] (φ = 0 points straight down).
pub fn unit(phi: f64) -> Vector2<f64> {
    Vector2::new(phi.sin(), -phi.cos())
}

/// Foot relative to the hip: L1·u(θ1) + L2·u(θ1 + θ2).
pub fn foot_from_hip(l1: f64, l2: f64, th1: f64, th2: f64) -> Vector2<f64> {
    unit(th1) * l1 + unit(th1 + th2) * l2
}

/// Foot position p_F from the generalised coordinates q = [x_H, y_H, θ1, θ2].
pub(crate) fn foot_position(l1: f64, l2: f64, q: &Vector4<f64>) -> Vector2<f64> {
    Vector2::new(q[0], q[1]) + foot_from_hip(l1, l2, q[2], q[3])
}

/// J_r = ∂(foot − hip)/∂θ = [[L1·c1 + L2·c12, L2·c12], [L1·s1 + L2·s12, L2·s12]].
pub(crate) fn joint_jacobian(l1: f64, l2: f64, th1: f64, th2: f64) -> Matrix2<f64> {
    let (s1, c1) = th1.sin_cos();
    let (s12, c12) = (th1 + th2).sin_cos();
    Matrix2::new(l1 * c1 + l2 * c12, l2 * c12, l1 * s1 + l2 * s12, l2 * s12)
}

/// The foot of one leg's state (docs/MODEL.md §2, §5): its position p_F,
/// its velocity J_F·q̇ and the Jacobian J_F.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FootKinematics {
    pub(crate) pos: Vector2<f64>,
    pub(crate) vel: Vector2<f64>,
    pub(crate) jacobian: Matrix2x4<f64>,
}

/// The leg step "foot kinematics": p_F, ṗ_F = J_F·q̇ and J_F of the state
/// (q, q̇) (the reference's; the engines' `foot_kinematics` are its twins).
pub(crate) fn foot_kinematics(
    l1: f64,
    l2: f64,
    q: &Vector4<f64>,
    qd: &Vector4<f64>,
) -> FootKinematics {
    let jacobian = foot_jacobian(l1, l2, q);
    let pos = foot_position(l1, l2, q);
    let vel = jacobian * qd;
    FootKinematics { pos, vel, jacobian }
}

/// J_F = ∂p_F/∂q = [[1, 0, a·c1 + b·c12, b·c12], [0, 1, a·s1 + b·s12, b·s12]].
pub(crate) fn foot_jacobian(l1: f64, l2: f64, q: &Vector4<f64>) -> Matrix2x4<f64> {
    let jr = joint_jacobian(l1, l2, q[2], q[3]);
    Matrix2x4::new(
        1.0,
        0.0,
        jr[(0, 0)],
        jr[(0, 1)], //
        0.0,
        1.0,
        jr[(1, 0)],
        jr[(1, 1)],
    )
}

/// The joint angles that put the foot at `r` from the hip, forward knee
/// (θ2 ≤ 0), or `None` when |r| is out of reach (cos θ2 outside [−1, 1]).
pub fn inverse_kinematics(l1: f64, l2: f64, r: Vector2<f64>) -> Option<(f64, f64)> {
    let cos2 = knee_cosine(l1, l2, r);
    (-1.0..=1.0)
        .contains(&cos2)
        .then(|| angles_from_knee_cosine(l1, l2, r, cos2))
}

/// `inverse_kinematics` with cos θ2 clamped to [−1, 1], for a target known
/// to be within reach up to rounding (the desired joints: configs are
/// checked for reach over the whole cycle before a run, so the clamp only
/// absorbs rounding at full extension).
pub(crate) fn inverse_kinematics_clamped(l1: f64, l2: f64, r: Vector2<f64>) -> (f64, f64) {
    angles_from_knee_cosine(l1, l2, r, knee_cosine(l1, l2, r).clamp(-1.0, 1.0))
}

/// cos θ2 = (|r|² − L1² − L2²) / (2·L1·L2).
fn knee_cosine(l1: f64, l2: f64, r: Vector2<f64>) -> f64 {
    (r.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
}

/// θ2 = −acos(cos θ2) (forward knee), θ1 = atan2(x, −y) − atan2(L2·sin θ2, L1 + L2·cos θ2).
fn angles_from_knee_cosine(l1: f64, l2: f64, r: Vector2<f64>, cos2: f64) -> (f64, f64) {
    let th2 = -cos2.acos();
    let th1 = r.x.atan2(-r.y) - (l2 * th2.sin()).atan2(l1 + l2 * th2.cos());
    (th1, th2)
}

/// Joint velocities θ̇ = J_r⁻¹·ṙ at the angles θ (Cramer's rule on the 2×2).
pub(crate) fn joint_velocity(
    l1: f64,
    l2: f64,
    th1: f64,
    th2: f64,
    rdot: Vector2<f64>,
) -> Vector2<f64> {
    let j = joint_jacobian(l1, l2, th1, th2);
    let det = j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)];
    Vector2::new(
        (j[(1, 1)] * rdot.x - j[(0, 1)] * rdot.y) / det,
        (-j[(1, 0)] * rdot.x + j[(0, 0)] * rdot.y) / det,
    )
}
