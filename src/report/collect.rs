//! One pass over a finished sweep's `results.csv`, row by row, keeping only
//! what the report needs: the status counts, the rows the plots draw
//! (thinned evenly beyond `PLOT_ROWS`, and the figures say so), the Pareto
//! front (exact, kept a block at a time), the results of the sampled ids
//! (the step check, the spot checks), and every result only when asked.
//! Memory is bounded by those, not by the sweep.

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use crate::backend::batch::{InstanceResult, Status};
use crate::error::Error;
use crate::model::params::Value;
use crate::store::results::scan_results;
use crate::sweep::expand::PLOT_ROWS;
use crate::sweep::job::Job;
use crate::sweep::plan::PlotPlan;
use crate::sweep::tune::pareto_front;

/// The rows a figure draws.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    pub ids: Vec<usize>,
    pub points: Vec<Vec<Value>>,
    pub results: Vec<InstanceResult>,
}

impl Rows {
    fn push(&mut self, id: usize, point: Vec<Value>, r: InstanceResult) {
        self.ids.push(id);
        self.points.push(point);
        self.results.push(r);
    }
}

/// Which rows the plot plan draws: those on its fixed values, every
/// `stride`-th value of an axis (or every `stride`-th id for scattered
/// samples) once there are more than `PLOT_ROWS`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSelect {
    fixed: Vec<(usize, Value)>,
    /// (axis, its value → position, stride) for grid figures.
    axes: Vec<(usize, HashMap<u64, usize>, usize)>,
    /// Every `id_stride`-th id (scattered samples).
    id_stride: usize,
    /// What the figures say of the thinning.
    pub note: Option<String>,
}

fn bits(v: &Value) -> u64 {
    match v {
        Value::Num(x) => (if *x == 0.0 { 0.0f64 } else { *x }).to_bits(),
        Value::Profile(p) => *p as u64,
    }
}

/// Every `stride`-th value of `values` (the first and then on), for a
/// figure that draws at most `cap` of them.
pub fn stride_for(len: usize, cap: usize) -> usize {
    len.div_ceil(cap.max(1)).max(1)
}

impl PlotSelect {
    pub fn new(job: &Job) -> PlotSelect {
        let n = job.expanded.len();
        let position = |a: usize| -> HashMap<u64, usize> {
            let mut m = HashMap::new();
            for (i, v) in job.axes[a].values.iter().enumerate() {
                m.entry(bits(v)).or_insert(i);
            }
            m
        };
        let mut s = PlotSelect {
            fixed: Vec::new(),
            axes: Vec::new(),
            id_stride: 1,
            note: None,
        };
        let scattered = |s: &mut PlotSelect| {
            s.id_stride = stride_for(n, PLOT_ROWS);
            if s.id_stride > 1 {
                s.note = Some(format!(
                    "every {} instance drawn ({} of {n})",
                    ordinal(s.id_stride),
                    n.div_ceil(s.id_stride)
                ));
            }
        };
        match &job.plan {
            PlotPlan::None(_) => {}
            PlotPlan::Samples { .. } => scattered(&mut s),
            PlotPlan::Lines {
                x,
                series,
                fixed,
                scattered: sc,
            } => {
                s.fixed = fixed.clone();
                if *sc {
                    scattered(&mut s);
                } else {
                    let per_x = series.map_or(1, |a| job.axes[a].values.len());
                    let len = job.axes[*x].values.len();
                    let stride = stride_for(len, PLOT_ROWS / per_x.max(1));
                    if stride > 1 {
                        s.note = Some(format!(
                            "every {} value of {} drawn",
                            ordinal(stride),
                            job.axes[*x].key
                        ));
                    }
                    s.axes.push((*x, position(*x), stride));
                }
            }
            PlotPlan::Heat { x, y, fixed } => {
                s.fixed = fixed.clone();
                let (lx, ly) = (job.axes[*x].values.len(), job.axes[*y].values.len());
                // about the same thinning on both axes
                let side = (PLOT_ROWS as f64).sqrt() as usize;
                let (sx, sy) = if lx * ly <= PLOT_ROWS {
                    (1, 1)
                } else if lx <= side {
                    (1, stride_for(ly, PLOT_ROWS / lx))
                } else if ly <= side {
                    (stride_for(lx, PLOT_ROWS / ly), 1)
                } else {
                    (stride_for(lx, side), stride_for(ly, side))
                };
                let mut parts = Vec::new();
                for (a, st) in [(*x, sx), (*y, sy)] {
                    if st > 1 {
                        parts.push(format!(
                            "every {} value of {}",
                            ordinal(st),
                            job.axes[a].key
                        ));
                    }
                    s.axes.push((a, position(a), st));
                }
                if !parts.is_empty() {
                    s.note = Some(format!("{} drawn", parts.join(" and ")));
                }
            }
        }
        s
    }

