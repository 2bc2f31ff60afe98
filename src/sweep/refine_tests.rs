//! Unit tests of `refine`: the acceptance rule on constructed histories,
//! the levels, and a refined batch row for row the same as its instances
//! refined alone.

use super::*;
use crate::backend::cpu::CpuBackend;
use crate::catalogue::parity_set;
use crate::model::indices::{EdgePeaks, Indices, N_INDICES, TAU_P};

fn settings() -> RefineSettings {
    RefineSettings {
        dt_max: 1e-4,
        dt_min: 1.5e-6,
        rtol: 0.01,
        noise_floor: 0.001,
        early_stop: true,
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
    assert_eq!(decide(&h, 1e-5, false, &s), None);
    // 1.6 %, 0.8 %, 0.4 %: both differences within 1 %, shrinking by half
    let h = [ok(1.0, 3, 1.016), ok(1.0, 3, 1.008), ok(1.0, 3, 1.004)];
    let ev = decide(&h, 1e-5, false, &s).expect("accepted");
    assert_eq!(ev.accuracy, Accuracy::WithinRtol);
    assert_eq!(ev.err_index, Some(3));
    approx::assert_relative_eq!(ev.err_est.unwrap(), 0.004 / 1.004, max_relative = 1e-9);
}

#[test]
fn two_steps_agreeing_by_coincidence_are_not_enough() {
    let s = settings();
    // a spike: 10 % off at Δ, then two values that agree to 0.1 %
    let h = [ok(1.0, 3, 1.1), ok(1.0, 3, 1.001), ok(1.0, 3, 1.0)];
    assert_eq!(decide(&h, 1e-5, false, &s), None);
    // nor do differences that agree within rtol but grow
    let h = [ok(1.0, 3, 1.0), ok(1.0, 3, 1.004), ok(1.0, 3, 1.0)];
    assert_eq!(decide(&h, 1e-5, false, &s), None);
    let ev = decide(&h, 1e-5, true, &s).expect("at dt_min");
    assert_eq!(ev.accuracy, Accuracy::Erratic);
    assert_eq!(ev.erratic_names(), vec!["tau_p"]);
}

#[test]
fn the_last_index_can_be_the_non_convergent_one() {
    // the highest position of the set, alone and beside the lowest
    let s = settings();
    let last = N_INDICES - 1;
    let h = [ok(1.0, last, 1.0), ok(1.0, last, 1.004), ok(1.0, last, 1.0)];
    let ev = decide(&h, 1e-5, true, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::Erratic);
    assert_eq!(ev.erratic().iter().collect::<Vec<_>>(), vec![last]);
    assert_eq!(ev.erratic_names(), vec!["eps_yF"]);
    let mut a = [1.0; N_INDICES];
    let hist = [1.0, 1.004, 1.0].map(|v| {
        a[0] = v;
        a[last] = v;
        InstanceResult::ok(Indices::from_array(a), 0.1)
    });
    let ev = decide(&hist, 1e-5, true, &s).unwrap();
    assert_eq!(ev.erratic_names(), vec!["E_av", "eps_yF"]);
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
        assert_eq!(decide(&h, 1e-5, false, &s), None);
        let ev = decide(&h, 1e-5, true, &s).unwrap();
        assert_eq!(ev.accuracy, Accuracy::NeedsFinerStep);
        assert!(ev.status_changed);
    }
    // the same stopped status at three steps holds
    let ev = decide(&[f, f, f], 1e-5, false, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::WithinRtol);
    assert_eq!(ev.err_est, None);
}

#[test]
fn fewer_than_three_steps_at_dt_min_are_unconverged() {
    let s = settings();
    let h = [ok(1.0, 0, 1.0), ok(1.0, 0, 1.0)];
    assert_eq!(decide(&h, 1e-5, false, &s), None);
    assert_eq!(
        decide(&h, 1e-5, true, &s).unwrap().accuracy,
        Accuracy::NeedsFinerStep
    );
}

