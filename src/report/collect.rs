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
use crate::model::indices::IndexSet;
use crate::model::params::Value;
use crate::report::pareto::ParetoStream;
use crate::store::results::scan_refined;
use crate::sweep::expand::PLOT_ROWS;
use crate::sweep::job::Job;
use crate::sweep::plan::{heat_strides, in_sample, ordinal, stride_for, value_key, PlotPlan};
use crate::sweep::policy::StepPolicy;
use crate::sweep::refine::{Accuracy, Refined};
use crate::sweep::tally::Tally;

/// The rows a figure draws, and how they were chosen.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    /// The sweep id of each row.
    pub ids: Vec<usize>,
    /// Each row's swept values, in the order of the job's axes.
    pub points: Vec<Vec<Value>>,
    /// Each row's result (status, indices, stop time, clearance).
    pub results: Vec<InstanceResult>,
    /// Each row's accuracy verdict and step (`sim.dt = "auto"`; None and
    /// NaN otherwise).
    pub accuracy: Vec<Option<Accuracy>>,
    /// Each row's indices that are not within rtol (`sim.dt = "auto"`).
    pub not_within: Vec<IndexSet>,
    /// The step each row was computed at, s.
    pub dt: Vec<f64>,
    /// (axis, stride) of each thinned grid axis.
    pub(crate) strides: Vec<(usize, usize)>,
    /// What the figures say of the thinning (and the failures in all rows).
    pub note: Option<String>,
    /// Rows drawn as the sample (the others are failures kept besides).
    pub drawn: usize,
}

impl Rows {
    fn push(&mut self, id: usize, point: Vec<Value>, r: &Refined) {
        self.ids.push(id);
        self.points.push(point);
        self.results.push(r.result);
        self.accuracy.push(r.evidence.map(|e| e.accuracy));
        self.not_within.push(r.not_within());
        self.dt.push(r.dt);
    }

    /// Whether row `i` is marked on the plot of index `k` (None: a plot of
    /// the row, such as its step): that index, or the row, not within rtol.
    pub fn flagged_in(&self, i: usize, k: Option<usize>) -> bool {
        match k {
            Some(k) => self.not_within.get(i).is_some_and(|s| s.contains(k)),
            None => self.flagged(i),
        }
    }

    /// Whether row `i` is marked as not within rtol.
    pub fn flagged(&self, i: usize) -> bool {
        self.accuracy
            .get(i)
            .copied()
            .flatten()
            .is_some_and(|a| a != Accuracy::WithinRtol)
    }

    /// The stride on axis `a` (1 when it is not thinned).
    pub(crate) fn stride(&self, a: usize) -> usize {
        self.strides
            .iter()
            .find(|(b, _)| *b == a)
            .map_or(1, |(_, s)| *s)
    }
}

/// What a row is to the plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Want {
    /// Drawn.
    Draw,
    /// Thinned out, but on the figure's fixed values: drawn only if it
    /// failed (a line figure's band, a scatter's grey mark), so that no
    /// failure disappears from a figure.
    IfFailed,
    /// Thinned out of a heat map, counted in its subtitle.
    Counted,
    /// Not on the figure.
    No,
}

/// Which rows the plot plan draws: those on its fixed values, every
/// `stride`-th value of a grid axis (or every `stride`-th id for scattered
/// samples) once there are more than `PLOT_ROWS`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PlotSelect {
    draws: bool,
    fixed: Vec<(usize, Value)>,
    /// (axis, position of a value, stride) for thinned grid axes.
    axes: Vec<(usize, Position, usize)>,
    /// Every `id_stride`-th id (scattered samples).
    id_stride: usize,
    /// Thinned-out failures are kept (line figures, scatters).
    keep_failures: bool,
    strides: Vec<(usize, usize)>,
    note: Option<String>,
}

/// Where a value lies on an axis: by binary search when the axis is
/// strictly monotone (a range: no table), else by a table (a list).
#[derive(Clone, Debug, PartialEq)]
enum Position {
    Increasing(Vec<f64>),
    Decreasing(Vec<f64>),
    Table(HashMap<(u8, u64), usize>),
}

