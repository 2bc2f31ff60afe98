//! Unit tests of `step_check`.

use super::*;
use crate::model::indices::{Indices, N_INDICES};

fn ok(v: f64) -> InstanceResult {
    InstanceResult::ok(Indices::from_array([v; N_INDICES]), 0.5)
}

#[test]
fn first_order_differences_give_the_error() {
    // I(dt) = 1 + c·dt: the error at dt is c·dt, estimated exactly
    let c = 0.08;
    let e = estimate(1.0 + c, 1.0 + c / 2.0, 1.0 + c / 4.0, 1e-3).unwrap();
    assert!((e - c / (1.0 + c / 2.0)).abs() < 1e-12, "{e}");
}

#[test]
fn differences_that_do_not_shrink_are_non_convergent() {
    // a spike that comes and goes: 197, 199, 253
    assert_eq!(estimate(197.0, 199.0, 253.0, 1e-3), None);
    // a spike present at dt and dt/2, gone at dt/4
    assert_eq!(estimate(250.0, 251.0, 199.0, 1e-3), None);
    // both differences below the floor: converged, small
    let e = estimate(1.0, 1.0 + 2e-5, 1.0 + 3e-5, 1e-3).unwrap();
    assert!(e < 1e-4);
}

#[test]
fn status_changes_and_non_convergence_are_counted_apart() {
    let ids = [3, 7, 9];
    let fallen = InstanceResult::fallen(0.5, -0.1);
    let a = [ok(1.1), ok(1.0), fallen];
    let b = [ok(1.05), ok(1.0), ok(1.0)];
    let c = [ok(1.025), ok(1.3), ok(1.0)];
    let sc = StepCheck::evaluate(1e-4, &ids, [&a, &b, &c], 0.01, 1e-3);
    assert_eq!(sc.status_changes, 1);
    assert_eq!(sc.status_changed_ids, vec![9]);
    // id 7: 1.0, 1.0, 1.3 does not shrink, on every index
    assert_eq!(sc.non_convergent.len(), N_INDICES);
    assert!(sc.non_convergent.iter().all(|p| p.id == 7));
    let w = sc.worst.as_ref().unwrap();
    assert_eq!(w.id, 3);
    assert!((w.estimate - 2.0 * 0.05 / 1.05).abs() < 1e-12);
    assert!(!sc.converged && !sc.accepts_step());
    assert_eq!(sc.indices[0].estimates[1], None);
    assert!(sc.verdict().contains("not converged"), "{}", sc.verdict());
    let warn = sc.warning(&|_| String::new()).unwrap();
    assert!(warn.contains("E_av") && warn.contains("status"), "{warn}");
}

#[test]
fn samples_spread_over_the_sweep_with_its_extremes() {
    let pts: Vec<Vec<Value>> = (0..1000)
        .map(|i| vec![Value::Num((i * 37 % 1000) as f64), Value::Num(i as f64)])
        .collect();
    let ids = sample_ids(&pts, 32);
    assert_eq!(ids.len(), 32);
    assert!(ids.windows(2).all(|w| w[0] < w[1]));
    assert!(ids.contains(&0) && ids.contains(&999));
    // the extremes of the first axis: value 0 at i = 0, 999 at i·37 ≡ 999
    let hi = (0..1000).find(|i| i * 37 % 1000 == 999).unwrap();
    assert!(ids.contains(&hi));
    assert_eq!(sample_ids(&pts[..10], 32), (0..10).collect::<Vec<_>>());
    assert_eq!(sample_ids(&pts, 32), ids, "deterministic");
}

#[test]
fn percent_is_short() {
    assert_eq!(percent(0.004), "0.40 %");
    assert_eq!(percent(0.25), "25 %");
    assert_eq!(percent(0.0), "0 %");
}

#[test]
fn the_manifest_record_of_a_large_sample_is_bounded() {
    // the case: 100 000 sampled instances, every other one
    // non-convergent and every tenth changing status
    let n = 100_000;
    let ids: Vec<usize> = (0..n).map(|i| 3 * i).collect();
    let fallen = InstanceResult::fallen(0.5, -0.1);
    let a: Vec<InstanceResult> = (0..n)
        .map(|j| if j % 10 == 0 { fallen } else { ok(1.0) })
        .collect();
    let b: Vec<InstanceResult> = (0..n).map(|_| ok(1.0)).collect();
    let c: Vec<InstanceResult> = (0..n)
        .map(|j| ok(if j % 2 == 0 { 1.3 } else { 1.0 }))
        .collect();
    let sc = StepCheck::evaluate(1e-4, &ids, [&a, &b, &c], 0.01, 1e-3);
    assert!(sc.non_convergent.len() > 300_000 && sc.status_changes == n / 10);
    let v = sc.to_json();
    let text = serde_json::to_string_pretty(&v).unwrap();
    assert!(text.len() < 2 << 20, "{} bytes", text.len());
    assert_eq!(v["samples"], n);
    assert_eq!(v["non_convergent_count"], sc.non_convergent.len());
    assert_eq!(v["status_changes"], n / 10);
    assert_eq!(v["ids"].as_array().unwrap().len(), DETAIL_SAMPLES);
    assert_eq!(
        v["indices"][0]["estimates"].as_array().unwrap().len(),
        DETAIL_SAMPLES
    );
    assert!(v["detail"]
        .as_str()
        .unwrap()
        .contains("first 1000 of 100000"));
    assert_eq!(v["verdict"], sc.verdict());
    // a small sample is recorded whole, as before
    let small = StepCheck::evaluate(1e-4, &ids[..3], [&a[..3], &b[..3], &c[..3]], 0.01, 1e-3);
    let v = small.to_json();
    assert_eq!(v["ids"].as_array().unwrap().len(), 3);
    assert!(v.get("detail").is_none());
    let warn = sc.warning(&|_| String::new()).unwrap();
    assert!(warn.len() < 2000 && warn.contains("more"), "{warn}");
}
