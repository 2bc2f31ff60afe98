//! Validation: each key's rule from the key table, then the cross-key
//! rules (the ladder's ends, the evaluation window, the step count, the
//! foot's reach).

use crate::error::{ConfigError, Part, Text};

use super::keys::{Slot, KEYS};
use super::params::{Params, SimSettings, StepSettings};

/// Validates the global settings (`sim.dt`, the cycle counts) by their rules.
pub(crate) fn validate_sim(sim: &SimSettings, file: &str) -> Result<(), ConfigError> {
    for k in KEYS {
        if let Slot::Sim(f) = k.slot {
            let v = *f(&mut sim.clone());
            if let Some(msg) = k.rule.check(v) {
                return Err(ConfigError::key(file, k.name, v, msg));
            }
        }
    }
    Ok(())
}

/// Validates the step-check settings by their rules, and the ladder's ends.
pub(crate) fn validate_step(step: &StepSettings, file: &str) -> Result<(), ConfigError> {
    for k in KEYS {
        if let Slot::Step(f) = k.slot {
            let v = *f(&mut step.clone());
            if let Some(msg) = k.rule.check(v) {
                return Err(ConfigError::key(file, k.name, v, msg));
            }
        }
    }
    if step.dt_min > step.dt_max {
        return Err(ConfigError::key(
            file,
            "sim.dt_min",
            step.dt_min,
            format!("must be <= sim.dt_max = {}", step.dt_max),
        ));
    }
    Ok(())
}

/// The key of an error with the instance of a batch it is about, if any:
/// `control.kp (instance 3)` (in Python, the row).
pub(crate) fn instance_key(key: &str, instance: Option<usize>) -> Text {
    match instance {
        Some(i) => crate::error::text!(format!("{key} ("), Part::Instance(i), ")"),
        None => key.into(),
    }
}

/// Validates one instance's parameters: each key's rule, the evaluation
/// window, the step count, and that the desired trajectory stays within the
/// leg's reach over the whole cycle. `instance` names the instance in a
/// batch, if any.
pub(crate) fn validate_params(
    p: &Params,
    sim: &SimSettings,
    file: &str,
    instance: Option<usize>,
) -> Result<(), ConfigError> {
    let at = |key: &str| instance_key(key, instance);
    let mut scratch = p.clone();
    for k in KEYS {
        if let Slot::Param(f) = k.slot {
            let v = *f(&mut scratch);
            if let Some(msg) = k.rule.check(v) {
                return Err(ConfigError::key(file, at(k.name), v, msg));
            }
        }
    }
    let t = p.cycle_time();
    if sim.eval_steps(t) == 0 {
        return Err(ConfigError::key(
            file,
            at("sim.eval_cycles"),
            sim.eval_cycles,
            format!("gives no evaluation step (T = {t} s, dt = {} s)", sim.dt),
        ));
    }
    check_step_count(p, sim, file, &at)?;
    crate::model::gait::check_reach(p).map_err(|reach| {
        ConfigError::key(
            file,
            at("gait"),
            format!(
                "step_length={}, body_height={}, foot_clearance={}, foot_offset={}, duty_factor={}, l1={}, l2={}",
                p.step_length, p.body_height, p.foot_clearance, p.foot_offset, p.duty_factor, p.l1, p.l2
            ),
            format!("desired foot trajectory out of the leg's reach: {reach}"),
        )
    })?;
    check_masses(p, file, &at)
}

/// A number as a message shows it: `0.5`, or `1e-300` where the plain
/// form would be long.
fn num(v: f64) -> String {
    let plain = format!("{v}");
    match plain.len() > 12 {
        true => format!("{v:e}"),
        false => plain,
    }
}

/// Refuses masses and lengths whose mass matrix f64 cannot invert at the
/// start (e.g. robot.m1 = robot.m2 = 1e-300: its determinant underflows),
/// or whose effective masses are not finite: no step of such a robot is
/// computable.
fn check_masses(p: &Params, file: &str, at: &dyn Fn(&str) -> Text) -> Result<(), ConfigError> {
    let Some((q, h_inv)) = crate::model::stability::initial_mobility(p) else {
        return Err(ConfigError::key(
            file,
            at("robot.m1/robot.m2/robot.body_mass"),
            format!(
                "m1={}, m2={}, body_mass={}, l1={}, l2={}",
                num(p.m1),
                num(p.m2),
                num(p.body_mass),
                num(p.l1),
                num(p.l2)
            ),
            "the mass matrix is numerically singular at the start (masses or inertias too small, or too far apart, for f64: with the paper's lengths and body, leg masses must be above about 1e-150 kg)",
        ));
    };
    let jf = crate::model::kinematics::foot_jacobian(p.l1, p.l2, &q);
    let foot = jf * h_inv * jf.transpose();
    if !(foot.iter().all(|v| v.is_finite()) && foot[(0, 0)] > 0.0 && foot[(1, 1)] > 0.0) {
        return Err(ConfigError::key(
            file,
            at("robot.m1/robot.m2"),
            format!(
                "m1={}, m2={}, l1={}, l2={}",
                num(p.m1),
                num(p.m2),
                num(p.l1),
                num(p.l2)
            ),
            "the foot's effective mass is not finite at the start (masses too small for f64)",
        ));
    }
    Ok(())
}

/// The most steps one instance may take: one instance runs on one core, and
/// 1e13 steps are months of it.
pub(crate) const MAX_INSTANCE_STEPS: f64 = 1e13;

/// Refuses a step count that no machine can run (or that overflows the
/// step counters), computed in floating point.
fn check_step_count(
    p: &Params,
    sim: &SimSettings,
    file: &str,
    at: &dyn Fn(&str) -> Text,
) -> Result<(), ConfigError> {
    let t = p.cycle_time();
    let warm = sim.warmup_cycles * t / sim.dt;
    let eval = sim.eval_cycles * t / sim.dt;
    let steps = warm + eval;
    if steps.is_finite() && steps <= MAX_INSTANCE_STEPS {
        return Ok(());
    }
    let (key, v) = if warm > eval {
        ("sim.warmup_cycles", sim.warmup_cycles)
    } else {
        ("sim.eval_cycles", sim.eval_cycles)
    };
    Err(ConfigError::key(
        file,
        at(key),
        v,
        format!(
            "gives {steps:.3e} steps per instance (T = {t} s, dt = {} s): more than {MAX_INSTANCE_STEPS:.0e}, which no machine can run",
            sim.dt
        ),
    ))
}
