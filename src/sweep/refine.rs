//! `sim.dt = "auto"`: per-instance step refinement (docs/MODEL.md §11).
//!
//! Every instance starts at `sim.dt_max`, halved until below its own
//! explicit stability limit, and is rerun at half the step while its own
//! evidence says it is not converged. The evidence is the last three steps
//! run, Δ, Δ/2, Δ/4, with values a, b, c of an index: relative to |c|,
//! d₁ = |a − b| and d₂ = |b − c|. With first-order integration the error of
//! c is about d₂, which is the row's estimate. An index is *accepted* when
//! both differences are within `sim.rtol` and they shrink
//! (d₂ ≤ `SHRINK`·d₁, `sweep::trend`), or when both are below the noise floor; agreement of
//! two steps alone is not enough (near a contact event two steps can agree
//! by coincidence). A row is *within rtol* when every index is accepted
//! and its status is the same at all three steps (a `fallen` or `diverged`
//! row is within rtol when its status is). It stops at `sim.dt_min` (the
//! last halving not below it) otherwise: *non-convergent* when some index's
//! differences do not shrink there, else *unconverged* (estimates above
//! rtol, a status still changing, or fewer than three steps to compare).
//!
//! Each level runs as one batch of only the instances that still need it,
//! on the sweep's backend; an instance's levels are decided from its own
//! runs only, so any split of the work (chunks, resume, shards) gives the
//! same rows. The reported row is the finest level run.

use serde::{Deserialize, Serialize};

use std::sync::atomic::AtomicBool;

use crate::backend::batch::{Backend, Batch, InstanceResult, RunContext};
use crate::error::SimError;
use crate::model::indices::{IndexSet, INDEX_NAMES};
use crate::model::params::{Params, SimSettings, StepSettings};
use crate::sweep::trend::{noise_floor, Trend};

/// A row's accuracy verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Accuracy {
    /// Every index accepted (and the status the same) over the last three steps.
    WithinRtol,
    /// Reached `sim.dt_min` with an estimate above rtol, a status still
    /// changing, or fewer than three steps to compare.
    Unconverged,
    /// Some index's differences do not shrink at the last steps run.
    NonConvergent,
}

impl Accuracy {
    /// Every verdict, best first (the names `parse` accepts).
    pub const ALL: [Accuracy; 3] = [
        Accuracy::WithinRtol,
        Accuracy::Unconverged,
        Accuracy::NonConvergent,
    ];

    /// The name in results.csv: `within_rtol`, `unconverged`, `non_convergent`.
    pub fn as_str(self) -> &'static str {
        match self {
            Accuracy::WithinRtol => "within_rtol",
            Accuracy::Unconverged => "unconverged",
            Accuracy::NonConvergent => "non_convergent",
        }
    }

    /// The verdict named `s` in results.csv (`within_rtol`, …), or None.
    pub fn parse(s: &str) -> Option<Accuracy> {
        Accuracy::ALL.into_iter().find(|a| a.as_str() == s)
    }
}

impl std::fmt::Display for Accuracy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a row's refinement found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// The row's verdict.
    pub accuracy: Accuracy,
    /// The largest estimated relative error of the reported indices (over
    /// the indices whose differences shrink); `None` for a stopped row or
    /// where nothing could be estimated.
    pub err_est: Option<f64>,
    /// The index (position in `INDEX_NAMES`) of `err_est`.
    pub err_index: Option<u8>,
    /// The non-convergent indices (positions in `INDEX_NAMES`).
    pub non_convergent: IndexSet,
    /// Whether the status differed between the last steps compared.
    pub status_changed: bool,
}

impl Evidence {
    /// The names of the non-convergent indices.
    pub fn non_convergent_names(&self) -> Vec<&'static str> {
        self.non_convergent.iter().map(|k| INDEX_NAMES[k]).collect()
    }
}

/// One instance's reported result: the finest level's, its step, and (for
/// `"auto"`) the evidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refined {
    /// The result of the finest level run (the only one at a fixed step).
    pub result: InstanceResult,
    /// The step that result was computed at, s (results.csv's `dt`).
    pub dt: f64,
    /// What the refinement found (None at a fixed `sim.dt`).
    pub evidence: Option<Evidence>,
    /// The instance-steps the row took, over every step it ran (None where
    /// unknown: a row read from a results.csv without the column).
    pub instance_steps: Option<u64>,
}

impl Refined {
    /// A result of a fixed step (no evidence) that took `instance_steps`.
    pub fn fixed(result: InstanceResult, dt: f64, instance_steps: Option<u64>) -> Self {
        Refined {
            result,
            dt,
            evidence: None,
            instance_steps,
        }
    }
}

