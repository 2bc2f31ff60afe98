//! The chunks of a run, on a backend: one chunk's rows (refined per
//! instance for `sim.dt = "auto"`, `sweep::refine`, on the backend that
//! runs the chunk; else at the batch's step), the fallback engine taking
//! over when one fails, and the in-memory run (the chunk loop without a
//! folder: the Python bindings, `tune`, `figures`).

use std::sync::atomic::{AtomicBool, Ordering};

use crate::backend::batch::{engine_identity, Backend, Batch};
use crate::error::{Error, SimError};
use crate::model::params::StepSettings;
use crate::observe::{RunObserver, Warning, WarningKind};
use crate::store::source::ChunkSource;
use crate::sweep::refine::{self, LevelRun, RefineSettings, Refined};
use serde::{Deserialize, Serialize};

/// Ids `start..end` (of the batch) were computed by `backend`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    pub start: usize,
    pub end: usize,
    pub backend: String,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Every instance ran; `results.csv` is complete and verified.
    Complete {
        /// Which engine computed which ids.
        segments: Vec<Segment>,
        /// Instances computed by this process (not recovered).
        computed: usize,
        /// What each refinement level ran in this process (`"auto"`).
        levels: Vec<LevelRun>,
    },
    /// Stopped between chunks; `--resume` continues.
    Interrupted {
        /// The instances whose results are durable (the chunks written).
        done: usize,
        /// The instances of the folder's run.
        total: usize,
    },
}

/// How a run computes its chunks.
pub(crate) struct Chunks<'a> {
    /// Instances per chunk.
    pub chunk: usize,
    /// `sim.dt = "auto"`: each chunk is refined per instance
    /// (`sweep::refine`) on the backend that runs it.
    pub refine: Option<StepSettings>,
    /// Told of the instance-steps done (and announced, for `"auto"`) and of
    /// an engine that fails.
    pub observer: &'a dyn RunObserver,
}

/// What a run in memory made.
pub(crate) struct MemoryRun {
    /// How it ended (`Outcome::Interrupted` when stopped).
    pub outcome: Outcome,
    /// Each instance's row, in order (the first `done` when interrupted).
    pub rows: Vec<Refined>,
}

impl Chunks<'_> {
    /// One chunk's rows on `backend`: refined per instance for `"auto"`,
    /// else at the batch's step. `levels` gathers what the levels ran.
    pub(crate) fn compute(
        &self,
        backend: &dyn Backend,
        sub: &Batch,
        levels: &mut Vec<LevelRun>,
    ) -> Result<Vec<Refined>, SimError> {
        let obs = self.observer;
        let Some(step) = &self.refine else {
            let dt = sub.sim.dt;
            let r = backend.run(sub, &|s| obs.advance(s))?;
            return Ok(r.into_iter().map(|r| Refined::fixed(r, dt)).collect());
        };
        let s = RefineSettings::new(step, backend.is_f32());
        let (rows, ran) = refine::run(backend, sub, &s, &|s| obs.advance(s), &|s| obs.grow(s))?;
        for l in ran {
            match levels.iter_mut().find(|m| m.dt == l.dt) {
                Some(m) => {
                    m.instances += l.instances;
                    m.instance_steps += l.instance_steps;
                    m.wall_s += l.wall_s;
                }
                None => levels.push(l),
            }
        }
        levels.sort_by(|a, b| b.dt.total_cmp(&a.dt));
        Ok(rows)
    }

    /// One chunk on `*active`; when that engine fails, on `fallback`, which
    /// then stays active for the `remaining` instances (the observer is
    /// warned). Ctrl-C answered inside the chunk is `SimError::Stopped`.
    pub(crate) fn compute_or_fall_back<'b>(
        &self,
        active: &mut &'b dyn Backend,
        fallback: Option<&'b dyn Backend>,
        sub: &Batch,
        remaining: usize,
        levels: &mut Vec<LevelRun>,
    ) -> Result<Vec<Refined>, Error> {
        let rows = match self.compute(*active, sub, levels) {
            Ok(r) => r,
            Err(e @ SimError::Stopped) => return Err(e.into()),
            Err(e) => match fallback {
                Some(fb) if !std::ptr::addr_eq(*active, fb) => {
                    self.observer.warning(&Warning::new(
                        WarningKind::Fallback,
                        format!(
                            "{} failed ({e}); running the remaining {remaining} instances on {}",
                            active.describe(),
                            fb.describe()
                        ),
                    ));
                    *active = fb;
                    self.compute(fb, sub, levels)?
                }
                _ => return Err(e.into()),
            },
        };
        if rows.len() != sub.instances.len() {
            return Err(SimError::Unavailable(format!(
                "{} returned {} results for {} instances",
                active.describe(),
                rows.len(),
                sub.instances.len()
            ))
            .into());
        }
        Ok(rows)
    }

    /// Runs `source` a chunk at a time and keeps every row in memory;
    /// `stop` is honoured between chunks (and inside one, where the engine
    /// answers it).
    pub fn run_in_memory(
        &self,
        backend: &dyn Backend,
        fallback: Option<&dyn Backend>,
        source: &dyn ChunkSource,
        stop: &AtomicBool,
    ) -> Result<MemoryRun, Error> {
        let total = source.len();
        let mut rows = Vec::with_capacity(total);
        let mut levels = Vec::new();
        let mut segments: Vec<Segment> = Vec::new();
        let mut active = backend;
        while rows.len() < total {
            let done = rows.len();
            let interrupted = Outcome::Interrupted { done, total };
            if stop.load(Ordering::SeqCst) {
                return Ok(MemoryRun {
                    outcome: interrupted,
                    rows,
                });
            }
            let end = done.saturating_add(self.chunk.max(1)).min(total);
            let sub = source.batch(done..end);
            match self.compute_or_fall_back(&mut active, fallback, &sub, total - done, &mut levels)
            {
                Ok(r) => rows.extend(r),
                Err(Error::Sim(SimError::Stopped)) => {
                    return Ok(MemoryRun {
                        outcome: interrupted,
                        rows,
                    })
                }
                Err(e) => return Err(e),
            }
            let engine = engine_identity(&active.describe());
            match segments.last_mut() {
                Some(s) if s.backend == engine => s.end = end,
                _ => segments.push(Segment {
                    start: done,
                    end,
                    backend: engine,
                }),
            }
        }
        Ok(MemoryRun {
            outcome: Outcome::Complete {
                segments,
                computed: total,
                levels,
            },
            rows,
        })
    }
}
