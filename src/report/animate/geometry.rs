//! The robot as the model sees it, at one step: hips, knees, feet, the
//! desired hips and feet and the desired foot paths, the contacts and the
//! ground forces. One function, [`robot_geometry`], built on the model's
//! forward kinematics (`model::kinematics`), and nothing about drawing: the
//! animation, the filmstrip and the paper's Fig. 1 all draw what it returns.

use nalgebra::Vector2;

use crate::backend::reference::StepRecord;
use crate::model::gait::{desired_foot, phase};
use crate::model::kinematics::{foot_from_hip, unit};
use crate::model::params::Params;
use crate::model::N_LEGS;

/// Points of each leg's ghosted desired foot path (one cycle, centred on t).
pub(crate) const PATH_POINTS: usize = 48;

/// One leg at one step (m, N, N·m).
#[derive(Clone, Debug, PartialEq)]
pub struct LegPose {
    /// Actual hip p_H = [x_H, y_H].
    pub hip: Vector2<f64>,
    /// Knee p_K = p_H + L1·u(θ1).
    pub knee: Vector2<f64>,
    /// Foot p_F = p_H + L1·u(θ1) + L2·u(θ1 + θ2).
    pub foot: Vector2<f64>,
    /// Desired hip p_Hd(t).
    pub(crate) hip_d: Vector2<f64>,
    /// Desired foot p_Fd(t).
    pub(crate) foot_d: Vector2<f64>,
    /// The desired foot path over one cycle, t − T/2 … t + T/2.
    pub(crate) foot_path: Vec<Vector2<f64>>,
    /// Whether the desired foot is in transfer (swing) at t.
    pub(crate) swing: bool,
    /// The foot's contact flag (y_F < 0) at this step.
    pub in_contact: bool,
    /// Ground reaction force F_RF on the foot.
    pub f_ground: Vector2<f64>,
    /// Applied joint torques τ_m (hip, knee).
    pub(crate) torque: Vector2<f64>,
}

/// The whole robot at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// t_k of the step.
    pub t: f64,
    pub legs: Vec<LegPose>,
}

impl Pose {
    /// The mean actual hip x: the view follows it.
    pub(crate) fn centre_x(&self) -> f64 {
        self.legs.iter().map(|l| l.hip.x).sum::<f64>() / self.legs.len() as f64
    }

    /// The legs whose desired foot is in transfer.
    pub fn swinging(&self) -> Vec<usize> {
        (0..self.legs.len())
            .filter(|&i| self.legs[i].swing)
            .collect()
    }
}

/// The local gait phase s ∈ [0, 1) of leg i at t (docs/MODEL.md §3): the
/// leg is in transfer for s < 1 − β, in stance after.
pub(crate) fn local_phase(p: &Params, i: usize, t: f64) -> f64 {
    let c = t / p.cycle_time() - phase(i, p.duty_factor);
    c - c.floor()
}

/// The robot of one step record: joints and feet by forward kinematics of
/// the record's (x_H, y_H, θ1, θ2), desired points and paths from the gait.
pub(crate) fn robot_geometry(p: &Params, rec: &StepRecord) -> Pose {
    let period = p.cycle_time();
    let legs = (0..N_LEGS)
        .map(|i| {
            let l = &rec.legs[i];
            let (th1, th2) = (l.theta.x, l.theta.y);
            let hip = l.hip;
            let foot_path = (0..PATH_POINTS)
                .map(|k| {
                    let f = k as f64 / (PATH_POINTS - 1) as f64 - 0.5;
                    desired_foot(p, i, rec.t + f * period).pos
                })
                .collect();
            LegPose {
                hip,
                knee: hip + unit(th1) * p.l1,
                foot: hip + foot_from_hip(p.l1, p.l2, th1, th2),
                hip_d: l.hip_d.pos,
                foot_d: l.foot_d.pos,
                foot_path,
                swing: local_phase(p, i, rec.t) < 1.0 - p.duty_factor,
                in_contact: l.in_contact,
                f_ground: l.f_ground,
                torque: l.torques.applied,
            }
        })
        .collect();
    Pose { t: rec.t, legs }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::reference::ReferenceSim;
    use crate::model::kinematics::foot_position;
    use nalgebra::Vector4;

    /// The drawn joints and feet are the model's forward kinematics of the
    /// trace's state at that time, for a walking robot after some steps.
    #[test]
    fn drawn_joints_are_the_forward_kinematics_of_the_state() {
        let p = Params {
            kf_low: 0.4,
            ..Params::default()
        };
        let mut sim = ReferenceSim::new(&p, 1e-4);
        let mut checked = 0;
        for k in 0..4000 {
            let rec = sim.step();
            if k % 500 != 499 {
                continue;
            }
            let pose = robot_geometry(&p, &rec);
            assert_eq!(pose.t, rec.t);
            for (i, (g, l)) in pose.legs.iter().zip(rec.legs.iter()).enumerate() {
                let q = Vector4::new(l.hip.x, l.hip.y, l.theta.x, l.theta.y);
                // the record's own hip and foot (foot_position on q)
                assert_eq!(g.hip, l.hip, "leg {i} hip");
                assert!((g.foot - l.foot).norm() < 1e-12, "leg {i} foot");
                assert!((g.foot - foot_position(p.l1, p.l2, &q)).norm() < 1e-12);
                // the knee on the thigh, the foot on the shank, at L1 and L2
                let knee = l.hip + Vector2::new(p.l1 * l.theta.x.sin(), -p.l1 * l.theta.x.cos());
                assert!((g.knee - knee).norm() < 1e-12, "leg {i} knee");
                assert!(((g.knee - g.hip).norm() - p.l1).abs() < 1e-12);
                assert!(((g.foot - g.knee).norm() - p.l2).abs() < 1e-12);
                let rel = foot_from_hip(p.l1, p.l2, l.theta.x, l.theta.y);
                assert!((g.foot - g.hip - rel).norm() < 1e-12);
                // desired points, contact and force as recorded
                assert_eq!(g.hip_d, l.hip_d.pos);
                assert_eq!(g.foot_d, l.foot_d.pos);
                assert_eq!(g.in_contact, l.in_contact);
                assert_eq!(g.f_ground, l.f_ground);
                assert_eq!(g.torque, l.torques.applied);
                // the ghosted path passes through the desired foot at t
                assert_eq!(g.foot_path.len(), PATH_POINTS);
                let nearest = g
                    .foot_path
                    .iter()
                    .map(|x| (x - g.foot_d).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    nearest < 0.05,
                    "leg {i}: path {nearest} m from the desired foot"
                );
            }
            checked += 1;
        }
        assert_eq!(checked, 8);
    }

    #[test]
    fn the_tripod_swings_legs_one_three_five_in_the_second_half_cycle() {
        let p = Params::default();
        let mut sim = ReferenceSim::new(&p, 1e-4);
        let rec = sim.step();
        // t = 0: legs 0, 2, 4 have phase 0 and lift off
        assert_eq!(robot_geometry(&p, &rec).swinging(), vec![0, 2, 4]);
        let mut later = rec;
        for _ in 0..6000 {
            later = sim.step();
        }
        assert!((later.t - 0.6).abs() < 1e-9);
        assert_eq!(robot_geometry(&p, &later).swinging(), vec![1, 3, 5]);
    }
}
