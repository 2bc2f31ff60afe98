//! f32 spot checks (`--verify K`): a sample of a GPU f32 run is rerun on an
//! f64 backend, and the per-index relative differences of this very run are
//! recorded (`manifest.json`, `verify`), with a warning above the f32
//! tolerance of the conformance suite.

use serde::Serialize;

use crate::backend::batch::{Backend, Batch, InstanceResult};
use crate::error::SimError;
use crate::model::indices::{INDEX_NAMES, TAU_P};
use crate::model::params::{Params, SimSettings};

/// Instances verified by default.
pub const DEFAULT_VERIFY: usize = 8;

/// The f32 tolerance (relative) on every index but tau_p.
pub(crate) const F32_RTOL: f64 = 2e-3;
/// The f32 tolerance on tau_p (a peak, decided by single steps).
pub(crate) const F32_RTOL_TAU_P: f64 = 5e-2;

/// The tolerance of index `k` (of `INDEX_NAMES`).
pub fn tolerance(k: usize) -> f64 {
    if k == TAU_P {
        F32_RTOL_TAU_P
    } else {
        F32_RTOL
    }
}

/// One index's differences over the verified instances.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IndexDiff {
    /// The index's name, from `INDEX_NAMES`.
    pub index: String,
    /// The largest relative difference accepted: 2e-3, or 5e-2 for tau_p.
    pub tolerance: f64,
    /// |I_run − I_f64| / |I_f64| per verified id (null where either is not
    /// `ok`).
    pub(crate) rel_diff: Vec<Option<f64>>,
    /// The largest relative difference over the verified ids (None when none could be compared).
    pub max: Option<f64>,
}

/// The spot check of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verify {
    /// The backend the sample was rerun on.
    pub against: String,
    /// The verified sweep ids.
    pub ids: Vec<usize>,
    /// Per index, in the order of `INDEX_NAMES`.
    pub indices: Vec<IndexDiff>,
    /// Verified ids whose status differs between the run and the rerun.
    pub(crate) status_mismatches: Vec<usize>,
    /// No status mismatch, and every index's largest difference within its tolerance.
    pub within_tolerance: bool,
}

impl Verify {
    /// Compares `run` (the run's results for `ids`) with `reference` (the
    /// rerun's, same order).
    pub fn compare(
        against: String,
        ids: &[usize],
        run: &[InstanceResult],
        reference: &[InstanceResult],
    ) -> Verify {
        assert_eq!(run.len(), ids.len());
        assert_eq!(reference.len(), ids.len());
        let mut status_mismatches = Vec::new();
        let mut diffs = vec![vec![None; ids.len()]; INDEX_NAMES.len()];
        for (j, (a, b)) in run.iter().zip(reference).enumerate() {
            if a.status != b.status {
                status_mismatches.push(ids[j]);
                continue;
            }
            if let (Some(x), Some(y)) = (a.indices, b.indices) {
                let (x, y) = (x.to_array(), y.to_array());
                for k in 0..INDEX_NAMES.len() {
                    diffs[k][j] = Some((x[k] - y[k]).abs() / y[k].abs().max(f64::MIN_POSITIVE));
                }
            }
        }
        let indices: Vec<IndexDiff> = diffs
            .into_iter()
            .enumerate()
            .map(|(k, rel_diff)| IndexDiff {
                index: INDEX_NAMES[k].to_string(),
                tolerance: tolerance(k),
                max: rel_diff.iter().flatten().copied().reduce(f64::max),
                rel_diff,
            })
            .collect();
        let within_tolerance = status_mismatches.is_empty()
            && indices
                .iter()
                .all(|d| d.max.is_none_or(|m| m <= d.tolerance));
        Verify {
            against,
            ids: ids.to_vec(),
            indices,
            status_mismatches,
            within_tolerance,
        }
    }

    /// Reruns `sample` (sweep ids `ids`, the run's results `run`) on
    /// `against` at `sim.dt` and compares.
    pub fn run(
        against: &dyn Backend,
        sim: &SimSettings,
        sample: Vec<Params>,
        ids: &[usize],
        run: &[InstanceResult],
    ) -> Result<Verify, SimError> {
        let dts = vec![sim.dt; sample.len()];
        Verify::run_at(against, sim, sample, &dts, ids, run)
    }

    /// As `run`, each instance rerun at the step its own result was
    /// computed at, `dts[j]` (with `sim.dt = "auto"` every row has its own):
    /// one batch per distinct step.
    pub fn run_at(
        against: &dyn Backend,
        sim: &SimSettings,
        sample: Vec<Params>,
        dts: &[f64],
        ids: &[usize],
        run: &[InstanceResult],
    ) -> Result<Verify, SimError> {
        assert_eq!(dts.len(), sample.len());
        let mut steps = dts.to_vec();
        steps.sort_by(f64::total_cmp);
        steps.dedup();
        let mut reference = vec![None; sample.len()];
        for dt in steps {
            let at: Vec<usize> = (0..dts.len()).filter(|&j| dts[j] == dt).collect();
            let sim = SimSettings { dt, ..sim.clone() };
            let batch = Batch::new(sim, at.iter().map(|&j| sample[j].clone()).collect());
            for (&j, r) in at.iter().zip(against.run(&batch, &|_| {})?) {
                reference[j] = Some(r);
            }
        }
        let reference: Vec<InstanceResult> = reference.into_iter().flatten().collect();
        Ok(Verify::compare(against.describe(), ids, run, &reference))
    }

    /// One line for stderr.
    pub fn summary_line(&self) -> String {
        let worst = self
            .indices
            .iter()
            .filter_map(|d| d.max.map(|m| (m / d.tolerance, m, &d.index)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        format!(
            "verify: {} instances rerun on {}: {}{}",
            self.ids.len(),
            self.against,
            match worst {
                Some((_, m, i)) => format!("largest relative difference {m:.2e} ({i})"),
                None => "no ok instance to compare".into(),
            },
            if self.status_mismatches.is_empty() {
                String::new()
            } else {
                format!(", {} status mismatches", self.status_mismatches.len())
            }
        )
    }

    /// The warning when a difference exceeds the f32 tolerance.
    pub fn warning(&self) -> Option<String> {
        if self.within_tolerance {
            return None;
        }
        let over: Vec<String> = self
            .indices
            .iter()
            .filter_map(|d| {
                d.max
                    .filter(|m| *m > d.tolerance)
                    .map(|m| format!("{} {m:.2e} > {:.0e}", d.index, d.tolerance))
            })
            .collect();
        let mut parts = over;
        if !self.status_mismatches.is_empty() {
            parts.push(format!(
                "statuses differ at ids {:?}",
                self.status_mismatches
            ));
        }
        Some(format!(
            "warning: f32 spot check against {}: {} (this run's f32 error exceeds the tested tolerance; rerun in f64 precision or on the cpu backend for numbers to quote)",
            self.against,
            parts.join(", ")
        ))
    }
}
