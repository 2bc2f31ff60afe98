//! Unit tests of `refine`: the acceptance rule on constructed histories,
//! the levels, and a refined batch row for row the same as its instances
//! refined alone.

use super::*;
use crate::backend::cpu::CpuBackend;
use crate::catalogue::parity_set;
use crate::model::indices::{Indices, N_INDICES};

fn settings() -> RefineSettings {
    RefineSettings {
        dt_max: 1e-4,
        dt_min: 1.5e-6,
        rtol: 0.01,
        noise_floor: 0.001,
    }
}

/// An ok result whose every index is `v`, but index `k` is `vk`.
fn ok(v: f64, k: usize, vk: f64) -> InstanceResult {
    let mut a = [v; N_INDICES];
    a[k] = vk;
    InstanceResult::ok(Indices::from_array(a), 0.1)
}

#[test]
fn levels_are_halvings_of_dt_max_down_to_dt_min() {
    let mut s = settings();
    assert_eq!(s.last_level(), 6);
    assert_eq!(s.dt(6), 1.5625e-6);
    s.dt_min = 1e-5;
    assert_eq!(s.steps(), vec![1e-4, 5e-5, 2.5e-5, 1.25e-5]);
    s.dt_min = 2e-4;
    assert_eq!(s.steps(), vec![1e-4]);
}

#[test]
fn first_order_convergence_within_rtol_is_accepted_with_its_estimate() {
    let s = settings();
    // error 4 %, 2 %, 1 % of 1: the last differences 2 % and 1 % … too big
    let h = [ok(1.0, 0, 1.04), ok(1.0, 0, 1.02), ok(1.0, 0, 1.01)];
    assert_eq!(decide(&h, false, &s), None);
    // 1.6 %, 0.8 %, 0.4 %: both differences within 1 %, shrinking by half
    let h = [ok(1.0, 3, 1.016), ok(1.0, 3, 1.008), ok(1.0, 3, 1.004)];
    let ev = decide(&h, false, &s).expect("accepted");
    assert_eq!(ev.accuracy, Accuracy::WithinRtol);
    assert_eq!(ev.err_index, Some(3));
    approx::assert_relative_eq!(ev.err_est.unwrap(), 0.004 / 1.004, max_relative = 1e-9);
}

#[test]
fn two_steps_agreeing_by_coincidence_are_not_enough() {
    let s = settings();
    // a spike: 10 % off at Δ, then two values that agree to 0.1 %
    let h = [ok(1.0, 3, 1.1), ok(1.0, 3, 1.001), ok(1.0, 3, 1.0)];
    assert_eq!(decide(&h, false, &s), None);
    // nor do differences that agree within rtol but grow
    let h = [ok(1.0, 3, 1.0), ok(1.0, 3, 1.004), ok(1.0, 3, 1.0)];
    assert_eq!(decide(&h, false, &s), None);
    let ev = decide(&h, true, &s).expect("at dt_min");
    assert_eq!(ev.accuracy, Accuracy::NonConvergent);
    assert_eq!(ev.non_convergent_names(), vec!["tau_p"]);
}

#[test]
fn the_last_index_can_be_the_non_convergent_one() {
    // the highest position of the set, alone and beside the lowest
    let s = settings();
    let last = N_INDICES - 1;
    let h = [ok(1.0, last, 1.0), ok(1.0, last, 1.004), ok(1.0, last, 1.0)];
    let ev = decide(&h, true, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::NonConvergent);
    assert_eq!(ev.non_convergent.iter().collect::<Vec<_>>(), vec![last]);
    assert_eq!(ev.non_convergent_names(), vec!["eps_yF"]);
    let mut a = [1.0; N_INDICES];
    let hist = [1.0, 1.004, 1.0].map(|v| {
        a[0] = v;
        a[last] = v;
        InstanceResult::ok(Indices::from_array(a), 0.1)
    });
    let ev = decide(&hist, true, &s).unwrap();
    assert_eq!(ev.non_convergent_names(), vec!["E_av", "eps_yF"]);
}

#[test]
fn a_status_that_changes_is_never_within_rtol() {
    let s = settings();
    let f = InstanceResult::fallen(0.3, -0.01);
    for h in [
        vec![ok(1.0, 0, 1.0), f, ok(1.0, 0, 1.0)],
        vec![f, f, ok(1.0, 0, 1.0)],
        vec![ok(1.0, 0, 1.0), ok(1.0, 0, 1.0), f],
    ] {
        assert_eq!(decide(&h, false, &s), None);
        let ev = decide(&h, true, &s).unwrap();
        assert_eq!(ev.accuracy, Accuracy::Unconverged);
        assert!(ev.status_changed);
    }
    // the same stopped status at three steps holds
    let ev = decide(&[f, f, f], false, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::WithinRtol);
    assert_eq!(ev.err_est, None);
}

#[test]
fn fewer_than_three_steps_at_dt_min_are_unconverged() {
    let s = settings();
    let h = [ok(1.0, 0, 1.0), ok(1.0, 0, 1.0)];
    assert_eq!(decide(&h, false, &s), None);
    assert_eq!(
        decide(&h, true, &s).unwrap().accuracy,
        Accuracy::Unconverged
    );
}

#[test]
fn estimates_above_rtol_that_shrink_are_unconverged_at_dt_min() {
    let s = settings();
    let h = [ok(1.0, 5, 1.12), ok(1.0, 5, 1.06), ok(1.0, 5, 1.03)];
    let ev = decide(&h, true, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::Unconverged);
    assert!(ev.non_convergent.is_empty());
    assert!(ev.err_est.unwrap() > 0.02);
}

#[test]
fn a_refined_batch_gives_each_instance_the_rows_it_gets_alone() {
    let b = CpuBackend::new(2).unwrap();
    let ps = parity_set(5, 3);
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.25,
        eval_cycles: 0.25,
    };
    let s = RefineSettings {
        dt_max: 4e-4,
        dt_min: 2.5e-5,
        rtol: 0.01,
        noise_floor: 0.001,
    };
    let (all, levels) = run(
        &b,
        &Batch::new(sim.clone(), ps.clone()),
        &s,
        RunContext::new(&|_| {}),
        &|_| {},
    )
    .unwrap();
    assert_eq!(all.len(), 5);
    assert!(!levels.is_empty());
    for (i, p) in ps.iter().enumerate() {
        let alone = refine_one(&b, p, &sim, &s, None).unwrap();
        assert_eq!(alone, all[i], "instance {i}");
        assert!(alone.evidence.is_some());
    }
}
