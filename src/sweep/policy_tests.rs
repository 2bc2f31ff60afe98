//! Unit tests of the step policies: each row's own work is what its steps
//! ran, level by level, and the work bounds hold it.

use super::*;
use crate::backend::cpu::CpuBackend;
use crate::catalogue::parity_set;

fn sim() -> SimSettings {
    SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.25,
        eval_cycles: 0.25,
    }
}

fn ladder() -> Ladder {
    Ladder {
        step: StepSettings {
            auto_dt: true,
            rtol: 0.01,
            dt_max: 4e-4,
            dt_min: 2.5e-5,
        },
    }
}

#[test]
fn a_ladder_rows_work_is_the_sum_of_the_steps_it_ran() {
    let b = CpuBackend::new(2).unwrap();
    let ps = parity_set(6, 5);
    let batch = Batch::new(sim(), ps.clone());
    let l = ladder();
    let (rows, levels) = l
        .rows(&b, &batch, RunContext::new(&|_| {}), &|_, _| {})
        .unwrap();
    let total: u64 = levels.iter().map(|l| l.instance_steps).sum();
    let mut by_rows = 0;
    for (i, r) in rows.iter().enumerate() {
        let ran = l.steps_run(r, &ps[i], &batch.sim);
        let sum: u64 = ran.iter().map(|s| s.instance_steps).sum();
        assert_eq!(r.instance_steps, Some(sum), "row {i}");
        assert_eq!(ran.last().unwrap().dt, r.dt, "row {i} ends at its step");
        // at least three steps, unless the ladder is shorter
        assert!(ran.len() >= 3, "row {i} ran {} steps", ran.len());
        by_rows += sum;
    }
    assert_eq!(by_rows, total, "the rows' work is the levels' work");
    let at_max = Batch::new(SimSettings { dt: 4e-4, ..sim() }, ps).instance_steps();
    assert!(total >= l.work_least(at_max) && total <= l.work_bound(at_max));
}

#[test]
fn a_fixed_rows_work_is_its_windows_at_the_batch_step() {
    let b = CpuBackend::new(2).unwrap();
    let ps = parity_set(3, 2);
    let batch = Batch::new(sim(), ps.clone());
    let (rows, levels) = Fixed
        .rows(&b, &batch, RunContext::new(&|_| {}), &|_, _| {})
        .unwrap();
    assert!(levels.is_empty());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.dt, 1e-4);
        assert_eq!(r.instance_steps, Some(batch.windows(i).total()));
        let ran = Fixed.steps_run(r, &ps[i], &batch.sim);
        assert_eq!(ran.len(), 1);
        assert_eq!(Some(ran[0].instance_steps), r.instance_steps);
    }
    assert_eq!(Fixed.work_bound(123), 123);
    assert_eq!(Fixed.work_least(123), 123);
}

#[test]
fn the_ladder_bounds_are_seven_times_and_every_level() {
    let l = ladder();
    // dt_max 4e-4 down to 2.5e-5: five levels, 1 + 2 + 4 + 8 + 16 = 31
    assert_eq!(l.work_bound(10), 310);
    assert_eq!(l.work_least(10), 70);
    let short = Ladder {
        step: StepSettings {
            dt_min: 2e-4,
            ..l.step.clone()
        },
    };
    assert_eq!(short.work_least(10), 30, "two levels: 1 + 2");
    assert_eq!(Policy::of(&l.step), Policy::Ladder(l.clone()));
    let fixed = StepSettings {
        auto_dt: false,
        ..l.step
    };
    assert_eq!(Policy::of(&fixed).as_dyn().judged_by(), None);
}
