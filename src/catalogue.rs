//! The catalogue of reference problems, shared by tests and benchmarks: the
//! paper's robot, and the parity set drawn across the ranges of the paper's
//! study.

use rand::{Rng, SeedableRng};

use crate::batch::Batch;
use crate::config::{Params, Profile, SimSettings};

/// `n` parameter sets drawn uniformly across the ranges of the paper's study
/// (kp 1000–4000, kd 20–100, kf_low 0.2–0.95, kf_high 0.5–1, foot_threshold
/// 0–0.03, both profiles alternately, foot_clearance 0.05–0.15, duty_factor
/// 0.5–0.62, velocity 0.8–1.2), reproducible from `seed`.
pub fn parity_set(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| Params {
            kp: rng.random_range(1000.0..4000.0),
            kd: rng.random_range(20.0..100.0),
            kf_low: rng.random_range(0.2..0.95),
            kf_high: rng.random_range(0.5..1.0),
            foot_threshold: rng.random_range(0.0..0.03),
            profile: if i % 2 == 0 {
                Profile::Cycloid
            } else {
                Profile::Sinusoid
            },
            foot_clearance: rng.random_range(0.05..0.15),
            duty_factor: rng.random_range(0.5..0.62),
            velocity: rng.random_range(0.8..1.2),
            ..Params::default()
        })
        .collect()
}

/// dt = 1e-4, half a cycle of warm-up and one of evaluation.
pub fn parity_sim() -> SimSettings {
    SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 1.0,
    }
}

/// dt = 1e-5 over one cycle (half warm-up, half evaluation).
pub fn fine_sim() -> SimSettings {
    SimSettings {
        dt: 1e-5,
        warmup_cycles: 0.5,
        eval_cycles: 0.5,
    }
}

/// The parity batch: 64 instances at dt = 1e-4.
pub fn parity_batch() -> Batch {
    Batch::new(parity_sim(), parity_set(64, 20261213))
}

/// A few instances at dt = 1e-5.
pub fn fine_batch() -> Batch {
    Batch::new(fine_sim(), parity_set(4, 7))
}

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

    #[test]
    fn parity_set_is_reproducible_and_valid() {
        let a = parity_set(16, 3);
        assert_eq!(a, parity_set(16, 3));
        Batch::new(parity_sim(), a).validate("catalogue").unwrap();
    }
}
