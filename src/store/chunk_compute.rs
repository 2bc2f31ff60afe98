//! One chunk's rows: refined per instance for `sim.dt = "auto"`
//! (`sweep::refine`, on the backend that runs the chunk), else at the
//! batch's step; and the progress a chunked run reports.

use crate::backend::batch::{Backend, Batch};
use crate::error::SimError;
use crate::store::chunked::{ChunkedRun, Progressing};
use crate::sweep::refine::{self, LevelRun, RefineSettings, Refined};

impl ChunkedRun<'_> {
    /// One chunk's rows on `backend`: refined per instance for `"auto"`,
    /// else at the batch's step. `levels` gathers what the levels ran.
    pub(crate) fn compute(
        &self,
        backend: &dyn Backend,
        sub: &Batch,
        progress: &Progressing,
        levels: &mut Vec<LevelRun>,
    ) -> Result<Vec<Refined>, SimError> {
        let Some(step) = &self.refine else {
            let dt = sub.sim.dt;
            let r = backend.run(sub, progress.done)?;
            return Ok(r.into_iter().map(|r| Refined::fixed(r, dt)).collect());
        };
        let s = RefineSettings::new(step, backend.is_f32());
        let (rows, ran) = refine::run(backend, sub, &s, progress.done, progress.grow)?;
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
}