impl Position {
    fn new(values: &[Value]) -> Position {
        let nums: Option<Vec<f64>> = values
            .iter()
            .map(|v| match v {
                Value::Num(x) if x.is_finite() => Some(*x),
                _ => None,
            })
            .collect();
        if let Some(x) = nums {
            if x.windows(2).all(|w| w[0] < w[1]) {
                return Position::Increasing(x);
            }
            if x.windows(2).all(|w| w[0] > w[1]) {
                return Position::Decreasing(x);
            }
        }
        let mut m = HashMap::new();
        for (i, v) in values.iter().enumerate() {
            m.entry(value_key(v)).or_insert(i);
        }
        Position::Table(m)
    }

    fn of(&self, v: &Value) -> Option<usize> {
        match (self, v) {
            (Position::Increasing(a), Value::Num(x)) => a.binary_search_by(|p| p.total_cmp(x)).ok(),
            (Position::Decreasing(a), Value::Num(x)) => a.binary_search_by(|p| x.total_cmp(p)).ok(),
            (Position::Table(m), _) => m.get(&value_key(v)).copied(),
            _ => None,
        }
    }
}

impl PlotSelect {
    pub fn new(job: &Job) -> PlotSelect {
        let n = job.expanded.len();
        let mut s = PlotSelect {
            draws: true,
            fixed: Vec::new(),
            axes: Vec::new(),
            id_stride: 1,
            keep_failures: false,
            strides: Vec::new(),
            note: None,
        };
        let scattered = |s: &mut PlotSelect| {
            s.id_stride = stride_for(n, PLOT_ROWS);
            s.keep_failures = true;
            if s.id_stride > 1 {
                s.note = Some(format!(
                    "a fixed sample of about 1 in {} instances drawn",
                    s.id_stride
                ));
            }
        };
        let thin = |s: &mut PlotSelect, a: usize, stride: usize| {
            if stride > 1 {
                s.axes.push((a, Position::new(&job.axes[a].values), stride));
                s.strides.push((a, stride));
            }
        };
        match &job.plan {
            PlotPlan::None(_) => s.draws = false,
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
                    s.keep_failures = true;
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
                    thin(&mut s, *x, stride);
                }
            }
            PlotPlan::Heat { x, y, fixed } => {
                s.fixed = fixed.clone();
                let (sx, sy) = heat_strides(job.axes[*x].values.len(), job.axes[*y].values.len());
                let mut parts = Vec::new();
                for (a, st) in [(*x, sx), (*y, sy)] {
                    if st > 1 {
                        parts.push(format!(
                            "every {} value of {}",
                            ordinal(st),
                            job.axes[a].key
                        ));
                    }
                    thin(&mut s, a, st);
                }
                if !parts.is_empty() {
                    s.note = Some(format!("{} drawn", parts.join(" and ")));
                }
            }
        }
        s
    }

    /// What point `id` is to the plots.
    pub(crate) fn wants(&self, id: usize, point: &[Value]) -> Want {
        if !self.draws || !self.fixed.iter().all(|(a, v)| point[*a] == *v) {
            return Want::No;
        }
        let on = id.is_multiple_of(self.id_stride)
            && self
                .axes
                .iter()
                .all(|(a, pos, st)| pos.of(&point[*a]).is_some_and(|i| i.is_multiple_of(*st)));
        match (on, self.keep_failures) {
            (true, _) => Want::Draw,
            (false, true) => Want::IfFailed,
            (false, false) => Want::Counted,
        }
    }
}

/// What a pass is asked to keep.
#[derive(Clone, Default)]
pub struct Wants<'a> {
    /// The rows of the plot plan.
    pub plots: bool,
    /// The Pareto front of these two indices, and a thinned background.
    pub pareto: Option<(usize, usize)>,
    /// Sweep ids (sorted) whose results are wanted.
    pub samples: Vec<usize>,
    /// Every result, in order.
    pub all: bool,
    /// The tally of rows judged by this policy (`sim.dt = "auto"`'s ladder).
    pub tally: Option<&'a dyn StepPolicy>,
}

