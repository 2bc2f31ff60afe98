//! One run's record, from which its manifest is assembled: what ran
//! (the job, the engine, the ids), when, what the checks found, the work
//! and the files. A run into a folder writes the manifest; a run in memory
//! returns it (the Python bindings' full record).

use std::ops::Range;
use std::time::SystemTime;

use crate::error::Error;
use crate::model::config::resolved_config_json;
use crate::store::manifest::{rfc3339, Manifest, SegmentRecord, ShardRecord};
use crate::store::shard::Shard;
use crate::store::sink::Segment;
use crate::sweep::checks::Checks;
use crate::sweep::job::{fingerprint, Job};

/// What a run did, as its manifest records it.
pub(crate) struct RunRecord<'a> {
    pub job: &'a Job,
    /// The engine (`Backend::describe`).
    pub backend: String,
    pub shard: Option<Shard>,
    /// The sweep ids run.
    pub ids: Range<usize>,
    /// When the computing started and ended.
    pub start: SystemTime,
    pub end: SystemTime,
    /// Instances per durable chunk.
    pub chunk: usize,
    /// The fixed step (None: refined per instance).
    pub dt: Option<f64>,
    pub diverged: usize,
    pub fallen: usize,
    pub checks: &'a Checks,
    /// The instance-steps of the run's rows (all levels, for `"auto"`).
    pub instance_steps: u64,
    /// The instance-steps this process computed (less after a resume).
    pub instance_steps_run: u64,
    /// The computing's wall time (the checks have theirs).
    pub wall_s: f64,
    /// Which engine computed which ids (local to the run's ids).
    pub segments: &'a [Segment],
    pub files: Vec<String>,
    pub notes: Vec<String>,
    pub missing_plots: Vec<String>,
    /// The SHA-256 of the verified `results.csv` (None in memory).
    pub results_sha256: Option<String>,
}

impl RunRecord<'_> {
    /// The manifest of the run.
    pub fn manifest(&self) -> Result<Manifest, Error> {
        let job = self.job;
        let c = self.checks;
        let json = |v: serde_json::Result<serde_json::Value>| {
            v.map_err(|e| Error::output(&job.file, format!("the run's record: {e}")))
        };
        let step_check = c.step_check.as_ref().map(|s| {
            let mut v = s.to_json();
            if let Some(o) = v.as_object_mut() {
                o.insert("wall_s".into(), c.step_check_s.into());
            }
            v
        });
        let first = self.ids.start;
        Ok(Manifest {
            hexsweep_version: env!("CARGO_PKG_VERSION").into(),
            command: "sweep".into(),
            config_file: job.file.clone(),
            config: resolved_config_json(&job.cfg),
            sweep: job.definition.clone(),
            grid_order: "row-major: the first axis varies slowest".into(),
            swept_keys: job.keys().to_vec(),
            backend: self.backend.clone(),
            config_hash: fingerprint(job),
            total_instances: job.expanded.len(),
            shard: self.shard.map(|sh| ShardRecord {
                index: sh.index,
                count: sh.count,
                ids: [self.ids.start, self.ids.end],
            }),
            start: rfc3339(self.start),
            end: rfc3339(self.end),
            instances: self.ids.len(),
            dt: self.dt,
            dt_per_shard: None,
            diverged: self.diverged,
            fallen: self.fallen,
            step_check: step_check.unwrap_or_default(),
            dt_auto: json(serde_json::to_value(&c.tally))?,
            verify: json(serde_json::to_value(&c.verify))?,
            warnings: c.warnings.iter().map(|w| w.to_string()).collect(),
            instance_steps: self.instance_steps,
            wall_s: self.wall_s,
            instance_steps_run: self.instance_steps_run,
            instance_steps_per_s: self.instance_steps_run as f64 / self.wall_s.max(1e-9),
            segments: self
                .segments
                .iter()
                .map(|s| SegmentRecord {
                    ids: [first + s.start, first + s.end],
                    backend: s.backend.clone(),
                })
                .collect(),
            files: self.files.clone(),
            notes: self.notes.clone(),
            merged_from: Vec::new(),
            backends: Vec::new(),
            peak_memory_bytes: crate::sweep::expand::peak_memory(),
            chunk: Some(self.chunk.min(self.ids.len())),
            results_sha256: self.results_sha256.clone(),
            missing_plots: self.missing_plots.clone(),
        })
    }
}
