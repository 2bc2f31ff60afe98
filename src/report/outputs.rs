//! A finished sweep's outputs beside its results: the plots of its plan and
//! the Pareto front (`pareto.csv`, `pareto.png`), under the rule for a plot
//! that fails once the results are complete (a warning, a note, and the
//! plots not drawn listed in the manifest; the run still succeeds).

use std::path::Path;

use crate::backend::batch::InstanceResult;
use crate::error::Error;
use crate::model::params::Value;
use crate::observe::{RunObserver, Warning, WarningKind};
use crate::report::collect::Collected;
use crate::report::plot::{self, Scatter};
use crate::report::sweep_plots::{after_failure, draw_plots_into, stale_note};
use crate::store::outdir::write_atomically;
use crate::sweep::job::Job;
use crate::sweep::plan::PlotPlan;

/// What the outputs phase wrote and noted.
#[derive(Clone, Debug, Default)]
pub(crate) struct Outputs {
    /// results.csv first, then every file drawn.
    pub files: Vec<String>,
    pub notes: Vec<String>,
    /// The plots that failed (the manifest's `missing_plots`).
    pub missing_plots: Vec<String>,
}

/// What ends every subtitle of a sweep's figures: its step and the checks'
/// verdict.
pub(crate) struct Subtitle<'a> {
    /// `dt = 1e-4 s`, or the refinement's range.
    pub(crate) dt: &'a str,
    /// The refinement's or the step check's verdict, if any.
    pub(crate) verdict: Option<&'a str>,
}

/// Draws the plots and the Pareto front of a finished run into `dir` (a
/// shard's plots are drawn by `merge`, over the whole sweep), `subtitle`
/// ending every subtitle.
pub(crate) fn write_outputs(
    job: &Job,
    kept: &Collected,
    dir: &Path,
    shard: bool,
    subtitle: Subtitle,
    observer: &dyn RunObserver,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Outputs, Error> {
    let Subtitle { dt, verdict } = subtitle;
    let ex = &job.expanded;
    // the results file first, named by the sink that wrote it
    let mut files = Vec::new();
    let mut notes = Vec::new();
    let mut missing_plots = Vec::new();
    // plots (a shard's are drawn by `merge`, over the whole sweep)
    if shard {
        notes.push("a shard: plots are drawn by `hexsweep merge`".into());
    } else {
        let mut drew = Vec::new();
        match draw_plots_into(job, &kept.plot, dir, dt, verdict, stop, &mut drew) {
            Ok(()) => files.append(&mut drew),
            Err(Error::Plot(e)) => {
                // only the figures this process wrote are counted as drawn
                let (mut drawn, mut missing) = after_failure(job, &drew);
                tell_failure(&e, &missing, dir, &mut notes, observer);
                files.append(&mut drawn);
                missing_plots.append(&mut missing);
            }
            Err(e) => return Err(e),
        }
        if let PlotPlan::None(why) = &job.plan {
            notes.push(format!("no plots: {why}"));
        }
        if let Some(t) = &kept.plot.note {
            notes.push(format!("plots thinned: {t}"));
        }
    }
    // pareto
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(crate::error::SimError::Stopped.into());
    }
    if let (Some(_), false) = (job.pareto, shard) {
        let front: Vec<usize> = kept.front.iter().map(|f| f.0).collect();
        let pts: Vec<Vec<Value>> = front.iter().map(|&i| ex.point(i)).collect();
        let res: Vec<InstanceResult> = kept.front.iter().map(|f| f.1.result).collect();
        // the columns of results.csv, a refined row's evidence included
        write_atomically(&dir.join("pareto.csv"), |w| {
            let mut c = csv::Writer::from_writer(w);
            // the rows carry evidence where the run kept a tally of it
            let header =
                crate::store::results::results_header_with(job.keys(), kept.tally.is_some());
            c.write_record(header).map_err(|e| e.to_string())?;
            for (k, (id, r)) in kept.front.iter().enumerate() {
                c.write_record(crate::store::results::refined_row(*id, &pts[k], r))
                    .map_err(|e| e.to_string())?;
            }
            c.flush().map_err(|e| e.to_string())
        })?;
        files.push("pareto.csv".into());
        let mut sc = pareto_figure(job, kept, &pts, &res);
        // the front's rows whose plotted indices are not within rtol, ringed
        let (a, b) = job.pareto.expect("a Pareto request");
        sc.flagged = kept
            .front
            .iter()
            .filter(|f| {
                let out = f.1.not_within();
                out.contains(a) || out.contains(b)
            })
            .filter_map(|f| {
                f.1.result
                    .indices
                    .map(|ix| (ix.to_array()[a], ix.to_array()[b]))
            })
            .collect();
        match plot::scatter(&dir.join("pareto.png"), &sc) {
            Ok(()) => files.extend(plot::written("pareto.png")),
            Err(e) => {
                let missing = plot::written("pareto.png");
                tell_failure(&e, &missing, dir, &mut notes, observer);
                missing_plots.extend(missing);
            }
        }
    }
    Ok(Outputs {
        files,
        notes,
        missing_plots,
    })
}

/// A plot's failure told (`plot_failed`), and the stale files by the
/// names of the plots `missing` named (`stale_note`): warnings and notes.
fn tell_failure(
    e: &dyn std::fmt::Display,
    missing: &[String],
    dir: &Path,
    notes: &mut Vec<String>,
    observer: &dyn RunObserver,
) {
    observer.warning(&plot_failed(e, missing, notes));
    if let Some(stale) = stale_note(dir, missing) {
        observer.warning(&Warning::new(WarningKind::Plot, stale.clone()));
        notes.push(stale);
    }
}

/// The rule for a plot that fails once the results are complete (the same
/// for `sweep` and `merge`): a warning, a note, and the manifest lists the
/// plots not drawn (`missing_plots`); the run still succeeds. Returns the
/// warning, for the caller to tell.
pub fn plot_failed(
    e: &dyn std::fmt::Display,
    missing: &[String],
    notes: &mut Vec<String>,
) -> Warning {
    let what = format!(
        "plots failed: {e}; the results are complete; not drawn: {} (draw them again with `hexsweep plot DIR`)",
        missing.join(", ")
    );
    notes.push(what.clone());
    Warning::new(WarningKind::Plot, what)
}

/// The Pareto figure: the front over a background of every
/// `pareto_stride`-th instance (all of them up to `PLOT_ROWS`).
fn pareto_figure(
    job: &Job,
    kept: &Collected,
    front_points: &[Vec<Value>],
    front_results: &[InstanceResult],
) -> Scatter {
    let (a, b) = job.pareto.expect("a Pareto request");
    let bg = &kept.background;
    // the background, then the front rows it lacks; front as positions
    let mut points = bg.points.clone();
    let mut results = bg.results.clone();
    let mut front = Vec::with_capacity(front_points.len());
    for (k, (&(id, _), p)) in kept.front.iter().zip(front_points).enumerate() {
        match bg.ids.binary_search(&id) {
            Ok(pos) => front.push(pos),
            Err(_) => {
                front.push(points.len());
                points.push(p.clone());
                results.push(front_results[k]);
            }
        }
    }
    crate::report::pareto::scatter(
        job.keys(),
        &points,
        &results,
        &front,
        a,
        b,
        kept.pareto_totals.as_ref(),
    )
}
