//! The batched CPU backend (scaffold: filled in by the CPU-backend issue).

use crate::batch::{Backend, Batch, InstanceResult, Progress};
use crate::error::SimError;

pub struct CpuBackend {
    threads: usize,
}

impl CpuBackend {
    pub fn new(threads: usize) -> Result<Self, SimError> {
        Ok(CpuBackend { threads })
    }
}

impl Backend for CpuBackend {
    fn describe(&self) -> String {
        format!("cpu ({} threads)", self.threads)
    }
    fn run(&self, _batch: &Batch, _progress: Progress) -> Result<Vec<InstanceResult>, SimError> {
        Err(SimError::Unavailable(
            "the CPU backend is not built yet".into(),
        ))
    }
}
