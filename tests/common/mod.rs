//! Shared test support: the catalogue of reference problems (the parity set),
//! the parity tolerances (named here, once), and the comparison used by the
//! conformance suite of every backend.
#![allow(dead_code)]

use hexsweep::batch::{Batch, InstanceResult, Status, INDEX_NAMES};
use hexsweep::config::Params;

/// Relative tolerance of every index but tau_p, f32 backends against the f64
/// reference.
pub const PARITY_REL_TOL: f64 = 2e-3;
/// Relative tolerance of tau_p (a maximum over impacts, sensitive to the
/// exact step at which a foot lands), f32 backends.
pub const TAU_P_REL_TOL: f64 = 5e-2;
/// Relative tolerance of every index for f64 backends.
pub const F64_REL_TOL: f64 = 1e-9;

pub use hexsweep::catalogue::{fine_batch, fine_sim, parity_batch, parity_set, parity_sim};

/// The reference results of a batch (instances in parallel).
pub fn reference_results(batch: &Batch) -> Vec<InstanceResult> {
    use hexsweep::Backend;
    hexsweep::reference::ReferenceBackend
        .run(batch, &|_| {})
        .expect("reference backend")
}

/// Worst relative error per index over the `ok` instances.
pub fn worst_relative_errors(got: &[InstanceResult], want: &[InstanceResult]) -> [f64; 8] {
    let mut worst = [0.0f64; 8];
    for (g, w) in got.iter().zip(want) {
        if let (Some(gi), Some(wi)) = (g.indices, w.indices) {
            for (k, (a, b)) in gi.to_array().iter().zip(wi.to_array()).enumerate() {
                let rel = (a - b).abs() / b.abs().max(1e-300);
                worst[k] = worst[k].max(if rel.is_nan() { f64::INFINITY } else { rel });
            }
        }
    }
    worst
}

/// Asserts that statuses agree and every index of every `ok` instance is
/// within `tol` relative (tau_p within `tol_tau_p`), printing the worst
/// relative error per index.
pub fn assert_parity(
    label: &str,
    got: &[InstanceResult],
    want: &[InstanceResult],
    tol: f64,
    tol_tau_p: f64,
) {
    assert_eq!(got.len(), want.len(), "{label}: result count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.status, w.status, "{label}: status of instance {i}");
        if g.status == Status::Diverged {
            assert!(
                g.indices.is_none(),
                "{label}: diverged instance {i} has indices"
            );
        }
    }
    let worst = worst_relative_errors(got, want);
    let line: Vec<String> = INDEX_NAMES
        .iter()
        .zip(worst)
        .map(|(n, e)| format!("{n}={e:.2e}"))
        .collect();
    println!(
        "{label}: worst relative error per index: {}",
        line.join(" ")
    );
    for (k, name) in INDEX_NAMES.iter().enumerate() {
        let t = if *name == "tau_p" { tol_tau_p } else { tol };
        assert!(
            worst[k] <= t,
            "{label}: {name} relative error {:.3e} > {t:.1e}",
            worst[k]
        );
    }
}

/// Whether a test that needs a GPU adapter should fail (CI=true) or skip.
pub fn require_adapter_or_skip(why: &str) -> bool {
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI=true and no GPU adapter: {why}");
    }
    eprintln!("skipping: no GPU adapter ({why})");
    false
}

/// Six stable instances of the parity set.
pub fn stable_instances() -> Vec<Params> {
    parity_set(6, 11)
}

/// The stable instances with two unstable ones inserted (returned indices):
/// one collapses (kf_low = 0: a hip falls below the ground), one explodes (a
/// ground far too stiff for dt = 1e-4: the state becomes non-finite).
pub fn mixed_batch() -> (Batch, Vec<usize>) {
    let mut mixed = stable_instances();
    mixed.insert(
        1,
        Params {
            kf_low: 0.0,
            ..Params::default()
        },
    );
    mixed.insert(
        5,
        Params {
            ground_ky: 1e10,
            ground_by: 1e8,
            ..Params::default()
        },
    );
    (Batch::new(parity_sim(), mixed), vec![1, 5])
}

/// The unstable instances are `diverged` (no indices, a divergence time close
/// to the reference's) and the others' results are exactly those of the
/// stable instances run alone.
pub fn assert_divergence_isolated(
    together: &[InstanceResult],
    alone: &[InstanceResult],
    reference: &[InstanceResult],
    unstable: &[usize],
) {
    for &i in unstable {
        assert_eq!(
            reference[i].status,
            Status::Diverged,
            "reference instance {i}"
        );
        assert_eq!(
            together[i].status,
            Status::Diverged,
            "instance {i}: {:?}",
            together[i]
        );
        assert!(together[i].indices.is_none());
        let (t, t_ref) = (
            together[i].diverged_at.unwrap(),
            reference[i].diverged_at.unwrap(),
        );
        assert!(
            t > 0.0 && (t - t_ref).abs() <= 0.05 * t_ref + 1e-3,
            "instance {i} diverged at {t} s, the reference at {t_ref} s"
        );
    }
    let others: Vec<InstanceResult> = together
        .iter()
        .enumerate()
        .filter(|(i, _)| !unstable.contains(i))
        .map(|(_, r)| *r)
        .collect();
    assert_eq!(
        others, alone,
        "the stable instances' results must not change"
    );
}
