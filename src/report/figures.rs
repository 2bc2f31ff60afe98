//! The paper's Figs. 3–14 (`hexsweep figures`).
//!
//! * Figs. 3–6: hip errors |Δ1xH|, |Δ1yH| and joint torques T_m11, T_m12
//!   against t, cycloid against sinusoid, Kf = 0.9 (unscheduled).
//! * Figs. 7–10: the indices against Kf_low in [0, 0.9] with Kf_high = 0.9,
//!   y_F0 = 0.01, a sweep run on the selected batched backend.
//! * Figs. 11–14: T_m11, T_m12, |Δ1xH|, |Δ1yH| against t with the scheduled
//!   gains {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}, drawn over the
//!   unscheduled Kf = 0.9 case on the same axes.
//!
//! The paper's leg 1 is leg index 0 (left front); T_m1j is its joint j
//! torque τ_m (after saturation). Time series come from
//! `reference::simulate_observed` at the config's dt (each robot refined to its own step with `sim.dt = "auto"`).

mod time_series;

use std::path::Path;

use crate::backend::batch::InstanceResult;
use crate::error::ConfigError;
use crate::error::Error;
use crate::model::config::Config;
use crate::model::indices::index_label;
use crate::model::params::Value;
use crate::model::validate::validate_sim;
use crate::report::plot::{self, Curve, LineFigure, Panel};
use crate::sweep::def::{linspace, Scale};
use crate::sweep::job::{Job, JobOptions};
use crate::sweep::points_csv::PointsCsv;
use crate::sweep::refine::Refined;
use crate::sweep::tally::Tally;
pub use time_series::trace;
use time_series::{draw_figs_11_14, draw_figs_3_6, Cases, Traces};

/// Options of the figures command.
#[derive(Clone, Debug)]
pub struct FigureOptions {
    /// Points of the Kf_low sweep (Figs. 7–10), 0 to 0.9 inclusive (181,
    /// as `configs/fig7-10.toml`).
    pub kf_steps: usize,
    /// Time step of that sweep; `None`: refined per instance as
    /// `sim.dt = "auto"` (the config's `sim.dt_max`, `sim.dt_min`,
    /// `sim.rtol`), as the main job runs it.
    pub sweep_dt: Option<f64>,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            kf_steps: 181,
            sweep_dt: None,
        }
    }
}

/// The config of the Kf_low sweep of Figs. 7–10: base `cfg`, Kf_high = 0.9,
/// y_F0 = 0.01, at the fixed `sweep_dt` or refined per instance.
fn kf_config(cfg: &Config, opts: &FigureOptions) -> Result<Config, ConfigError> {
    let mut c = cfg.clone();
    // the sweep is Kf_low's, of `kf_steps` points: a config's [sweep] is
    // not used (the command says so)
    c.sweep = None;
    c.params.kf_high = 0.9;
    c.params.foot_threshold = 0.01;
    c.sim.dt = opts.sweep_dt.unwrap_or(c.step.dt_max);
    c.step.auto_dt = opts.sweep_dt.is_none();
    validate_sim(&c.sim, "").map_err(|e| e.at(crate::error::Arg::SweepDt))?;
    Ok(c)
}

/// The Kf_low values of the sweep, 0 to 0.9 inclusive.
fn kf_values(opts: &FigureOptions) -> Vec<Value> {
    let points = linspace(0.0, 0.9, opts.kf_steps.max(2), Scale::Linear);
    points.into_iter().map(Value::Num).collect()
}

/// The Kf_low sweep of Figs. 7–10, expanded.
pub fn kf_sweep(
    cfg: &Config,
    opts: &FigureOptions,
) -> Result<crate::sweep::expand::Expanded, ConfigError> {
    crate::sweep::expand::expand(
        &kf_config(cfg, opts)?,
        &["control.kf_low".to_string()],
        crate::sweep::points::PointSet::columns(vec![kf_values(opts)]),
        "figures",
    )
}

/// The Kf_low sweep of Figs. 7–10 as a job of its points, for the one sweep
/// pipeline (the command runs it with `run::run_in_memory`, refined per
/// instance as the main job, or at the fixed `sweep_dt`).
pub fn kf_job(cfg: &Config, opts: &FigureOptions) -> Result<Job, ConfigError> {
    let table = PointsCsv {
        keys: vec!["control.kf_low".to_string()],
        columns: vec![kf_values(opts)],
    };
    let job_opts = JobOptions {
        points: Some("figures".into()),
        points_table: Some(table),
        ..JobOptions::default()
    };
    Job::new(kf_config(cfg, opts)?, "figures", &job_opts)
}