    /// The stride on axis `a` (1 when it is not thinned).
    pub fn stride(&self, a: usize) -> usize {
        self.axes
            .iter()
            .find(|(b, _, _)| *b == a)
            .map_or(1, |(_, _, s)| *s)
    }

    /// Whether the plots draw point `id`.
    pub fn wants(&self, id: usize, point: &[Value]) -> bool {
        id.is_multiple_of(self.id_stride)
            && self.fixed.iter().all(|(a, v)| point[*a] == *v)
            && self.axes.iter().all(|(a, pos, st)| {
                pos.get(&bits(&point[*a]))
                    .is_some_and(|i| i.is_multiple_of(*st))
            })
    }
}

fn ordinal(k: usize) -> String {
    let suffix = match (k % 10, k % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{k}{suffix}")
}

/// The Pareto front of two minimised indices, computed over blocks of rows:
/// the front of the rows so far and the next block is the front of all of
/// them (a dominated row stays dominated), so memory is the front and one
/// block.
#[derive(Clone, Debug)]
pub struct ParetoStream {
    a: usize,
    b: usize,
    ids: Vec<usize>,
    results: Vec<InstanceResult>,
    /// How many of the held rows are the front (the rest is the block).
    front: usize,
}

const PARETO_BLOCK: usize = 1 << 16;

impl ParetoStream {
    pub fn new(a: usize, b: usize) -> ParetoStream {
        ParetoStream {
            a,
            b,
            ids: Vec::new(),
            results: Vec::new(),
            front: 0,
        }
    }

    pub fn push(&mut self, id: usize, r: InstanceResult) {
        if r.indices.is_none() {
            return;
        }
        self.ids.push(id);
        self.results.push(r);
        if self.ids.len() - self.front >= PARETO_BLOCK {
            self.reduce();
        }
    }

    fn reduce(&mut self) {
        // pareto_front keeps equal rows in input order: ids stay ascending
        let mut keep = pareto_front(&self.results, self.a, self.b);
        keep.sort_unstable();
        self.ids = keep.iter().map(|&i| self.ids[i]).collect();
        self.results = keep.iter().map(|&i| self.results[i]).collect();
        self.front = self.ids.len();
    }

    /// The front's sweep ids and results, sorted as `pareto_front` sorts.
    pub fn finish(mut self) -> Vec<(usize, InstanceResult)> {
        self.reduce();
        pareto_front(&self.results, self.a, self.b)
            .into_iter()
            .map(|i| (self.ids[i], self.results[i]))
            .collect()
    }
}

/// What a pass is asked to keep.
#[derive(Clone, Debug, Default)]
pub struct Wants {
    /// The rows of the plot plan.
    pub plots: bool,
    /// The Pareto front of these two indices, and a thinned background.
    pub pareto: Option<(usize, usize)>,
    /// Sweep ids (sorted) whose results are wanted.
    pub samples: Vec<usize>,
    /// Every result, in order.
    pub all: bool,
}

/// What a pass kept.
#[derive(Clone, Debug, Default)]
pub struct Collected {
    pub rows: usize,
    pub diverged: usize,
    pub fallen: usize,
    pub plot: Rows,
    pub plot_note: Option<String>,
    /// The front (sweep ids and results, in the front's order).
    pub front: Vec<(usize, InstanceResult)>,
    /// Every `pareto_stride`-th instance, for the Pareto figure.
    pub background: Rows,
    pub pareto_stride: usize,
    /// The results of `Wants::samples`, in that order.
    pub sampled: Vec<InstanceResult>,
    pub all: Vec<InstanceResult>,
}

/// Reads `path` (the results of sweep ids `ids`, each once, in order) and
/// keeps what `wants` asks for.
pub fn collect(
    job: &Job,
    path: &Path,
    ids: Range<usize>,
    wants: &Wants,
) -> Result<Collected, Error> {
    let select = wants.plots.then(|| PlotSelect::new(job));
    let mut pareto = wants.pareto.map(|(a, b)| ParetoStream::new(a, b));
    let pareto_stride = stride_for(ids.len(), PLOT_ROWS);
    let mut c = Collected {
        plot_note: select.as_ref().and_then(|s| s.note.clone()),
        pareto_stride,
        ..Collected::default()
    };
    let mut next_sample = 0;
    let mut expected = ids.start;
    let bad_ids = || Error::Input {
        path: path.display().to_string(),
        message: format!(
            "the ids are not those of the sweep ({}..{}), each once, in order",
            ids.start, ids.end
        ),
    };
    scan_results(path, &mut |id, r, _| {
        if id != expected || id >= ids.end {
            return Err(bad_ids());
        }
        expected += 1;
        c.rows += 1;
        match r.status {
            Status::Diverged => c.diverged += 1,
            Status::Fallen => c.fallen += 1,
            Status::Ok => {}
        }
        if let Some(s) = &select {
            let p = job.expanded.point(id);
            if s.wants(id, &p) {
                c.plot.push(id, p, r);
            }
        }
        if let Some(p) = pareto.as_mut() {
            p.push(id, r);
            if (id - ids.start).is_multiple_of(pareto_stride) {
                c.background.push(id, job.expanded.point(id), r);
            }
        }
        while next_sample < wants.samples.len() && wants.samples[next_sample] == id {
            c.sampled.push(r);
            next_sample += 1;
        }
        if wants.all {
            c.all.push(r);
        }
        Ok(())
    })?;
    if expected != ids.end {
        return Err(bad_ids());
    }
    if let Some(p) = pareto {
        c.front = p.finish();
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::indices::Indices;

    #[test]
    fn the_front_kept_a_block_at_a_time_is_the_front_of_all() {
        let mut rng = crate::sweep::points::SplitMix64::new(9);
        let results: Vec<InstanceResult> = (0..3 * PARETO_BLOCK + 17)
            .map(|i| {
                if i % 97 == 0 {
                    return InstanceResult::diverged(0.1, 0.0);
                }
                let mut v = [0.0; 8];
                // a trade-off with coarse values: a long front, with ties
                // and duplicates on it
                let u = rng.next_f64();
                v[0] = (u * 200.0).floor();
                v[4] = ((1.0 - u) * 200.0 + rng.next_f64() * 20.0).floor();
                InstanceResult::ok(Indices::from_array(v), 0.1)
            })
            .collect();
        let want: Vec<usize> = pareto_front(&results, 0, 4);
        let mut s = ParetoStream::new(0, 4);
        for (i, r) in results.iter().enumerate() {
            s.push(i, *r);
        }
        let got: Vec<usize> = s.finish().into_iter().map(|(i, _)| i).collect();
        assert!(want.len() > 100, "{}", want.len());
        assert_eq!(got, want);
    }

    #[test]
    fn strides_keep_at_most_the_cap() {
        assert_eq!(stride_for(10, 100), 1);
        assert_eq!(stride_for(100, 100), 1);
        assert_eq!(stride_for(101, 100), 2);
        assert_eq!(stride_for(50_000_000, PLOT_ROWS), 200);
        assert_eq!(ordinal(2), "2nd");
        assert_eq!(ordinal(11), "11th");
        assert_eq!(ordinal(23), "23rd");
    }
}
