//! The CPU backend beyond the conformance suite: lanes are independent
//! (a diverged lane, padding lanes and neighbours with other windows change
//! no other instance's result, bit for bit), every instruction set and
//! thread count agrees, and progress counts the instance-steps.

use crate::common;

use std::sync::atomic::{AtomicU64, Ordering};

use common::*;
use hexsweep::backend::batch::{Backend, Batch, InstanceResult, Status};
use hexsweep::backend::cpu::{CpuBackend, Isa};
use hexsweep::model::params::Params;

/// 11 instances (not a multiple of the lane width) of different cycle
/// times, one of which collapses (kf_low = 0).
fn mixed_batch() -> Batch {
    let mut ps = parity_set(10, 99);
    ps.insert(
        4,
        Params {
            kf_low: 0.0,
            ..Params::default()
        },
    );
    Batch::new(parity_sim(), ps)
}

fn run(b: &dyn Backend, batch: &Batch) -> Vec<InstanceResult> {
    b.run(batch, &|_| {}).expect("backend run")
}

#[test]
fn diverged_and_padding_lanes_leave_the_others_unchanged() {
    let batch = mixed_batch();
    let cpu = CpuBackend::new(2).unwrap();
    let got = run(&cpu, &batch);
    let want = reference_results(&batch);
    assert_eq!(got[4].status, Status::Fallen);
    assert_eq!(got[4].status, want[4].status);
    assert!(got[4].indices.is_none());
    let (tg, tw) = (got[4].stopped_at.unwrap(), want[4].stopped_at.unwrap());
    assert!((tg - tw).abs() < 1e-2 * tw, "fell at {tg} vs {tw}");
    assert_parity("cpu mixed", &got, &want, PARITY_REL_TOL, TAU_P_REL_TOL);
    // each instance alone (one lane, seven padding lanes) gives the same bits
    for (i, p) in batch.instances.iter().enumerate() {
        let alone = run(&cpu, &Batch::new(batch.sim.clone(), vec![p.clone()]));
        assert_eq!(alone[0], got[i], "instance {i} alone");
    }
}

#[test]
fn thread_counts_agree_bit_for_bit() {
    let batch = Batch::new(parity_sim(), parity_set(24, 5));
    let one = run(&CpuBackend::new(1).unwrap(), &batch);
    let two = run(&CpuBackend::new(2).unwrap(), &batch);
    assert_eq!(one, two);
}

#[test]
fn every_available_instruction_set_matches_the_reference() {
    let batch = Batch::new(parity_sim(), parity_set(16, 11));
    let want = reference_results(&batch);
    for isa in [Isa::Portable, Isa::Avx2, Isa::Avx512] {
        if !isa.available() {
            eprintln!("skipping {}: not on this CPU", isa.as_str());
            continue;
        }
        let b = CpuBackend::with_isa(2, isa).unwrap();
        assert!(b.describe().contains(isa.as_str()), "{}", b.describe());
        let got = run(&b, &batch);
        assert_parity(&b.describe(), &got, &want, PARITY_REL_TOL, TAU_P_REL_TOL);
    }
}

#[test]
fn progress_counts_every_instance_step() {
    let batch = Batch::new(parity_sim(), parity_set(13, 3));
    let done = AtomicU64::new(0);
    let r = CpuBackend::new(2)
        .unwrap()
        .run(&batch, &|n| {
            done.fetch_add(n, Ordering::Relaxed);
        })
        .unwrap();
    assert!(r.iter().all(|r| r.status == Status::Ok));
    assert_eq!(done.load(Ordering::Relaxed), batch.instance_steps());
}

#[test]
fn zero_threads_means_all_cores_and_describe_names_them() {
    let b = CpuBackend::new(0).unwrap();
    let n = std::thread::available_parallelism().unwrap().get();
    assert_eq!(b.threads(), n);
    assert!(
        b.describe().starts_with(&format!("cpu ({n} thread")),
        "{}",
        b.describe()
    );
    assert!(run(&b, &Batch::new(parity_sim(), vec![])).is_empty());
}

#[test]
fn tripod_blocks_match_the_reference() {
    // β = ½ in every lane: the desired joints are shared by legs of equal
    // phase
    let mut ps = parity_set(16, 21);
    for p in &mut ps {
        p.duty_factor = 0.5;
    }
    let batch = Batch::new(parity_sim(), ps);
    let got = run(&CpuBackend::new(2).unwrap(), &batch);
    let want = reference_results(&batch);
    assert_parity("cpu tripod", &got, &want, PARITY_REL_TOL, TAU_P_REL_TOL);
}
