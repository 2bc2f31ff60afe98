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
use crate::model::indices::{IndexSet, INDEX_NAMES, N_INDICES, TAU_P};
use crate::model::params::{Params, SimSettings, StepSettings};
use crate::sweep::trend::{noise_floor, Trend};

/// The half-range of an erratic index, in units of the spread of its last
/// values about the reported one (docs/MODEL.md §11).
pub const ERRATIC_BAR: f64 = 2.0;
/// An accuracy verdict: of one index of a row, or of the row (its eight
/// indices and its status together, the worst of them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Accuracy {
    /// Accepted over the last three steps: both differences within rtol
    /// and shrinking (for a row: every index, and the status the same).
    WithinRtol,
    /// The differences shrink but are still above rtol at `sim.dt_min`
    /// (for a row also: a status still changing, or fewer than three
    /// steps to compare); a finer `sim.dt_min` would likely resolve it
    /// (`Evidence::dt_needed`).
    NeedsFinerStep,
    /// The differences do not shrink over the last levels: the value comes
    /// and goes with the step, and its estimate is the spread of its last
    /// three values.
    Erratic,
}

impl Accuracy {
    /// Every verdict, best first (the names `parse` accepts).
    pub const ALL: [Accuracy; 3] = [
        Accuracy::WithinRtol,
        Accuracy::NeedsFinerStep,
        Accuracy::Erratic,
    ];

    /// The name in results.csv: `within_rtol`, `needs_finer_step`, `erratic`.
    pub fn as_str(self) -> &'static str {
        match self {
            Accuracy::WithinRtol => "within_rtol",
            Accuracy::NeedsFinerStep => "needs_finer_step",
            Accuracy::Erratic => "erratic",
        }
    }

    /// The verdict named `s` in results.csv (`within_rtol`, …, and the
    /// names of results written before per-index verdicts: `unconverged`,
    /// `non_convergent`), or None.
    pub fn parse(s: &str) -> Option<Accuracy> {
        match s {
            "unconverged" => Some(Accuracy::NeedsFinerStep),
            "non_convergent" => Some(Accuracy::Erratic),
            _ => Accuracy::ALL.into_iter().find(|a| a.as_str() == s),
        }
    }

    /// The verdict in words, e.g. `needs a finer step`.
    pub fn words(self) -> &'static str {
        match self {
            Accuracy::WithinRtol => "within rtol",
            Accuracy::NeedsFinerStep => "needs a finer step",
            Accuracy::Erratic => "erratic",
        }
    }
}

impl std::fmt::Display for Accuracy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One index's verdict and estimate (docs/MODEL.md §11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexEvidence {
    /// The index's verdict.
    pub verdict: Accuracy,
    /// Its estimated relative error: within rtol or needing a finer step,
    /// the last difference |b − c|/|c| (first order: the error of the
    /// reported value c); erratic, the spread max(|a − c|, |b − c|)/|c|
    /// (and |p − c|/|c| of the value p before a, where it has the same
    /// status), so that c·(1 ± err) holds those values. None where nothing
    /// could be estimated (a status that changes, a stopped row, fewer than
    /// three steps, a value not finite).
    pub err: Option<f64>,
}

impl IndexEvidence {
    /// A verdict with no estimate.
    pub const fn unknown(verdict: Accuracy) -> Self {
        IndexEvidence { verdict, err: None }
    }
}

/// What a row's refinement found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evidence {
    /// The row's verdict: within rtol when every index is and the status
    /// held, else the worst of its indices' (needs a finer step for a
    /// status that changes or fewer than three steps).
    pub accuracy: Accuracy,
    /// The largest estimated relative error of the indices that are not
    /// erratic; `None` for a stopped row or where nothing could be
    /// estimated.
    pub err_est: Option<f64>,
    /// The index (position in `INDEX_NAMES`) of `err_est`.
    pub err_index: Option<u8>,
    /// Each index's verdict and estimate, in the order of `INDEX_NAMES`.
    pub indices: [IndexEvidence; N_INDICES],
    /// Whether the status differed between the last steps compared.
    pub status_changed: bool,
    /// The step the ladder would likely have to reach for every index
    /// that needs a finer step to be within rtol (from each one's observed
    /// rate, `Trend::halvings_to`): a `sim.dt_min` that would resolve them.
    /// None when no index needs a finer step, or none has a rate.
    pub dt_needed: Option<f64>,
}

impl Evidence {
    /// Evidence with no estimate, the row and every index given `verdict`
    /// (a row stopped at every step, a status that changes, too few steps).
    pub fn unknown(verdict: Accuracy) -> Self {
        Evidence {
            accuracy: verdict,
            err_est: None,
            err_index: None,
            indices: [IndexEvidence::unknown(verdict); N_INDICES],
            status_changed: false,
            dt_needed: None,
        }
    }

    /// The indices with verdict `v`.
    pub fn with_verdict(&self, v: Accuracy) -> IndexSet {
        let mut set = IndexSet::EMPTY;
        for (k, e) in self.indices.iter().enumerate() {
            if e.verdict == v {
                set.insert(k);
            }
        }
        set
    }

