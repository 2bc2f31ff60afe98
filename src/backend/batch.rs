//! The batch API shared by every backend: a batch of instances in, one result
//! per instance out, in order, and the `Backend` trait.

use serde::Serialize;

use crate::error::{ConfigError, SimError};
use crate::model::indices::Indices;
use crate::model::params::{Params, SimSettings, Windows};
use crate::model::validate::{validate_params, validate_sim};

/// How an instance ended (docs/MODEL.md §10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Ran its windows to the end; its indices are valid.
    Ok,
    /// A component of q or q̇ became non-finite.
    Diverged,
    /// A hip or a knee went below the ground (the model has no contact for
    /// knees or body, so the motion after that is not physical).
    Fallen,
}

impl Status {
    /// Every status: `ok`, `diverged`, `fallen` (the names `parse` accepts).
    pub const ALL: [Status; 3] = [Status::Ok, Status::Diverged, Status::Fallen];

    /// The name in results.csv's `status` column: `ok`, `diverged` or `fallen`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged => "diverged",
            Status::Fallen => "fallen",
        }
    }

    /// The status called `s` (`ok`, `diverged` or `fallen`).
    pub fn parse(s: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|st| st.as_str() == s)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The largest magnitude of an index an `ok` row may report: beyond it the
/// sums have overflowed or the parameters are absurd (an E_av of 1e30 J/m,
/// a torque of 1e30 N·m), and past what an f32 engine holds reliably.
pub const ABSURD_INDEX: f64 = 1e30;

/// The result of one instance. A stopped (diverged or fallen) instance has
/// no indices.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InstanceResult {
    /// How the instance ended.
    pub status: Status,
    /// The eight indices (docs/MODEL.md §9); `Some` only for `ok`, never zeros for a stop.
    pub indices: Option<Indices>,
    /// Simulated time at which a stopped instance stopped: t_{k+1} = (k+1)·Δt
    /// of the step whose update became non-finite or put a hip or a knee
    /// below the ground. `None` for `ok`.
    pub stopped_at: Option<f64>,
    /// The lowest hip or knee height (m) over the states after every update
    /// (q_1 … q_stop); negative for a fallen instance, NaN when unknown.
    pub min_clearance: f64,
}

impl InstanceResult {
    /// An instance that ran its windows to the end, with its indices.
    pub fn ok(indices: Indices, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Ok,
            indices: Some(indices),
            stopped_at: None,
            min_clearance,
        }
    }
    /// An instance that ran its windows to the end (at time `end`, s): `ok`
    /// with its indices when every index is finite and at most
    /// `ABSURD_INDEX` in magnitude, else `diverged` at `end` (its index sums
    /// overflowed: docs/MODEL.md §10), never an `ok` row of absurd values.
    pub fn finished(indices: Indices, min_clearance: f64, end: f64) -> Self {
        let sane = indices
            .to_array()
            .iter()
            .all(|v| v.is_finite() && v.abs() <= ABSURD_INDEX);
        match sane {
            true => InstanceResult::ok(indices, min_clearance),
            false => InstanceResult::diverged(end, min_clearance),
        }
    }
    /// An instance whose state became non-finite at time `at`, s.
    pub fn diverged(at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Diverged,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
        }
    }
    /// An instance with a hip or a knee below the ground at time `at`, s.
    pub fn fallen(at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Fallen,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
        }
    }
    /// A stopped instance: `diverged` or `fallen` at `at`.
    pub fn stopped(status: Status, at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
        }
    }
    /// Whether the instance ran to the end (status `ok`, indices present).
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }
}

/// A batch: the global settings and one parameter set per instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// The global settings: Δt and the warm-up and evaluation cycles.
    pub sim: SimSettings,
    /// One parameter set per instance; results come back in this order.
    pub instances: Vec<Params>,
}

impl Batch {
    /// A batch of `instances` run with the settings `sim` (not validated: see `validate`).
    pub fn new(sim: SimSettings, instances: Vec<Params>) -> Self {
        Batch { sim, instances }
    }

    /// Validates every instance (finite, physical, within reach), naming the
    /// instance that fails.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        validate_sim(&self.sim, file)?;
        for (i, p) in self.instances.iter().enumerate() {
            validate_params(p, &self.sim, file, Some(i))?;
        }
        Ok(())
    }

    /// The step windows of instance `i`.
    pub fn windows(&self, i: usize) -> Windows {
        Windows::new(&self.instances[i], &self.sim)
    }

    /// Total instance-steps of the batch.
    pub fn instance_steps(&self) -> u64 {
        (0..self.instances.len())
            .map(|i| self.windows(i).total())
            .sum()
    }
}

/// Progress: called with the number of instance-steps just completed.
pub type Progress<'a> = &'a (dyn Fn(u64) + Sync);

/// Which of the three backends a `Backend` is (for decisions that depend on
/// it, such as the CPU fallback of `--backend auto`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendKind {
    /// The f64 reference (`reference::ReferenceBackend`).
    Reference,
    /// The batched CPU backend (`cpu::CpuBackend`).
    Cpu,
    /// The wgpu/WGSL engine (`gpu::GpuBackend`).
    Gpu,
}

/// A backend simulates a batch. Every backend takes the same batch and
/// returns the same result type; the batch has been validated by the caller
/// (`Batch::validate`).
pub trait Backend: Send + Sync {
    /// A one-line description, e.g. `cpu (2 threads)` or the GPU adapter.
    fn describe(&self) -> String;
    /// Simulates the batch, returning one result per instance, in order.
    fn run(&self, batch: &Batch, progress: Progress) -> Result<Vec<InstanceResult>, SimError>;
    /// Whether the backend computes in f32 (its indices then carry f32
    /// rounding, which the step check and `--verify` allow for).
    fn is_f32(&self) -> bool {
        false
    }
    /// Which backend this is. The default, `Reference`, is for backends
    /// outside the three (test doubles): neither the CPU nor the GPU engine.
    fn kind(&self) -> BackendKind {
        BackendKind::Reference
    }
    /// The instances the engine holds resident at once (a GPU's sub-batch),
    /// if it has such a size: a sweep's default chunk is then at least
    /// that, so a large device is not fed in CPU-sized chunks.
    fn resident_instances(&self) -> Option<usize> {
        None
    }
}

/// The engine a backend's description names, without what does not change
/// the results (its thread count): `cpu (2 threads, f64x4, avx2)` is
/// `cpu (f64x4, avx2)`.
pub(crate) fn engine_identity(describe: &str) -> String {
    let Some((head, rest)) = describe.split_once(" (") else {
        return describe.to_string();
    };
    let inner = rest.strip_suffix(')').unwrap_or(rest);
    let parts: Vec<&str> = inner
        .split(", ")
        .filter(|p| !(p.ends_with(" thread") || p.ends_with(" threads")))
        .collect();
    if parts.is_empty() {
        head.to_string()
    } else {
        format!("{head} ({})", parts.join(", "))
    }
}
