//! The batch API shared by every backend: a batch of instances in, one result
//! per instance out, in order.

use serde::Serialize;

use crate::error::{ConfigError, SimError};
use crate::model::config::{validate_params, validate_sim, Params, SimSettings};
use crate::model::N_LEGS;

/// The eight indices of docs/MODEL.md §9.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Indices {
    #[serde(rename = "E_av")]
    pub e_av: f64,
    #[serde(rename = "T_L")]
    pub t_l: f64,
    #[serde(rename = "F_L")]
    pub f_l: f64,
    pub tau_p: f64,
    #[serde(rename = "eps_xH")]
    pub eps_xh: f64,
    #[serde(rename = "eps_yH")]
    pub eps_yh: f64,
    #[serde(rename = "eps_xF")]
    pub eps_xf: f64,
    #[serde(rename = "eps_yF")]
    pub eps_yf: f64,
}

/// The indices' names, in the order of `Indices::to_array`.
pub const INDEX_NAMES: [&str; 8] = [
    "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF",
];

impl Indices {
    pub fn to_array(&self) -> [f64; 8] {
        [
            self.e_av,
            self.t_l,
            self.f_l,
            self.tau_p,
            self.eps_xh,
            self.eps_yh,
            self.eps_xf,
            self.eps_yf,
        ]
    }
    pub fn from_array(a: [f64; 8]) -> Self {
        Indices {
            e_av: a[0],
            t_l: a[1],
            f_l: a[2],
            tau_p: a[3],
            eps_xh: a[4],
            eps_yh: a[5],
            eps_xf: a[6],
            eps_yf: a[7],
        }
    }
    /// The index called `name` (one of `INDEX_NAMES`).
    pub fn get(&self, name: &str) -> Option<f64> {
        INDEX_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.to_array()[i])
    }
}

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
    pub const ALL: [Status; 3] = [Status::Ok, Status::Diverged, Status::Fallen];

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

/// The result of one instance. A stopped (diverged or fallen) instance has
/// no indices.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InstanceResult {
    pub status: Status,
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
    pub fn ok(indices: Indices, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Ok,
            indices: Some(indices),
            stopped_at: None,
            min_clearance,
        }
    }
    pub fn diverged(at: f64, min_clearance: f64) -> Self {
        InstanceResult {
            status: Status::Diverged,
            indices: None,
            stopped_at: Some(at),
            min_clearance,
        }
    }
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
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }
}

/// The height of the lowest hip or knee of a state (m): min over the legs of
/// y_H and y_K = y_H − l1·cos θ1 (docs/MODEL.md §10, `fallen`).
pub fn clearance(l1: f64, legs: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    legs.into_iter()
        .map(|(y_h, theta1)| y_h.min(y_h - l1 * theta1.cos()))
        .fold(f64::INFINITY, f64::min)
}

/// A batch: the global settings and one parameter set per instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    pub sim: SimSettings,
    pub instances: Vec<Params>,
}

impl Batch {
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

/// Warm-up and evaluation windows of one instance (docs/MODEL.md §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Windows {
    pub warmup: u64,
    pub eval: u64,
}

impl Windows {
    pub fn new(p: &Params, sim: &SimSettings) -> Self {
        let t = p.cycle_time();
        Windows {
            warmup: sim.warmup_steps(t),
            eval: sim.eval_steps(t),
        }
    }
    pub fn total(&self) -> u64 {
        self.warmup + self.eval
    }
    pub fn in_eval(&self, k: u64) -> bool {
        k >= self.warmup && k < self.warmup + self.eval
    }
}

/// The running sums of docs/MODEL.md §9, before normalisation. Every
/// backend reduces its accumulators to this, and `finish` turns it into the
/// indices in f64, so that normalisation is identical everywhere.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IndexSums {
    /// Σ |τ_m·θ̇|·Δt
    pub energy: f64,
    /// Σ τ_m²·Δt
    pub torque_sq: f64,
    /// Σ (F_RHx² + F_RHy²)·Δt
    pub hip_force_sq: f64,
    /// max |τ_C|
    pub tau_peak: f64,
    /// Σ_k of squared errors per leg: [x_H, y_H, x_F, y_F]
    pub err_sq: [[f64; 4]; N_LEGS],
}

impl IndexSums {
    /// The indices from the sums over `n_eval` steps; L = V_F·eval_cycles·T.
    pub fn finish(&self, p: &Params, sim: &SimSettings, n_eval: u64) -> Indices {
        let l = p.velocity * sim.eval_cycles * p.cycle_time();
        let n = n_eval as f64;
        let eps = |c: usize| -> f64 { self.err_sq.iter().map(|e| (e[c] / n).sqrt()).sum() };
        Indices {
            e_av: self.energy / l,
            t_l: self.torque_sq.sqrt() / l,
            f_l: self.hip_force_sq.sqrt() / l,
            tau_p: self.tau_peak,
            eps_xh: eps(0),
            eps_yh: eps(1),
            eps_xf: eps(2),
            eps_yf: eps(3),
        }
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
pub trait Backend {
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
}
