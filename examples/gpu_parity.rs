//! Per-instance relative error of each index, GPU engine (`f32` or `f64`)
//! against the f64 reference on the parity set (dt = 1e-4); NOSWITCH=1 sets
//! kf_high = kf_low. `cargo run --release --example gpu_parity -- f32`
use hexsweep::backends::{BackendOptions, Precision};
use hexsweep::batch::{Backend, Batch};
use hexsweep::config::{Params, Profile, SimSettings};
use rand::{Rng, SeedableRng};
fn parity_set(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| Params {
            kp: rng.random_range(1000.0..4000.0),
            kd: rng.random_range(20.0..100.0),
            kf_low: rng.random_range(0.2..0.95),
            kf_high: rng.random_range(0.5..1.0),
            foot_threshold: rng.random_range(0.0..0.03),
            profile: if i % 2 == 0 {
                Profile::Cycloid
            } else {
                Profile::Sinusoid
            },
            foot_clearance: rng.random_range(0.05..0.15),
            duty_factor: rng.random_range(0.5..0.62),
            velocity: rng.random_range(0.8..1.2),
            ..Params::default()
        })
        .collect()
}
fn main() {
    let p64 = std::env::args().nth(1).as_deref() == Some("f64");
    let opts = BackendOptions {
        precision: if p64 { Precision::F64 } else { Precision::F32 },
        ..Default::default()
    };
    let b = hexsweep::gpu::GpuBackend::new(&opts).unwrap();
    let batch = Batch::new(
        SimSettings {
            dt: 1e-4,
            warmup_cycles: 0.5,
            eval_cycles: 1.0,
        },
        {
            let mut set = parity_set(64, 20261213);
            if std::env::var("NOSWITCH").is_ok() {
                for p in set.iter_mut() {
                    p.kf_high = p.kf_low;
                }
            }
            set
        },
    );
    let r = b.run(&batch, &|_| {}).unwrap();
    let w = hexsweep::reference::ReferenceBackend
        .run(&batch, &|_| {})
        .unwrap();
    for i in 0..64 {
        if let (Some(g), Some(x)) = (r[i].indices, w[i].indices) {
            let e: Vec<String> = g
                .to_array()
                .iter()
                .zip(x.to_array())
                .map(|(a, b)| format!("{:.0e}", (a - b).abs() / b.abs()))
                .collect();
            let p = &batch.instances[i];
            println!(
                "{i:2} {} | kfl {:.2} kfh {:.2} yf0 {:.4} beta {:.3} v {:.3}",
                e.join(" "),
                p.kf_low,
                p.kf_high,
                p.foot_threshold,
                p.duty_factor,
                p.velocity
            );
        } else {
            println!("{i} {:?} {:?}", r[i].status, w[i].status);
        }
    }
}
