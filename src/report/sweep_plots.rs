//! The plots of a sweep (line figures, heat maps, colour scatters) drawn
//! from its plot plan, and their redrawing from a finished folder.

use std::path::Path;

use crate::backend::batch::{InstanceResult, Status};
use crate::error::Error;
use crate::model::config::Config;
use crate::model::indices::index_label;
use crate::model::indices::{index_symbol, INDEX_NAMES};
use crate::model::keys::key_label;
use crate::model::params::Value;
use crate::report::plot::{self, Curve, Heatmap, LineFigure, Panel};

use crate::report::collect::{collect, Rows, Wants};
use crate::store::manifest::load_finished;
use crate::sweep::job::Job;
use crate::sweep::plan::PlotPlan;

/// The subtitle of a sweep figure: the fixed values of the other axes, the
/// base keys that differ from the paper's defaults, and the time step.
fn fixed_note(job: &Job, fixed: &[(usize, Value)], dt: &str) -> Option<String> {
    let mut parts: Vec<String> = Vec::new();
    let fixed_parts: Vec<String> = fixed
        .iter()
        .filter(|(a, _)| job.axes[*a].values.len() > 1)
        .map(|(a, v)| format!("{} = {}", job.axes[*a].key, note_value(v)))
        .collect();
    if !fixed_parts.is_empty() {
        parts.push(format!("other axes fixed at {}", fixed_parts.join(", ")));
    }
    let default = Config::default();
    let changed: Vec<String> = crate::model::keys::KEYS
        .iter()
        .map(|key| (key.name, key.kind))
        .filter(|(k, kind)| {
            *kind != crate::model::keys::KeyKind::Global
                && !job.keys().iter().any(|s| s == k)
                && (job.cfg.get(k) != default.get(k)
                    || (k.starts_with("control.") && *k != "control.tau_max")
                    || *k == "gait.profile")
        })
        .filter_map(|(k, _)| {
            job.cfg
                .get(k)
                .map(|v| format!("{} = {}", short_key(k), note_value(&v)))
        })
        .collect();
    if !changed.is_empty() {
        parts.push(changed.join(", "));
    }
    parts.push(format!(
        "{dt}, {} + {} cycles",
        job.cfg.sim.warmup_cycles, job.cfg.sim.eval_cycles
    ));
    Some(parts.join("; "))
}

/// A value as a subtitle shows it: as written, or in exponent form where
/// that would be long (a stride of 1e-306 m is not 300 zeros).
fn note_value(v: &Value) -> String {
    let plain = v.to_string();
    match (v, plain.len() > 20) {
        (Value::Num(x), true) => format!("{x:e}"),
        _ => plain,
    }
}

fn short_key(k: &str) -> &str {
    k.split_once('.').map(|(_, b)| b).unwrap_or(k)
}

fn matches_fixed(point: &[Value], fixed: &[(usize, Value)]) -> bool {
    fixed.iter().all(|(a, v)| point[*a] == *v)
}

/// What every figure of a sweep shares: the job, its rows, the folder, and
/// the subtitle's step and verdict.
struct Figures<'a> {
    job: &'a Job,
    rows: &'a Rows,
    dt: &'a str,
    tail: Vec<&'a str>,
}

impl Figures<'_> {
    /// The subtitle: `base`, then the thinning and the step check's verdict.
    fn note(&self, base: Option<String>) -> Option<String> {
        match (base, self.tail.is_empty()) {
            (Some(b), false) => Some(format!("{b}; {}", self.tail.join("; "))),
            (None, false) => Some(self.tail.join("; ")),
            (b, true) => b,
        }
    }

    /// The value plotted for row `i`: index `k`, or (k = None) its step.
    fn value(&self, i: usize, k: Option<usize>) -> Option<f64> {
        match k {
            Some(k) => self.rows.results[i].indices.map(|ix| ix.to_array()[k]),
            None => Some(self.rows.dt[i]).filter(|d| d.is_finite()),
        }
    }

    /// The figures to draw: each index, and `dt` for a refined sweep.
    fn quantities(&self) -> Vec<(String, Option<usize>)> {
        let mut q: Vec<(String, Option<usize>)> = INDEX_NAMES
            .iter()
            .enumerate()
            .map(|(k, n)| (n.to_string(), Some(k)))
            .collect();
        if self.rows.dt.iter().any(|d| d.is_finite()) {
            q.push(("dt".into(), None));
        }
        q
    }

    fn label(&self, name: &str) -> String {
        if name == "dt" {
            "step dt chosen per instance (s)".into()
        } else {
            index_label(name)
        }
    }
}

