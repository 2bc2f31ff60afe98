//! `sim.dt = "auto"`: the step-size ladder (docs/MODEL.md §11), halving
//! dt from `sim.dt_max` until a sample's step check is satisfied, and the
//! explicit stability limit that starts it.

use super::step_check::*;
use crate::backend::batch::Backend;
use crate::error::SimError;
use crate::model::params::{Params, SimSettings, StepSettings, Value};
use serde::Serialize;

/// The ladder of `sim.dt = "auto"`: the step chosen and the evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ladder {
    /// The step the run uses.
    pub dt: f64,
    /// Whether some step of the ladder satisfied the check (else `dt` is
    /// `sim.dt_min`).
    pub satisfied: bool,
    /// `sim.dt_max` lowered (by halving) to the stability limit, if needed.
    pub dt_start: f64,
    pub dt_min: f64,
    /// One check per step tried, largest first; the last is the chosen one's.
    pub rungs: Vec<StepCheck>,
}

impl Ladder {
    /// The check of the chosen step.
    pub fn chosen(&self) -> &StepCheck {
        self.rungs.last().expect("a ladder has a rung")
    }

    /// One line for stderr.
    pub fn summary_line(&self) -> String {
        let tried: Vec<String> = self
            .rungs
            .iter()
            .map(|r| {
                format!(
                    "{} ({}{})",
                    r.dt,
                    percent(r.max_estimate()),
                    if r.status_changes > 0 {
                        format!(", {} status changes", r.status_changes)
                    } else {
                        String::new()
                    }
                )
            })
            .collect();
        if self.satisfied {
            format!(
                "sim.dt = \"auto\": chose dt = {} s (tried {})",
                self.dt,
                tried.join(", ")
            )
        } else {
            format!(
                "sim.dt = \"auto\": no dt down to sim.dt_min = {} s satisfies the check (tried {}); running at dt_min",
                self.dt_min,
                tried.join(", ")
            )
        }
    }
}

/// The steps of the ladder: `start`, `start/2`, … while above `dt_min`, and
/// `dt_min` last.
pub fn ladder_steps(start: f64, dt_min: f64) -> Vec<f64> {
    let mut v = Vec::new();
    let mut dt = start;
    while dt > dt_min * (1.0 + 1e-9) {
        v.push(dt);
        dt /= 2.0;
    }
    v.push(dt_min.min(start));
    v
}

/// Runs the ladder of `sim.dt = "auto"` on the sample `sample` (with sweep
/// ids `ids`), starting at `step.dt_max` halved until at or below
/// `stability_limit`.
pub fn run_ladder(
    runs: &mut SampleRuns,
    ids: &[usize],
    step: &StepSettings,
    stability_limit: f64,
    floor: f64,
) -> Result<Ladder, SimError> {
    let mut start = step.dt_max;
    while start >= stability_limit && start > step.dt_min {
        start /= 2.0;
    }
    let mut rungs: Vec<StepCheck> = Vec::new();
    // a pair non-convergent at the previous step (2Δt, Δt, Δt/2) stays so at
    // Δt: over the four steps 2Δt … Δt/4 its differences failed to shrink
    // once, which a spike that comes and goes with Δt does at some rung
    let mut known: Vec<NonConvergent> = Vec::new();
    for dt in ladder_steps(start, step.dt_min) {
        let c = runs.check_known(dt, ids, step.rtol, floor, &known)?;
        // this step's own evidence (the runs are cached: no new run)
        known = runs.check(dt, ids, step.rtol, floor)?.non_convergent;
        let ok = c.accepts_step();
        rungs.push(c);
        if ok {
            return Ok(Ladder {
                dt,
                satisfied: true,
                dt_start: start,
                dt_min: step.dt_min,
                rungs,
            });
        }
    }
    Ok(Ladder {
        dt: step.dt_min.min(start),
        satisfied: false,
        dt_start: start,
        dt_min: step.dt_min,
        rungs,
    })
}

/// The smallest explicit stability limit over `instances`.
pub fn stability_limit(instances: &[Params]) -> f64 {
    instances
        .iter()
        .map(|p| crate::model::stability::step_limit(p).dt_max)
        .fold(f64::INFINITY, f64::min)
}

/// `sim.dt = "auto"` for a sweep: the ladder on a sample of `samples` of
/// its instances (made one at a time), under the smallest stability limit
/// of them all (found when the sweep was expanded).
pub fn choose_dt_sweep(
    backend: &dyn Backend,
    ex: &crate::sweep::expand::Expanded,
    sim: &SimSettings,
    step: &StepSettings,
    samples: usize,
) -> Result<Ladder, SimError> {
    let ids = crate::sweep::step_check::sample_range(&ex.points, 0..ex.len(), samples);
    let sample = ids.iter().map(|&i| ex.instance(i)).collect();
    let mut runs = SampleRuns::new(backend, sample, sim);
    let floor = noise_floor(step.rtol, backend.is_f32());
    let limit = ex.stats.limit.map_or(f64::INFINITY, |l| l.0);
    run_ladder(&mut runs, &ids, step, limit, floor)
}

/// `sim.dt = "auto"` for a run of `instances` (their sweep points
/// `points`, one row each): the ladder on a sample of `samples` of them.
pub fn choose_dt(
    backend: &dyn Backend,
    points: &[Vec<Value>],
    instances: &[Params],
    sim: &SimSettings,
    step: &StepSettings,
    samples: usize,
) -> Result<Ladder, SimError> {
    let ids = sample_ids(points, samples);
    let sample = ids.iter().map(|&i| instances[i].clone()).collect();
    let mut runs = SampleRuns::new(backend, sample, sim);
    let floor = noise_floor(step.rtol, backend.is_f32());
    run_ladder(&mut runs, &ids, step, stability_limit(instances), floor)
}
