//! Gait and desired trajectories (docs/MODEL.md §3).

use nalgebra::Vector2;

use super::{row, side};
use crate::model::params::{Params, Profile};

/// Nominal hip offset along the body: X_i = (1 − row(i))·S_P.
pub(crate) fn hip_offset(p: &Params, i: usize) -> f64 {
    (1.0 - row(i) as f64) * p.stroke_pitch
}

fn frac(x: f64) -> f64 {
    x - x.floor()
}

/// Wave-gait phase φ_i: the fraction of a cycle at which leg i first lifts
/// off. Left legs frac((2 − row)·β); right legs frac(φ_{i−3} + ½).
pub fn phase(i: usize, beta: f64) -> f64 {
    let left = frac((2.0 - row(i) as f64) * beta);
    if side(i) == 0 {
        left
    } else {
        frac(left + 0.5)
    }
}

/// A desired position and velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Desired {
    pub(crate) pos: Vector2<f64>,
    pub(crate) vel: Vector2<f64>,
}

/// Desired hip: [X_i + V_F·t, H_B], velocity [V_F, 0].
pub(crate) fn desired_hip(p: &Params, i: usize, t: f64) -> Desired {
    Desired {
        pos: Vector2::new(hip_offset(p, i) + p.velocity * t, p.body_height),
        vel: Vector2::new(p.velocity, 0.0),
    }
}

/// The swing shape over the transfer, u ∈ [0, 1): (x fraction of L_S,
/// its u-derivative, y, its u-derivative), before scaling by t_T.
/// Returns (dx/L_S, d(dx/L_S)/du, y, dy/du).
pub(crate) fn swing(p: &Params, u: f64) -> (f64, f64, f64, f64) {
    use std::f64::consts::PI;
    let two_pi_u = 2.0 * PI * u;
    let x = u - two_pi_u.sin() / (2.0 * PI);
    let dx = 1.0 - two_pi_u.cos();
    let fc = p.foot_clearance;
    let (y, dy) = match p.profile {
        Profile::Cycloid => (0.5 * fc * (1.0 - two_pi_u.cos()), fc * PI * two_pi_u.sin()),
        Profile::Sinusoid => {
            let (up, sigma) = if u < 0.5 { (u, 1.0) } else { (1.0 - u, -1.0) };
            let y = 2.0 * fc * up - fc / (2.0 * PI) * (4.0 * PI * up).sin();
            let dy = sigma * 2.0 * fc * (1.0 - (4.0 * PI * up).cos());
            (y, dy)
        }
    };
    (x, dx, y, dy)
}

/// Desired foot position and velocity of leg i at time t.
pub(crate) fn desired_foot(p: &Params, i: usize, t: f64) -> Desired {
    let period = p.cycle_time();
    let beta = p.duty_factor;
    let t_transfer = (1.0 - beta) * period;
    let phi = phase(i, beta);
    let c = t / period - phi;
    let n = c.floor();
    let s = c - n;
    // previous stance point: under the hip (+ O) at mid-stance
    let x_prev = hip_offset(p, i)
        + p.foot_offset
        + p.velocity * (n - 1.0 + phi + (1.0 - beta) + beta / 2.0) * period;
    if s < 1.0 - beta {
        let u = s * period / t_transfer;
        let (x, dx, y, dy) = swing(p, u);
        Desired {
            pos: Vector2::new(x_prev + p.step_length * x, y),
            vel: Vector2::new(p.step_length * dx / t_transfer, dy / t_transfer),
        }
    } else {
        Desired {
            pos: Vector2::new(x_prev + p.step_length, 0.0),
            vel: Vector2::zeros(),
        }
    }
}

/// The desired foot relative to the desired hip as a function of the local
/// phase s ∈ [0, 1) alone (the same for every leg and every cycle):
/// position [x_Fd − x_Hd, y_Fd − y_Hd] and velocity. Since
/// x_p − X_i − V_F·t = O − L_S·(s + β/2), this is what the single-precision
/// engines use to stay accurate as the robot walks away from the origin.
pub(crate) fn foot_relative(p: &Params, s: f64) -> Desired {
    let beta = p.duty_factor;
    let t_transfer = (1.0 - beta) * p.cycle_time();
    let base = p.foot_offset - p.step_length * (s + beta / 2.0);
    if s < 1.0 - beta {
        let u = s / (1.0 - beta);
        let (x, dx, y, dy) = swing(p, u);
        Desired {
            pos: Vector2::new(base + p.step_length * x, y - p.body_height),
            vel: Vector2::new(
                p.step_length * dx / t_transfer - p.velocity,
                dy / t_transfer,
            ),
        }
    } else {
        Desired {
            pos: Vector2::new(base + p.step_length, -p.body_height),
            vel: Vector2::new(-p.velocity, 0.0),
        }
    }
}

