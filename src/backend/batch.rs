//! The batch API shared by every backend: a batch of instances in, one result
//! per instance out, in order, and the `Backend` trait.

use serde::Serialize;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{ConfigError, SimError};
use crate::model::indices::{EdgePeaks, Indices};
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
#[derive(Clone, Copy, Debug, Serialize)]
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
    /// The interior and edge peaks of |τ_C| (docs/MODEL.md §11), evidence
    /// for the refinement of a run just made; None where unknown (a row
    /// read back from results.csv). Not part of the result: equality and
    /// the JSON leave it out.
    #[serde(skip)]
    pub peaks: Option<EdgePeaks>,
}

impl PartialEq for InstanceResult {
    /// The reported result: status, indices, stop time and clearance (the
    /// refinement's `peaks` evidence aside, so that a row read back equals
    /// the row computed).
    fn eq(&self, o: &Self) -> bool {
        self.status == o.status
            && self.indices == o.indices
            && self.stopped_at == o.stopped_at
            && self.min_clearance == o.min_clearance
    }
}

impl InstanceResult {
    /// An instance that ran its windows to the end, with its indices.
    pub fn ok(indices: Indices, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Ok,
            indices: Some(indices),
            stopped_at: None,
            min_clearance,
            peaks: None,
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
            peaks: None,
        }
    }
    /// An instance with a hip or a knee below the ground at time `at`, s.
    pub fn fallen(at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Fallen,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
            peaks: None,
        }
    }
    /// A stopped instance: `diverged` or `fallen` at `at`.
    pub fn stopped(status: Status, at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
            peaks: None,
        }
    }
    /// The same result with the edge peaks of its run (docs/MODEL.md §11).
    pub fn with_peaks(self, peaks: EdgePeaks) -> Self {
        InstanceResult {
            peaks: Some(peaks),
            ..self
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

/// A run's context: who is told of its progress, and the stop flag it
/// answers (Ctrl-C): a backend ends a run with `SimError::Stopped` soon
/// after the flag is set, inside an instance too (the reference every
/// `reference::STOP_EVERY` steps, the cpu backend between chunks of a
/// block, the GPU engine at its waits).
#[derive(Clone, Copy)]
pub struct RunContext<'a> {
    /// Told of the instance-steps done.
    pub progress: Progress<'a>,
    /// Set to stop the run (None: nothing stops it).
    pub stop: Option<&'a AtomicBool>,
}

impl<'a> RunContext<'a> {
    /// A run told of its progress, which nothing stops.
    pub fn new(progress: Progress<'a>) -> Self {
        RunContext {
            progress,
            stop: None,
        }
    }

    /// The same run, answering `stop`.
    pub fn stopping_on(self, stop: Option<&'a AtomicBool>) -> Self {
        RunContext { stop, ..self }
    }

    /// Whether the stop flag is set.
    pub fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

/// Which of the three engines a `Backend` is (for decisions that depend on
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

impl BackendKind {
    /// Every kind with the name `--backend` and Python's `backend=` give it.
    pub const ALL: [(BackendKind, &'static str); 3] = [
        (BackendKind::Reference, "reference"),
        (BackendKind::Cpu, "cpu"),
        (BackendKind::Gpu, "gpu"),
    ];

    /// The kind's name: `reference`, `cpu` or `gpu`.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|k| k.0 == self).map_or("", |k| k.1)
    }
}

/// How a sweep's chunks are best sized on an engine
/// (`store::sizing`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChunkHint {
    /// The instances the engine holds resident at once (a GPU's
    /// sub-batch): a durable chunk is then at least that, so a large device
    /// is not fed in CPU-sized chunks.
    pub resident: Option<usize>,
    /// About half a second of the engine's work, in instance-steps: the
    /// chunk of an interactive call (Python's), so that its progress moves
    /// (None: the durable chunk serves).
    pub brisk_steps: Option<u64>,
}

/// A backend simulates a batch. Every backend takes the same batch and
/// returns the same result type; the batch has been validated by the caller
/// (`Batch::validate`).
pub trait Backend: Send + Sync {
    /// A one-line description for people, e.g. `cpu (2 threads, f64x4,
    /// avx2)` or the GPU adapter. Nothing parses it.
    fn describe(&self) -> String;

    /// The engine as the records name it: what changes its results
    /// (backend, arithmetic, instruction set, adapter), not what does not
    /// (its thread count). A resume compares it with the engine the run
    /// was started on. The default, for backends outside the three (test
    /// doubles): `describe`.
    fn identity(&self) -> String {
        self.describe()
    }

    /// Simulates the batch in `ctx` (its progress told, its stop flag
    /// answered), returning one result per instance, in order.
    fn run_in(&self, batch: &Batch, ctx: RunContext) -> Result<Vec<InstanceResult>, SimError>;

    /// As `run_in`, with nothing to stop it.
    fn run(&self, batch: &Batch, progress: Progress) -> Result<Vec<InstanceResult>, SimError> {
        self.run_in(batch, RunContext::new(progress))
    }

    /// Whether the backend computes in f32 (its indices then carry f32
    /// rounding, which the step check and `--verify` allow for).
    fn is_f32(&self) -> bool {
        false
    }

    /// Which of the three engines this is (None for a backend outside
    /// them: a test double).
    fn kind(&self) -> Option<BackendKind> {
        None
    }

    /// How its chunks are best sized (the default: no preference, the
    /// durable chunk everywhere).
    fn chunk_hint(&self) -> ChunkHint {
        ChunkHint::default()
    }
}

/// `backend` answering `stop` in every run, whatever stop flag the caller's
/// context has: for checks and commands that call an engine directly (the
/// step check's reruns, the spot checks, `simulate`).
pub struct Stopping<'a> {
    /// The engine.
    pub backend: &'a dyn Backend,
    /// The stop flag it answers (None: the caller's alone).
    pub stop: Option<&'a AtomicBool>,
}

impl Backend for Stopping<'_> {
    fn describe(&self) -> String {
        self.backend.describe()
    }
    fn identity(&self) -> String {
        self.backend.identity()
    }
    fn run_in(&self, batch: &Batch, ctx: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        self.backend
            .run_in(batch, ctx.stopping_on(ctx.stop.or(self.stop)))
    }
    fn is_f32(&self) -> bool {
        self.backend.is_f32()
    }
    fn kind(&self) -> Option<BackendKind> {
        self.backend.kind()
    }
    fn chunk_hint(&self) -> ChunkHint {
        self.backend.chunk_hint()
    }
}
