//! How much the indices move with the step size: relative error of each index
//! at dt = 1e-4 and 3e-5 against dt = 1e-5 (f64 reference), over the paper's
//! two cases and 16 instances of the parity set, one warm-up and one
//! evaluation cycle.
//!
//!     cargo run --release --example step_size

use hexsweep::backend::batch::{Backend, Batch};
use hexsweep::backend::reference::ReferenceBackend;
use hexsweep::catalogue::parity_set;
use hexsweep::model::indices::{INDEX_NAMES, N_INDICES};
use hexsweep::model::params::{Params, SimSettings};

fn main() {
    let mut instances = vec![
        Params::default(),
        Params {
            kf_low: 0.4,
            ..Params::default()
        },
    ];
    instances.extend(parity_set(16, 99));
    let run = |dt: f64| {
        let sim = SimSettings {
            dt,
            warmup_cycles: 1.0,
            eval_cycles: 1.0,
        };
        ReferenceBackend::new()
            .run(&Batch::new(sim, instances.clone()), &|_| {})
            .unwrap()
    };
    let fine = run(1e-5);
    println!(
        "relative error against dt = 1e-5 over {} instances: median / max",
        instances.len()
    );
    println!(
        "{:<8} {}",
        "dt",
        INDEX_NAMES.map(|n| format!("{n:>19}")).join("")
    );
    for dt in [1e-4, 3e-5] {
        let coarse = run(dt);
        let mut per_index: Vec<Vec<f64>> = vec![Vec::new(); N_INDICES];
        for (c, f) in coarse.iter().zip(&fine) {
            if let (Some(c), Some(f)) = (c.indices, f.indices) {
                let (c, f) = (c.to_array(), f.to_array());
                for (k, v) in per_index.iter_mut().enumerate() {
                    v.push(((c[k] - f[k]) / f[k]).abs());
                }
            }
        }
        let cells: Vec<String> = per_index
            .iter_mut()
            .map(|v| {
                v.sort_by(f64::total_cmp);
                format!("{:>9.1e} /{:>8.1e}", v[v.len() / 2], v[v.len() - 1])
            })
            .collect();
        println!("{:<8} {}", dt, cells.join(""));
    }
}
