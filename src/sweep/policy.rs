//! How each row's step is chosen: one object, a `StepPolicy`. It computes a
//! chunk's rows on a backend (each row carrying the step it was computed
//! at, its evidence, and the instance-steps it took), bounds the work a run
//! can take, and says which steps a row ran for the tally's breakdown per
//! step. The run (`run::pipeline`), the durable chunks, the tally and the
//! records ask the policy; none of them knows how a step is chosen.
//!
//! Two policies: `Fixed` (every row at the batch's `sim.dt`) and `Ladder`
//! (`sim.dt = "auto"`: each row refined on its own evidence,
//! `sweep::refine`). Another estimator is a third implementation, passed to
//! a run through `RunOptions::policy`.

use crate::backend::batch::{Backend, Batch, RunContext};
use crate::error::SimError;
use crate::model::params::{Params, SimSettings, StepSettings, Windows};
use crate::sweep::refine::{self, LevelRun, RefineSettings, Refined};

/// Told of the instance-steps a level is about to run (the progress total
/// grows by them).
pub type Grow<'a> = &'a (dyn Fn(u64, &str) + Sync);

/// One step a row ran, with the instance-steps it took there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRun {
    /// The step, s.
    pub dt: f64,
    /// The row's instance-steps at that step.
    pub instance_steps: u64,
}

/// How the step of each row of a run is chosen.
pub trait StepPolicy: Sync {
    /// The rows of `batch` on `backend`, in order: each with the step it
    /// was computed at, its evidence (a policy that judges its rows) and
    /// its instance-steps; and what each step ran (largest step first).
    /// `ctx` is told of the progress and its stop flag answered; `grow` of
    /// the instance-steps of each step as it starts.
    fn rows(
        &self,
        backend: &dyn Backend,
        batch: &Batch,
        ctx: RunContext,
        grow: Grow,
    ) -> Result<(Vec<Refined>, Vec<LevelRun>), SimError>;

    /// The settings the rows' evidence is judged by (their tolerance and
    /// the ladder's ends): `None` for a policy whose rows carry no evidence
    /// (results.csv then has no evidence columns and no tally is kept).
    fn judged_by(&self) -> Option<&StepSettings>;

    /// The most instance-steps a run can take whose rows take `steps` at
    /// the job's `sim.dt` (the confirmation, the opening line, the checks
    /// before a run).
    fn work_bound(&self, steps: u64) -> u64;

    /// The least instance-steps such a run takes (the progress bar's first
    /// total, the default chunk).
    fn work_least(&self, steps: u64) -> u64;

    /// The steps `row` (of parameters `p`, the run's windows `sim`) ran,
    /// largest first: the tally's breakdown per step. The row's own
    /// `instance_steps`, where known, is their sum.
    fn steps_run(&self, row: &Refined, p: &Params, sim: &SimSettings) -> Vec<StepRun>;
}

/// Every row at the batch's `sim.dt`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fixed;

impl StepPolicy for Fixed {
    fn rows(
        &self,
        backend: &dyn Backend,
        batch: &Batch,
        ctx: RunContext,
        _grow: Grow,
    ) -> Result<(Vec<Refined>, Vec<LevelRun>), SimError> {
        let dt = batch.sim.dt;
        let results = backend.run_in(batch, ctx)?;
        let rows = results
            .into_iter()
            .enumerate()
            .map(|(i, r)| Refined::fixed(r, dt, Some(batch.windows(i).total())))
            .collect();
        Ok((rows, Vec::new()))
    }

    fn judged_by(&self) -> Option<&StepSettings> {
        None
    }

    fn work_bound(&self, steps: u64) -> u64 {
        steps
    }

    fn work_least(&self, steps: u64) -> u64 {
        steps
    }

    fn steps_run(&self, row: &Refined, p: &Params, sim: &SimSettings) -> Vec<StepRun> {
        let dt = if row.dt.is_finite() { row.dt } else { sim.dt };
        vec![at_step(p, sim, dt)]
    }
}

/// `sim.dt = "auto"`: each row starts at `sim.dt_max` (halved below its
/// stability limit) and is halved while its own evidence says it has not
/// converged, down to `sim.dt_min` (`sweep::refine`).
#[derive(Clone, Debug, PartialEq)]
pub struct Ladder {
    /// `sim.rtol`, `sim.dt_max`, `sim.dt_min`.
    pub step: StepSettings,
}

impl StepPolicy for Ladder {
    fn rows(
        &self,
        backend: &dyn Backend,
        batch: &Batch,
        ctx: RunContext,
        grow: Grow,
    ) -> Result<(Vec<Refined>, Vec<LevelRun>), SimError> {
        let s = RefineSettings::new(&self.step, backend.is_f32());
        refine::run(backend, batch, &s, ctx, grow)
    }

    fn judged_by(&self) -> Option<&StepSettings> {
        Some(&self.step)
    }

    /// Every level run, dt_max down to the finest (`StepSettings::work_factor`).
    fn work_bound(&self, steps: u64) -> u64 {
        (steps as f64 * self.step.work_factor()).min(u64::MAX as f64) as u64
    }

    /// The three levels every row runs (dt_max, dt_max/2, dt_max/4: 7 ×
    /// `steps`), or every level when there are fewer.
    fn work_least(&self, steps: u64) -> u64 {
        steps.saturating_mul(7).min(self.work_bound(steps))
    }

    /// From the row's first level (`RefineSettings::first_level`) down to
    /// the step it reports: the ladder runs every level between.
    fn steps_run(&self, row: &Refined, p: &Params, sim: &SimSettings) -> Vec<StepRun> {
        let s = RefineSettings::new(&self.step, false);
        let steps = s.steps();
        let Some(last) = steps.iter().position(|&dt| dt <= row.dt * (1.0 + 1e-9)) else {
            return Vec::new();
        };
        let first = (s.first_level(p) as usize).min(last);
        steps[first..=last]
            .iter()
            .map(|&dt| at_step(p, sim, dt))
            .collect()
    }
}

/// The instance-steps of one instance at step `dt`.
fn at_step(p: &Params, sim: &SimSettings, dt: f64) -> StepRun {
    let sim = SimSettings { dt, ..sim.clone() };
    StepRun {
        dt,
        instance_steps: Windows::new(p, &sim).total(),
    }
}

/// The policy of a config's `sim.*` step keys: `Ladder` for
/// `sim.dt = "auto"`, else `Fixed`.
#[derive(Clone, Debug, PartialEq)]
pub enum Policy {
    /// A fixed `sim.dt`.
    Fixed(Fixed),
    /// `sim.dt = "auto"`.
    Ladder(Ladder),
}

impl Policy {
    /// The policy of `step`.
    pub fn of(step: &StepSettings) -> Policy {
        match step.auto_dt {
            true => Policy::Ladder(Ladder { step: step.clone() }),
            false => Policy::Fixed(Fixed),
        }
    }

    /// The policy as the trait object the run takes.
    pub fn as_dyn(&self) -> &dyn StepPolicy {
        match self {
            Policy::Fixed(f) => f,
            Policy::Ladder(l) => l,
        }
    }
}

#[cfg(test)]
#[path = "policy_tests.rs"]
mod tests;
