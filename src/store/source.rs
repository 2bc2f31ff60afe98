//! The instances of a chunked run, made a chunk at a time: a sweep's are
//! never all in memory at once (a plain `Batch` is a source too).

use std::ops::Range;

use crate::backend::batch::Batch;
use crate::model::params::SimSettings;
use crate::sweep::expand::Expanded;

/// The instances of a chunked run.
pub(crate) trait ChunkSource: Sync {
    /// The number of instances.
    fn len(&self) -> usize;

    /// The instances `ids` as a batch.
    fn batch(&self, ids: Range<usize>) -> Batch;
    /// The instance-steps of `ids`.
    fn steps(&self, ids: Range<usize>) -> u64;
}

impl ChunkSource for Batch {
    fn len(&self) -> usize {
        self.instances.len()
    }
    fn batch(&self, ids: Range<usize>) -> Batch {
        Batch::new(self.sim.clone(), self.instances[ids].to_vec())
    }
    fn steps(&self, ids: Range<usize>) -> u64 {
        ids.map(|i| self.windows(i).total()).sum()
    }
}

/// The sweep ids `ids` run with `sim` (local id `i` is sweep id
/// `ids.start + i`).
pub(crate) struct SweepSlice<'a> {
    pub expanded: &'a Expanded,
    pub ids: Range<usize>,
    pub sim: SimSettings,
}

impl SweepSlice<'_> {
    fn global(&self, r: Range<usize>) -> Range<usize> {
        self.ids.start + r.start..self.ids.start + r.end
    }
}

impl ChunkSource for SweepSlice<'_> {
    fn len(&self) -> usize {
        self.ids.len()
    }
    fn batch(&self, r: Range<usize>) -> Batch {
        self.expanded.batch(self.global(r), &self.sim)
    }
    fn steps(&self, r: Range<usize>) -> u64 {
        self.expanded.steps(self.global(r), &self.sim)
    }
}
