//! The chunks of a run, on a backend: one chunk's rows (as the run's step
//! policy makes them, `sweep::policy`, on the backend that runs the
//! chunk), the fallback engine taking over when one fails, and the one
//! chunk loop that pushes each chunk's rows into the run's sink
//! (`store::sink`: the durable folder, or memory).

use std::sync::atomic::{AtomicBool, Ordering};

use crate::backend::batch::{Backend, Batch, RunContext};
use crate::error::{Error, SimError};
use crate::observe::{RunObserver, Warning, WarningKind};
use crate::store::sink::{Opened, RowSink, Segment};
use crate::store::source::ChunkSource;
use crate::sweep::policy::StepPolicy;
use crate::sweep::refine::{LevelRun, Refined};

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Every instance ran; the sink is closed (a folder's `results.csv`
    /// complete and verified).
    Complete {
        /// Which engine computed which ids.
        segments: Vec<Segment>,
        /// Instances computed by this process (not recovered).
        computed: usize,
        /// What each refinement level ran in this process (`"auto"`).
        levels: Vec<LevelRun>,
    },
    /// Stopped between chunks (or inside one, where the engine answers).
    Interrupted {
        /// The instances whose rows are in the sink (the chunks written).
        done: usize,
        /// The instances of the folder's run.
        total: usize,
    },
}

/// How a run computes its chunks.
pub(crate) struct Chunks<'a> {
    /// Instances per chunk.
    pub chunk: usize,
    /// How each row's step is chosen (and its work counted).
    pub policy: &'a dyn StepPolicy,
    /// Told of the instance-steps done (and announced, for `"auto"`) and of
    /// an engine that fails.
    pub observer: &'a dyn RunObserver,
    /// Set (by Ctrl-C) to stop: answered between chunks and, by the engine,
    /// inside one.
    pub stop: Option<&'a AtomicBool>,
}

impl Chunks<'_> {
    /// One chunk's rows on `backend`, as the policy makes them. `levels`
    /// gathers what each step ran.
    pub(crate) fn compute(
        &self,
        backend: &dyn Backend,
        sub: &Batch,
        levels: &mut Vec<LevelRun>,
    ) -> Result<Vec<Refined>, SimError> {
        let obs = self.observer;
        let advance = |s| obs.advance(s);
        let ctx = RunContext::new(&advance).stopping_on(self.stop);
        let (rows, ran) = self.policy.rows(backend, sub, ctx, &|s, what| {
            obs.grow(s);
            obs.stage(what);
        })?;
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

    /// Runs `source` a chunk at a time into `sink`: opened first (a
    /// resume continues after the rows it already holds), each chunk's rows
    /// pushed as they are made, closed when all are in. The stop flag is
    /// honoured between chunks (and inside one, where the engine answers
    /// it): `Outcome::Interrupted`. The observer is told of the
    /// instance-steps done, by the backend as it goes (and at once for
    /// recovered rows).
    pub(crate) fn run(
        &self,
        backend: &dyn Backend,
        fallback: Option<&dyn Backend>,
        source: &dyn ChunkSource,
        sink: &mut dyn RowSink,
    ) -> Result<Outcome, Error> {
        let total = source.len();
        let obs = self.observer;
        let mut done = match sink.open(total, &backend.identity())? {
            Opened::At(done) => done.min(total),
            Opened::Complete(segments) => {
                obs.advance(source.steps(0..total));
                return Ok(Outcome::Complete {
                    segments,
                    computed: 0,
                    levels: Vec::new(),
                });
            }
        };
        let first_done = done;
        obs.advance(source.steps(0..done));
        let mut levels = Vec::new();
        let mut active = backend;
        while done < total {
            let interrupted = Outcome::Interrupted { done, total };
            if self.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Ok(interrupted);
            }
            let end = done.saturating_add(self.chunk.max(1)).min(total);
            let sub = source.batch(done..end);
            let rows = match self.compute_or_fall_back(
                &mut active,
                fallback,
                &sub,
                total - done,
                &mut levels,
            ) {
                Ok(r) => r,
                // Ctrl-C answered inside the chunk: it is done again on resume
                Err(Error::Sim(SimError::Stopped)) => return Ok(interrupted),
                Err(e) => return Err(e),
            };
            sink.push(done..end, rows, &active.identity())?;
            done = end;
        }
        Ok(Outcome::Complete {
            segments: sink.close()?,
            computed: done - first_done,
            levels,
        })
    }
}