#[test]
fn estimates_above_rtol_that_shrink_are_unconverged_at_dt_min() {
    let s = settings();
    let h = [ok(1.0, 5, 1.12), ok(1.0, 5, 1.06), ok(1.0, 5, 1.03)];
    let ev = decide(&h, 1e-5, true, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::NeedsFinerStep);
    assert!(ev.erratic().is_empty());
    assert_eq!(ev.indices[5].verdict, Accuracy::NeedsFinerStep);
    assert_eq!(ev.indices[0].verdict, Accuracy::WithinRtol);
    // 6 %, 3 %: halving; the triple (1.5 %, 0.75 %) is two halvings on,
    // (0.75 %, …) three: dt_min = 1e-5 / 8
    assert_eq!(ev.dt_needed, Some(1e-5 / 8.0));
    assert!(ev.err_est.unwrap() > 0.02);
}

#[test]
fn each_index_gets_its_own_verdict_and_estimate() {
    let s = settings();
    // E_av converges, tau_p comes and goes, eps_xF shrinks but is above rtol
    let row = |e: f64, t: f64, x: f64| {
        let mut a = [1.0; N_INDICES];
        (a[0], a[3], a[6]) = (e, t, x);
        InstanceResult::ok(Indices::from_array(a), 0.1)
    };
    let h = [
        row(1.016, 1.0, 1.12),
        row(1.008, 1.05, 1.06),
        row(1.004, 0.98, 1.03),
    ];
    let ev = decide(&h, 1e-5, true, &s).unwrap();
    assert_eq!(ev.accuracy, Accuracy::Erratic, "the worst of the indices");
    let v: Vec<Accuracy> = ev.indices.iter().map(|e| e.verdict).collect();
    assert_eq!(v[0], Accuracy::WithinRtol);
    assert_eq!(v[3], Accuracy::Erratic);
    assert_eq!(v[6], Accuracy::NeedsFinerStep);
    assert!(ev.index_within(0) && !ev.index_within(3) && !ev.index_within(6));
    approx::assert_relative_eq!(
        ev.indices[0].err.unwrap(),
        0.004 / 1.004,
        max_relative = 1e-9
    );
    // the erratic index's estimate is twice the spread of its last three
    // values
    approx::assert_relative_eq!(
        ev.indices[3].err.unwrap(),
        ERRATIC_BAR * 0.07 / 0.98,
        max_relative = 1e-9
    );
    approx::assert_relative_eq!(ev.indices[6].err.unwrap(), 0.03 / 1.03, max_relative = 1e-9);
    // the row's estimate is over the indices that are not erratic
    assert_eq!(ev.err_index, Some(6));
    assert_eq!(ev.erratic_names(), vec!["tau_p"]);
}

#[test]
fn a_row_erratic_at_two_comparisons_stops_early_and_one_that_shrinks_goes_on() {
    let s = settings();
    let spike = |v: f64| ok(1.0, 3, v);
    // erratic at the last comparison only (the one before shrank): refine further
    let once = [spike(1.2), spike(1.1), spike(1.05), spike(1.1)];
    assert_eq!(decide(&once, 1e-5, false, &s), None);
    assert_eq!(
        decide(&once, 1e-5, true, &s).unwrap().accuracy,
        Accuracy::Erratic
    );
    // erratic at the last two comparisons, every other index within: stop
    let h = [spike(1.0), spike(1.05), spike(0.98), spike(1.04)];
    let ev = decide(&h, 1e-5, false, &s).expect("stopped early");
    assert_eq!(ev.accuracy, Accuracy::Erratic);
    assert_eq!(ev.erratic_names(), vec!["tau_p"]);
    approx::assert_relative_eq!(
        ev.indices[3].err.unwrap(),
        ERRATIC_BAR * 0.06 / 1.04,
        max_relative = 1e-9
    );
    // the bar spans the value before the three compared too
    let wide = [spike(0.9), spike(1.05), spike(0.98), spike(1.04)];
    let e = decide(&wide, 1e-5, true, &s).unwrap().indices[3]
        .err
        .unwrap();
    approx::assert_relative_eq!(e, ERRATIC_BAR * 0.14 / 1.04, max_relative = 1e-9);
    // with three steps only there is one comparison: refine further
    assert_eq!(decide(&h[1..], 1e-5, false, &s), None);
    // switched off, the same row runs on to dt_min
    let off = RefineSettings {
        early_stop: false,
        ..settings()
    };
    assert_eq!(decide(&h, 1e-5, false, &off), None);
    // an index that still shrinks keeps the row going
    let mut a = h.to_vec();
    for (r, x) in a.iter_mut().zip([1.16, 1.08, 1.04, 1.02]) {
        let mut v = r.indices.unwrap().to_array();
        v[6] = x;
        *r = InstanceResult::ok(Indices::from_array(v), 0.1);
    }
    assert_eq!(decide(&a, 1e-5, false, &s), None);
}

