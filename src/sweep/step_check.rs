//! The sampled step-size check of a fixed `sim.dt` (docs/MODEL.md, "Step
//! size and trust").
//!
//! A deterministic sample of a sweep's instances is rerun at Δt/2 and Δt/4
//! on the same backend. With first-order integration,
//! 2·|I(Δt) − I(Δt/2)| / |I(Δt/2)| estimates an index's relative error at
//! Δt; the Δt/4 run tells whether that estimate can be trusted: where the
//! difference does not shrink from (Δt, Δt/2) to (Δt/2, Δt/4) the index is
//! *non-convergent* for that instance and is reported as such (no estimate),
//! never as a small error. This sampled check serves a fixed `sim.dt`;
//! `sim.dt = "auto"` refines every instance on its own evidence instead
//! (`sweep::refine`).

use serde::Serialize;

use crate::backend::batch::{Backend, Batch, InstanceResult};
use crate::error::SimError;
use crate::model::indices::INDEX_NAMES;
use crate::model::params::{Params, SimSettings, Value};
use crate::sweep::points::PointSet;
use crate::sweep::trend::{noise_floor, Trend};
use std::ops::Range;

/// Instances sampled by default.
pub const DEFAULT_SAMPLES: usize = 32;

/// The most sampled instances whose per-sample detail a manifest records
/// (`StepCheck::to_json`); about 1 KiB of JSON each.
pub(crate) const DETAIL_SAMPLES: usize = 1000;

/// The most ids a warning line lists.
const WARNING_IDS: usize = 20;

/// A deterministic sample of `points.len()` instances: all of them when at
/// most `n`; otherwise the instances holding each numeric axis's smallest
/// and largest value, the first and the last, and evenly spaced ids filling
/// up to `n`. Sorted, each once.
#[cfg(test)]
pub(crate) fn sample_ids(points: &[Vec<Value>], n: usize) -> Vec<usize> {
    let axes = points.first().map_or(0, |p| p.len());
    sample_by(points.len(), axes, &|i, a| points[i][a].clone(), n)
}

/// As `sample_ids`, over the points `ids` of a sweep (made one at a time);
/// the sample is of positions in `ids`.
pub fn sample_range(points: &PointSet, ids: Range<usize>, n: usize) -> Vec<usize> {
    let first = ids.start;
    sample_by(
        ids.len(),
        points.axes(),
        &|i, a| points.value(first + i, a),
        n,
    )
}

/// The sample of `m` points of `axes` values each, `value(i, a)`.
fn sample_by(m: usize, axes: usize, value: &dyn Fn(usize, usize) -> Value, n: usize) -> Vec<usize> {
    if m <= n {
        return (0..m).collect();
    }
    let mut extremes = vec![0, m - 1];
    for a in 0..axes {
        let num = |i: usize| match value(i, a) {
            Value::Num(v) => Some(v),
            Value::Profile(_) => None,
        };
        if num(0).is_none() {
            continue;
        }
        let cmp = |x: &usize, y: &usize| {
            num(*x)
                .unwrap_or(f64::NAN)
                .total_cmp(&num(*y).unwrap_or(f64::NAN))
        };
        // the first instance holding the minimum, and the first holding the maximum
        let lo = (0..m).min_by(|x, y| cmp(x, y).then(x.cmp(y)));
        let hi = (0..m).max_by(|x, y| cmp(x, y).then(y.cmp(x)));
        extremes.extend(lo);
        extremes.extend(hi);
    }
    extremes.sort_unstable();
    extremes.dedup();
    let spread = |c: usize| -> Vec<usize> {
        let mut v = extremes.clone();
        if c >= 2 {
            v.extend(
                (0..c).map(|j| ((j as f64) * (m - 1) as f64 / (c - 1) as f64).round() as usize),
            );
        }
        v.sort_unstable();
        v.dedup();
        v
    };
    let mut best = extremes.clone();
    for c in (2..=n).rev() {
        let v = spread(c);
        if v.len() <= n {
            best = v;
            break;
        }
    }
    best
}

/// One index's estimates over the sampled instances.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IndexEstimates {
    /// The index's name, from `INDEX_NAMES` (`E_av` … `eps_yF`).
    pub index: String,
    /// Estimated relative error at Δt per sampled id (in `StepCheck::ids`
    /// order); null where non-convergent or where the instance is not `ok`
    /// at every step of the check.
    pub estimates: Vec<Option<f64>>,
    /// The median of the estimates that exist (None when none does).
    pub median: Option<f64>,
    /// The largest of the estimates that exist (None when none does).
    pub max: Option<f64>,
}

