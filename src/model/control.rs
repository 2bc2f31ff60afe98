//! The cascade controller of Fig. 2 (docs/MODEL.md §7): PD joint control
//! G_c1, foot-force feedback, scheduled P gain G_c2 and saturation.

use nalgebra::{Matrix2x4, Vector2};

use crate::model::params::Params;

/// Torques of one leg at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torques {
    /// τ_C, demanded by the controller.
    pub demanded: Vector2<f64>,
    /// τ_m = clamp(τ_C, ±τ_max), applied by the motors.
    pub applied: Vector2<f64>,
}

/// The scheduled force-loop gain: Kf_low if y_F ≤ y_F0, else Kf_high.
pub(crate) fn force_gain(p: &Params, foot_height: f64) -> f64 {
    if foot_height <= p.foot_threshold {
        p.kf_low
    } else {
        p.kf_high
    }
}

/// τ_C = Kf·(τ_PD − τ_F), τ_PD = Kp·(θ_d − θ) + Kd·(θ̇_d − θ̇),
/// τ_F = rows θ1, θ2 of J_Fᵀ·F_RF; τ_m = clamp(τ_C, ±τ_max).
#[allow(clippy::too_many_arguments)]
pub fn cascade(
    p: &Params,
    theta_d: Vector2<f64>,
    theta_d_dot: Vector2<f64>,
    theta: Vector2<f64>,
    theta_dot: Vector2<f64>,
    jf: &Matrix2x4<f64>,
    f_ground: Vector2<f64>,
    foot_height: f64,
) -> Torques {
    let tau_pd = (theta_d - theta) * p.kp + (theta_d_dot - theta_dot) * p.kd;
    let tau_f = Vector2::new(
        jf[(0, 2)] * f_ground.x + jf[(1, 2)] * f_ground.y,
        jf[(0, 3)] * f_ground.x + jf[(1, 3)] * f_ground.y,
    );
    let demanded = (tau_pd - tau_f) * force_gain(p, foot_height);
    let applied = demanded.map(|t| t.clamp(-p.tau_max, p.tau_max));
    Torques { demanded, applied }
}
