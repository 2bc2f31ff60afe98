//! How a sweep is cut into durable chunks: the default chunk on a backend
//! and what a run holds in memory at once.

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
    match backend.resident_instances() {
        Some(r) => cpu.max(r.min(crate::sweep::expand::MAX_CHUNK)),
        None => cpu,
    }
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