/// An (instance, index) pair whose differences do not shrink with Δt.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NonConvergent {
    /// The sweep id of the instance.
    pub id: usize,
    /// The index's name, from `INDEX_NAMES`.
    pub index: String,
}

/// The largest estimate of a check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Worst {
    /// The index's name, from `INDEX_NAMES`.
    pub index: String,
    /// The sweep id of the instance.
    pub id: usize,
    /// Its estimated relative error at Δt, 2·|I(Δt) − I(Δt/2)|/|I(Δt/2)|.
    pub estimate: f64,
}

/// The step check of one Δt.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepCheck {
    /// The step checked.
    pub dt: f64,
    /// The steps run: Δt, Δt/2, Δt/4.
    pub dts: [f64; 3],
    /// `sim.rtol`: the largest estimate the check accepts.
    pub rtol: f64,
    /// Relative differences below this (both pairs) count as converged.
    pub noise_floor: f64,
    /// The sampled instance ids (sweep ids).
    pub ids: Vec<usize>,
    /// Per index, in the order of `INDEX_NAMES`.
    pub indices: Vec<IndexEstimates>,
    /// The (instance, index) pairs whose differences do not shrink, reported without an estimate.
    pub non_convergent: Vec<NonConvergent>,
    /// Sampled instances whose status differs between the three steps.
    pub status_changes: usize,
    pub(crate) status_changed_ids: Vec<usize>,
    /// Every estimate ≤ rtol, no status change, nothing non-convergent.
    pub converged: bool,
    /// The largest estimate over every index and sampled instance (None when there is none).
    pub worst: Option<Worst>,
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// The estimate for one index of one instance from its values at Δt, Δt/2
/// and Δt/4: `Some(error)`, or `None` when non-convergent.
pub fn estimate(i1: f64, i2: f64, i4: f64, floor: f64) -> Option<f64> {
    let t = Trend::of(i1, i2, i4);
    let est = t.coarse_error();
    if !est.is_finite() || !t.fine_error().is_finite() {
        return None;
    }
    t.shrinks(floor).then_some(est)
}

impl StepCheck {
    /// The check from the results at Δt, Δt/2 and Δt/4 of the instances
    /// `ids` (each slice in the order of `ids`).
    pub(crate) fn evaluate(
        dt: f64,
        ids: &[usize],
        runs: [&[InstanceResult]; 3],
        rtol: f64,
        noise_floor: f64,
    ) -> StepCheck {
        let n = ids.len();
        assert!(
            runs.iter().all(|r| r.len() == n),
            "one result per sampled id"
        );
        let mut changed = Vec::new();
        let mut per_index: Vec<Vec<Option<f64>>> = vec![vec![None; n]; INDEX_NAMES.len()];
        let mut non_convergent = Vec::new();
        for (j, &id) in ids.iter().enumerate() {
            let st = [runs[0][j].status, runs[1][j].status, runs[2][j].status];
            if st[0] != st[1] || st[1] != st[2] {
                changed.push(id);
                continue;
            }
            let (Some(a), Some(b), Some(c)) =
                (runs[0][j].indices, runs[1][j].indices, runs[2][j].indices)
            else {
                continue;
            };
            let (a, b, c) = (a.to_array(), b.to_array(), c.to_array());
            for k in 0..INDEX_NAMES.len() {
                match estimate(a[k], b[k], c[k], noise_floor) {
                    Some(e) => per_index[k][j] = Some(e),
                    None => non_convergent.push(NonConvergent {
                        id,
                        index: INDEX_NAMES[k].to_string(),
                    }),
                }
            }
        }
        let mut worst: Option<Worst> = None;
        let indices: Vec<IndexEstimates> = per_index
            .into_iter()
            .enumerate()
            .map(|(k, estimates)| {
                let mut vals: Vec<f64> = estimates.iter().flatten().copied().collect();
                for (j, e) in estimates.iter().enumerate() {
                    if let Some(e) = *e {
                        if worst.as_ref().is_none_or(|w| e > w.estimate) {
                            worst = Some(Worst {
                                index: INDEX_NAMES[k].to_string(),
                                id: ids[j],
                                estimate: e,
                            });
                        }
                    }
                }
                let max = vals.iter().copied().reduce(f64::max);
                IndexEstimates {
                    index: INDEX_NAMES[k].to_string(),
                    median: median(&mut vals),
                    max,
                    estimates,
                }
            })
            .collect();
        let within = worst.as_ref().is_none_or(|w| w.estimate <= rtol);
        StepCheck {
            dt,
            dts: [dt, dt / 2.0, dt / 4.0],
            rtol,
            noise_floor,
            ids: ids.to_vec(),
            converged: within && changed.is_empty() && non_convergent.is_empty(),
            status_changes: changed.len(),
            status_changed_ids: changed,
            non_convergent,
            indices,
            worst,
        }
    }

