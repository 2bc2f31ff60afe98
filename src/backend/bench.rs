//! Throughput measurement: instance-steps per second of a backend on the
//! paper's robot, excluding start-up and shader compilation.

use std::time::Instant;

use serde::Serialize;

use crate::backend::batch::{Backend, Batch};
use crate::error::SimError;
use crate::model::params::{Params, SimSettings};

/// `n` copies of the paper's robot running exactly `steps` steps of
/// evaluation at `dt` (no warm-up): the throughput benchmark's problem.
pub fn paper_batch(n: usize, steps: u64, dt: f64) -> Batch {
    let p = Params::default();
    let sim = SimSettings {
        dt,
        warmup_cycles: 0.0,
        eval_cycles: steps as f64 * dt / p.cycle_time(),
    };
    Batch::new(sim, vec![p; n])
}

/// Instance counts measured by default.
pub const DEFAULT_INSTANCES: [usize; 5] = [1, 64, 1024, 16384, 131072];

/// One measurement.
#[derive(Clone, Debug, Serialize)]
pub struct Measurement {
    /// The label the caller gave the backend (such as `cpu` or `gpu`).
    pub backend: String,
    /// The backend's own description (`Backend::describe`): threads, instruction set or adapter.
    pub adapter: String,
    /// The paper robots in the batch.
    pub instances: usize,
    /// The steps each instance ran.
    pub steps: u64,
    /// Throughput: instances × steps over the best wall time.
    pub instance_steps_per_s: f64,
    /// The best wall time of the timed runs, s.
    pub wall_s: f64,
}

/// Times `backend` on `n` paper robots for `steps` steps at `dt`, after a
/// short untimed warm-up run of the same size (buffers allocated, pipelines
/// compiled, caches and thread pools warm). Returns the best of `repeats`
/// timed runs.
pub fn measure(
    backend: &dyn Backend,
    label: &str,
    n: usize,
    steps: u64,
    dt: f64,
    repeats: usize,
) -> Result<Measurement, SimError> {
    backend.run(&paper_batch(n, steps.min(16), dt), &|_| {})?;
    let batch = paper_batch(n, steps, dt);
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let r = backend.run(&batch, &|_| {})?;
        let wall = t.elapsed().as_secs_f64();
        debug_assert_eq!(r.len(), n);
        best = best.min(wall);
    }
    Ok(Measurement {
        backend: label.to_string(),
        adapter: backend.describe(),
        instances: n,
        steps,
        instance_steps_per_s: (n as u64 * steps) as f64 / best,
        wall_s: best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_batch_runs_exactly_the_steps_asked() {
        for steps in [1, 999, 2000, 123_457] {
            let b = paper_batch(3, steps, 1e-5);
            assert_eq!(b.windows(2).total(), steps);
        }
    }
}
