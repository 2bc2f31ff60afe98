use hexsweep::backends::{BackendOptions, Precision};
use hexsweep::batch::{Backend, Batch};
use hexsweep::config::{Params, SimSettings};
fn main() {
    let p64 = std::env::args().nth(1).as_deref() == Some("f64");
    let opts = BackendOptions {
        precision: if p64 { Precision::F64 } else { Precision::F32 },
        ..Default::default()
    };
    let work: u64 = std::env::var("WORK")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1 << 19);
    let b = hexsweep::gpu::GpuBackend::with_options(
        &opts,
        hexsweep::gpu::GpuOptions {
            work_per_dispatch: work,
            ..Default::default()
        },
        false,
    )
    .unwrap();
    eprintln!("{}", b.describe());
    eprintln!("probe {:?}", b.probe_compensated_sum(10000));
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 1.0,
    };
    let batch = Batch::new(sim, vec![Params::default(); 2]);
    let r = b.run(&batch, &|_| {}).unwrap();
    let w = hexsweep::reference::ReferenceBackend
        .run(&batch, &|_| {})
        .unwrap();
    println!("{:?}\n{:?}", r[0], w[0]);
}