fn fallen(r: &InstanceResult) -> bool {
    r.status == Status::Fallen
}

/// Draws the plot plan; returns the files written. A refined sweep
/// (`sim.dt = "auto"`) marks its rows not within rtol and adds `dt.png`,
/// the step chosen per instance.
///
/// `rows` are the rows the plan draws (`collect` with `Wants::plots`: on
/// the fixed values, thinned evenly past `PLOT_ROWS` as `PlotSelect` says,
/// with every failure of a thinned line figure or scatter kept).
pub(crate) fn draw_plots(
    job: &Job,
    rows: &Rows,
    dir: &Path,
    dt: &str,
    verdict: Option<&str>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Vec<String>, Error> {
    let mut files = Vec::new();
    draw_plots_into(job, rows, dir, dt, verdict, stop, &mut files)?;
    Ok(files)
}

/// `draw_plots`, each figure's files added to `files` as soon as this
/// process has written them: after a failure, `files` holds exactly the
/// figures it drew (for `after_failure`), never a file found on disk.
pub(crate) fn draw_plots_into(
    job: &Job,
    rows: &Rows,
    dir: &Path,
    dt: &str,
    verdict: Option<&str>,
    stop: &std::sync::atomic::AtomicBool,
    files: &mut Vec<String>,
) -> Result<(), Error> {
    let f = Figures {
        job,
        rows,
        dt,
        tail: rows.note.as_deref().into_iter().chain(verdict).collect(),
    };
    for (name, k) in f.quantities() {
        // Ctrl-C between figures (each is bounded: its ranges are checked)
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(crate::error::SimError::Stopped.into());
        }
        let file = format!("{name}.png");
        let path = dir.join(&file);
        match &job.plan {
            PlotPlan::None(_) => continue,
            PlotPlan::Lines {
                x,
                series,
                fixed,
                scattered,
            } => plot::line_figure(
                &path,
                &line_figure(&f, &name, k, *x, *series, fixed, *scattered),
            )?,
            PlotPlan::Samples { x, y } => {
                plot::colour_scatter(&path, &samples_figure(&f, &name, k, *x, *y))?
            }
            PlotPlan::Heat { x, y, fixed } => {
                plot::heatmap(&path, &heat_figure(&f, &name, k, *x, *y, fixed))?
            }
        }
        files.extend(plot::written(&file));
    }
    Ok(())
}

/// One line figure: `name` (index `k`, or the step) against axis `x`, a
/// curve per value of `series`.
fn line_figure(
    f: &Figures,
    name: &str,
    k: Option<usize>,
    x: usize,
    series: Option<usize>,
    fixed: &[(usize, Value)],
    scattered: bool,
) -> LineFigure {
    let (job, rows) = (f.job, f.rows);
    let ax = &job.axes[x];
    let series_values: Vec<Option<Value>> = match series {
        Some(s) => job.axes[s].values.iter().cloned().map(Some).collect(),
        None => vec![None],
    };
    let (mut curves, mut diverged, mut fell, mut flagged) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for sv in &series_values {
        let mut pts: Vec<(f64, Option<f64>)> = Vec::new();
        for (i, p) in rows.points.iter().enumerate() {
            let in_series = match (series, sv) {
                (Some(s), Some(v)) => p[s] == *v,
                _ => true,
            };
            if !matches_fixed(p, fixed) || !in_series {
                continue;
            }
            let (xv, yv) = (Value::as_f64(&p[x]), f.value(i, k));
            if rows.results[i].indices.is_none() {
                if fallen(&rows.results[i]) {
                    fell.push(xv);
                } else {
                    diverged.push(xv);
                }
            }
            if rows.flagged_in(i, k) {
                flagged.push((xv, yv));
            }
            pts.push((xv, yv));
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        curves.push(Curve {
            name: sv.as_ref().map(|v| v.to_string()).unwrap_or_default(),
            markers: scattered || pts.len() <= 40,
            points: pts,
        });
    }
    for v in [&mut diverged, &mut fell] {
        v.sort_by(|a, b| a.total_cmp(b));
        v.dedup();
    }
    let label = f.label(name);
    let sym = label.split(" (").next().unwrap_or(name).to_string();
    let x_sym = key_label(&ax.key);
    let y_log = k.is_none()
        || plot::wants_log(
            curves
                .iter()
                .flat_map(|c: &Curve| c.points.iter().filter_map(|p| p.1)),
            30.0,
        );
    LineFigure {
        title: format!("{sym} vs {}", x_sym.split(" (").next().unwrap_or(&ax.key)),
        subtitle: f.note(fixed_note(job, fixed, f.dt)),
        x_label: x_sym,
        x_log: ax.log,
        panels: vec![Panel {
            y_label: if y_log {
                format!("{label} — log scale")
            } else {
                label
            },
            curves,
            diverged_x: diverged,
            fallen_x: fell,
            flagged,
            y_log,
            y_from_zero: false,
        }],
    }
}

/// One colour scatter of scattered samples over axes `x` and `y`.
fn samples_figure(
    f: &Figures,
    name: &str,
    k: Option<usize>,
    x: usize,
    y: usize,
) -> plot::ColourScatter {
    let (job, rows) = (f.job, f.rows);
    let (ax, ay) = (&job.axes[x], &job.axes[y]);
    let pts = (0..rows.points.len())
        .map(|i| {
            let p = &rows.points[i];
            (Value::as_f64(&p[x]), Value::as_f64(&p[y]), f.value(i, k))
        })
        .collect();
    let xl = key_label(&ax.key);
    let yl = key_label(&ay.key);
    let count = if rows.drawn < job.expanded.len() {
        format!("{} of {}", rows.drawn, job.expanded.len())
    } else {
        rows.points.len().to_string()
    };
    let label = f.label(name);
    plot::ColourScatter {
        title: format!(
            "{} over {} × {} ({count} samples)",
            if k.is_some() {
                index_symbol(name)
            } else {
                "dt".into()
            },
            xl.split(" (").next().unwrap_or(&ax.key),
            yl.split(" (").next().unwrap_or(&ay.key),
        ),
        subtitle: f.note(fixed_note(job, &[], f.dt)),
        x_label: xl,
        y_label: yl,
        z_label: label,
        x_log: ax.log,
        y_log: ay.log,
        points: pts,
        fallen: rows
            .results
            .iter()
            .map(|r| k.is_some() && fallen(r))
            .collect(),
        flagged: (0..rows.points.len())
            .map(|i| rows.flagged_in(i, k))
            .collect(),
    }
}

/// Grid value -> its column (or row), in constant time per point.
fn value_index(values: &[Value]) -> std::collections::HashMap<u64, usize> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| (zero_bits(Value::as_f64(v)), i))
        .rev()
        .collect()
}

