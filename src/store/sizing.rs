//! How a sweep is cut into chunks: the default durable chunk on a backend,
//! the chunk of an interactive call, and what a run holds in memory at
//! once. The engines say what suits them (`Backend::chunk_hint`); this is
//! the one policy that decides.

use crate::backend::batch::Backend;
use crate::store::shard::Shard;
use crate::sweep::job::Job;

/// Default chunk size, in instance-steps: a few seconds on a CPU, well under
/// a second on a GPU; each chunk is made durable before the next starts.
pub(crate) const CHUNK_INSTANCE_STEPS: u64 = 200_000_000;

/// What a run of `job` (its shard `shard`) holds in memory, about: a chunk
/// at a time (`chunk`, or the default), the plots' rows, what grows with the
/// sweep, and every result with `keep_results`.
pub fn memory_use(
    job: &Job,
    shard: Option<Shard>,
    chunk: Option<usize>,
    keep_results: bool,
) -> crate::sweep::expand::MemoryUse {
    let ex = &job.expanded;
    let n = shard.map_or(ex.len(), |sh| sh.range(ex.len()).len());
    let steps = (ex.stats.work / ex.len().max(1) as f64 * n as f64) as u64;
    crate::sweep::expand::MemoryUse {
        chunk: chunk.unwrap_or_else(|| default_chunk(steps, n)),
        keep_results,
        // a shard draws no plots (merge draws them)
        plot_rows: if shard.is_some() {
            0
        } else {
            crate::sweep::plan::held_rows(ex.len(), &job.axes, &job.plan, job.pareto.is_some())
        },
        ..crate::sweep::expand::MemoryUse::new(n, job.keys().len(), ex.points.held_bytes())
    }
}

/// The default chunk of a sweep (or its shard) on `backend`: about
/// `CHUNK_INSTANCE_STEPS` of work (at least the three steps a refined
/// instance runs, for `"auto"`), and at least what the engine holds
/// resident at once (a GPU's sub-batch), within `MAX_CHUNK`.
pub(crate) fn chunk_for(job: &Job, backend: &dyn Backend, shard: Option<Shard>) -> usize {
    let ex = &job.expanded;
    let n = shard.map_or(ex.len(), |sh| sh.range(ex.len()).len());
    let steps = (ex.stats.work / ex.len().max(1) as f64 * n as f64) as u64;
    let cpu = default_chunk(job.work_least(steps), n);
    match backend.chunk_hint().resident {
        Some(r) => cpu.max(r.min(crate::sweep::expand::MAX_CHUNK)),
        None => cpu,
    }
}

/// The chunk of an interactive call in memory (Python's) on `backend`:
/// about half a second of the engine's work (`ChunkHint::brisk_steps`), so
/// that the progress moves; None (the durable chunk) where the engine has
/// no such size (the GPU engine, fed its resident batch). Ctrl-C does not
/// wait for a chunk's end: every engine answers the stop flag inside one.
pub fn brisk_chunk(job: &Job, backend: &dyn Backend) -> Option<usize> {
    let budget = backend.chunk_hint().brisk_steps?;
    let ex = &job.expanded;
    let per_instance = (ex.stats.instance_steps / ex.len().max(1) as u64).max(1);
    Some((budget / per_instance).max(1) as usize)
}

/// The default chunk: about `CHUNK_INSTANCE_STEPS` of work, at least 64
/// instances and at most `MAX_CHUNK`.
pub(crate) fn default_chunk(steps: u64, n: usize) -> usize {
    let per_instance = (steps / n.max(1) as u64).max(1);
    (CHUNK_INSTANCE_STEPS / per_instance).clamp(
        crate::sweep::expand::MIN_CHUNK as u64,
        crate::sweep::expand::MAX_CHUNK as u64,
    ) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::batch::{Batch, ChunkHint, InstanceResult, RunContext};
    use crate::error::SimError;

    /// An engine that says what suits it.
    struct Hinted(ChunkHint);
    impl Backend for Hinted {
        fn describe(&self) -> String {
            "hinted".into()
        }
        fn run_in(&self, _b: &Batch, _c: RunContext) -> Result<Vec<InstanceResult>, SimError> {
            Ok(Vec::new())
        }
        fn chunk_hint(&self) -> ChunkHint {
            self.0
        }
    }

    fn job() -> Job {
        let text = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
                    \"control.kf_low\" = { start = 0.1, stop = 0.9, steps = 5000 }\n\
                    [sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n";
        let cfg = crate::model::config::Config::from_toml_str(text, "s.toml").unwrap();
        Job::new(cfg, "s.toml", &Default::default()).unwrap()
    }

    #[test]
    fn the_chunks_follow_the_engines_hint() {
        let job = job();
        let ex = &job.expanded;
        let per = ex.stats.instance_steps / ex.len() as u64;
        assert_eq!(per, 10_000, "1 s of 1e-4 steps");
        let none = Hinted(ChunkHint::default());
        assert_eq!(brisk_chunk(&job, &none), None);
        let brisk = Hinted(ChunkHint {
            resident: None,
            brisk_steps: Some(2_000_000),
        });
        assert_eq!(brisk_chunk(&job, &brisk), Some(200));
        // a resident batch larger than the durable chunk raises it
        let plain = chunk_for(&job, &none, None);
        let big = Hinted(ChunkHint {
            resident: Some(plain + 100),
            brisk_steps: None,
        });
        assert_eq!(chunk_for(&job, &big, None), plain + 100);
        let cpu = crate::backend::cpu::CpuBackend::new(2).unwrap();
        assert_eq!(brisk_chunk(&job, &cpu), Some(800), "4e6 × 2 threads / 1e4");
    }
}
