//! The wgpu/WGSL engine (scaffold: filled in by the GPU-engine issue).

use crate::backends::BackendOptions;
use crate::batch::{Backend, Batch, InstanceResult, Progress};
use crate::error::SimError;

pub struct GpuBackend;

impl GpuBackend {
    pub fn new(_opts: &BackendOptions) -> Result<Self, SimError> {
        Err(SimError::Unavailable(
            "the GPU engine is not built yet".into(),
        ))
    }
    /// Like `new`, but refuses software adapters (for `--backend auto`).
    pub fn new_hardware(opts: &BackendOptions) -> Result<Self, SimError> {
        Self::new(opts)
    }
}

impl Backend for GpuBackend {
    fn describe(&self) -> String {
        "gpu".into()
    }
    fn run(&self, _batch: &Batch, _progress: Progress) -> Result<Vec<InstanceResult>, SimError> {
        Err(SimError::Unavailable(
            "the GPU engine is not built yet".into(),
        ))
    }
}