/// The rows of the Kf_low sweep as the pipeline returned them, the step as
/// the subtitles name it, and a line saying what ran (with the
/// refinement's summary) for the caller to show.
pub struct KfRows {
    /// One row per Kf_low value, in order.
    pub rows: Vec<Refined>,
    /// The step, for the subtitles.
    pub note: String,
    /// What ran, in one line.
    pub line: String,
}

impl KfRows {
    /// The rows of `job` (a `kf_job`) as run on `backend` (its
    /// description), with the refinement's `tally` (None at a fixed step).
    pub fn new(job: &Job, rows: Vec<Refined>, tally: Option<&Tally>, backend: &str) -> KfRows {
        let n = rows.len();
        let (note, line) = match tally {
            Some(t) => (
                format!("{}; {}", t.step_label(), t.verdict()),
                format!(
                    "figures: Kf_low sweep, {n} points on {backend}: {}",
                    t.summary_line()
                ),
            ),
            None => {
                let dt = job.cfg.sim.dt;
                (
                    format!("dt = {dt} s"),
                    format!("figures: Kf_low sweep, {n} points at dt = {dt} s on {backend}"),
                )
            }
        };
        KfRows { rows, note, line }
    }
}

/// Checks the options before anything is created.
pub fn check(cfg: &Config, opts: &FigureOptions) -> Result<(), ConfigError> {
    kf_sweep(cfg, opts).map(|_| ())
}

/// The command whose record (`store::owned`) lists the files of a figures
/// folder.
const FIGURES: &str = "figures";

/// The names `figures` writes into its folder, as `--format` asks: Fig. 1,
/// Figs. 3–14 and the rows of Figs. 7–10 (`fig07-10.csv`).
pub fn output_names() -> Vec<String> {
    let mut v = plot::written("fig01-model.png");
    for n in 3..=14 {
        v.extend(plot::written(&format!("fig{n:02}.png")));
    }
    v.push("fig07-10.csv".into());
    v
}

/// Whether `name` is one `figures` writes, in either format.
fn is_figure_name(name: &str) -> bool {
    let fig = |stem: &str| {
        stem == "fig01-model"
            || stem
                .strip_prefix("fig")
                .and_then(|n| n.parse::<u32>().ok().filter(|n| (3..=14).contains(n)))
                .is_some_and(|n| format!("fig{n:02}") == stem)
    };
    name == "fig07-10.csv"
        || [".png", ".svg"]
            .iter()
            .any(|ext| name.strip_suffix(ext).is_some_and(fig))
}

/// Checks the folder before anything runs, under `sweep --force`'s rule:
/// a file by one of the output names (`output_names`) is replaced only
/// with `force`, and only when the record of an earlier `figures` run in
/// the folder accounts for it; only a regular file is ever replaced. Every
/// refusal comes before anything is written (bad input, exit 2; a record
/// that is not one, exit 3). Returns the files of the earlier run that
/// this one does not write again (another `--format`), to be removed.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<Vec<std::path::PathBuf>, Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::input(dir, "exists and is not a directory"));
    }
    let record = crate::store::owned::read_record(dir, FIGURES)?;
    let owns = |n: &str| record.as_ref().is_some_and(|r| r.owns(n));
    let names = output_names();
    let earlier: Vec<String> = record
        .iter()
        .flat_map(|r| r.names.iter())
        .filter(|n| is_figure_name(n) && !names.contains(*n))
        .filter(|n| dir.join(n).exists())
        .cloned()
        .collect();
    for n in names.iter().chain(&earlier) {
        let path = dir.join(n);
        if std::fs::symlink_metadata(&path).is_err() {
            continue;
        }
        crate::store::atomic::check_replaceable(&path)?;
        if !owns(n) {
            return Err(Error::input(
                &path,
                crate::error::text!(format!(
                    "has the name of a figure, but no record of an earlier `hexsweep figures` run in {} accounts for it; ",
                    dir.display()
                ))
                .append(match force {
                    true => crate::error::text!(crate::error::Arg::Force, " will not replace it"),
                    false => "it is left alone".into(),
                })
                .then(" (remove it yourself, or choose another folder)"),
            ));
        }
        if !force {
            return Err(Error::input(
                dir,
                crate::error::text!(
                    "holds figures of an earlier run (use ",
                    crate::error::Arg::Force,
                    " to replace them)"
                ),
            ));
        }
    }
    Ok(earlier.iter().map(|n| dir.join(n)).collect())
}

