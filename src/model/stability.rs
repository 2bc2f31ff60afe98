//! An estimate of the explicit step-size limit of an instance, so that a step
//! too large for its stiffest spring–damper is flagged before a run.
//!
//! Semi-implicit Euler on m·ẍ = −k·x − b·ẋ is stable when
//! Δt²·k/m + 2·Δt·b/m < 4, i.e. Δt < 4m / (b + √(b² + 4km)). That bound is
//! applied to each stiff element with the effective mass it drives:
//! - ground contact, x and y: the foot's effective mass
//!   1/(J_F·H⁻¹·J_Fᵀ) at the initial configuration of a stance leg; in y
//!   without the damper, since the clipped (push-only) contact force turns a
//!   damper overshoot into a lift-off rather than a growing oscillation
//!   (measured: the paper's robot runs at Δt = 1e-3 and diverges at 2e-3,
//!   while the damped bound would say 1.2e-4);
//! - body compliance, x and y: the hip's effective mass 1/(H⁻¹)_hip, with the
//!   stiffness scaled by 5, the largest eigenvalue of the Laplacian of the
//!   body's ladder of seven edges;
//! - the joint loop: Kf·Kp and Kf·Kd (Kf the larger gain) on the knee's
//!   effective inertia 1/(H⁻¹)_θ2.

use nalgebra::{Matrix4, Vector4};

use crate::model::dynamics::{mass_matrix, LegInertia};
use crate::model::gait::{desired_foot, desired_hip};
use crate::model::kinematics::foot_jacobian;
use crate::model::params::Params;
use crate::model::state::desired_joints;

/// The tightest step-size limit of an instance and what sets it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StepLimit {
    /// Which element sets the limit, e.g. `ground.ky/ground.by`.
    pub(crate) element: &'static str,
    /// The largest stable Δt, s.
    pub dt_max: f64,
}

/// Δt_max of a spring–damper (k, b) on mass m.
pub(crate) fn spring_damper_limit(k: f64, b: f64, m: f64) -> f64 {
    let denom = b + (b * b + 4.0 * k * m).sqrt();
    if denom > 0.0 {
        4.0 * m / denom
    } else {
        f64::INFINITY
    }
}

/// The configuration the limits are taken at (a stance leg at t = 0: the
/// leg whose desired foot is lowest, at its desired joint angles) and the
/// inverse of the mass matrix there; `None` when that matrix is not
/// numerically invertible, or its inverse not finite (masses or inertias
/// below what f64 resolves: `validate` refuses such parameters).
pub(crate) fn initial_mobility(p: &Params) -> Option<(Vector4<f64>, Matrix4<f64>)> {
    let inertia = LegInertia::new(p);
    // each leg's desired foot once (it runs twice for every instance of a
    // sweep: validation and the step limit)
    let feet: [_; 6] = std::array::from_fn(|i| desired_foot(p, i, 0.0));
    let leg = (0..6)
        .min_by(|&a, &b| feet[a].pos.y.total_cmp(&feet[b].pos.y))
        .unwrap_or(0);
    let hip = desired_hip(p, leg, 0.0);
    let (th, _) = desired_joints(p, &hip, &feet[leg]);
    let q = Vector4::new(hip.pos.x, hip.pos.y, th.x, th.y);
    let h_inv = mass_matrix(&inertia, &q).try_inverse()?;
    let sane = h_inv.iter().all(|v| v.is_finite()) && (0..4).all(|i| h_inv[(i, i)] > 0.0);
    sane.then_some((q, h_inv))
}

/// The explicit step limit of one instance (the tightest element); a zero
/// limit, set by the masses, when the mass matrix is singular.
pub(crate) fn step_limit(p: &Params) -> StepLimit {
    let Some((q, h_inv)) = initial_mobility(p) else {
        return StepLimit {
            element: "robot.m1/robot.m2/robot.body_mass",
            dt_max: 0.0,
        };
    };
    let jf = foot_jacobian(p.l1, p.l2, &q);
    let foot_mobility = jf * h_inv * jf.transpose();
    let kf = p.kf_low.max(p.kf_high);
    let candidates = [
        (
            "ground.kx/ground.bx",
            spring_damper_limit(p.ground_kx, p.ground_bx, 1.0 / foot_mobility[(0, 0)]),
        ),
        // unilateral: F_y is clipped at 0, so a damper overshoot lifts the
        // foot off instead of growing; the undamped bound applies
        (
            "ground.ky",
            spring_damper_limit(p.ground_ky, 0.0, 1.0 / foot_mobility[(1, 1)]),
        ),
        (
            "body.kx/body.bx",
            spring_damper_limit(5.0 * p.body_kx, 5.0 * p.body_bx, 1.0 / h_inv[(0, 0)]),
        ),
        (
            "body.ky/body.by",
            spring_damper_limit(5.0 * p.body_ky, 5.0 * p.body_by, 1.0 / h_inv[(1, 1)]),
        ),
        (
            "control.kp/control.kd",
            spring_damper_limit(kf * p.kp, kf * p.kd, 1.0 / h_inv[(3, 3)]),
        ),
    ];
    let (element, dt_max) = candidates
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or(("robot.m1/robot.m2/robot.body_mass", 0.0));
    StepLimit { element, dt_max }
}