/// What a pass kept.
#[derive(Clone, Debug, Default)]
pub struct Collected {
    /// The rows read (every row of results.csv).
    pub rows: usize,
    /// Rows whose status is `diverged`.
    pub diverged: usize,
    /// Rows whose status is `fallen`.
    pub fallen: usize,
    /// The rows the plot plan draws (with `Wants::plots`).
    pub plot: Rows,
    /// The front (sweep ids and rows, in the front's order).
    pub front: Vec<(usize, Refined)>,
    /// About one in `pareto_stride` instances (`in_sample`), for the figure.
    pub(crate) background: Rows,
    /// The whole sweep's counts for a thinned Pareto figure.
    pub(crate) pareto_totals: Option<crate::report::pareto::Totals>,
    /// The results of `Wants::samples`, in that order.
    pub sampled: Vec<InstanceResult>,
    /// The step each of `sampled` was computed at, s (its own with "auto").
    pub sampled_dt: Vec<f64>,
    /// The refinement's evidence of each of `sampled` (None at a fixed step).
    pub sampled_evidence: Vec<Option<crate::sweep::refine::Evidence>>,
    /// Every row's result, in id order (with `Wants::all`; empty otherwise).
    pub all: Vec<InstanceResult>,
    /// Every row's step and evidence, with `Wants::all`.
    pub(crate) all_refined: Vec<Refined>,
    /// The refinement's tally over every row (with `Wants::tally`).
    pub tally: Option<Tally>,
}

/// The plot plan's part of a pass: the rows drawn, the failures kept
/// besides them, and what the note of a thinned figure counts.
struct PlotPass {
    select: PlotSelect,
    /// The figures' rows, thinned or not, and those of them that diverged
    /// and fell.
    on_figure: usize,
    failed_on_figure: [usize; 2],
    /// The failures kept beyond the drawn rows (at most `PLOT_ROWS`), and
    /// those beyond that.
    extra_failures: usize,
    unmarked: usize,
}

impl PlotPass {
    fn new(select: PlotSelect) -> PlotPass {
        PlotPass {
            select,
            on_figure: 0,
            failed_on_figure: [0; 2],
            extra_failures: 0,
            unmarked: 0,
        }
    }

    /// Row `id` onto `plot` if the figures draw it (or keep it as a failure).
    fn push(&mut self, plot: &mut Rows, job: &Job, id: usize, rr: &Refined) {
        let status = rr.result.status;
        let p = job.expanded.point(id);
        let want = self.select.wants(id, &p);
        if want != Want::No {
            self.on_figure += 1;
            match status {
                Status::Diverged => self.failed_on_figure[0] += 1,
                Status::Fallen => self.failed_on_figure[1] += 1,
                Status::Ok => {}
            }
        }
        match want {
            Want::Draw => {
                plot.drawn += 1;
                plot.push(id, p, rr)
            }
            Want::IfFailed if status != Status::Ok => {
                if self.extra_failures < PLOT_ROWS {
                    self.extra_failures += 1;
                    plot.push(id, p, rr);
                } else {
                    self.unmarked += 1;
                }
            }
            _ => {}
        }
    }

    /// What a thinned figure says: how it is thinned, how many rows failed.
    fn note(&self) -> Option<String> {
        let note = self.select.note.clone()?;
        let [d, f] = self.failed_on_figure;
        let marked = self.select.keep_failures && self.unmarked == 0;
        Some(if d + f > 0 {
            format!(
                "{note}; of all {}: {f} fallen, {d} diverged{}",
                self.on_figure,
                if marked { ", each marked" } else { "" }
            )
        } else {
            note
        })
    }
}

/// Row `id` counted in the totals of a thinned Pareto figure (per category
/// of the `categorical` axes too).
fn count_total(
    t: &mut crate::report::pareto::Totals,
    job: &Job,
    categorical: &[usize],
    id: usize,
    r: &InstanceResult,
) {
    if r.indices.is_none() {
        t.stopped += 1;
        return;
    }
    t.ok += 1;
    if !categorical.is_empty() {
        let label =
            crate::report::pareto::category_label(job.keys(), categorical, &job.expanded.point(id));
        *t.ok_by_category.entry(label).or_insert(0) += 1;
    }
}

impl Collected {
    /// A row counted, in all and as diverged or fallen.
    fn count(&mut self, status: Status) {
        self.rows += 1;
        match status {
            Status::Diverged => self.diverged += 1,
            Status::Fallen => self.fallen += 1,
            Status::Ok => {}
        }
    }
}

/// What a thinned Pareto figure counts: every instance, per category of
/// the varying list axes (returned) too; `None` when it is not thinned.
fn thinned_totals(
    job: &Job,
    pareto: bool,
    stride: usize,
) -> (Vec<usize>, Option<crate::report::pareto::Totals>) {
    let categorical: Vec<usize> = (0..job.axes.len())
        .filter(|&a| !job.axes[a].numeric && job.axes[a].values.len() >= 2)
        .collect();
    let totals = (pareto && stride > 1).then(|| crate::report::pareto::Totals {
        stride,
        ..Default::default()
    });
    (categorical, totals)
}

