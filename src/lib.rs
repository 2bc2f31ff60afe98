//! hexsweep: batched simulation of planar hexapod robots under cascade
//! control (the model of `docs/MODEL.md`), on the GPU through wgpu and on every
//! CPU core, checked against an f64 reference.

pub mod batch;
pub mod config;
pub mod error;
pub mod model;
pub mod reference;

pub use batch::{Backend, Batch, Indices, InstanceResult, Status, INDEX_NAMES};
pub use config::{Config, Params, Profile, SimSettings, StepSettings};
pub use error::{ConfigError, IntegrityError, SimError};
pub mod animate;
pub mod backends;
pub mod bench;
pub mod catalogue;
pub mod cpu;
pub mod estimate;
pub mod figures;
pub mod gpu;
pub mod lock;
pub mod merge;
pub mod plot;
pub mod results;
pub mod runner;
pub mod shard;
pub mod stability;
pub mod step_check;
pub mod sweep;
pub mod sweep_run;
pub mod trace;
pub mod verify;
