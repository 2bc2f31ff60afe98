//! The state of the model that every backend starts from and checks:
//! one leg's state, the initial state of docs/MODEL.md §8, the desired
//! joints (the IK at the desired hip and foot), and the clearance of the
//! `fallen` status (§10).

use nalgebra::{Vector2, Vector4};

use super::forces::Contact;
use super::gait::{desired_foot, desired_hip, Desired};
use super::kinematics::{inverse_kinematics_clamped, joint_velocity};
use super::params::Params;
use super::N_LEGS;

/// The state of one leg: q = [x_H, y_H, θ1, θ2], q̇, and its contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegState {
    /// q = [x_H, y_H, θ1, θ2]: the hip position (m), the hip angle and the knee angle (rad).
    pub q: Vector4<f64>,
    /// q̇, the rates of q (m/s, rad/s).
    pub qd: Vector4<f64>,
    /// The foot's ground contact: its flag and anchor x_A.
    pub contact: Contact,
}

/// IK of docs/MODEL.md §4 at the desired hip and foot. cos θ2 is clamped
/// to [−1, 1]: configs are checked for reach over the whole cycle before a
/// run, so the clamp only absorbs rounding at full extension.
pub(crate) fn desired_joints(
    p: &Params,
    hip: &Desired,
    foot: &Desired,
) -> (Vector2<f64>, Vector2<f64>) {
    let (l1, l2) = (p.l1, p.l2);
    let (th1, th2) = inverse_kinematics_clamped(l1, l2, foot.pos - hip.pos);
    let thd = joint_velocity(l1, l2, th1, th2, foot.vel - hip.vel);
    (Vector2::new(th1, th2), thd)
}

/// The initial state of docs/MODEL.md §8: hips at their desired
/// positions and velocities, joints from the IK at t = 0, no contact.
pub(crate) fn initial_state(p: &Params) -> [LegState; N_LEGS] {
    std::array::from_fn(|i| {
        let hip = desired_hip(p, i, 0.0);
        let foot = desired_foot(p, i, 0.0);
        let (th, thd) = desired_joints(p, &hip, &foot);
        LegState {
            q: Vector4::new(hip.pos.x, hip.pos.y, th.x, th.y),
            qd: Vector4::new(hip.vel.x, hip.vel.y, thd.x, thd.y),
            contact: Contact::default(),
        }
    })
}

/// The height of the lowest hip or knee of a state (m): min over the legs of
/// y_H and y_K = y_H − l1·cos θ1 (docs/MODEL.md §10, `fallen`).
pub fn clearance(l1: f64, legs: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    legs.into_iter()
        .map(|(y_h, theta1)| y_h.min(y_h - l1 * theta1.cos()))
        .fold(f64::INFINITY, f64::min)
}
