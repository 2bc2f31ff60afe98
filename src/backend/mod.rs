//! The engines. `batch` holds the `Backend` trait every engine implements
//! and what flows through it (a `Batch` in, one `InstanceResult` per
//! instance out); `options` shapes an engine and `select` picks one by name.
//!
//! - `reference`: the f64 reference, one instance at a time, nalgebra;
//! - `cpu`: the batched CPU engine (f64 or f32 lanes, every core);
//! - `gpu`: the wgpu/WGSL engine (f32, state resident on the device);
//! - `bench`: throughput measurement shared by `hexsweep bench` and the
//!   criterion benches.

pub mod batch;
pub mod bench;
pub mod cpu;
pub mod gpu;
pub mod options;
pub mod reference;
pub mod select;
#[cfg(test)]
mod twin_check;
