//! Instance-steps per second of the CPU backend (1 and 2 threads) and the
//! f64 reference, for copies of the paper config at fixed steps.
//!
//! cargo run --release --example cpu_throughput -- [--steps 20000]
//!     [--ns 64,1024,4096,16384] [--threads 1,2] [--ref-steps 2000]
//!     [--ref-max-n 16384] [--config configs/paper.toml]

use hexsweep::cpu::{measure, CpuBackend};
use hexsweep::reference::ReferenceBackend;
use hexsweep::Config;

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
            other => panic!("unknown option {other}"),
        }
        i += 2;
    }
    let cfg = Config::load(std::path::Path::new(&config)).expect("config");
    let dt = cfg.sim.dt;
    println!("config {config}, dt = {dt:e}; instance-steps per second");
    println!(
        "{:<44} {:>7} {:>7} {:>9} {:>12}",
        "backend", "N", "steps", "seconds", "rate"
    );
    for &n in &ns {
        for &t in &threads {
            let b = CpuBackend::new(t).expect("cpu backend");
            let m = measure(&b, &cfg.params, dt, n, steps).expect("run");
            println!(
                "{:<44} {:>7} {:>7} {:>9.3} {:>12.4e}",
                m.backend, m.instances, m.steps, m.seconds, m.rate
            );
        }
        if n <= ref_max_n && ref_steps > 0 {
            let m = measure(&ReferenceBackend, &cfg.params, dt, n, ref_steps).expect("run");
            println!(
                "{:<44} {:>7} {:>7} {:>9.3} {:>12.4e}",
                format!("{} (2 threads)", m.backend),
                m.instances,
                m.steps,
                m.seconds,
                m.rate
            );
        }
    }
}
