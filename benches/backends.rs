//! Criterion benchmarks: the reference, the CPU backend and the GPU engine on
//! small and medium batches of the paper's robot (`backend::bench::paper_batch`).
//! GPU timings include the wait for the device (a run returns only after its
//! results are read back).
//!
//! `cargo bench --bench backends -- --quick` for a fast pass.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hexsweep::backend::batch::Backend;
use hexsweep::backend::bench::paper_batch;
use hexsweep::backend::options::BackendOptions;
use hexsweep::backend::select::{self, BackendChoice};

const STEPS: u64 = 200;
const DT: f64 = 1e-5;

fn bench_backend(c: &mut Criterion, name: &str, backend: &dyn Backend, sizes: &[usize]) {
    let mut group = c.benchmark_group(name);
    group.sample_size(10);
    for &n in sizes {
        let batch = paper_batch(n, STEPS, DT);
        group.throughput(Throughput::Elements(n as u64 * STEPS));
        group.bench_with_input(BenchmarkId::new("instances", n), &batch, |b, batch| {
            b.iter(|| backend.run(batch, &|_| {}).expect("run"))
        });
    }
    group.finish();
}

fn benches(c: &mut Criterion) {
    let opts = BackendOptions::default();
    bench_backend(
        c,
        "reference",
        &hexsweep::backend::reference::ReferenceBackend::new(),
        &[1, 64],
    );
    match select::select(BackendChoice::Cpu, &opts) {
        Ok(cpu) => bench_backend(c, "cpu", cpu.as_ref(), &[64, 1024, 4096]),
        Err(e) => eprintln!("cpu backend unavailable: {e}"),
    }
    match select::select(BackendChoice::Gpu, &opts) {
        Ok(gpu) => bench_backend(c, "gpu", gpu.as_ref(), &[64, 1024, 16384]),
        Err(e) => eprintln!("skipping the GPU benchmarks: no adapter ({e})"),
    }
}

criterion_group!(all, benches);
criterion_main!(all);
