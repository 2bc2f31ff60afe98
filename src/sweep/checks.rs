//! The checks after a run: which instances a run samples (the step check
//! of a fixed `sim.dt`, the f32 spot checks), the checks on them, and the
//! refinement's tally (`sim.dt = "auto"`), with their verdicts and warnings
//! told to the run's observer.

use std::ops::Range;
use std::time::Instant;

use crate::backend::batch::{Backend, InstanceResult, Stopping};
use crate::error::SimError;
use crate::model::params::SimSettings;
use crate::observe::{RunObserver, Warning, WarningKind};
use crate::sweep::expand::Expanded;
use crate::sweep::job::{describe_instance, Job};
use crate::sweep::refine::LevelRun;
use crate::sweep::step_check::{self, StepCheck};
use crate::sweep::tally::Tally;
use crate::sweep::verify::Verify;

/// The instances a run samples for its checks.
#[derive(Clone, Debug, Default)]
pub(crate) struct Samples {
    /// The first sweep id of the run (positions below are from it).
    pub first: usize,
    /// A fixed step's check was asked for (an empty shard's sample is
    /// empty, and its check empty and converged: merge counts it).
    pub step_check: bool,
    /// The step check's sample (positions in the run's ids).
    pub step: Vec<usize>,
    /// The f32 spot checks' sample (positions in the run's ids).
    pub verify: Vec<usize>,
    /// Both, as sweep ids, sorted, each once: the results to keep.
    pub(crate) wanted: Vec<usize>,
}

impl Samples {
    /// The samples of a run of sweep ids `ids`: `step` instances for the
    /// sampled step check (0 where the policy judges every row on its own
    /// evidence, as `"auto"` does), and `verify` for the spot checks of an
    /// f32 engine that has a verifier.
    pub(crate) fn choose(job: &Job, ids: Range<usize>, step: usize, verify: usize) -> Samples {
        let points = &job.expanded.points;
        let first = ids.start;
        let step_check = step > 0;
        let step = match step {
            0 => Vec::new(),
            s => step_check::sample_range(points, ids.clone(), s),
        };
        let verify = match verify {
            0 => Vec::new(),
            v => step_check::sample_range(points, ids, v),
        };
        let mut wanted: Vec<usize> = step.iter().chain(&verify).map(|&j| first + j).collect();
        wanted.sort_unstable();
        wanted.dedup();
        Samples {
            first,
            step_check,
            step,
            verify,
            wanted,
        }
    }

    /// The run's result of position `j`, from the results of `wanted`.
    fn result(&self, sampled: &[InstanceResult], j: usize) -> InstanceResult {
        sampled[self.at(j)]
    }

    /// Where position `j`'s result is among the results of `wanted`.
    fn at(&self, j: usize) -> usize {
        let i = self.wanted.binary_search(&(self.first + j));
        i.expect("a sampled id")
    }

    fn ids(&self, positions: &[usize]) -> Vec<usize> {
        positions.iter().map(|&j| self.first + j).collect()
    }
}

/// What the checks after a run found.
#[derive(Clone, Debug, Default)]
pub struct Checks {
    /// The sampled step check of a fixed step.
    pub step_check: Option<StepCheck>,
    /// Its wall time.
    pub(crate) step_check_s: f64,
    /// The f32 spot checks.
    pub verify: Option<Verify>,
    /// The refinement's tally (`"auto"`), with each level's wall time.
    pub tally: Option<Tally>,
    /// The warnings of all three, in that order.
    pub warnings: Vec<Warning>,
}

impl Checks {
    /// The verdict a figure's subtitle gives: the tally's, else the step
    /// check's.
    pub fn verdict(&self) -> Option<String> {
        match &self.tally {
            Some(t) => Some(t.verdict()),
            None => self.step_check.as_ref().map(|c| c.verdict()),
        }
    }
}