fn zero_bits(x: f64) -> u64 {
    (if x == 0.0 { 0.0f64 } else { x }).to_bits()
}

/// One heat map over grid axes `x` and `y` (every stride-th value when thinned).
fn heat_figure(
    f: &Figures,
    name: &str,
    k: Option<usize>,
    x: usize,
    y: usize,
    fixed: &[(usize, Value)],
) -> Heatmap {
    let (job, rows) = (f.job, f.rows);
    let (ax, ay) = (&job.axes[x], &job.axes[y]);
    let shown = |a: usize| -> Vec<Value> {
        job.axes[a]
            .values
            .iter()
            .step_by(rows.stride(a))
            .cloned()
            .collect()
    };
    let (vx, vy) = (shown(x), shown(y));
    let xs: Vec<f64> = vx.iter().map(Value::as_f64).collect();
    let ys: Vec<f64> = vy.iter().map(Value::as_f64).collect();
    let (xi, yi) = (value_index(&vx), value_index(&vy));
    let cells = xs.len() * ys.len();
    let (mut z, mut fell, mut flagged) =
        (vec![None; cells], vec![false; cells], vec![false; cells]);
    for (i, p) in rows.points.iter().enumerate() {
        if !matches_fixed(p, fixed) {
            continue;
        }
        let ix = xi.get(&zero_bits(Value::as_f64(&p[x]))).copied();
        let iy = yi.get(&zero_bits(Value::as_f64(&p[y]))).copied();
        if let (Some(ix), Some(iy)) = (ix, iy) {
            let c = iy * xs.len() + ix;
            z[c] = f.value(i, k);
            // the step map colours fallen rows by their step too
            fell[c] = k.is_some() && fallen(&rows.results[i]);
            flagged[c] = rows.flagged_in(i, k);
        }
    }
    let label = f.label(name);
    let sym = label.split(" (").next().unwrap_or(name).to_string();
    let xl = key_label(&ax.key);
    let yl = key_label(&ay.key);
    Heatmap {
        title: format!(
            "{sym} over {} × {}",
            xl.split(" (").next().unwrap_or(&ax.key),
            yl.split(" (").next().unwrap_or(&ay.key)
        ),
        subtitle: f.note(fixed_note(job, fixed, f.dt)),
        x_label: xl,
        y_label: yl,
        z_label: label,
        xs,
        ys,
        x_log: ax.log,
        y_log: ay.log,
        z,
        fallen: fell,
        flagged,
    }
}