    /// Whether the step passes: convergent estimates within rtol and no
    /// status change (non-convergent pairs are reported apart).
    pub(crate) fn accepts_step(&self) -> bool {
        self.status_changes == 0 && self.worst.as_ref().is_none_or(|w| w.estimate <= self.rtol)
    }

    /// The check as `manifest.json` records it: its fields and its verdict.
    /// The per-sample detail (the ids, each estimate, the non-convergent
    /// pairs, the ids whose status changed) is that of the first
    /// `DETAIL_SAMPLES` sampled instances at most, so that a manifest stays
    /// within what hexsweep reads (`store::manifest::MAX_MANIFEST_BYTES`)
    /// however many are sampled; the counts, medians, maxima, the worst
    /// estimate and the verdict are over every sampled instance.
    pub(crate) fn to_json(&self) -> serde_json::Value {
        let n = self.ids.len();
        let kept = n.min(DETAIL_SAMPLES);
        let mut bounded = self.clone();
        if kept < n {
            let last = self.ids[kept - 1];
            bounded.ids.truncate(kept);
            for e in &mut bounded.indices {
                e.estimates.truncate(kept);
            }
            bounded.non_convergent.retain(|p| p.id <= last);
            bounded.status_changed_ids.retain(|id| *id <= last);
        }
        let mut v = serde_json::to_value(&bounded).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("verdict".into(), self.verdict().into());
            o.insert("samples".into(), n.into());
            o.insert(
                "non_convergent_count".into(),
                self.non_convergent.len().into(),
            );
            if kept < n {
                o.insert(
                    "detail".into(),
                    format!(
                        "per-sample detail (ids, estimates, non_convergent, status_changed_ids) of the first {kept} of {n} sampled instances; the counts, medians, maxima and worst are over all {n}"
                    )
                    .into(),
                );
            }
        }
        v
    }

    /// The largest estimate, or 0 when there is none.
    pub(crate) fn max_estimate(&self) -> f64 {
        self.worst.as_ref().map_or(0.0, |w| w.estimate)
    }

    /// The non-convergent count per index, most first.
    pub(crate) fn non_convergent_by_index(&self) -> Vec<(String, usize)> {
        let mut v: Vec<(String, usize)> = INDEX_NAMES
            .iter()
            .map(|n| {
                (
                    n.to_string(),
                    self.non_convergent.iter().filter(|p| p.index == *n).count(),
                )
            })
            .filter(|(_, c)| *c > 0)
            .collect();
        v.sort_by_key(|p| std::cmp::Reverse(p.1));
        v
    }

    /// A short verdict for plot subtitles, e.g. `step check: ≤ 0.4 % est.
    /// error`, `not converged at dt = 1e-4 s` or `tau_p non-convergent at 7
    /// of 32 sampled`.
    pub fn verdict(&self) -> String {
        let n = self.ids.len();
        let mut s = if self.accepts_step() {
            format!("step check: ≤ {} est. error", percent(self.max_estimate()))
        } else {
            format!("step check: not converged at dt = {} s", self.dt)
        };
        let nc: Vec<String> = self
            .non_convergent_by_index()
            .iter()
            .map(|(index, c)| format!("{index} non-convergent at {c}"))
            .collect();
        if !nc.is_empty() {
            s.push_str(&format!("; {} of {n} sampled", nc.join(", ")));
        }
        s
    }

    /// One line for stderr: the verdict with the worst estimate and the
    /// counts.
    pub fn summary_line(&self, describe: &dyn Fn(usize) -> String) -> String {
        let mut s = format!(
            "step check at dt = {} s ({} sampled, rerun at dt/2 and dt/4): ",
            self.dt,
            self.ids.len()
        );
        match &self.worst {
            Some(w) => s.push_str(&format!(
                "worst est. error {} ({} at instance {}{})",
                percent(w.estimate),
                w.index,
                w.id,
                describe(w.id)
            )),
            None => s.push_str("no index to estimate"),
        }
        s.push_str(&format!(
            ", {} non-convergent, {} status change{}",
            self.non_convergent.len(),
            self.status_changes,
            if self.status_changes == 1 { "" } else { "s" }
        ));
        s.push_str(if self.converged {
            ": converged"
        } else if self.accepts_step() {
            ": convergent indices within rtol"
        } else {
            ": NOT converged"
        });
        s
    }

    /// The warning for a check that did not converge, or `None`.
    pub fn warning(&self, describe: &dyn Fn(usize) -> String) -> Option<String> {
        if self.converged {
            return None;
        }
        let mut parts = Vec::new();
        if let Some(w) = self.worst.as_ref().filter(|w| w.estimate > self.rtol) {
            parts.push(format!(
                "{} est. error {} > rtol {} at instance {}{}",
                w.index,
                percent(w.estimate),
                percent(self.rtol),
                w.id,
                describe(w.id)
            ));
        }
        if self.status_changes > 0 {
            let ids = &self.status_changed_ids;
            let mut listed: Vec<String> = ids
                .iter()
                .take(WARNING_IDS)
                .map(|i| i.to_string())
                .collect();
            if ids.len() > WARNING_IDS {
                listed.push(format!("… {} more", ids.len() - WARNING_IDS));
            }
            parts.push(format!(
                "{} of {} sampled statuses change with dt (ids [{}])",
                self.status_changes,
                self.ids.len(),
                listed.join(", ")
            ));
        }
        if !self.non_convergent.is_empty() {
            let by: Vec<String> = self
                .non_convergent_by_index()
                .iter()
                .map(|(i, c)| format!("{i} at {c}"))
                .collect();
            parts.push(format!(
                "{} erratic (instance, index) pairs ({}: their differences do not shrink between dt, dt/2 and dt/4, so their error is not known from these steps; sim.dt = \"auto\" judges each row and reports such an index with its spread)",
                self.non_convergent.len(),
                by.join(", ")
            ));
        }
        let advice = if self.accepts_step() {
            ""
        } else {
            "; use a smaller sim.dt or sim.dt = \"auto\""
        };
        Some(format!(
            "warning: step check at dt = {} s: {}{advice} (details: manifest.json step_check)",
            self.dt,
            parts.join("; ")
        ))
    }
}