/// Checks that the desired foot stays within the leg's reach (|L1 − L2| ≤
/// |r| ≤ L1 + L2) over the whole cycle. The error says where and by how much.
///
/// The answer depends only on the leg and the foot path's shape, which a
/// sweep over gains shares between all its instances: the last geometry's
/// answer is remembered (per thread) so a large sweep samples it once.
pub(crate) fn check_reach(p: &Params) -> Result<(), String> {
    use std::cell::RefCell;
    type Geometry = ([u64; 7], Profile);
    thread_local! {
        static LAST: RefCell<Option<(Geometry, Result<(), String>)>> = const { RefCell::new(None) };
    }
    let key: Geometry = (
        [
            p.l1,
            p.l2,
            p.step_length,
            p.duty_factor,
            p.foot_clearance,
            p.foot_offset,
            p.body_height,
        ]
        .map(f64::to_bits),
        p.profile,
    );
    if let Some(hit) = LAST.with(|l| {
        l.borrow()
            .as_ref()
            .filter(|(k, _)| *k == key)
            .map(|(_, r)| r.clone())
    }) {
        return hit;
    }
    let r = sample_reach(p);
    LAST.with(|l| *l.borrow_mut() = Some((key, r.clone())));
    r
}

/// `check_reach` without the memo: samples the relative foot path (which
/// depends on nothing but the geometry in the key above).
fn sample_reach(p: &Params) -> Result<(), String> {
    const SAMPLES: usize = 4096;
    let (reach_max, reach_min) = (p.l1 + p.l2, (p.l1 - p.l2).abs());
    for k in 0..SAMPLES {
        let s = k as f64 / SAMPLES as f64;
        let r = foot_relative(p, s).pos;
        let d = r.norm();
        if d > reach_max {
            return Err(format!(
                "at phase {s:.4} the foot is {d:.4} m from the hip, beyond l1 + l2 = {reach_max}"
            ));
        }
        if d < reach_min {
            return Err(format!(
                "at phase {s:.4} the foot is {d:.4} m from the hip, inside |l1 - l2| = {reach_min}"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_duty_factor_gives_the_tripod() {
        let phases: Vec<f64> = (0..6).map(|i| phase(i, 0.5)).collect();
        assert_eq!(phases, vec![0.0, 0.5, 0.0, 0.5, 0.0, 0.5]);
    }

    #[test]
    fn relative_form_equals_absolute_form() {
        for profile in [Profile::Cycloid, Profile::Sinusoid] {
            let p = Params {
                profile,
                duty_factor: 0.6,
                velocity: 1.1,
                foot_offset: 0.05,
                ..Params::default()
            };
            for i in 0..6 {
                for k in 0..997 {
                    let t = k as f64 * 0.00731;
                    let (h, f) = (desired_hip(&p, i, t), desired_foot(&p, i, t));
                    let c = t / p.cycle_time() - phase(i, p.duty_factor);
                    let rel = foot_relative(&p, c - c.floor());
                    assert!((f.pos - h.pos - rel.pos).norm() < 1e-9, "leg {i} t {t}");
                    assert!((f.vel - h.vel - rel.vel).norm() < 1e-9, "leg {i} t {t}");
                }
            }
        }
    }

    #[test]
    fn foot_trajectory_is_continuous_and_lands_one_stride_ahead() {
        let p = Params::default();
        let dt = 1e-5;
        let mut prev = desired_foot(&p, 0, 0.0).pos;
        for k in 1..200_000 {
            let f = desired_foot(&p, 0, k as f64 * dt).pos;
            assert!((f - prev).norm() < 1e-4, "jump at step {k}");
            prev = f;
        }
        // leg 4 (right middle, X = 0, φ = 0) lifts at t = 0 a quarter stride
        // behind its hip and lands one stride ahead, a quarter stride in front
        // of the hip at t = t_T
        assert!((desired_foot(&p, 4, 0.0).pos.x + 0.25).abs() < 1e-12);
        assert!((desired_foot(&p, 4, 0.5).pos.x - 0.75).abs() < 1e-12);
    }

    #[test]
    fn out_of_reach_is_reported() {
        let p = Params {
            body_height: 1.2,
            ..Params::default()
        };
        assert!(check_reach(&p).is_err());
        assert!(check_reach(&Params::default()).is_ok());
    }
}
