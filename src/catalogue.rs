//! The catalogue of reference problems, shared by tests and examples: the
//! parity set drawn across the ranges of the paper's study, its
//! perturbations, and the collapse edge. It sits above `backend` (its problems are `Batch`es);
//! the throughput benchmark's problem, the paper's robot, is the backend's
//! own (`backend::bench::paper_batch`).

use rand::{Rng, SeedableRng};

use crate::backend::batch::Batch;
use crate::model::params::{Params, Profile, SimSettings};

/// `n` parameter sets drawn uniformly across the ranges of the paper's study
/// (kp 1000–4000, kd 20–100, kf_low 0.2–0.95, kf_high 0.5–1, foot_threshold
/// 0–0.03, both profiles alternately, foot_clearance 0.05–0.15, duty_factor
/// 0.5–0.62, velocity 0.8–1.2), reproducible from `seed`. Every value is
/// representable in f32, so that f32 engines are handed exactly the problem
/// the f64 reference solves.
pub fn parity_set(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut round = |lo: f64, hi: f64| rng.random_range(lo..hi) as f32 as f64;
    (0..n)
        .map(|i| Params {
            kp: round(1000.0, 4000.0),
            kd: round(20.0, 100.0),
            kf_low: round(0.2, 0.95),
            kf_high: round(0.5, 1.0),
            foot_threshold: round(0.0, 0.03),
            profile: if i % 2 == 0 {
                Profile::Cycloid
            } else {
                Profile::Sinusoid
            },
            foot_clearance: round(0.05, 0.15),
            duty_factor: round(0.5, 0.62),
            velocity: round(0.8, 1.2),
            ..Params::default()
        })
        .collect()
}

/// The collapse edge (the honesty test of `tests/suite/refinement.rs` and
/// `examples/event_location.rs`): Kf_low across 0.06 … 0.30 at Kf_high 0.3,
/// 0.6 and 0.9, y_F0 = 0.01, dt = 1e-4 (the top of the step ladder), one
/// cycle of warm-up and one of evaluation.
pub fn collapse_edge() -> (Vec<Params>, SimSettings) {
    let mut ps = Vec::new();
    for &kf_high in &[0.3, 0.6, 0.9] {
        for i in 0..16 {
            ps.push(Params {
                kf_low: 0.06 + 0.016 * i as f64,
                kf_high,
                foot_threshold: 0.01,
                ..Params::default()
            });
        }
    }
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    };
    (ps, sim)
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
pub(crate) fn fine_sim() -> SimSettings {
    SimSettings {
        dt: 1e-5,
        warmup_cycles: 0.5,
        eval_cycles: 0.5,
    }
}

/// The seed of the parity set at dt = 1e-4.
pub(crate) const PARITY_SEED: u64 = 20261213;
/// The seed of the few instances at dt = 1e-5.
pub(crate) const FINE_SEED: u64 = 7;

/// `n` instances of the parity set at dt = 1e-4 (unscreened; the conformance
/// suite screens them for conditioning, see tests/common).
pub fn parity_batch(n: usize) -> Batch {
    Batch::new(parity_sim(), parity_set(n, PARITY_SEED))
}

/// `n` instances at dt = 1e-5.
pub fn fine_batch(n: usize) -> Batch {
    Batch::new(fine_sim(), parity_set(n, FINE_SEED))
}

/// The batch with every numeric parameter of every instance scaled by
/// (1 + eps·u), u uniform in [−1, 1] from `seed`: a probe of how strongly the
/// results depend on the last digits of the inputs.
pub fn perturbed(batch: &Batch, eps: f64, seed: u64) -> Batch {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut b = batch.clone();
    for p in &mut b.instances {
        for key in crate::model::keys::KEYS {
            if let Some(v) = p.number_mut(key.name) {
                *v *= 1.0 + eps * rng.random_range(-1.0..1.0);
            }
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parity_set_is_reproducible_and_valid() {
        let a = parity_set(16, 3);
        assert_eq!(a, parity_set(16, 3));
        Batch::new(parity_sim(), a.clone())
            .validate("catalogue")
            .unwrap();
        assert!(a
            .iter()
            .all(|p| p.kp as f32 as f64 == p.kp && p.velocity as f32 as f64 == p.velocity));
    }
}
