//! Criterion benchmark of the per-instance and per-chunk costs of a sweep:
//! many instances of few steps (#29 item 12: a 300 000-instance, 100-step
//! points sweep had grown 40 % slower while `hexsweep bench`, at 2000
//! steps, had not moved). Each iteration builds the job (the points read
//! as a table, every instance validated and its step limit taken) and runs
//! it on the CPU backend: in memory (`run_in_memory`: the chunks and the
//! rows), and into a folder (`run_job_with`: the durable chunks of
//! results.csv, the collect pass and the manifest; no plots, whose cost is
//! per drawn point, not per instance).
//!
//! `cargo bench --bench pipeline -- --quick` for a fast pass.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hexsweep::backend::batch::Backend;
use hexsweep::backend::options::BackendOptions;
use hexsweep::backend::select::{self, BackendChoice};
use hexsweep::sweep::plan::PlotPlan;
use hexsweep::{Config, Job, JobOptions, PointsCsv, RunOptions, Value};

/// Instances per iteration: one iteration takes about 1.2 s in memory and
/// 1.8 s into a folder on a loaded 2-core machine (one chunk: the default
/// chunk of 100-step instances is the largest, 262 144 instances).
const INSTANCES: usize = 40_000;

/// 100 steps per instance: T = 1 s, 0.01 s of it at dt = 1e-4.
const CONFIG: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.005\neval_cycles = 0.005\n";

/// The points: control.kf_low and control.kf_high in [0, 0.9], from a
/// fixed generator (the same every run).
fn points(n: usize) -> PointsCsv {
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        Value::Num(((s >> 11) as f64 / (1u64 << 53) as f64 * 0.9 * 1e6).round() / 1e6)
    };
    let mut columns = vec![Vec::with_capacity(n), Vec::with_capacity(n)];
    for _ in 0..n {
        columns[0].push(next());
        columns[1].push(next());
    }
    PointsCsv {
        keys: vec!["control.kf_low".into(), "control.kf_high".into()],
        columns,
    }
}

/// The job of `table`, without plots (`PlotPlan::None`).
fn job(cfg: &Config, table: &PointsCsv) -> Job {
    let opts = JobOptions {
        points: Some("points.csv".into()),
        points_table: Some(table.clone()),
        ..JobOptions::default()
    };
    let mut job = Job::new(cfg.clone(), "bench.toml", &opts).expect("job");
    job.plan = PlotPlan::None("a benchmark".into());
    job
}

fn bench_pipeline(c: &mut Criterion, cpu: &dyn Backend) {
    let cfg = Config::from_toml_str(CONFIG, "bench.toml").expect("config");
    let table = points(INSTANCES);
    let dir = tempfile::tempdir().expect("temporary folder");
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(10));
    group.throughput(Throughput::Elements(INSTANCES as u64));
    group.bench_function("in_memory_40k_x_100_steps", |b| {
        b.iter(|| {
            let job = job(&cfg, &table);
            hexsweep::run_in_memory(&job, cpu, &RunOptions::default()).expect("run")
        })
    });
    group.bench_function("folder_40k_x_100_steps", |b| {
        b.iter(|| {
            let job = job(&cfg, &table);
            let opts = RunOptions {
                force: true,
                ..RunOptions::default()
            };
            hexsweep::run_job_with(&job, cpu, &dir.path().join("run"), &opts).expect("run")
        })
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    match select::select(BackendChoice::Cpu, &BackendOptions::default()) {
        Ok(cpu) => bench_pipeline(c, cpu.as_ref()),
        Err(e) => eprintln!("cpu backend unavailable: {e}"),
    }
}

criterion_group!(all, benches);
criterion_main!(all);
