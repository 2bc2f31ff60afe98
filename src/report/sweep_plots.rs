//! The plots of a sweep (line figures, heat maps, colour scatters) drawn
//! from its plot plan, and their redrawing from a finished folder.

use std::path::Path;

use crate::backend::batch::{InstanceResult, Status};
use crate::error::Error;
use crate::model::config::Config;
use crate::model::indices::{index_symbol, INDEX_NAMES};
use crate::model::params::Value;
use crate::report::plot::{self, Curve, Heatmap, LineFigure, Panel};

use crate::report::collect::{collect, Rows, Wants};
use crate::store::manifest::load_finished;
use crate::sweep::job::Job;
use crate::sweep::plan::PlotPlan;

/// The subtitle of a sweep figure: the fixed values of the other axes, the
/// base keys that differ from the paper's defaults, and the time step.
fn fixed_note(job: &Job, fixed: &[(usize, Value)], dt: f64) -> Option<String> {
    let mut parts: Vec<String> = Vec::new();
    let fixed_parts: Vec<String> = fixed
        .iter()
        .filter(|(a, _)| job.axes[*a].values.len() > 1)
        .map(|(a, v)| format!("{} = {}", job.axes[*a].key, v))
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
        .filter_map(|(k, _)| job.cfg.get(k).map(|v| format!("{} = {v}", short_key(k))))
        .collect();
    if !changed.is_empty() {
        parts.push(changed.join(", "));
    }
    parts.push(format!(
        "dt = {dt} s{}, {} + {} cycles",
        if job.cfg.step.auto_dt { " (auto)" } else { "" },
        job.cfg.sim.warmup_cycles,
        job.cfg.sim.eval_cycles
    ));
    Some(parts.join("; "))
}

fn short_key(k: &str) -> &str {
    k.split_once('.').map(|(_, b)| b).unwrap_or(k)
}

fn matches_fixed(point: &[Value], fixed: &[(usize, Value)]) -> bool {
    fixed.iter().all(|(a, v)| point[*a] == *v)
}

