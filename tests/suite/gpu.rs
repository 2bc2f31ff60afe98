//! GPU-engine tests beyond the conformance suite: the compensated sum as the
//! driver compiles it, splitting into sub-batches, divergence, f64 refusal.
//! They skip (printing why) without an adapter, and fail under CI=true.

use crate::common;

use common::*;
use hexsweep::backend::batch::{Backend, Batch, Status};
use hexsweep::backend::gpu::{list_adapters, GpuBackend, GpuOptions};
use hexsweep::backend::options::{BackendOptions, Precision};
use hexsweep::model::params::{Params, SimSettings};

fn gpu(precision: Precision, options: GpuOptions) -> Option<GpuBackend> {
    let opts = BackendOptions {
        precision,
        ..Default::default()
    };
    match GpuBackend::with_options(&opts, options, false) {
        Ok(b) => Some(b),
        Err(e) => {
            require_adapter_or_skip(&e.to_string());
            None
        }
    }
}

fn short_sim() -> SimSettings {
    SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.05,
        eval_cycles: 0.1,
    }
}

#[test]
fn compensated_sum_is_not_folded_away_by_the_driver() {
    for precision in [Precision::F32, Precision::F64] {
        let Some(b) = gpu(precision, GpuOptions::default()) else {
            return;
        };
        let (hi, lo) = b.probe_compensated_sum(10_000).expect("probe");
        let exact = 1.0 + 10_000.0 * (1e-8f32 as f64);
        let exact = if precision == Precision::F64 {
            1.0 + 10_000.0 * 1e-8
        } else {
            exact
        };
        let got = hi + lo;
        println!("{precision:?}: 1 + 1e4·1e-8 = {got:.12} (hi {hi}, lo {lo:e})");
        // a naive f32 sum stays at exactly 1.0; compensated, it is exact to
        // about 1e-12
        assert!(
            (got - exact).abs() < 1e-11,
            "{precision:?}: compensated sum gave {got}, expected {exact}: \
             the driver folded the compensation away"
        );
    }
}

#[test]
fn split_batch_matches_unsplit_batch() {
    let Some(whole) = gpu(Precision::F32, GpuOptions::default()) else {
        return;
    };
    let bytes = std::mem::size_of::<hexsweep::backend::gpu::layout::GpuState<f32>>() as u64;
    let Some(split) = gpu(
        Precision::F32,
        GpuOptions {
            max_binding_size: Some(3 * bytes),
            work_per_dispatch: 640,
            ..Default::default()
        },
    ) else {
        return;
    };
    assert_eq!(split.max_sub_batch::<f32>(), 3);
    let batch = Batch::new(short_sim(), parity_set(10, 99));
    let a = whole.run(&batch, &|_| {}).expect("whole");
    let b = split.run(&batch, &|_| {}).expect("split");
    assert_eq!(a, b, "sub-batches (3 instances each) differ from one batch");
    // and each instance alone gives the same
    for (i, p) in batch.instances.iter().enumerate().step_by(4) {
        let one = Batch::new(short_sim(), vec![p.clone()]);
        let r = whole.run(&one, &|_| {}).expect("single");
        assert_eq!(r[0], a[i], "instance {i} alone");
    }
    // against the reference, each instance within its own conditioning
    // (with event location a tau_p spike of this short run comes and goes
    // with the f32 cuts)
    let case = ParityCase::probed(batch.clone());
    assert_within_conditioning(
        "split batch",
        &b,
        &case,
        PARITY_REL_TOL,
        TAU_P_REL_TOL,
        F32_CONDITIONING_FACTOR,
    );
}

#[test]
fn progress_counts_every_instance_step() {
    let Some(b) = gpu(
        Precision::F32,
        GpuOptions {
            work_per_dispatch: 64 * 100,
            ..Default::default()
        },
    ) else {
        return;
    };
    let batch = Batch::new(short_sim(), parity_set(5, 5));
    let total = std::sync::atomic::AtomicU64::new(0);
    b.run(&batch, &|n| {
        total.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
    })
    .expect("run");
    assert_eq!(total.into_inner(), batch.instance_steps());
}