/// The warning for a batch whose step exceeds some instance's limit: names
/// the tightest instance, its element and limit, and how many exceed it.
pub fn batch_warning(instances: &[Params], dt: f64) -> Option<String> {
    warning_over(instances, Over::Fixed(dt))
}

/// As `batch_warning`, for `sim.dt = "auto"` whose finest step is
/// `finest`: each instance starts below its limit, so only a limit at or
/// below the finest step is over (its rows will need a finer step).
pub fn auto_batch_warning(instances: &[Params], finest: f64) -> Option<String> {
    warning_over(instances, Over::Finest(finest))
}

fn warning_over(instances: &[Params], step: Over) -> Option<String> {
    let dt = match step {
        Over::Fixed(dt) | Over::Finest(dt) => dt,
    };
    let limits: Vec<StepLimit> = instances.iter().map(step_limit).collect();
    let over = limits.iter().filter(|l| dt >= l.dt_max).count();
    let (worst, lim) = limits
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.dt_max.total_cmp(&b.1.dt_max))?;
    limit_warning(step, lim, worst, over, instances.len())
}

/// The warning of `batch_warning` from its parts: the tightest limit `lim`
/// (of instance `worst`) and the `over` of `n` instances whose limit `dt`
/// reaches; none when `over` is 0.
pub(crate) fn limit_warning(
    step: Over,
    lim: &StepLimit,
    worst: usize,
    over: usize,
    n: usize,
) -> Option<String> {
    (over > 0).then(|| {
        let which = if n > 1 {
            format!(" of instance {worst} ({over} of {n} instances exceed theirs)")
        } else {
            String::new()
        };
        match step {
            Over::Fixed(dt) => format!(
                "sim.dt = {dt} s is at or above the explicit stability limit {:.3e} s set by {}{which}; instances may diverge",
                lim.dt_max, lim.element
            ),
            Over::Finest(dt) => format!(
                "sim.dt = \"auto\": every step down to sim.dt_min (the finest, {dt:e} s) is at or above the explicit stability limit {:.3e} s set by {}{which}; those rows will need a finer step than sim.dt_min allows (a smaller sim.dt_min)",
                lim.dt_max, lim.element
            ),
        }
    })
}

/// The step a stability warning is about.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Over {
    /// A fixed `sim.dt`, s.
    Fixed(f64),
    /// The finest level of `sim.dt = "auto"` (every level is over), s.
    Finest(f64),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_formula_matches_its_special_cases() {
        let (k, m, b) = (1e6, 2.0, 1e3);
        assert!((spring_damper_limit(k, 0.0, m) - 2.0 * (m / k).sqrt()).abs() < 1e-15);
        assert!((spring_damper_limit(0.0, b, m) - 2.0 * m / b).abs() < 1e-15);
        let dt = spring_damper_limit(k, b, m);
        assert!((dt * dt * k / m + 2.0 * dt * b / m - 4.0).abs() < 1e-9);
    }

    #[test]
    fn limit_is_a_real_stability_boundary() {
        // semi-implicit Euler on a single spring-damper: just below the limit
        // it decays, just above it grows
        let (k, b, m) = (1e6, 1e2, 0.5);
        let lim = spring_damper_limit(k, b, m);
        let run = |dt: f64| {
            let (mut x, mut v) = (1.0f64, 0.0f64);
            for _ in 0..300 {
                v += dt * (-k * x - b * v) / m;
                x += dt * v;
            }
            x.abs() + v.abs() * dt
        };
        assert!(run(0.99 * lim) < 1.0);
        assert!(run(1.01 * lim) > 1.0);
    }

    #[test]
    fn paper_robot_is_stable_at_the_paper_steps_and_flagged_beyond() {
        let p = Params::default();
        let lim = step_limit(&p);
        assert!(lim.dt_max > 1e-4, "{lim:?}");
        assert!(batch_warning(std::slice::from_ref(&p), 1e-4).is_none());
        let stiff = Params {
            ground_ky: 1e10,
            ground_by: 1e8,
            ..p
        };
        let w = batch_warning(&[Params::default(), stiff], 1e-4).unwrap();
        assert!(w.contains("ground.ky") && w.contains("instance 1"), "{w}");
    }
}
