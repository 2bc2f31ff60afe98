//! The step policy is a seam: a policy the library does not know (a test
//! double that runs each row at dt and dt/2 and reports dt/2) runs through
//! the pipeline unchanged — into a folder and in memory — and the rows, the
//! tally and the manifest's work are its own, not a replay of the ladder.

use hexsweep::backend::batch::{Backend, Batch, RunContext};
use hexsweep::backend::cpu::CpuBackend;
use hexsweep::model::params::{Params, SimSettings, StepSettings, Windows};
use hexsweep::sweep::policy::{Grow, StepPolicy, StepRun};
use hexsweep::sweep::refine::{Accuracy, Evidence, LevelRun, Refined};
use hexsweep::SimError;

/// Runs every row at the batch's dt and at dt/2, and reports dt/2: within
/// rtol where every index of the two runs agrees within `rtol`.
struct TwoSteps {
    judged: StepSettings,
}

impl TwoSteps {
    fn new(dt: f64, rtol: f64) -> Self {
        TwoSteps {
            judged: StepSettings {
                auto_dt: true,
                rtol,
                dt_max: dt,
                dt_min: dt / 2.0,
            },
        }
    }
}

fn at(p: &Params, sim: &SimSettings, dt: f64) -> StepRun {
    let sim = SimSettings { dt, ..sim.clone() };
    StepRun {
        dt,
        instance_steps: Windows::new(p, &sim).total(),
    }
}

impl StepPolicy for TwoSteps {
    fn rows(
        &self,
        backend: &dyn Backend,
        batch: &Batch,
        ctx: RunContext,
        grow: Grow,
    ) -> Result<(Vec<Refined>, Vec<LevelRun>), SimError> {
        let dt = batch.sim.dt;
        let fine = Batch::new(
            SimSettings {
                dt: dt / 2.0,
                ..batch.sim.clone()
            },
            batch.instances.clone(),
        );
        grow(fine.instance_steps(), "fine");
        let (a, b) = (backend.run_in(batch, ctx)?, backend.run_in(&fine, ctx)?);
        let levels = [batch, &fine]
            .iter()
            .map(|x| LevelRun {
                dt: x.sim.dt,
                instances: x.instances.len() as u64,
                instance_steps: x.instance_steps(),
                wall_s: 0.0,
            })
            .collect();
        let rows = (0..a.len())
            .map(|i| {
                let (ia, ib) = (a[i].indices.unwrap(), b[i].indices.unwrap());
                let (va, vb) = (ia.to_array(), ib.to_array());
                let (worst, k) = (0..hexsweep::model::indices::N_INDICES)
                    .map(|k| ((va[k] - vb[k]).abs() / vb[k].abs(), k))
                    .fold((0.0, 0), |w, x| if x.0 > w.0 { x } else { w });
                let within = worst <= self.judged.rtol;
                Refined {
                    result: b[i],
                    dt: dt / 2.0,
                    evidence: Some({
                        let v = match within {
                            true => Accuracy::WithinRtol,
                            false => Accuracy::NeedsFinerStep,
                        };
                        let mut ev = Evidence::unknown(v);
                        (ev.err_est, ev.err_index) = (Some(worst), Some(k as u8));
                        ev
                    }),
                    instance_steps: Some(batch.windows(i).total() + fine.windows(i).total()),
                }
            })
            .collect();
        Ok((rows, levels))
    }

    fn judged_by(&self) -> Option<&StepSettings> {
        Some(&self.judged)
    }

    fn work_bound(&self, steps: u64) -> u64 {
        3 * steps
    }

    fn work_least(&self, steps: u64) -> u64 {
        3 * steps
    }

    fn steps_run(&self, row: &Refined, p: &Params, sim: &SimSettings) -> Vec<StepRun> {
        vec![at(p, sim, row.dt * 2.0), at(p, sim, row.dt)]
    }
}

fn job() -> hexsweep::Job {
    let text = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
                \"control.kf_low\" = { start = 0.3, stop = 0.9, steps = 5 }\n\
                [sim]\ndt = 2e-4\nwarmup_cycles = 0.25\neval_cycles = 0.25\n";
    let cfg = hexsweep::Config::from_toml_str(text, "double.toml").unwrap();
    hexsweep::Job::new(cfg, "double.toml", &hexsweep::JobOptions::default()).unwrap()
}

#[test]
fn a_policy_the_library_does_not_know_runs_through_the_pipeline() {
    let job = job();
    let cpu = CpuBackend::new(2).unwrap();
    let double = TwoSteps::new(2e-4, 0.05);
    let opts = hexsweep::RunOptions {
        policy: Some(&double),
        step_samples: 8,
        keep_results: true,
        ..hexsweep::RunOptions::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let folder = hexsweep::run_job_with(&job, &cpu, &out, &opts).unwrap();
    let memory = hexsweep::run_in_memory(&job, &cpu, &opts).unwrap();
    // the same rows both ways, each at dt/2 with its own work
    assert_eq!(folder.refined, memory.refined);
    assert_eq!(folder.refined.len(), 5);
    let fine = Batch::new(
        SimSettings {
            dt: 1e-4,
            ..job.expanded.sim.clone()
        },
        (0..5).map(|i| job.expanded.instance(i)).collect(),
    );
    let plain = cpu.run(&fine, &|_| {}).unwrap();
    let coarse = Batch::new(job.expanded.sim.clone(), fine.instances.clone());
    let mut work = 0;
    for (i, r) in folder.refined.iter().enumerate() {
        assert_eq!(r.dt, 1e-4, "row {i}");
        assert_eq!(r.result, plain[i], "row {i} is the run at dt/2");
        let own = r.instance_steps.unwrap();
        let both = coarse.windows(i).total() + fine.windows(i).total();
        assert_eq!(own, both, "row {i}");
        work += own;
    }
    // the record's work is the rows', the tally the double's verdicts
    let m = &folder.manifest;
    assert_eq!(m.instance_steps, work);
    assert_eq!(memory.manifest.instance_steps, work);
    let t = folder
        .tally
        .as_ref()
        .expect("a judged policy keeps a tally");
    let within = folder
        .refined
        .iter()
        .filter(|r| r.evidence.unwrap().accuracy == Accuracy::WithinRtol)
        .count() as u64;
    assert_eq!(
        (t.rows, t.within_rtol, t.needs_finer_step),
        (5, within, 5 - within)
    );
    assert_eq!(t.levels.len(), 2, "{:?}", t.levels);
    assert_eq!(t.levels[0].dt, 2e-4);
    assert_eq!((t.levels[0].ran, t.levels[1].ran), (5, 5));
    assert_eq!(t.levels[1].reported, 5);
    // a policy that judges its rows has no sampled step check, and no dt
    assert!(folder.step_check.is_none() && m.dt.is_none());
    // results.csv holds the double's rows: its evidence and work columns
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.contains(
            ",dt,instance_steps,accuracy,err_est,err_index,nonconv,dt_needed,E_av_verdict,"
        ) && header.ends_with(",eps_yF_err")
    );
    for (line, r) in text.lines().skip(1).zip(&folder.refined) {
        let cells: Vec<&str> = line.split(',').collect();
        let col = |name: &str| header.split(',').position(|c| c == name).unwrap();
        assert_eq!(cells[col("dt")], "0.0001", "{line}");
        assert_eq!(
            cells[col("instance_steps")],
            r.instance_steps.unwrap().to_string(),
            "{line}"
        );
    }
}