#[test]
fn collapsing_robot_diverges_like_the_reference() {
    let Some(b) = gpu(Precision::F64, GpuOptions::default()) else {
        return;
    };
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 0.5,
    };
    let p = Params {
        kf_low: 0.01,
        kf_high: 0.01,
        ..Params::default()
    };
    let batch = Batch::new(sim, vec![p, Params::default()]);
    let got = b.run(&batch, &|_| {}).expect("run");
    let want = reference_results(&batch);
    assert_eq!(got[1].status, Status::Ok);
    assert_eq!(got[0].status, want[0].status);
    assert_ne!(want[0].status, Status::Ok);
    assert!(got[0].indices.is_none());
    let (g, w) = (got[0].stopped_at.unwrap(), want[0].stopped_at.unwrap());
    assert!((g - w).abs() < 1e-6, "stopped at {g} vs {w}");
}

#[test]
fn f64_is_refused_clearly_where_the_adapter_lacks_it() {
    let adapters = list_adapters();
    if adapters.is_empty() {
        require_adapter_or_skip("no adapter at all");
        return;
    }
    let Some(a) = adapters.iter().find(|a| !a.shader_f64) else {
        eprintln!("skipping: every adapter offers SHADER_F64");
        return;
    };
    let opts = BackendOptions {
        precision: Precision::F64,
        adapter: Some(a.index),
        ..Default::default()
    };
    let err = GpuBackend::new(&opts).err().expect("f64 must be refused");
    assert!(err.to_string().contains("SHADER_F64"), "{err}");
}

#[test]
fn describe_names_adapter_backend_and_precision() {
    let Some(b) = gpu(Precision::F32, GpuOptions::default()) else {
        return;
    };
    let d = b.describe();
    let info = b.adapter_info();
    assert!(d.contains(&info.name) && d.contains("f32"), "{d}");
    assert!(d.contains(&format!("{:?}", info.backend)), "{d}");
}

#[test]
fn many_dispatches_share_one_wait() {
    // 10 steps per dispatch for 64 instances: a batch of a few hundred
    // short dispatches, which the host must encode many to a submit
    let Some(b) = gpu(
        Precision::F32,
        GpuOptions {
            work_per_dispatch: 64 * 10,
            ..Default::default()
        },
    ) else {
        return;
    };
    let batch = Batch::new(short_sim(), parity_set(64, 13));
    let longest = (0..batch.instances.len())
        .map(|i| batch.windows(i).total())
        .max()
        .unwrap();
    let (w0, d0) = (b.waits(), b.dispatches());
    let got = b.run(&batch, &|_| {}).expect("run");
    let (waits, dispatches) = (b.waits() - w0, b.dispatches() - d0);
    println!("{longest} steps: {dispatches} dispatches, {waits} blocking waits");
    assert_eq!(dispatches, longest.div_ceil(10));
    assert!(dispatches >= 40, "{dispatches} dispatches");
    assert!(
        waits * 4 <= dispatches,
        "{waits} waits for {dispatches} dispatches: the submits did not grow"
    );
    // the same results as one instance-chunk per submit would give
    let want = reference_results(&batch);
    assert_parity(
        "many dispatches per submit",
        &got,
        &want,
        PARITY_REL_TOL,
        TAU_P_REL_TOL,
    );
    let again = b.run(&batch, &|_| {}).expect("rerun");
    assert_eq!(got, again, "reused buffers changed a result");
}

#[test]
fn stop_flag_ends_a_run_at_a_wait() {
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let Some(b) = gpu(
        Precision::F32,
        GpuOptions {
            // one step per dispatch: more dispatches than one submit holds
            work_per_dispatch: 64,
            ..Default::default()
        },
    ) else {
        return;
    };
    flag.store(true, std::sync::atomic::Ordering::Relaxed);
    let batch = Batch::new(short_sim(), parity_set(8, 3));
    let ctx = hexsweep::backend::batch::RunContext::new(&|_| {}).stopping_on(Some(&*flag));
    let err = b
        .run_in(&batch, ctx)
        .expect_err("a set stop flag ends the run");
    assert!(err.to_string().contains("stopped"), "{err}");
}