/// Draws the plot plan; returns the files written.
///
/// `rows` are the rows the plan draws (`collect` with `Wants::plots`: on
/// the fixed values, thinned evenly past `PLOT_ROWS` as `PlotSelect` says,
/// with every failure of a thinned line figure or scatter kept).
pub fn draw_plots(
    job: &Job,
    rows: &Rows,
    dir: &Path,
    dt: f64,
    verdict: Option<&str>,
) -> Result<Vec<String>, Error> {
    let (points, results) = (&rows.points, &rows.results);
    // every subtitle ends with the thinning and the step check's verdict
    let tail: Vec<&str> = rows.note.as_deref().into_iter().chain(verdict).collect();
    let note = |base: Option<String>| -> Option<String> {
        match (base, tail.is_empty()) {
            (Some(b), false) => Some(format!("{b}; {}", tail.join("; "))),
            (None, false) => Some(tail.join("; ")),
            (b, true) => b,
        }
    };
    let fallen = |r: &InstanceResult| r.status == Status::Fallen;
    let mut files = Vec::new();
    match &job.plan {
        PlotPlan::None(_) => {}
        PlotPlan::Lines {
            x,
            series,
            fixed,
            scattered,
        } => {
            let ax = &job.axes[*x];
            let series_values: Vec<Option<Value>> = match series {
                Some(s) => job.axes[*s].values.iter().cloned().map(Some).collect(),
                None => vec![None],
            };
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let mut curves = Vec::new();
                let mut diverged = Vec::new();
                let mut fell = Vec::new();
                for sv in &series_values {
                    let mut pts: Vec<(f64, Option<f64>)> = points
                        .iter()
                        .zip(results)
                        .filter(|(p, _)| matches_fixed(p, fixed))
                        .filter(|(p, _)| match (series, sv) {
                            (Some(s), Some(v)) => p[*s] == *v,
                            _ => true,
                        })
                        .map(|(p, r)| {
                            let xv = Value::as_f64(&p[*x]);
                            let yv = r.indices.map(|ix| ix.to_array()[k]);
                            if yv.is_none() {
                                if fallen(r) {
                                    fell.push(xv);
                                } else {
                                    diverged.push(xv);
                                }
                            }
                            (xv, yv)
                        })
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    curves.push(Curve {
                        name: match sv {
                            Some(v) => v.to_string(),
                            None => String::new(),
                        },
                        markers: *scattered || pts.len() <= 40,
                        points: pts,
                    });
                }
                for v in [&mut diverged, &mut fell] {
                    v.sort_by(|a, b| a.total_cmp(b));
                    v.dedup();
                }
                let sym = plot::index_label(name);
                let sym = sym.split(" (").next().unwrap_or(name).to_string();
                let x_sym = plot::key_label(&ax.key);
                let y_log = plot::wants_log(
                    curves
                        .iter()
                        .flat_map(|c: &Curve| c.points.iter().filter_map(|p| p.1)),
                    30.0,
                );
                let fig = LineFigure {
                    title: format!("{sym} vs {}", x_sym.split(" (").next().unwrap_or(&ax.key)),
                    subtitle: note(fixed_note(job, fixed, dt)),
                    x_label: x_sym,
                    x_log: ax.log,
                    panels: vec![Panel {
                        y_label: if y_log {
                            format!("{} — log scale", plot::index_label(name))
                        } else {
                            plot::index_label(name)
                        },
                        curves,
                        diverged_x: diverged,
                        fallen_x: fell,
                        y_log,
                        y_from_zero: false,
                    }],
                };
                let f = format!("{name}.png");
                plot::line_figure(&dir.join(&f), &fig)?;
                files.extend(plot::written(&f));
            }
        }
        PlotPlan::Samples { x, y } => {
            let (ax, ay) = (&job.axes[*x], &job.axes[*y]);
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let pts = points
                    .iter()
                    .zip(results)
                    .map(|(p, r)| {
                        (
                            Value::as_f64(&p[*x]),
                            Value::as_f64(&p[*y]),
                            r.indices.map(|i| i.to_array()[k]),
                        )
                    })
                    .collect();
                let xl = plot::key_label(&ax.key);
                let yl = plot::key_label(&ay.key);
                let cs = plot::ColourScatter {
                    title: format!(
                        "{} over {} × {} ({} samples)",
                        index_symbol(name),
                        xl.split(" (").next().unwrap_or(&ax.key),
                        yl.split(" (").next().unwrap_or(&ay.key),
                        if rows.drawn < job.expanded.len() {
                            format!("{} of {}", rows.drawn, job.expanded.len())
                        } else {
                            points.len().to_string()
                        }
                    ),
                    subtitle: note(fixed_note(job, &[], dt)),
                    x_label: xl,
                    y_label: yl,
                    z_label: plot::index_label(name),
                    x_log: ax.log,
                    y_log: ay.log,
                    points: pts,
                    fallen: results.iter().map(fallen).collect(),
                };
                let f = format!("{name}.png");
                plot::colour_scatter(&dir.join(&f), &cs)?;
                files.extend(plot::written(&f));
            }
        }
        PlotPlan::Heat { x, y, fixed } => {
            let (ax, ay) = (&job.axes[*x], &job.axes[*y]);
            // the values drawn (every stride-th, when thinned)
            let shown = |a: usize| -> Vec<Value> {
                job.axes[a]
                    .values
                    .iter()
                    .step_by(rows.stride(a))
                    .cloned()
                    .collect()
            };
            let (vx, vy) = (shown(*x), shown(*y));
            let xs: Vec<f64> = vx.iter().map(Value::as_f64).collect();
            let ys: Vec<f64> = vy.iter().map(Value::as_f64).collect();
            // grid value -> its column (row), in constant time per point
            let index_of = |values: &[Value]| -> std::collections::HashMap<u64, usize> {
                values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let x = Value::as_f64(v);
                        ((if x == 0.0 { 0.0f64 } else { x }).to_bits(), i)
                    })
                    .rev()
                    .collect()
            };
            let (xi, yi) = (index_of(&vx), index_of(&vy));
            let cell = |m: &std::collections::HashMap<u64, usize>, v: &Value| {
                let x = Value::as_f64(v);
                m.get(&(if x == 0.0 { 0.0f64 } else { x }).to_bits())
                    .copied()
            };
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let mut z = vec![None; xs.len() * ys.len()];
                let mut fell = vec![false; xs.len() * ys.len()];
                for (p, r) in points.iter().zip(results) {
                    if !matches_fixed(p, fixed) {
                        continue;
                    }
                    let ix = cell(&xi, &p[*x]);
                    let iy = cell(&yi, &p[*y]);
                    if let (Some(ix), Some(iy)) = (ix, iy) {
                        z[iy * xs.len() + ix] = r.indices.map(|i| i.to_array()[k]);
                        fell[iy * xs.len() + ix] = fallen(r);
                    }
                }
                let sym = plot::index_label(name);
                let sym = sym.split(" (").next().unwrap_or(name).to_string();
                let xl = plot::key_label(&ax.key);
                let yl = plot::key_label(&ay.key);
                let hm = Heatmap {
                    title: format!(
                        "{sym} over {} × {}",
                        xl.split(" (").next().unwrap_or(&ax.key),
                        yl.split(" (").next().unwrap_or(&ay.key)
                    ),
                    subtitle: note(fixed_note(job, fixed, dt)),
                    x_label: xl,
                    y_label: yl,
                    z_label: plot::index_label(name),
                    xs: xs.clone(),
                    ys: ys.clone(),
                    x_log: ax.log,
                    y_log: ay.log,
                    z,
                    fallen: fell,
                };
                let f = format!("{name}.png");
                plot::heatmap(&dir.join(&f), &hm)?;
                files.extend(plot::written(&f));
            }
        }
    }
    Ok(files)
}