/// The plots a job's plan draws (file names, as `--format` asks).
pub(crate) fn plot_files(job: &Job) -> Vec<String> {
    let step_map = job.cfg.step.auto_dt.then_some("dt");
    match job.plan {
        PlotPlan::None(_) => Vec::new(),
        _ => INDEX_NAMES
            .iter()
            .copied()
            .chain(step_map)
            .flat_map(|n| plot::written(&format!("{n}.png")))
            .collect(),
    }
}

/// After a plot failed: the plan's plots this process `drew` (only those:
/// a file found on disk by a plot's name is no proof it was drawn now) and
/// those it did not, the plots missing.
pub(crate) fn after_failure(job: &Job, drew: &[String]) -> (Vec<String>, Vec<String>) {
    plot_files(job).into_iter().partition(|f| drew.contains(f))
}

/// The plots missing (not drawn by this run) that a regular file in `dir`
/// still stands for (an earlier drawing's): named in a note, beside
/// `missing_plots`, as they are not this run's figures. `None` if none.
pub(crate) fn stale_note(dir: &Path, missing: &[String]) -> Option<String> {
    let stale: Vec<&str> = missing
        .iter()
        .filter(|f| std::fs::symlink_metadata(dir.join(f)).is_ok_and(|m| m.file_type().is_file()))
        .map(String::as_str)
        .collect();
    (!stale.is_empty()).then(|| {
        format!(
            "stale plots: {} in {} are not counted as this run's figures (this run did not finish drawing them, and its manifest does not claim them): remove them, or draw them again with `hexsweep plot DIR`",
            stale.join(", "),
            dir.display()
        )
    })
}

/// The plots of a finished folder drawn again into it (as `merge` does),
/// under the rule for a plot that fails once the results are complete:
/// the plots drawn, and, if one failed, the failure and the plots not
/// drawn. `Err` only for what is not a plot's failure.
#[allow(clippy::type_complexity)]
pub fn replot_complete(
    dir: &Path,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<(Vec<String>, Option<(crate::error::PlotError, Vec<String>)>), Error> {
    let (job, kept, dt, verdict) = finished_rows(dir, None, Vec::new())?;
    let mut drew = Vec::new();
    match draw_plots_into(
        &job,
        &kept.plot,
        dir,
        &dt,
        verdict.as_deref(),
        stop,
        &mut drew,
    ) {
        Ok(()) => Ok((drew, None)),
        Err(Error::Plot(e)) => {
            let (drawn, missing) = after_failure(&job, &drew);
            Ok((drawn, Some((e, missing))))
        }
        Err(e) => Err(e),
    }
}

/// A finished folder's job and the rows its plots draw, its step as the
/// subtitles name it, and the verdict (the refinement's, or the step
/// check's).
fn finished_rows(
    dir: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<
    (
        Job,
        crate::report::collect::Collected,
        String,
        Option<String>,
    ),
    Error,
> {
    let (job, m) = load_finished(dir, map, fix)?;
    let policy = job.policy();
    let kept = collect(
        &job,
        &dir.join(m.results_file()),
        0..job.expanded.len(),
        &Wants {
            plots: true,
            tally: Some(policy.as_dyn()),
            ..Wants::default()
        },
    )?;
    let verdict = match &kept.tally {
        Some(t) => Some(t.verdict()),
        None => m.verdict().map(str::to_string),
    };
    let dt = match (&kept.tally, m.dt) {
        (Some(t), _) => step_label(&job, Some(t)),
        (None, Some(dt)) => format!("dt = {dt} s"),
        (None, None) => step_label(&job, None),
    };
    Ok((job, kept, dt, verdict))
}

/// Re-draws the plots of a finished sweep from its `manifest.json` and
/// `results.csv` (e.g. with another `--map`/`--fix`), without simulating,
/// reading the results row by row, into `out` (`dir` itself or another
/// folder). Returns the files drawn.
pub fn replot_into(
    dir: &Path,
    out: &Path,
    map: Option<String>,
    fix: Vec<String>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Vec<String>, Error> {
    let (job, kept, dt, verdict) = finished_rows(dir, map, fix)?;
    if out != dir {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    }
    draw_plots(&job, &kept.plot, out, &dt, verdict.as_deref(), stop)
}

/// The step a sweep's figures name: `dt = 1e-4 s`, or the range the
/// refinement reported (`dt auto 1e-4 … 1.5625e-6 s`).
pub(crate) fn step_label(job: &Job, tally: Option<&crate::sweep::tally::Tally>) -> String {
    match tally {
        Some(t) => t.step_label(),
        None => format!("dt = {} s", job.cfg.sim.dt),
    }
}
