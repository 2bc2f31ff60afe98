//! hexsweep: batched simulation of planar hexapod robots under cascade
//! control (the model of `docs/MODEL.md`), on the GPU through wgpu and on every
//! CPU core, checked against an f64 reference.
//!
//! The crate is layered; each folder uses only those above it in this list
//! (`docs/ARCHITECTURE.md` draws the flow):
//!
//! - [`model`]: the equations, the parameters and their key table, the
//!   initial state, the index definitions, the stability estimate;
//! - [`backend`]: the `Backend` trait and the three engines (the f64
//!   reference, the batched CPU engine, the wgpu/WGSL engine);
//! - [`sweep`]: what to run: the sweep definition, its points, the job and
//!   its plan, the step-size check, tune and Pareto logic;
//! - [`store`]: where it goes: the chunked durable run, results CSV, the
//!   manifest, the folder lock, shards and merge;
//! - [`report`]: what a person sees: plots, the paper's figures, traces,
//!   progress;
//! - [`run`]: a sweep end to end (job → backend → store → report).

pub mod backend;
pub mod catalogue;
pub mod error;
pub mod model;
pub mod observe;
pub mod report;
pub mod run;
pub mod store;
pub mod sweep;

pub use backend::batch::{Backend, Batch, InstanceResult, Status};
pub use error::{ConfigError, Error, IntegrityError, SimError};
pub use model::config::Config;
pub use model::indices::{Indices, INDEX_NAMES};
pub use model::params::{Params, Profile, SimSettings, StepSettings};