/// `0.4 %`, `25 %`, `3e-4 %`.
pub fn percent(x: f64) -> String {
    let p = 100.0 * x;
    if p == 0.0 {
        "0 %".into()
    } else if p >= 10.0 {
        format!("{p:.0} %")
    } else if p >= 0.01 {
        format!("{:.2} %", p).replace(".00 ", " ")
    } else {
        format!("{p:.0e} %")
    }
}

/// The sample's results at several steps, each run once.
pub struct SampleRuns<'a> {
    backend: &'a dyn Backend,
    sample: Vec<Params>,
    sim: SimSettings,
    runs: Vec<(f64, Vec<InstanceResult>)>,
}

impl<'a> SampleRuns<'a> {
    /// The sample `sample` (its instances' parameters) at the base settings `sim`, nothing run yet.
    pub fn new(backend: &'a dyn Backend, sample: Vec<Params>, sim: &SimSettings) -> Self {
        SampleRuns {
            backend,
            sample,
            sim: sim.clone(),
            runs: Vec::new(),
        }
    }

    /// Adds results already known at `dt` (e.g. the sweep's own).
    pub fn insert(&mut self, dt: f64, results: Vec<InstanceResult>) {
        assert_eq!(results.len(), self.sample.len());
        self.runs.push((dt, results));
    }

    /// The sample's results at `dt`, run when not known yet.
    pub fn at(&mut self, dt: f64) -> Result<&[InstanceResult], SimError> {
        let pos = match self.runs.iter().position(|(d, _)| *d == dt) {
            Some(p) => p,
            None => {
                let sim = SimSettings {
                    dt,
                    ..self.sim.clone()
                };
                let batch = Batch::new(sim, self.sample.clone());
                let r = self.backend.run(&batch, &|_| {})?;
                self.runs.push((dt, r));
                self.runs.len() - 1
            }
        };
        Ok(&self.runs[pos].1)
    }

    /// The step check at `dt`.
    pub fn check(
        &mut self,
        dt: f64,
        ids: &[usize],
        rtol: f64,
        floor: f64,
    ) -> Result<StepCheck, SimError> {
        let a = self.at(dt)?.to_vec();
        let b = self.at(dt / 2.0)?.to_vec();
        let c = self.at(dt / 4.0)?.to_vec();
        Ok(StepCheck::evaluate(dt, ids, [&a, &b, &c], rtol, floor))
    }
}

/// The step check of a finished run at `sim.dt`: `results[j]` is the run's
/// result for `sample[j]`, sweep id `ids[j]`; only the sample's runs at
/// dt/2 and dt/4 are new.
pub(crate) fn check_run(
    backend: &dyn Backend,
    ids: &[usize],
    sample: Vec<Params>,
    results: Vec<InstanceResult>,
    sim: &SimSettings,
    rtol: f64,
) -> Result<StepCheck, SimError> {
    let mut runs = SampleRuns::new(backend, sample, sim);
    runs.insert(sim.dt, results);
    runs.check(sim.dt, ids, rtol, noise_floor(rtol, backend.is_f32()))
}

#[cfg(test)]
#[path = "step_check_tests.rs"]
mod tests;
