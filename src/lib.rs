//! hexsweep: batched simulation of planar hexapod robots under cascade
//! control (the model of `docs/MODEL.md`), on the GPU through wgpu and on every
//! CPU core, checked against an f64 reference.
//!
//! The crate is layered; each module uses only those above it in this list
//! (`docs/ARCHITECTURE.md` draws the flow; the architecture test,
//! `tests/suite/architecture.rs`, holds the table and checks this list
//! against it):
//!
//! - [`error`]: the typed errors, with their exit codes;
//! - [`observe`]: what a run says to its observer (progress, the engine
//!   chosen, the checks' verdicts, warnings);
//! - [`model`]: the equations, the parameters and their key table, the
//!   initial state, the index definitions, the stability estimate;
//! - [`backend`]: the `Backend` trait and the three engines (the f64
//!   reference, the batched CPU engine, the wgpu/WGSL engine), and
//!   throughput on the paper's robot;
//! - [`catalogue`]: the reference problems the tests and examples share
//!   (the parity set);
//! - [`sweep`]: what to run: the sweep definition, its points, the job and
//!   its plan, the step-size check, tune and Pareto logic;
//! - [`store`]: where it goes: the chunked durable run, results CSV, the
//!   manifest, the folder lock, shards and merge;
//! - [`report`]: what a person sees: plots, the paper's figures, traces,
//!   progress;
//! - [`run`]: a sweep end to end (job → backend → store → report);
//! - [`serve`]: the local page and read-only API over a sweep folder
//!   (feature `serve`, part of `cli`).
//!
//! The binary's command line (`src/cli/`, `src/main.rs`) sits above them
//! all, and the library never uses it.

#![warn(missing_docs)]

pub mod backend;
pub mod catalogue;
pub mod error;
pub mod model;
pub mod observe;
pub mod report;
pub mod run;
#[cfg(feature = "serve")]
pub mod serve;
pub mod store;
pub mod sweep;

// The API: what a front end (the command line, the Python bindings) needs to
// describe a run, start it and read its outcome. The Python crate uses only
// these names; the layers above stay public for the command line, the
// benches and the integration tests, with what no one outside uses kept
// `pub(crate)`.
pub use backend::batch::{Backend, BackendKind, Batch, InstanceResult, RunContext, Status};
pub use backend::gpu::list_adapters;
pub use backend::options::{BackendOptions, Precision};
pub use backend::reference::{simulate_observed, simulate_until, ReferenceBackend};
pub use backend::select::{select, select_observed, BackendChoice};
pub use error::{
    one_line, Arg, ConfigError, Error, IntegrityError, Part, Plain, SimError, Text, Words,
};
pub use model::config::Config;
pub use model::indices::{Indices, INDEX_NAMES, INDEX_UNITS};
pub use model::keys::{key_kind, resembled_key, unknown_key_message, KeyKind, KEYS};
pub use model::params::{Params, Profile, SimSettings, StepSettings, Value};
pub use model::stability::{auto_batch_warning, batch_warning};
pub use observe::{Collect, RunObserver, Silent, Warning, WarningKind};
pub use report::trace::{
    header as trace_header, record_many, row as trace_row, Recorder, Recording, Trace,
    WIDTH as TRACE_WIDTH,
};
pub use run::{run_in_memory, run_job, run_job_with, RunOptions, Summary};
#[cfg(feature = "serve")]
pub use serve::{serve as serve_folder, Memory as ServeMemory, Options as ServeOptions};
pub use store::columnar::Format;
pub use store::finished::open_finished;
pub use store::results::RowReader;
pub use store::sizing::brisk_chunk;
pub use sweep::estimate::{estimate, Estimate};
pub use sweep::expand::{human_bytes, memory_limit};
pub use sweep::job::{Job, JobOptions};
pub use sweep::points_csv::PointsCsv;
pub use sweep::refine::{describe_one, refine_one, Accuracy, Evidence, RefineSettings, Refined};
pub use sweep::step_check::{percent, sample_range, DEFAULT_SAMPLES};