    /// The erratic indices (results.csv's `nonconv`).
    pub fn erratic(&self) -> IndexSet {
        self.with_verdict(Accuracy::Erratic)
    }

    /// The names of the erratic indices.
    pub fn erratic_names(&self) -> Vec<&'static str> {
        self.erratic().iter().map(|k| INDEX_NAMES[k]).collect()
    }

    /// Whether index `k` is within rtol (every index of a row whose
    /// stopped status held).
    pub fn index_within(&self, k: usize) -> bool {
        self.accuracy == Accuracy::WithinRtol || self.indices[k].verdict == Accuracy::WithinRtol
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

    /// The indices not within rtol (none for a row without evidence): the
    /// plots of those indices mark the row.
    pub fn not_within(&self) -> IndexSet {
        let mut out = IndexSet::EMPTY;
        if let Some(ev) = &self.evidence {
            (0..N_INDICES)
                .filter(|&k| !ev.index_within(k))
                .for_each(|k| out.insert(k));
        }
        out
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
    /// Stop a row before `sim.dt_min` when no index outside rtol can be
    /// helped by the levels left (`decide`); off, every such row runs to
    /// `sim.dt_min` (the measurement of what stopping costs).
    pub early_stop: bool,
}

impl RefineSettings {
    /// The settings of `step`'s keys, with the noise floor of f64 (or of f32 when `f32`).
    pub fn new(step: &StepSettings, f32: bool) -> Self {
        RefineSettings {
            dt_max: step.dt_max,
            dt_min: step.dt_min,
            rtol: step.rtol,
            noise_floor: noise_floor(step.rtol, f32),
            early_stop: true,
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

/// How many halvings past `sim.dt_min` the predicted step of an index that
/// needs a finer step must lie for its row to stop early (`decide`): the
/// rate behind the prediction is at most first order's, and a touchdown
/// moving across steps can make a difference drop faster.
const FINER_MARGIN: u32 = 1;

/// The verdict on an instance from the results of its levels so far
/// (coarsest first, consecutive halvings, the last at step `dt`), or `None`
/// to refine further. `at_min`: the last result is at the finest level.
///
/// Each index is judged over the last three steps (`Trend`): accepted,
/// shrinking but above rtol (needs a finer step), or not shrinking
/// (erratic). A row with every index accepted is within rtol. Otherwise it
/// goes on, unless (with `early_stop`) no index outside rtol can be helped
/// by the levels left: each one that needs a finer step predicts more than
/// `FINER_MARGIN` halvings past `sim.dt_min`, and each erratic one spreads
/// wider than rtol and did not shrink at the comparison before either (four
/// steps of one status). A row whose differences shrink within reach, or
/// whose erratic spread is already inside rtol, goes on. At `sim.dt_min`,
/// or stopped early, the row takes the worst of its indices' verdicts.
pub(crate) fn decide(
    h: &[InstanceResult],
    dt: f64,
    at_min: bool,
    s: &RefineSettings,
) -> Option<Evidence> {
    let n = h.len();
    let finer = |status_changed: bool| {
        let mut ev = Evidence::unknown(Accuracy::NeedsFinerStep);
        ev.status_changed = status_changed;
        ev
    };
    if n < 3 {
        return at_min.then(|| finer(n == 2 && h[0].status != h[1].status));
    }
    let (a, b, c) = (&h[n - 3], &h[n - 2], &h[n - 1]);
    if a.status != b.status || b.status != c.status {
        return at_min.then(|| finer(true));
    }
    let (Some(ia), Some(ib), Some(ic)) = (a.indices, b.indices, c.indices) else {
        // stopped (fallen or diverged) at all three steps: the status holds
        return Some(Evidence::unknown(Accuracy::WithinRtol));
    };
    // the comparison before the last, where it has the same status
    let before = (n >= 4 && h[n - 4].status == a.status)
        .then(|| h[n - 4].indices.map(|i| i.to_array()))
        .flatten();
    let (va, vb, vc) = (ia.to_array(), ib.to_array(), ic.to_array());
    let mut ev = Evidence::unknown(Accuracy::WithinRtol);
    let mut halvings: Option<u32> = None;
    // the levels still to run below `dt`, and whether every index not
    // within rtol is past what they can settle
    let left = (dt / s.dt(s.last_level())).log2().round().max(0.0) as u32;
    let mut past_help = true;
    for k in 0..N_INDICES {
        let t = Trend::of(va[k], vb[k], vc[k]);
        let (verdict, err) = if !t.finite() {
            past_help = false;
            (Accuracy::Erratic, None)
        } else if t.accepted(s.rtol, s.noise_floor) {
            (Accuracy::WithinRtol, Some(t.fine_error()))
        } else if t.shrinks(s.noise_floor) {
            let n = t.halvings_to(s.rtol);
            halvings = halvings.max(n);
            past_help &= n.is_some_and(|n| n > left + FINER_MARGIN);
            (Accuracy::NeedsFinerStep, Some(t.fine_error()))
        } else {
            // wide (a spread above rtol) and erratic twice running
            let earlier = before.map(|p| Trend::of(p[k], va[k], vb[k]));
            past_help &= t.spread() > s.rtol && earlier.is_some_and(|p| !p.shrinks(s.noise_floor));
            // the bar spans every value the verdict saw: the fourth too
            let fourth = before.map_or(0.0, |p| Trend::of(p[k], vb[k], vc[k]).spread());
            // twice the spread: a drift that does not shrink may go on as
            // far again (docs/MODEL.md §11)
            (
                Accuracy::Erratic,
                Some(ERRATIC_BAR * t.spread().max(fourth)),
            )
        };
        // a tau_p spike at the window's edge: erratic whatever the trend
        let edge = (k == TAU_P).then(|| edge_bar([a, b, c], s.rtol)).flatten();
        let (verdict, err) = match edge {
            Some(bar) => (
                Accuracy::Erratic,
                Some(bar.max(t.spread())).filter(|e| e.is_finite()),
            ),
            None => (verdict, err),
        };
        ev.indices[k] = IndexEvidence { verdict, err };
        ev.accuracy = ev.accuracy.max(verdict);
        if let (Some(e), false) = (err, verdict == Accuracy::Erratic) {
            if ev.err_est.is_none_or(|w| e > w) {
                (ev.err_est, ev.err_index) = (Some(e), Some(k as u8));
            }
        }
    }
    ev.dt_needed = halvings.map(|h| dt / f64::powi(2.0, h as i32));
    let stop = match ev.accuracy {
        Accuracy::WithinRtol => true,
        _ => at_min || (s.early_stop && past_help),
    };
    stop.then_some(ev)
}

/// The error bar of a tau_p whose largest spike lies at the evaluation
/// window's edge in any of the runs compared (docs/MODEL.md §11, "a peak
/// at the window's edge"): (hi − lo)/lo over their `EdgePeaks::edge_range`s,
/// so that the reported value ± the bar holds tau_p with the spike counted
/// and with it left out. None when no run has such a spike (or its peaks
/// are unknown).
fn edge_bar(runs: [&InstanceResult; 3], rtol: f64) -> Option<f64> {
    let mut range: Option<(f64, f64)> = None;
    for r in runs {
        let (Some(p), Some(ix)) = (r.peaks, r.indices) else {
            continue;
        };
        if let Some((lo, hi)) = p.edge_range(ix.tau_p, rtol) {
            range = Some(range.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
    }
    range.map(|(lo, hi)| (hi - lo) / lo)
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
/// instance-steps of each level as it starts, and of the level (`level
/// 2/5 (dt 5.000e-5 s)`); `ctx` of those done, and its stop flag answered.
pub fn run(
    backend: &dyn Backend,
    batch: &Batch,
    s: &RefineSettings,
    ctx: RunContext,
    grow: &(dyn Fn(u64, &str) + Sync),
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
        grow(
            steps,
            &format!("level {}/{} (dt {dt:.3e} s)", k + 1, last + 1),
        );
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
            if let Some(ev) = decide(&hist[i], dt, k == last, s) {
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
    Ok(run(backend, &b, s, ctx, &|_, _| {})?.0[0])
}

/// One line on one refined instance (for `simulate`), e.g.
/// `dt auto: dt = 2.5e-5 s, within_rtol (est. 0.3 % in tau_p, rtol 1 %)`,
/// naming the indices that are not within rtol with their estimates.
pub fn describe_one(r: &Refined, s: &RefineSettings) -> String {
    let Some(ev) = r.evidence else {
        return format!("dt = {:e} s", r.dt);
    };
    let pc = crate::sweep::step_check::percent;
    let mut line = format!("dt auto: dt = {:e} s, {}", r.dt, ev.accuracy);
    if let (Some(e), Some(k)) = (ev.err_est, ev.err_index) {
        line.push_str(&format!(
            " (est. {} in {}, rtol {})",
            pc(e),
            INDEX_NAMES[k as usize],
            pc(s.rtol)
        ));
    }
    if ev.status_changed {
        line.push_str(" (its status changes with dt)");
    }
    for v in [Accuracy::NeedsFinerStep, Accuracy::Erratic] {
        let named: Vec<String> = ev
            .with_verdict(v)
            .iter()
            .map(|k| match (v, ev.indices[k].err) {
                (Accuracy::Erratic, Some(e)) => format!("{} ± {}", INDEX_NAMES[k], pc(e)),
                (_, Some(e)) => format!("{} (est. {})", INDEX_NAMES[k], pc(e)),
                (_, None) => INDEX_NAMES[k].to_string(),
            })
            .collect();
        if !named.is_empty() && !ev.status_changed {
            line.push_str(&format!("; {}: {}", v.words(), named.join(", ")));
        }
    }
    if let Some(d) = ev.dt_needed {
        line.push_str(&format!(
            "; sim.dt_min = {d:.3e} would likely resolve what needs a finer step"
        ));
    }
    line
}

#[cfg(test)]
#[path = "refine_tests.rs"]
mod tests;