/// The refinement's settings, the same for every instance of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefineSettings {
    /// `sim.dt_max`: the first step (before the stability limit).
    pub dt_max: f64,
    /// `sim.dt_min`: no step below it is run.
    pub dt_min: f64,
    /// `sim.rtol`: the largest relative difference an index may show to be accepted.
    pub rtol: f64,
    /// Relative differences (both) below this count as converged.
    pub noise_floor: f64,
}

impl RefineSettings {
    /// The settings of `step`'s keys, with the noise floor of f64 (or of f32 when `f32`).
    pub fn new(step: &StepSettings, f32: bool) -> Self {
        RefineSettings {
            dt_max: step.dt_max,
            dt_min: step.dt_min,
            rtol: step.rtol,
            noise_floor: noise_floor(step.rtol, f32),
        }
    }

    /// Level k's step: dt_max / 2^k.
    pub fn dt(&self, level: u32) -> f64 {
        self.dt_max / f64::powi(2.0, level as i32)
    }

    /// The finest level: the last halving of dt_max not below dt_min (0
    /// when dt_min ≥ dt_max).
    pub(crate) fn last_level(&self) -> u32 {
        StepSettings {
            auto_dt: true,
            rtol: self.rtol,
            dt_max: self.dt_max,
            dt_min: self.dt_min,
        }
        .last_level()
    }

    /// The first level of an instance: dt_max halved until below its
    /// explicit stability limit (never past the last level).
    pub(crate) fn first_level(&self, p: &Params) -> u32 {
        let limit = crate::model::stability::step_limit(p).dt_max;
        let last = self.last_level();
        (0..=last).find(|&k| self.dt(k) < limit).unwrap_or(last)
    }

    /// The steps from dt_max to the finest, largest first.
    pub fn steps(&self) -> Vec<f64> {
        (0..=self.last_level()).map(|k| self.dt(k)).collect()
    }
}

/// The verdict on an instance from the results of its levels so far
/// (coarsest first, consecutive halvings), or `None` to refine further.
/// `at_min`: the last result is at the finest level.
pub(crate) fn decide(h: &[InstanceResult], at_min: bool, s: &RefineSettings) -> Option<Evidence> {
    let n = h.len();
    let unconverged = Evidence {
        accuracy: Accuracy::Unconverged,
        err_est: None,
        err_index: None,
        non_convergent: IndexSet::EMPTY,
        status_changed: false,
    };
    if n < 3 {
        return at_min.then(|| Evidence {
            status_changed: n == 2 && h[0].status != h[1].status,
            ..unconverged
        });
    }
    let (a, b, c) = (&h[n - 3], &h[n - 2], &h[n - 1]);
    if a.status != b.status || b.status != c.status {
        return at_min.then_some(Evidence {
            status_changed: true,
            ..unconverged
        });
    }
    let (Some(ia), Some(ib), Some(ic)) = (a.indices, b.indices, c.indices) else {
        // stopped (fallen or diverged) at all three steps: the status holds
        return Some(Evidence {
            accuracy: Accuracy::WithinRtol,
            ..unconverged
        });
    };
    let (va, vb, vc) = (ia.to_array(), ib.to_array(), ic.to_array());
    let mut all = true;
    let mut nonconv = IndexSet::EMPTY;
    let mut worst: Option<(f64, u8)> = None;
    for k in 0..INDEX_NAMES.len() {
        let t = Trend::of(va[k], vb[k], vc[k]);
        if !t.finite() {
            all = false;
            nonconv.insert(k);
            continue;
        }
        if !t.shrinks(s.noise_floor) {
            nonconv.insert(k);
        } else if worst.is_none_or(|(w, _)| t.fine_error() > w) {
            worst = Some((t.fine_error(), k as u8));
        }
        all &= t.accepted(s.rtol, s.noise_floor);
    }
    let ev = |accuracy| Evidence {
        accuracy,
        err_est: worst.map(|w| w.0),
        err_index: worst.map(|w| w.1),
        non_convergent: nonconv,
        status_changed: false,
    };
    if all {
        return Some(ev(Accuracy::WithinRtol));
    }
    at_min.then(|| {
        if !nonconv.is_empty() {
            ev(Accuracy::NonConvergent)
        } else {
            ev(Accuracy::Unconverged)
        }
    })
}

