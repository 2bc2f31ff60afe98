//! Throughput of the GPU engine: `gpu_bench [f32|f64] N...` runs N copies of
//! the paper config (dt = 1e-5, 1000 warm-up + 1000 evaluation steps) and
//! prints instance-steps per second, shader compilation excluded.
use hexsweep::backends::{BackendOptions, Precision};
use hexsweep::batch::{Backend, Batch};
use hexsweep::config::{Params, SimSettings};
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let precision = if args.first().map(|s| s == "f64").unwrap_or(false) {
        Precision::F64
    } else {
        Precision::F32
    };
    let sizes: Vec<usize> = args.iter().filter_map(|s| s.parse().ok()).collect();
    let opts = BackendOptions {
        precision,
        ..Default::default()
    };
    let t0 = Instant::now();
    let b = hexsweep::gpu::GpuBackend::new(&opts).expect("gpu backend");
    eprintln!(
        "{} (device + shader compilation {:.2} s)",
        b.describe(),
        t0.elapsed().as_secs_f64()
    );
    let sim = SimSettings {
        dt: 1e-5,
        warmup_cycles: 0.01,
        eval_cycles: 0.01,
    };
    for n in sizes {
        let batch = Batch::new(sim.clone(), vec![Params::default(); n]);
        let steps = batch.instance_steps();
        let t = Instant::now();
        let r = b.run(&batch, &|_| {}).expect("run");
        let wall = t.elapsed().as_secs_f64();
        assert!(r.iter().all(|r| r.indices.is_some()));
        println!(
            "N={n:7} steps/instance={} wall={wall:8.3} s  {:.3e} instance-steps/s",
            steps / n as u64,
            steps as f64 / wall
        );
    }
}