#[test]
fn an_erratic_spread_inside_rtol_goes_on_and_a_shrink_past_reach_stops() {
    let s = settings();
    // erratic twice running but its spread (0.6 %) is inside rtol: go on
    let spike = |v: f64| ok(1.0, 3, v);
    let narrow = [spike(1.0), spike(1.002), spike(0.997), spike(1.002)];
    assert_eq!(decide(&narrow, 1e-5, false, &s), None);
    // first order from 25 %: six halvings, more than the levels left below
    // 2.5e-5 (four) and the margin: stop, the index needs a finer step
    let slow = |v: f64| ok(1.0, 6, v);
    let far = [slow(1.75), slow(1.25), slow(1.0)];
    let ev = decide(&far, 2.5e-5, false, &s).expect("past reach: stopped");
    assert_eq!(ev.accuracy, Accuracy::NeedsFinerStep);
    assert!(ev.dt_needed.unwrap() < s.dt_min / 2.0);
    // the same trend at 1e-4 has six levels left: it goes on
    assert_eq!(decide(&far, 1e-4, false, &s), None);
    // first order from 4 %: three halvings, within reach: go on
    let near = [slow(1.08), slow(1.04), slow(1.02)];
    assert_eq!(decide(&near, 2.5e-5, false, &s), None);
    // off, the far row runs on too
    let off = RefineSettings {
        early_stop: false,
        ..settings()
    };
    assert_eq!(decide(&far, 2.5e-5, false, &off), None);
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
        early_stop: true,
    };
    let (all, levels) = run(
        &b,
        &Batch::new(sim.clone(), ps.clone()),
        &s,
        RunContext::new(&|_| {}),
        &|_, _| {},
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

#[test]
fn a_tau_p_spike_at_the_window_edge_is_erratic_with_a_bar_holding_both_readings() {
    let s = settings();
    // tau_p 254 at three steps: within rtol on the values alone
    let h = [
        ok(1.0, TAU_P, 254.0),
        ok(1.0, TAU_P, 254.2),
        ok(1.0, TAU_P, 254.1),
    ];
    let within =
        |h: &[InstanceResult]| decide(h, 1e-5, false, &s).map(|e| e.indices[TAU_P].verdict);
    assert_eq!(within(&h), Some(Accuracy::WithinRtol));
    // an interior peak within rtol of the edge's: the spike decides nothing
    let quiet = h.map(|r| {
        r.with_peaks(EdgePeaks {
            inner: 252.0,
            edge: 254.2,
        })
    });
    assert_eq!(within(&quiet), Some(Accuracy::WithinRtol));
    // the spike at the edge 10 % above every interior peak, in one run
    let mut spike = quiet;
    spike[1] = spike[1].with_peaks(EdgePeaks {
        inner: 230.0,
        edge: 254.2,
    });
    let ev = decide(&spike, 1e-5, false, &s).expect("stops: only tau_p is out, at the edge");
    assert_eq!(ev.accuracy, Accuracy::Erratic);
    assert_eq!(ev.indices[TAU_P].verdict, Accuracy::Erratic);
    assert_eq!(ev.erratic().iter().count(), 1, "the rule is tau_p's alone");
    let bar = ev.indices[TAU_P].err.unwrap();
    approx::assert_relative_eq!(bar, (254.2 - 230.0) / 230.0, max_relative = 1e-12);
    // the reported value ± the bar holds tau_p with the spike and without
    let c = 254.1;
    assert!(c * (1.0 - bar) <= 230.0 && c * (1.0 + bar) >= 254.2);
    // a spike above the reported value widens the bar to it
    spike[2] = spike[2].with_peaks(EdgePeaks {
        inner: 240.0,
        edge: 300.0,
    });
    let bar = decide(&spike, 1e-5, false, &s).unwrap().indices[TAU_P]
        .err
        .unwrap();
    approx::assert_relative_eq!(bar, (300.0 - 230.0) / 230.0, max_relative = 1e-12);
}
