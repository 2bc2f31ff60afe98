//! Where a run's rows go as its chunks finish: one interface, `RowSink`,
//! that the one chunk loop (`chunk_compute::Chunks::run`) pushes rows into.
//! The durable folder's sink (`chunked::ChunkedRun`: append, checkpoint,
//! verify, rename) and the in-memory sink of a run without a folder
//! (`run`'s) are its two implementations.

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::sweep::refine::Refined;

/// Ids `start..end` (of the batch) were computed by `backend`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
    pub backend: String,
}

/// What a sink holds when it is opened.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Opened {
    /// The rows of the first `done` run positions are already in (a
    /// resume): the loop continues from there.
    At(usize),
    /// Every row is already in and published (a complete run resumed):
    /// which engine made which ids.
    Complete(Vec<Segment>),
}

/// A run's rows, taken a chunk at a time, in order.
pub(crate) trait RowSink {
    /// Opens the sink for the `total` rows of a run on `engine`.
    fn open(&mut self, total: usize, engine: &str) -> Result<Opened, Error>;

    /// Takes the rows of run positions `ids` (the next ones), computed on
    /// `engine`.
    fn push(&mut self, ids: Range<usize>, rows: Vec<Refined>, engine: &str) -> Result<(), Error>;

    /// Every row is in: verifies and publishes them, and says which engine
    /// made which ids.
    fn close(&mut self) -> Result<Vec<Segment>, Error>;
}

/// Adds ids `start..end`, made by `engine`, to `segments` (one segment per
/// run of ids made by one engine).
pub(crate) fn extend_segments(segments: &mut Vec<Segment>, ids: Range<usize>, engine: &str) {
    match segments.last_mut() {
        Some(s) if s.backend == engine && s.end == ids.start => s.end = ids.end,
        _ => segments.push(Segment {
            start: ids.start,
            end: ids.end,
            backend: engine.to_string(),
        }),
    }
}
