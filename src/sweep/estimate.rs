//! Run-time estimates for large sweeps: a short calibration run on the chosen
//! backend, and the confirmation asked for above a size threshold.

use std::time::Instant;

use crate::backend::batch::{Backend, Batch};
use crate::error::SimError;
use crate::model::params::SimSettings;

/// Sweeps above this many instance-steps state their estimated time and ask
/// for confirmation (`--yes` when not interactive).
pub const CONFIRM_INSTANCE_STEPS: u64 = 20_000_000_000;

/// Instance-steps per second of `backend` on the first instances of `batch`
/// (at most 1024 of them, for about 200 steps, untimed warm-up first).
pub fn calibrate(backend: &dyn Backend, batch: &Batch) -> Result<f64, SimError> {
    let n = batch.instances.len().clamp(1, 1024);
    let probe_steps = 200u64;
    let instances = batch.instances[..n.min(batch.instances.len())].to_vec();
    let period = instances
        .iter()
        .map(|p| p.cycle_time())
        .fold(f64::INFINITY, f64::min);
    let sim = SimSettings {
        dt: batch.sim.dt,
        warmup_cycles: 0.0,
        eval_cycles: probe_steps as f64 * batch.sim.dt / period,
    };
    let probe = Batch::new(sim, instances);
    backend.run(
        &Batch::new(probe.sim.clone(), probe.instances[..1].to_vec()),
        &|_| {},
    )?;
    let t = Instant::now();
    backend.run(&probe, &|_| {})?;
    let wall = t.elapsed().as_secs_f64().max(1e-6);
    Ok(probe.instance_steps() as f64 / wall)
}

/// Human-readable seconds.
pub fn human_duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_measures_a_positive_rate() {
        let batch = crate::backend::bench::paper_batch(3, 10_000, 1e-4);
        let rate = calibrate(&crate::backend::reference::ReferenceBackend::new(), &batch).unwrap();
        assert!(rate.is_finite() && rate > 1e3, "{rate}");
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(human_duration(42.0), "42 s");
        assert_eq!(human_duration(600.0), "10 min");
        assert_eq!(human_duration(36000.0), "10.0 h");
    }
}
