#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use hexsweep::Backend;
fn main() {
    let batch = parity_batch();
    let want = reference_results(&batch);
    let got = hexsweep::cpu::CpuBackend::new(2)
        .unwrap()
        .run(&batch, &|_| {})
        .unwrap();
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        let (g, w) = (g.indices.unwrap().to_array(), w.indices.unwrap().to_array());
        let rel: Vec<String> = g
            .iter()
            .zip(&w)
            .map(|(a, b)| format!("{:.1e}", (a - b).abs() / b.abs()))
            .collect();
        println!(
            "{i:2} {} eps_xF={:.4e} eps_xH={:.4e} kf_low={:.2} {:?}",
            rel.join(" "),
            w[6],
            w[4],
            batch.instances[i].kf_low,
            batch.instances[i].profile
        );
    }
}