/// What `draw_all` drew: the files, and the lines saying how the time
/// series and the Kf_low sweep of Figs. 7–10 ran (with the refinement's
/// summary), for the caller to show.
#[derive(Clone, Debug)]
pub struct Drawn {
    /// The files written into the folder (PNG and SVG figures, `fig07-10.csv`), by name.
    pub files: Vec<String>,
    /// How the time series of Figs. 3–6 and 11–14 ran: the reference, each
    /// robot at the config's `sim.dt` or (with "auto") at its refined step.
    pub time_series: String,
    /// How the Kf_low sweep of Figs. 7–10 ran: its points, backend and step (or the refinement's
    /// summary).
    pub sweep: String,
}

/// Draws Figs. 3–14 into `dir` (created if needed), checked first by
/// `check_out_dir`, whose `earlier` files (those of an earlier run not
/// written again) are removed; the folder's record lists the files this
/// run writes before the first is written, and those it wrote at the end.
/// `kf` is the Kf_low sweep of Figs. 7–10, run by the caller (`kf_job`).
pub fn draw_all(
    cfg: &Config,
    opts: &FigureOptions,
    kf: &KfRows,
    dir: &Path,
    earlier: &[std::path::PathBuf],
) -> Result<Drawn, Error> {
    let expanded = kf_sweep(cfg, opts)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    crate::store::owned::write_record(dir, FIGURES, &output_names())?;
    for f in earlier {
        if std::fs::symlink_metadata(f).is_ok_and(|m| m.file_type().is_file()) {
            let _ = std::fs::remove_file(f);
        }
    }
    let (files, time_series) = draw_figures(cfg, opts, kf, dir, &expanded)?;
    crate::store::owned::write_record(dir, FIGURES, &files)?;
    Ok(Drawn {
        files,
        time_series,
        sweep: kf.line.clone(),
    })
}

/// The figures of `draw_all`, drawn into `dir`: the files written, and
/// how the time series ran (each robot's step).
fn draw_figures(
    cfg: &Config,
    opts: &FigureOptions,
    kf: &KfRows,
    dir: &Path,
    expanded: &crate::sweep::expand::Expanded,
) -> Result<(Vec<String>, String), Error> {
    let mut files = Vec::new();
    // Fig. 1: the model schematic, from the animation's geometry
    files.extend(crate::report::animate::fig01(cfg, dir)?);
    let cases = Cases::of(cfg)?;
    let traces = Traces::of(&cases);
    files.extend(draw_figs_3_6(dir, &cases, &traces)?);
    // Figs. 7-10: the Kf_low sweep, refined per instance as the main job
    write_sweep_csv(dir, opts, expanded, &kf.rows)?;
    files.push("fig07-10.csv".into());
    files.extend(draw_figs_7_10(dir, cfg, expanded, &kf.rows, &kf.note)?);
    files.extend(draw_figs_11_14(dir, &cases, &traces)?);
    Ok((files, cases.summary()))
}

/// The rows of the Kf_low sweep as `fig07-10.csv` (a results.csv).
fn write_sweep_csv(
    dir: &Path,
    opts: &FigureOptions,
    expanded: &crate::sweep::expand::Expanded,
    rows: &[crate::sweep::refine::Refined],
) -> Result<(), Error> {
    let points = expanded.points.all();
    crate::store::outdir::write_atomically(&dir.join("fig07-10.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(crate::store::results::results_header_with(
            &expanded.keys,
            opts.sweep_dt.is_none(),
        ))
        .map_err(|e| e.to_string())?;
        for (i, (p, r)) in points.iter().zip(rows).enumerate() {
            c.write_record(crate::store::results::refined_row(i, p, r))
                .map_err(|e| e.to_string())?;
        }
        c.flush().map_err(|e| e.to_string())
    })?;
    Ok(())
}

/// The Kf_low sweep as the figures draw it: each row's Kf_low and result,
/// whether it is marked (each index not within rtol), and the Kf_low of the
/// rows that diverged and fell.
struct SweepRows {
    kf: Vec<f64>,
    results: Vec<InstanceResult>,
    /// Per row, the indices not within rtol (marked on their panels).
    flagged: Vec<crate::model::indices::IndexSet>,
    diverged: Vec<f64>,
    fallen: Vec<f64>,
}

impl SweepRows {
    fn of(
        expanded: &crate::sweep::expand::Expanded,
        rows: &[crate::sweep::refine::Refined],
    ) -> Self {
        use crate::backend::batch::Status;
        let results: Vec<_> = rows.iter().map(|r| r.result).collect();
        let flagged = rows.iter().map(|r| r.not_within()).collect();
        let kf: Vec<f64> = expanded
            .points
            .all()
            .iter()
            .map(|p| match p[0] {
                Value::Num(x) => x,
                _ => f64::NAN,
            })
            .collect();
        let stopped = |st: Status| -> Vec<f64> {
            kf.iter()
                .zip(&results)
                .filter(|(_, r)| r.status == st)
                .map(|(x, _)| *x)
                .collect()
        };
        let (diverged, fallen) = (stopped(Status::Diverged), stopped(Status::Fallen));
        SweepRows {
            kf,
            results,
            flagged,
            diverged,
            fallen,
        }
    }

