//! Run-time estimates for large sweeps: a short calibration run on the chosen
//! backend, and the confirmation asked for above a size threshold.

use std::time::Instant;

use crate::backend::batch::{Backend, Batch};
use crate::error::SimError;
use crate::model::params::SimSettings;
use crate::sweep::job::Job;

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

/// What a run of a job would take, before it runs: its work (a refined
/// run's least and most), and the time at the engine's rate measured on
/// the job's own first instances (`calibrate`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The instances (rows) the run computes.
    pub instances: usize,
    /// The least instance-steps it takes (a fixed step: exactly these).
    pub instance_steps_least: u64,
    /// The most it can take: a refined run's every level down to
    /// `sim.dt_min`, the sampled step check of a fixed step included.
    pub instance_steps_most: u64,
    /// The engine's instance-steps per second, measured now.
    pub instance_steps_per_s: f64,
    /// Seconds at that rate for the least and the most work.
    pub seconds_least: f64,
    /// See `seconds_least`.
    pub seconds_most: f64,
    /// The engine (`Backend::describe`).
    pub engine: String,
}

/// The estimate of running `job`'s rows `ids` on `backend` with a sampled
/// step check of `step_samples` points (0: none; a refined run has none).
/// Takes the calibration's time (a fraction of a second), computes none
/// of the run.
pub fn estimate(
    job: &Job,
    backend: &dyn Backend,
    ids: std::ops::Range<usize>,
    step_samples: usize,
) -> Result<Estimate, SimError> {
    let ex = &job.expanded;
    let steps = ex.steps(ids.clone(), &ex.sim);
    // the sampled step check of a fixed step, as the run chooses it
    let samples = crate::sweep::checks::Samples::choose(job, ids.clone(), step_samples, 0);
    let check = match job.policy().as_dyn().judged_by() {
        Some(_) => 0,
        None => crate::sweep::checks::step_check_work(&samples, ex, &ex.sim),
    };
    let least = job.work_least(steps);
    let most = job.work_bound(steps).saturating_add(check);
    let probe = ex.batch(ids.start..ids.end.min(ids.start + 1024), &ex.sim);
    let rate = match probe.instances.is_empty() {
        true => f64::NAN,
        false => calibrate(backend, &probe)?,
    };
    Ok(Estimate {
        instances: ids.len(),
        instance_steps_least: least,
        instance_steps_most: most,
        instance_steps_per_s: rate,
        seconds_least: least as f64 / rate,
        seconds_most: most as f64 / rate,
        engine: backend.describe(),
    })
}

impl Estimate {
    /// One line: `3 instances, 21 to 93 instance-steps: about 1 s to 4 s
    /// on cpu (... measured 2.1e7 instance-steps/s)`.
    pub fn line(&self) -> String {
        let (work, time) = match self.instance_steps_least == self.instance_steps_most {
            true => (
                format!("{:.3e} instance-steps", self.instance_steps_most as f64),
                format!("about {}", human_duration(self.seconds_most)),
            ),
            false => (
                format!(
                    "{:.3e} to {:.3e} instance-steps",
                    self.instance_steps_least as f64, self.instance_steps_most as f64
                ),
                format!(
                    "about {} to {}",
                    human_duration(self.seconds_least),
                    human_duration(self.seconds_most)
                ),
            ),
        };
        format!(
            "{} instances, {work}: {time} on {} ({:.2e} instance-steps/s measured)",
            self.instances, self.engine, self.instance_steps_per_s
        )
    }
}

/// Human-readable seconds.
pub fn human_duration(s: f64) -> String {
    if s < 1.0 {
        format!("{s:.2} s")
    } else if s < 120.0 {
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
    fn an_estimate_bounds_the_work_a_run_takes() {
        let cfg = crate::model::config::Config::from_toml_str(
            "[sim]\ndt = 1e-4\nwarmup_cycles = 0.25\neval_cycles = 0.25\n[sweep.axes]\n\"control.kf_low\" = [0.3, 0.45, 0.6]\n",
            "t.toml",
        )
        .unwrap();
        let job = Job::new(cfg, "t.toml", &Default::default()).unwrap();
        let b = crate::backend::reference::ReferenceBackend::new();
        let e = estimate(&job, &b, 0..3, 32).unwrap();
        let steps = job.expanded.stats.instance_steps;
        assert_eq!(e.instances, 3);
        assert_eq!(e.instance_steps_least, steps);
        // the step check reruns every row (3 of at most 32) at dt/2 and dt/4
        assert_eq!(e.instance_steps_most, 7 * steps);
        assert!(e.instance_steps_per_s > 1e3 && e.seconds_most > e.seconds_least);
        assert!(e.line().starts_with("3 instances, "), "{}", e.line());
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(human_duration(42.0), "42 s");
        assert_eq!(human_duration(600.0), "10 min");
        assert_eq!(human_duration(36000.0), "10.0 h");
    }
}