/// Reads `path` (the results of sweep ids `ids`, each once, in order) and
/// keeps what `wants` asks for.
pub fn collect(
    job: &Job,
    path: &Path,
    ids: Range<usize>,
    wants: &Wants,
) -> Result<Collected, Error> {
    collect_rows(job, path, ids, wants, &mut |visit| {
        scan_refined(path, &mut |id, rr, _| visit(id, rr)).map(|_| ())
    })
}

/// As `collect`, over the rows of a run in memory (`rows[k]` is sweep id
/// `ids.start + k`).
pub(crate) fn collect_memory(
    job: &Job,
    rows: &[Refined],
    ids: Range<usize>,
    wants: &Wants,
) -> Result<Collected, Error> {
    let first = ids.start;
    collect_rows(job, Path::new("(memory)"), ids, wants, &mut |visit| {
        rows.iter()
            .enumerate()
            .try_for_each(|(k, rr)| visit(first + k, *rr))
    })
}

/// Visits each row of a source: `visit(id, row)` in order.
type Scan<'a> =
    dyn FnMut(&mut dyn FnMut(usize, Refined) -> Result<(), Error>) -> Result<(), Error> + 'a;

/// The pass of `collect` over the rows `scan` visits (`path` names them).
fn collect_rows(
    job: &Job,
    path: &Path,
    ids: Range<usize>,
    wants: &Wants,
    scan: &mut Scan,
) -> Result<Collected, Error> {
    let mut plots = wants.plots.then(|| PlotPass::new(PlotSelect::new(job)));
    let mut pareto = wants.pareto.map(|(a, b)| ParetoStream::new(a, b));
    let pareto_stride = stride_for(ids.len(), PLOT_ROWS);
    let mut c = Collected::default();
    let (categorical, mut totals) = thinned_totals(job, pareto.is_some(), pareto_stride);
    if let Some(p) = &plots {
        c.plot.strides = p.select.strides.clone();
    }
    let mut next_sample = 0;
    let mut expected = ids.start;
    let bad_ids = || Error::Input {
        path: path.display().to_string(),
        message: format!(
            "the ids are not those of the sweep ({}..{}), each once, in order",
            ids.start, ids.end
        )
        .into(),
    };
    let mut tally = wants.tally.and_then(|p| p.judged_by()).map(Tally::new);
    scan(&mut |id, rr| {
        let r = rr.result;
        if id != expected || id >= ids.end {
            return Err(bad_ids());
        }
        expected += 1;
        c.count(r.status);
        if let Some(p) = plots.as_mut() {
            p.push(&mut c.plot, job, id, &rr);
        }
        if let Some(t) = totals.as_mut() {
            count_total(t, job, &categorical, id, &r);
        }
        if let Some(p) = pareto.as_mut() {
            p.push_refined(id, rr);
            if in_sample(id, pareto_stride) {
                c.background.push(id, job.expanded.point(id), &rr);
            }
        }
        while next_sample < wants.samples.len() && wants.samples[next_sample] == id {
            c.sampled.push(r);
            // a fixed step's results.csv has no dt column: the row's step is the run's
            let dt = if rr.dt.is_finite() {
                rr.dt
            } else {
                job.expanded.sim.dt
            };
            c.sampled_dt.push(dt);
            c.sampled_evidence.push(rr.evidence);
            next_sample += 1;
        }
        if wants.all {
            c.all.push(r);
            c.all_refined.push(rr);
        }
        if let (Some(t), Some(policy)) = (tally.as_mut(), wants.tally) {
            let ran = policy.steps_run(&rr, &job.expanded.instance(id), &job.expanded.sim);
            t.add(id, &rr, &ran);
        }
        Ok(())
    })?;
    if expected != ids.end {
        return Err(bad_ids());
    }
    if let Some(p) = pareto {
        c.front = p.finish();
    }
    c.pareto_totals = totals;
    c.tally = tally.map(|mut t| {
        t.finish();
        t
    });
    if let Some(note) = plots.as_ref().and_then(PlotPass::note) {
        c.plot.note = Some(note);
    }
    Ok(c)
}

#[cfg(test)]
#[path = "collect_tests.rs"]
mod tests;
