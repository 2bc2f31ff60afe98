//! The batched CPU backend: instances in blocks of `W` = 8 f64 lanes
//! (structure of arrays, `kernel::Block`), blocks spread over a dedicated
//! rayon pool. The lane code is branch-free and calls no libm, so LLVM
//! vectorises it; at run time the widest available instruction set is
//! chosen (AVX-512, AVX2+FMA, or the portable build).
//!
//! Set `HEXSWEEP_CPU_ISA=portable|avx2|avx512` to force one (for
//! measurements; an unavailable choice falls back to the best available).
//!
//! Why f64: an f32x16 version (commit history) missed the parity tolerance
//! of eps_xF (3.1e-3 > 2e-3) on a near-collapse instance of the parity set,
//! whose indices amplify per-step rounding ~1e3–1e4 times; f64 lanes with
//! f64-accurate polynomial trigonometry match the reference to ~6e-7
//! (dt = 1e-4) and ~1e-9 (dt = 1e-5). Blocks whose lanes all walk the
//! tripod (β = ½) compute the desired joints once per phase group.
//!
//! Results are independent of the thread count and of the other instances
//! of the batch, bit for bit for a given instruction set (each lane's
//! arithmetic depends on its own inputs only).

pub(crate) mod block_params;
mod cut;
mod events;
pub(crate) mod kernel;
pub(crate) mod lanes;
pub(crate) mod leg;
pub(crate) mod math;
#[cfg(test)]
mod twin_tests;

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::backend::batch::{Backend, Batch, InstanceResult, Progress, RunContext};
use crate::error::SimError;
use crate::model::params::{Params, Windows};
use kernel::{Block, CHUNK};
use lanes::{AVX2, AVX512, PORTABLE, W};

/// The instruction set the kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The portable build: no FMA, whatever vectorisation LLVM finds for the baseline target.
    Portable,
    /// AVX2 with FMA (`mul_add` fuses); chosen when the CPU has both.
    Avx2,
    /// AVX-512 (F, BW, DQ, VL): the common lane operations on `__m512d`, 8 f64 at once.
    Avx512,
}