/// What the checks run on.
pub(crate) struct CheckRun<'a> {
    pub job: &'a Job,
    /// The engine of the run (the step check reruns its sample there).
    pub backend: &'a dyn Backend,
    /// The f64 engine of the spot checks.
    pub verify_backend: Option<&'a dyn Backend>,
    /// The step of the run.
    pub sim: &'a SimSettings,
    pub samples: &'a Samples,
    /// The run's results of `samples.wanted`.
    pub sampled: &'a [InstanceResult],
    /// The step each of `sampled` was computed at, s.
    pub sampled_dt: &'a [f64],
    pub observer: &'a dyn RunObserver,
    /// Set (by Ctrl-C) to stop the reruns.
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
}

impl CheckRun<'_> {
    /// Runs the checks; each verdict is told to the observer as a line,
    /// then every warning.
    pub fn run(&self, tally: Option<Tally>, levels: &[LevelRun]) -> Result<Checks, SimError> {
        let obs = self.observer;
        let mut checks = Checks::default();
        if let Some(mut t) = tally {
            t.add_wall(levels);
            obs.info(&t.summary_line());
            checks.warnings.extend(
                t.warning()
                    .map(|w| Warning::new(WarningKind::NotConverged, w)),
            );
            checks.tally = Some(t);
        }
        let start = Instant::now();
        checks.step_check = self.step_check()?;
        checks.step_check_s = start.elapsed().as_secs_f64();
        if let Some(c) = &checks.step_check {
            let describe = |id: usize| describe_instance(self.job, id);
            obs.info(&c.summary_line(&describe));
            checks.warnings.extend(
                c.warning(&describe)
                    .map(|w| Warning::new(WarningKind::NotConverged, w)),
            );
        }
        checks.verify = self.verify()?;
        if let Some(v) = &checks.verify {
            obs.info(&v.summary_line());
            checks
                .warnings
                .extend(v.warning().map(|w| Warning::new(WarningKind::F32Verify, w)));
        }
        for w in &checks.warnings {
            obs.warning(w);
        }
        Ok(checks)
    }

    /// The sampled step check of a fixed step: the sample rerun at dt/2
    /// and dt/4 (its work is announced to the observer, and counted done).
    fn step_check(&self) -> Result<Option<StepCheck>, SimError> {
        let s = self.samples;
        if !s.step_check {
            return Ok(None);
        }
        let ex = &self.job.expanded;
        let ids = s.ids(&s.step);
        let work = step_check_work(s, ex, self.sim);
        self.observer.grow(work);
        self.observer.stage("step check");
        let c = step_check::check_run(
            &Stopping {
                backend: self.backend,
                stop: self.stop,
            },
            &ids,
            ids.iter().map(|&i| ex.instance(i)).collect(),
            s.step.iter().map(|&j| s.result(self.sampled, j)).collect(),
            self.sim,
            self.job.cfg.step.rtol,
        )?;
        self.observer.advance(work);
        Ok(Some(c))
    }

    /// The f32 spot checks: the sample rerun on the f64 engine.
    fn verify(&self) -> Result<Option<Verify>, SimError> {
        let s = self.samples;
        let Some(vb) = self.verify_backend.filter(|_| !s.verify.is_empty()) else {
            return Ok(None);
        };
        let ex = &self.job.expanded;
        let ids = s.ids(&s.verify);
        let sample = ids.iter().map(|&i| ex.instance(i)).collect();
        let mine: Vec<InstanceResult> = s
            .verify
            .iter()
            .map(|&j| s.result(self.sampled, j))
            .collect();
        // Each row is rerun at the step it was computed at (its own, with
        // "auto"), so the check measures the engine's f32 error only.
        let dts: Vec<f64> = s.verify.iter().map(|&j| self.sampled_dt[s.at(j)]).collect();
        let vb = Stopping {
            backend: vb,
            stop: self.stop,
        };
        Verify::run_at(&vb, self.sim, sample, &dts, &ids, &mine).map(Some)
    }
}

/// The instance-steps of a run's sampled step check: its sample rerun at
/// dt/2 and dt/4 (6 times the sample's steps at dt); 0 without one.
pub(crate) fn step_check_work(s: &Samples, ex: &Expanded, sim: &SimSettings) -> u64 {
    if !s.step_check {
        return 0;
    }
    6 * s
        .ids(&s.step)
        .iter()
        .map(|&i| ex.steps(i..i + 1, sim))
        .sum::<u64>()
}
