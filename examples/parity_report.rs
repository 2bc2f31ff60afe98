//! Per-instance relative error of each index of a backend against the f64
//! reference on the catalogue's parity set (dt = 1e-4, 72 instances as drawn,
//! before the conformance suite's screening).
//!
//!     cargo run --release --example parity_report -- cpu|gpu|gpu-f64

use hexsweep::backend::batch::Backend;
use hexsweep::backend::options::{BackendOptions, Precision};
use hexsweep::backend::reference::ReferenceBackend;
use hexsweep::backend::select::{self, BackendChoice};
use hexsweep::catalogue::parity_batch;
use hexsweep::model::indices::INDEX_NAMES;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "cpu".into());
    let (choice, precision) = match which.as_str() {
        "cpu" => (BackendChoice::Cpu, Precision::F32),
        "gpu" => (BackendChoice::Gpu, Precision::F32),
        "gpu-f64" => (BackendChoice::Gpu, Precision::F64),
        other => panic!("unknown backend {other}: cpu, gpu or gpu-f64"),
    };
    let opts = BackendOptions {
        precision,
        ..Default::default()
    };
    let backend = select::select(choice, &opts).expect("backend");
    let batch = parity_batch(72);
    let want = ReferenceBackend::new().run(&batch, &|_| {}).unwrap();
    let got = backend.run(&batch, &|_| {}).unwrap();
    println!("{}", backend.describe());
    println!(
        "{:>3} {} {:>8} {:>9}",
        "id",
        INDEX_NAMES.map(|n| format!("{n:>8}")).join(""),
        "kf_low",
        "profile"
    );
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        let cells = match (g.indices, w.indices) {
            (Some(g), Some(w)) => g
                .to_array()
                .iter()
                .zip(w.to_array())
                .map(|(a, b)| format!("{:>8.1e}", ((a - b) / b).abs()))
                .collect::<String>(),
            _ => format!(
                "{:>64}",
                format!("{} vs {}", g.status.as_str(), w.status.as_str())
            ),
        };
        let p = &batch.instances[i];
        println!("{i:>3} {cells} {:>8.3} {:>9}", p.kf_low, p.profile);
    }
}