/// What one level of a refined batch ran.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LevelRun {
    /// The step of the level, s.
    pub dt: f64,
    /// How many instances ran this level.
    pub instances: u64,
    /// Their instance-steps at this step.
    pub instance_steps: u64,
    /// The wall time of the level's runs, s.
    pub wall_s: f64,
}

/// Runs `batch` (its `sim.dt` is ignored) with per-instance refinement on
/// `backend`. Returns one row per instance, in order, and what each level
/// ran (levels by step, largest first). `grow` is told of the
/// instance-steps of each level as it starts; `ctx` of those done, and its
/// stop flag answered.
pub fn run(
    backend: &dyn Backend,
    batch: &Batch,
    s: &RefineSettings,
    ctx: RunContext,
    grow: &(dyn Fn(u64) + Sync),
) -> Result<(Vec<Refined>, Vec<LevelRun>), SimError> {
    let n = batch.instances.len();
    let last = s.last_level();
    let first: Vec<u32> = batch.instances.iter().map(|p| s.first_level(p)).collect();
    let mut hist: Vec<Vec<InstanceResult>> = vec![Vec::new(); n];
    let mut out: Vec<Option<Refined>> = vec![None; n];
    let mut work = vec![0u64; n];
    let mut levels = Vec::new();
    for k in 0..=last {
        let ids: Vec<usize> = (0..n)
            .filter(|&i| out[i].is_none() && first[i] <= k)
            .collect();
        if ids.is_empty() {
            if out.iter().all(|o| o.is_some()) {
                break;
            }
            continue;
        }
        let dt = s.dt(k);
        let sim = SimSettings {
            dt,
            ..batch.sim.clone()
        };
        let sub = Batch::new(
            sim,
            ids.iter().map(|&i| batch.instances[i].clone()).collect(),
        );
        // each instance's steps at this level: its work, and the level's
        let each: Vec<u64> = (0..ids.len()).map(|j| sub.windows(j).total()).collect();
        let steps = each.iter().sum();
        grow(steps);
        let t = std::time::Instant::now();
        let res = backend.run_in(&sub, ctx)?;
        if res.len() != ids.len() {
            return Err(SimError::Unavailable(format!(
                "{} returned {} results for {} instances",
                backend.describe(),
                res.len(),
                ids.len()
            )));
        }
        levels.push(LevelRun {
            dt,
            instances: ids.len() as u64,
            instance_steps: steps,
            wall_s: t.elapsed().as_secs_f64(),
        });
        for (j, (&i, r)) in ids.iter().zip(res).enumerate() {
            hist[i].push(r);
            work[i] += each[j];
            if let Some(ev) = decide(&hist[i], k == last, s) {
                out[i] = Some(Refined {
                    result: r,
                    dt,
                    evidence: Some(ev),
                    instance_steps: Some(work[i]),
                });
            }
        }
    }
    let rows = out
        .into_iter()
        .map(|o| o.expect("every instance decided at the last level"))
        .collect();
    Ok((rows, levels))
}

/// Refines one instance (for `simulate`): its row (answering `stop`).
pub fn refine_one(
    backend: &dyn Backend,
    p: &Params,
    sim: &SimSettings,
    s: &RefineSettings,
    stop: Option<&AtomicBool>,
) -> Result<Refined, SimError> {
    let b = Batch::new(sim.clone(), vec![p.clone()]);
    let ctx = RunContext::new(&|_| {}).stopping_on(stop);
    Ok(run(backend, &b, s, ctx, &|_| {})?.0[0])
}

/// One line on one refined instance (for `simulate`), e.g.
/// `dt auto: dt = 2.5e-5 s, within_rtol (est. 0.3 % in tau_p)`.
pub fn describe_one(r: &Refined, s: &RefineSettings) -> String {
    let Some(ev) = r.evidence else {
        return format!("dt = {:e} s", r.dt);
    };
    let mut line = format!("dt auto: dt = {:e} s, {}", r.dt, ev.accuracy);
    if let (Some(e), Some(k)) = (ev.err_est, ev.err_index) {
        line.push_str(&format!(
            " (est. {} in {}, rtol {})",
            crate::sweep::step_check::percent(e),
            INDEX_NAMES[k as usize],
            crate::sweep::step_check::percent(s.rtol)
        ));
    }
    if ev.status_changed {
        line.push_str(" (its status changes with dt)");
    }
    let nc = ev.non_convergent_names();
    if !nc.is_empty() {
        line.push_str(&format!("; non-convergent: {}", nc.join(", ")));
    }
    line
}

#[cfg(test)]
#[path = "refine_tests.rs"]
mod tests;