impl Isa {
    /// The name in the backend's description, `cpu (2 threads, f64x8, avx2+fma)`: `portable`,
    /// `avx2+fma` or `avx512`.
    pub fn as_str(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2+fma",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this machine can run it.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                Isa::Avx2.available()
                    && is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx512bw")
                    && is_x86_feature_detected!("avx512dq")
                    && is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The best available, or the one named by `HEXSWEEP_CPU_ISA` if it is
    /// available.
    pub fn detect() -> Isa {
        let forced = match std::env::var("HEXSWEEP_CPU_ISA").ok().as_deref() {
            Some("portable") => Some(Isa::Portable),
            Some("avx2") => Some(Isa::Avx2),
            Some("avx512") => Some(Isa::Avx512),
            _ => None,
        };
        if let Some(i) = forced.filter(|i| i.available()) {
            return i;
        }
        [Isa::Avx512, Isa::Avx2]
            .into_iter()
            .find(|i| i.available())
            .unwrap_or(Isa::Portable)
    }
}

fn chunk_portable(b: &mut Block, k0: u64, k1: u64) -> u64 {
    b.run_chunk::<PORTABLE>(k0, k1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn chunk_avx2(b: &mut Block, k0: u64, k1: u64) -> u64 {
    b.run_chunk::<AVX2>(k0, k1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
unsafe fn chunk_avx512(b: &mut Block, k0: u64, k1: u64) -> u64 {
    b.run_chunk::<AVX512>(k0, k1)
}

/// Runs steps [k0, k1) of a block with the kernel for `isa`.
fn run_chunk(isa: Isa, b: &mut Block, k0: u64, k1: u64) -> u64 {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Isa::detect` chose these only where the CPU has them.
        Isa::Avx512 => unsafe { chunk_avx512(b, k0, k1) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx2 => unsafe { chunk_avx2(b, k0, k1) },
        _ => chunk_portable(b, k0, k1),
    }
}

/// Runs a block to its end (every lane finished or diverged), looking at
/// `stop` between chunks of `CHUNK` steps: once it is set the block is
/// left unfinished and `SimError::Stopped` returned.
fn run_block(
    isa: Isa,
    b: &mut Block,
    progress: Progress,
    stop: Option<&AtomicBool>,
) -> Result<(), SimError> {
    let steps = b.steps();
    let mut k = 0;
    let mut pending = 0;
    while k < steps {
        if stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Err(SimError::Stopped);
        }
        let k1 = (k + CHUNK).min(steps);
        pending += run_chunk(isa, b, k, k1);
        k = k1;
        if pending >= 8 * CHUNK * W as u64 {
            progress(pending);
            pending = 0;
        }
        if b.finished(k) {
            break;
        }
    }
    b.check_final();
    if pending > 0 {
        progress(pending);
    }
    Ok(())
}

/// The batched CPU backend. A run's stop flag (`RunContext::stop`) ends it
/// with `SimError::Stopped` within a chunk of `CHUNK` steps of the flag's
/// being set (well under a millisecond a block), inside a long instance
/// too.
pub struct CpuBackend {
    threads: usize,
    isa: Isa,
    pool: rayon::ThreadPool,
}

/// About half a second of the cpu backend's work per thread, in
/// instance-steps (`ChunkHint::brisk_steps`).
const BRISK_STEPS_PER_THREAD: u64 = 4_000_000;

impl CpuBackend {
    /// A backend on `threads` threads (0: all cores).
    pub fn new(threads: usize) -> Result<Self, SimError> {
        Self::with_isa(threads, Isa::detect())
    }

    /// A backend with a given instruction set (it must be available).
    pub fn with_isa(threads: usize, isa: Isa) -> Result<Self, SimError> {
        if !isa.available() {
            return Err(SimError::Unavailable(format!(
                "the CPU has no {}",
                isa.as_str()
            )));
        }
        let threads = if threads == 0 {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        } else {
            threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("hexsweep-cpu-{i}"))
            .build()
            .map_err(|e| SimError::Unavailable(format!("cannot start {threads} threads: {e}")))?;
        Ok(CpuBackend { threads, isa, pool })
    }

    /// The threads of the backend's own rayon pool.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The instruction set the kernel runs with.
    pub fn isa(&self) -> Isa {
        self.isa
    }
}

impl Backend for CpuBackend {
    fn kind(&self) -> Option<crate::backend::batch::BackendKind> {
        Some(crate::backend::batch::BackendKind::Cpu)
    }

    /// `cpu (f64x8, avx512)`: the lanes and the instruction set (the
    /// thread count does not change a result).
    fn identity(&self) -> String {
        format!("cpu (f64x{W}, {})", self.isa.as_str())
    }

    fn chunk_hint(&self) -> crate::backend::batch::ChunkHint {
        crate::backend::batch::ChunkHint {
            resident: None,
            brisk_steps: Some(BRISK_STEPS_PER_THREAD * self.threads as u64),
        }
    }

    fn describe(&self) -> String {
        format!(
            "cpu ({} thread{}, f64x{W}, {})",
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            self.isa.as_str()
        )
    }

    fn run_in(&self, batch: &Batch, ctx: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        let (progress, stop) = (ctx.progress, ctx.stop);
        let n = batch.instances.len();
        if n == 0 {
            return Ok(Vec::new());
        }
        // Instances of similar length share a block, so that few lanes
        // idle, and tripod-gait instances share blocks (`block_params::is_tripod`).
        let windows: Vec<_> = (0..n).map(|i| batch.windows(i)).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| {
            (
                windows[i].total(),
                !block_params::is_tripod(&batch.instances[i]),
            )
        });
        let sim = &batch.sim;
        let isa = self.isa;
        // each block's rows are read in the worker that ran it: a block
        // (about 8 KB) is neither kept nor moved (collecting 32768 blocks of
        // a chunk through a Result cost a copy of each and ~250 MB, #29)
        let rows: Vec<Vec<InstanceResult>> = self.pool.install(|| {
            order
                .par_chunks(W)
                .map(|idx| {
                    let ps: Vec<&Params> = idx.iter().map(|&i| &batch.instances[i]).collect();
                    let mut b = Block::new(&ps, sim);
                    run_block(isa, &mut b, progress, stop)?;
                    Ok(block_results(&b, idx, batch, &windows))
                })
                .collect::<Result<_, SimError>>()
        })?;
        let mut out = vec![InstanceResult::diverged(f64::NAN, f64::NAN); n];
        for (r, idx) in rows.into_iter().zip(order.chunks(W)) {
            for (r, &i) in r.into_iter().zip(idx) {
                out[i] = r;
            }
        }
        Ok(out)
    }
}

/// The results of a block's lanes, in order: the instances `idx` of
/// `batch` (whose windows are `windows`).
fn block_results(
    b: &Block,
    idx: &[usize],
    batch: &Batch,
    windows: &[Windows],
) -> Vec<InstanceResult> {
    let sim = &batch.sim;
    idx.iter()
        .enumerate()
        .map(|(l, &i)| {
            let clear = b.min_clear[l];
            match b.stopped[l] {
                Some((k, status)) => {
                    InstanceResult::stopped(status, (k + 1) as f64 * sim.dt, clear)
                }
                None => InstanceResult::finished(
                    b.sums(l).finish(&batch.instances[i], sim, windows[i].eval),
                    clear,
                    windows[i].total() as f64 * sim.dt,
                )
                .with_peaks(b.peaks(l)),
            }
        })
        .collect()
}
