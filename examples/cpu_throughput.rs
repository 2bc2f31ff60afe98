//! Instance-steps per second of the CPU backend (1 and 2 threads) and the
//! f64 reference, for copies of the paper config at fixed steps.
//!
//! cargo run --release --example cpu_throughput -- [--steps 20000]
//!     [--ns 64,1024,4096,16384] [--threads 1,2] [--ref-steps 2000]
//!     [--ref-max-n 16384] [--config configs/paper.toml] [--set key=value]...

use hexsweep::cpu::{measure, CpuBackend};
use hexsweep::reference::ReferenceBackend;
use hexsweep::Config;

/// CPU seconds used by this process so far (all threads), from /proc.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(0.0))
        .collect();
    // fields 14 and 15 (utime, stime) are 12 and 13 after the ')'
    if f.len() > 13 {
        (f[11] + f[12]) / 100.0
    } else {
        f64::NAN
    }
}

fn list(s: &str) -> Vec<usize> {
    s.split(',')
        .map(|v| v.trim().parse().expect("a number"))
        .collect()
}

fn main() {
    let mut steps = 20_000u64;
    let mut ref_steps = 2_000u64;
    let mut ref_max_n = usize::MAX;
    let mut ns = vec![64, 1024, 4096, 16384];
    let mut threads = vec![1, 2];
    let mut config = "configs/paper.toml".to_string();
    let mut sets = Vec::new();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i + 1 < args.len() {
        let v = &args[i + 1];
        match args[i].as_str() {
            "--steps" => steps = v.parse().unwrap(),
            "--ref-steps" => ref_steps = v.parse().unwrap(),
            "--ref-max-n" => ref_max_n = v.parse().unwrap(),
            "--ns" => ns = list(v),
            "--threads" => threads = list(v),
            "--config" => config = v.clone(),
            "--set" => sets.push(v.clone()),
            other => panic!("unknown option {other}"),
        }
        i += 2;
    }
    let mut cfg = Config::load(std::path::Path::new(&config)).expect("config");
    for a in &sets {
        cfg.apply_set(a).expect("--set");
    }
    cfg.validate(&config).expect("config");
    let dt = cfg.sim.dt;
    println!("config {config} {sets:?}, dt = {dt:e}; instance-steps per second");
    println!(
        "{:<44} {:>7} {:>7} {:>9} {:>12} {:>9} {:>14}",
        "backend", "N", "steps", "seconds", "rate", "cpu_s", "rate/cpu_s"
    );
    let row = |name: &str, m: &hexsweep::cpu::Measurement, cpu: f64| {
        println!(
            "{:<44} {:>7} {:>7} {:>9.3} {:>12.4e} {:>9.2} {:>14.4e}",
            name,
            m.instances,
            m.steps,
            m.seconds,
            m.rate,
            cpu,
            m.rate * m.seconds / cpu
        );
    };
    for &n in &ns {
        for &t in &threads {
            let b = CpuBackend::new(t).expect("cpu backend");
            let c0 = cpu_seconds();
            let m = measure(&b, &cfg.params, dt, n, steps).expect("run");
            row(&m.backend, &m, cpu_seconds() - c0);
        }
        if n <= ref_max_n && ref_steps > 0 {
            let c0 = cpu_seconds();
            let m = measure(&ReferenceBackend, &cfg.params, dt, n, ref_steps).expect("run");
            row(
                &format!("{} (rayon, all cores)", m.backend),
                &m,
                cpu_seconds() - c0,
            );
        }
    }
}
