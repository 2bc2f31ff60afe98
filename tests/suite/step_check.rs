//! The step-size check is honest (its estimates match true errors against a
//! fine run, it says "not converged" when a true error exceeds rtol and
//! "converged" when every true error is well below), non-convergence is
//! caught (the tau_p spike near Kf_low ≈ 0.2), and the f32 spot checks
//! record and warn. (`sim.dt = "auto"`, refined per row, is tested in
//! `refinement`.)

use crate::common;

use hexsweep::backend::batch::{Backend, Batch, InstanceResult, RunContext, Status};
use hexsweep::backend::cpu::CpuBackend;
use hexsweep::error::SimError;
use hexsweep::model::indices::{INDEX_NAMES, N_INDICES};
use hexsweep::model::params::{Params, SimSettings};
use hexsweep::sweep::step_check::{SampleRuns, StepCheck};
use hexsweep::sweep::trend::noise_floor;
use hexsweep::sweep::verify::Verify;

const RTOL: f64 = 0.01;
/// The "true" step: 2.5e-6.
const DT_TRUE: f64 = 2.5e-6;

fn sim(dt: f64) -> SimSettings {
    SimSettings {
        dt,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    }
}

/// Kf_low from `start` by `step`, `n` values (Kf_high = 0.9, y_F0 = 0.01).
fn kf_sweep(start: f64, step: f64, n: usize) -> Vec<Params> {
    (0..n)
        .map(|i| Params {
            kf_low: start + step * i as f64,
            kf_high: 0.9,
            foot_threshold: 0.01,
            ..Params::default()
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn cpu() -> CpuBackend {
    CpuBackend::new(0).unwrap()
}

fn print_check(label: &str, c: &StepCheck) {
    println!("{label}: {}", c.summary_line(&|_| String::new()));
    for ix in &c.indices {
        println!("  {:<7} median {:?} max {:?}", ix.index, ix.median, ix.max);
    }
}

#[test]
fn step_check_estimates_match_true_errors() {
    // Kf_low over [0.25, 0.65] (17 values), checked at dt = 2e-4 (at 1e-4
    // event location keeps every index within 0.5 %)
    const COARSE: f64 = 2e-4;
    let ps = kf_sweep(0.25, 0.025, 17);
    let ids: Vec<usize> = (0..ps.len()).collect();
    let b = cpu();
    let mut runs = SampleRuns::new(&b, ps.clone(), &sim(COARSE));
    let floor = noise_floor(RTOL, false);
    let coarse = runs.check(COARSE, &ids, RTOL, floor).unwrap();
    print_check("dt = 2e-4", &coarse);
    let truth = runs.at(DT_TRUE).unwrap().to_vec();
    let at_coarse = runs.at(COARSE).unwrap().to_vec();
    let mut compared = 0;
    let mut worst_true: f64 = 0.0;
    for (j, (r, t)) in at_coarse.iter().zip(&truth).enumerate() {
        assert_eq!(r.status, Status::Ok);
        assert_eq!(t.status, Status::Ok);
        let (a, w) = (r.indices.unwrap().to_array(), t.indices.unwrap().to_array());
        for k in 0..N_INDICES {
            let true_err = rel(a[k], w[k]);
            worst_true = worst_true.max(true_err);
            if true_err > 0.01 {
                if let Some(e) = coarse.indices[k].estimates[j] {
                    compared += 1;
                    assert!(
                        e >= true_err / 3.0 && e <= 3.0 * true_err,
                        "Kf_low = {}: {} estimate {e:.3e}, true error {true_err:.3e}",
                        ps[j].kf_low,
                        INDEX_NAMES[k]
                    );
                }
            }
        }
    }
    println!("compared {compared} estimates with true errors above 1 %; worst true error {worst_true:.3e}");
    assert!(
        compared > 0,
        "no true error above 1 % at dt = 2e-4 to compare"
    );
    assert!(worst_true > RTOL);
    assert!(
        !coarse.converged,
        "a true error of {worst_true:.3e} > rtol, yet converged"
    );

    // at a fine step every true error is below rtol/2 and the check converges
    let fine_dt = 1e-5;
    let fine = runs.check(fine_dt, &ids, RTOL, floor).unwrap();
    print_check("dt = 1e-5", &fine);
    let at_fine = runs.at(fine_dt).unwrap().to_vec();
    for (r, t) in at_fine.iter().zip(&truth) {
        let (a, w) = (r.indices.unwrap().to_array(), t.indices.unwrap().to_array());
        for k in 0..N_INDICES {
            assert!(
                rel(a[k], w[k]) < RTOL / 2.0,
                "{}: {}",
                INDEX_NAMES[k],
                rel(a[k], w[k])
            );
        }
    }
    assert!(fine.converged, "{}", fine.summary_line(&|_| String::new()));
}

#[test]
fn tau_p_spike_is_reported_non_convergent() {
    // Kf_low over [0.19, 0.23] in steps of 0.005, checked at dt = 1e-5
    let ps = kf_sweep(0.19, 0.005, 9);
    let ids: Vec<usize> = (0..ps.len()).collect();
    let b = cpu();
    let mut runs = SampleRuns::new(&b, ps.clone(), &sim(1e-5));
    let c = runs
        .check(1e-5, &ids, RTOL, noise_floor(RTOL, false))
        .unwrap();
    print_check("dt = 1e-5 near Kf_low 0.2", &c);
    let tau = hexsweep::model::indices::TAU_P;
    let flagged = c
        .non_convergent
        .iter()
        .filter(|p| p.index == "tau_p")
        .count();
    assert!(
        flagged >= 1,
        "no tau_p non-convergence reported: {:?}",
        c.non_convergent
    );
    assert!(!c.converged);
    assert!(
        c.verdict().contains("tau_p non-convergent"),
        "{}",
        c.verdict()
    );
    let at = runs.at(1e-5).unwrap().to_vec();
    let fine = runs.at(DT_TRUE).unwrap().to_vec();
    for (j, (a, f)) in at.iter().zip(&fine).enumerate() {
        let (Some(a), Some(f)) = (a.indices, f.indices) else {
            continue;
        };
        let d = rel(a.tau_p, f.tau_p);
        println!(
            "Kf_low = {:.3}: tau_p {:.2} at 1e-5, {:.2} at 2.5e-6 ({d:.3}), estimate {:?}",
            ps[j].kf_low, a.tau_p, f.tau_p, c.indices[tau].estimates[j]
        );
        if d > 0.10 {
            if let Some(e) = c.indices[tau].estimates[j] {
                assert!(
                    e >= 0.01,
                    "Kf_low = {}: tau_p moves by {d:.3} yet its estimate is {e:.2e}",
                    ps[j].kf_low
                );
            }
        }
    }
}

/// A backend that returns the CPU backend's results with every index scaled.
struct Perturbed(CpuBackend, f64);

impl Backend for Perturbed {
    fn describe(&self) -> String {
        "perturbed".into()
    }
    fn run_in(&self, batch: &Batch, c: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        let mut r = self.0.run_in(batch, c)?;
        for x in &mut r {
            if let Some(ix) = &mut x.indices {
                let mut a = ix.to_array();
                for v in &mut a {
                    *v *= 1.0 + self.1;
                }
                *ix = hexsweep::Indices::from_array(a);
            }
        }
        Ok(r)
    }
    fn is_f32(&self) -> bool {
        true
    }
}

#[test]
fn verify_warns_on_perturbed_indices() {
    let batch = hexsweep::catalogue::parity_batch(8);
    let ids: Vec<usize> = (0..8).collect();
    let reference = cpu();
    for (eps, warns) in [(1e-2, true), (1e-5, false)] {
        let bad = Perturbed(cpu(), eps);
        let mine = bad.run(&batch, &|_| {}).unwrap();
        let v = Verify::run(&reference, &batch.sim, batch.instances.clone(), &ids, &mine).unwrap();
        println!("{}", v.summary_line());
        assert_eq!(
            v.warning().is_some(),
            warns,
            "eps = {eps}: {:?}",
            v.warning()
        );
        assert_eq!(v.within_tolerance, !warns);
        let worst = v.indices.iter().filter_map(|d| d.max).fold(0.0, f64::max);
        assert!(
            (worst - eps).abs() < 0.1 * eps,
            "worst {worst:e} for eps {eps:e}"
        );
    }
}

#[test]
fn verify_gpu_f32_parity_set_should_match_reference() {
    let opts = hexsweep::backend::options::BackendOptions::default();
    let gpu = match hexsweep::backend::gpu::GpuBackend::new(&opts) {
        Ok(g) => g,
        Err(e) => {
            common::require_adapter_or_skip(&e.to_string());
            return;
        }
    };
    let case = &common::parity_cases().0;
    let n = 16;
    let batch = Batch::new(case.batch.sim.clone(), case.batch.instances[..n].to_vec());
    let ids: Vec<usize> = (0..n).collect();
    let mine = gpu.run(&batch, &|_| {}).unwrap();
    let v = Verify::run(&cpu(), &batch.sim, batch.instances.clone(), &ids, &mine).unwrap();
    println!("{}", v.summary_line());
    assert!(v.within_tolerance, "{:?}", v.warning());
    assert!(v.warning().is_none());
}

/// Two instances computed at two steps: rerun each at its own step, the
/// comparison is exact; rerun both at one step, it is not.
#[test]
fn verify_reruns_each_row_at_its_own_step() {
    let batch = hexsweep::catalogue::parity_batch(2);
    let dts = [1e-4, 5e-5];
    let mine: Vec<InstanceResult> = (0..2)
        .map(|j| {
            let sim = SimSettings {
                dt: dts[j],
                ..batch.sim.clone()
            };
            let one = Batch::new(sim, vec![batch.instances[j].clone()]);
            cpu().run(&one, &|_| {}).unwrap()[0]
        })
        .collect();
    let ids = [0, 1];
    let sim = SimSettings {
        dt: dts[0],
        ..batch.sim.clone()
    };
    let own = Verify::run_at(&cpu(), &sim, batch.instances.clone(), &dts, &ids, &mine).unwrap();
    let worst = |v: &Verify| v.indices.iter().filter_map(|d| d.max).fold(0.0, f64::max);
    assert_eq!(worst(&own), 0.0, "{}", own.summary_line());
    let one = Verify::run(&cpu(), &sim, batch.instances.clone(), &ids, &mine).unwrap();
    assert!(worst(&one) > 1e-6, "{}", one.summary_line());
}

/// With `sim.dt = "auto"` the f32 spot checks compare each sampled row with
/// the f64 engine at that row's own refined step: an exact "f32" engine (the
/// cpu backend flagged f32) passes with a zero difference, not a warning.
#[test]
fn auto_dt_verify_compares_at_each_rows_step() {
    let text = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
                \"control.kf_low\" = { start = 0.15, stop = 0.9, steps = 6 }\n\
                [sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5\n";
    let cfg = hexsweep::Config::from_toml_str(text, "auto.toml").unwrap();
    let job = hexsweep::Job::new(cfg, "auto.toml", &hexsweep::JobOptions::default()).unwrap();
    let exact_f32 = Perturbed(cpu(), 0.0);
    let reference = cpu();
    let opts = hexsweep::RunOptions {
        verify: 6,
        verify_backend: Some(&reference),
        ..hexsweep::RunOptions::default()
    };
    let s = hexsweep::run_in_memory(&job, &exact_f32, &opts).unwrap();
    let v = s.verify.expect("a verify block");
    assert_eq!(v.ids.len(), 6);
    let worst = v.indices.iter().filter_map(|d| d.max).fold(0.0, f64::max);
    assert_eq!(worst, 0.0, "{}", v.summary_line());
    assert!(s
        .warnings
        .iter()
        .all(|w| w.kind != hexsweep::WarningKind::F32Verify));
}

/// The f32 spot checks of a run into a folder at a fixed step (the rows
/// read back from results.csv, which has no dt column): each sampled row is
/// rerun at the run's step.
#[test]
fn folder_run_verify_at_a_fixed_step() {
    for dt in ["1e-4", "\"auto\""] {
        let text = format!(
            "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
             \"control.kf_low\" = {{ start = 0.3, stop = 0.9, steps = 4 }}\n\
             [sim]\ndt = {dt}\ndt_max = 1e-4\ndt_min = 5e-5\n"
        );
        let cfg = hexsweep::Config::from_toml_str(&text, "f.toml").unwrap();
        let job = hexsweep::Job::new(cfg, "f.toml", &hexsweep::JobOptions::default()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let reference = cpu();
        let opts = hexsweep::RunOptions {
            verify: 4,
            verify_backend: Some(&reference),
            step_samples: 0,
            ..hexsweep::RunOptions::default()
        };
        let out = dir.path().join("out");
        let s = hexsweep::run_job_with(&job, &Perturbed(cpu(), 0.0), &out, &opts).unwrap();
        let v = s.verify.expect("a verify block");
        let worst = v.indices.iter().filter_map(|d| d.max).fold(0.0, f64::max);
        assert_eq!(
            (v.ids.len(), worst),
            (4, 0.0),
            "dt {dt}: {}",
            v.summary_line()
        );
    }
}