/// The plots a job's plan draws (file names, as `--format` asks).
pub fn plot_files(job: &Job) -> Vec<String> {
    match job.plan {
        PlotPlan::None(_) => Vec::new(),
        _ => INDEX_NAMES
            .iter()
            .flat_map(|n| plot::written(&format!("{n}.png")))
            .collect(),
    }
}

/// After a plot failed: the plan's plots that are in `dir` (drawn, as
/// regular files) and those that are not.
pub fn after_failure(job: &Job, dir: &Path) -> (Vec<String>, Vec<String>) {
    plot_files(job).into_iter().partition(|f| {
        std::fs::symlink_metadata(dir.join(f)).is_ok_and(|m| m.file_type().is_file())
    })
}

/// The plots of a finished folder drawn again into it (as `merge` does),
/// under the rule for a plot that fails once the results are complete:
/// the plots drawn, and, if one failed, the failure and the plots not
/// drawn. `Err` only for what is not a plot's failure.
#[allow(clippy::type_complexity)]
pub fn replot_complete(
    dir: &Path,
) -> Result<(Vec<String>, Option<(crate::error::PlotError, Vec<String>)>), Error> {
    let (job, kept, dt, verdict) = finished_rows(dir, None, Vec::new())?;
    match draw_plots(&job, &kept.plot, dir, dt, verdict.as_deref()) {
        Ok(f) => Ok((f, None)),
        Err(Error::Plot(e)) => {
            let (drawn, missing) = after_failure(&job, dir);
            Ok((drawn, Some((e, missing))))
        }
        Err(e) => Err(e),
    }
}

/// A finished folder's job and the rows its plots draw, its step and the
/// step check's verdict.
fn finished_rows(
    dir: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<(Job, crate::report::collect::Collected, f64, Option<String>), Error> {
    let (job, m) = load_finished(dir, map, fix)?;
    let kept = collect(
        &job,
        &dir.join("results.csv"),
        0..job.expanded.len(),
        &Wants {
            plots: true,
            ..Wants::default()
        },
    )?;
    let dt = m.dt.unwrap_or(job.cfg.sim.dt);
    Ok((job, kept, dt, m.verdict().map(str::to_string)))
}

/// Re-draws the plots of a finished sweep from its `manifest.json` and
/// `results.csv` (e.g. with another `--map`/`--fix`), without simulating,
/// reading the results row by row. Returns the files drawn.
pub fn replot(dir: &Path, map: Option<String>, fix: Vec<String>) -> Result<Vec<String>, Error> {
    replot_into(dir, dir, map, fix)
}

/// As `replot`, drawing into `out` (another folder) instead of `dir`.
pub fn replot_into(
    dir: &Path,
    out: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<Vec<String>, Error> {
    let (job, kept, dt, verdict) = finished_rows(dir, map, fix)?;
    if out != dir {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    }
    draw_plots(&job, &kept.plot, out, dt, verdict.as_deref())
}