    /// The panel of index `name` against Kf_low (log-scaled when its values
    /// span a wide range).
    fn panel(&self, name: &str) -> Panel {
        let k = crate::model::indices::INDEX_NAMES
            .iter()
            .position(|x| *x == name)
            .expect("index name");
        let points: Vec<(f64, Option<f64>)> = self
            .kf
            .iter()
            .zip(&self.results)
            .map(|(x, r)| (*x, r.indices.map(|ix| ix.to_array()[k])))
            .collect();
        let y_log = plot::wants_log(points.iter().filter_map(|p| p.1), 30.0);
        let flagged = points
            .iter()
            .zip(&self.flagged)
            .filter(|(_, f)| f.contains(k))
            .map(|(p, _)| *p)
            .collect();
        Panel {
            y_label: if y_log {
                format!("{} — log scale", index_label(name))
            } else {
                index_label(name)
            },
            curves: vec![Curve {
                name: String::new(),
                points,
                markers: true,
            }],
            flagged,
            diverged_x: self.diverged.clone(),
            fallen_x: self.fallen.clone(),
            y_log,
            y_from_zero: false,
        }
    }
}

/// Figs. 7–10: two indices each against Kf_low.
fn draw_figs_7_10(
    dir: &Path,
    cfg: &Config,
    expanded: &crate::sweep::expand::Expanded,
    rows: &[crate::sweep::refine::Refined],
    dt_note: &str,
) -> Result<Vec<String>, Error> {
    let s = SweepRows::of(expanded, rows);
    let (diverged, fallen) = (&s.diverged, &s.fallen);
    let subtitle = format!(
        "{} points, {dt_note}, {} + {} cycles, {}{}",
        s.kf.len(),
        expanded.sim.warmup_cycles,
        expanded.sim.eval_cycles,
        cfg.params.profile,
        if diverged.is_empty() && fallen.is_empty() {
            String::new()
        } else {
            format!(
                "; {}",
                plot::stopped_note(diverged.len(), fallen.len(), true)
            )
        }
    );
    let figs_710 = [
        (
            7,
            "Fig. 7 ε_xH and ε_yH vs. Kf_low, with {Kf_high, y_F0} = {0.9, 0.01}",
            ["eps_xH", "eps_yH"],
        ),
        (
            8,
            "Fig. 8 ε_xF and ε_yF vs. Kf_low, with {Kf_high, y_F0} = {0.9, 0.01}",
            ["eps_xF", "eps_yF"],
        ),
        (
            9,
            "Fig. 9 E_av and τ_p vs. Kf_low, with {Kf_high, y_F0} = {0.9, 0.01}",
            ["E_av", "tau_p"],
        ),
        (
            10,
            "Fig. 10 F_L and T_L vs. Kf_low, with {Kf_high, y_F0} = {0.9, 0.01}",
            ["F_L", "T_L"],
        ),
    ];
    let mut files = Vec::new();
    for (n, title, names) in figs_710 {
        let fig = LineFigure {
            title: title.to_string(),
            subtitle: Some(subtitle.clone()),
            x_label: "Kf_low".into(),
            x_log: false,
            panels: names.iter().map(|name| s.panel(name)).collect(),
        };
        let f = format!("fig{n:02}.png");
        plot::line_figure(&dir.join(&f), &fig)?;
        files.extend(plot::written(&f));
    }
    Ok(files)
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_output_name_is_a_figure_name() {
        assert!(output_names().iter().all(|n| is_figure_name(n)));
        for n in [
            "fig3.png",
            "fig02.png",
            "fig15.svg",
            "fig07-10.png",
            "x.png",
        ] {
            assert!(!is_figure_name(n), "{n}");
        }
    }

    #[test]
    fn kf_sweep_spans_zero_to_point_nine() {
        let ex = kf_sweep(&Config::default(), &FigureOptions::default()).unwrap();
        // the points of configs/fig7-10.toml: 0 to 0.9 by 0.005
        assert_eq!(ex.len(), 181);
        assert_eq!(ex.instance(0).kf_low, 0.0);
        assert_eq!(ex.instance(180).kf_low, 0.9);
        assert_eq!(ex.instance(40).kf_low, 0.2);
        assert!(ex
            .full_batch()
            .instances
            .iter()
            .all(|p| p.kf_high == 0.9 && p.foot_threshold == 0.01));
        assert_eq!(ex.sim.dt, 1e-4);
    }
}
