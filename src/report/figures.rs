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
//! `reference::simulate_observed` at the config's dt.

use std::path::Path;

use crate::backend::batch::{Backend, InstanceResult};
use crate::backend::reference;
use crate::error::ConfigError;
use crate::error::Error;
use crate::model::config::Config;
use crate::model::params::{Params, Profile, SimSettings, Value};
use crate::model::validate::validate_sim;
use crate::observe::RunObserver;
use crate::report::plot::{self, Curve, LineFigure, Panel};
use crate::sweep::def::{linspace, Scale};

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

/// The Kf_low sweep of Figs. 7–10 as a config (base `cfg`, Kf_high = 0.9,
/// y_F0 = 0.01, dt = `sweep_dt`).
pub fn kf_sweep(
    cfg: &Config,
    opts: &FigureOptions,
) -> Result<crate::sweep::expand::Expanded, ConfigError> {
    let mut c = cfg.clone();
    c.params.kf_high = 0.9;
    c.params.foot_threshold = 0.01;
    c.sim.dt = opts.sweep_dt.unwrap_or(c.step.dt_max);
    validate_sim(&c.sim, "--sweep-dt")?;
    let points = linspace(0.0, 0.9, opts.kf_steps.max(2), Scale::Linear)
        .into_iter()
        .map(Value::Num)
        .collect();
    crate::sweep::expand::expand(
        &c,
        &["control.kf_low".to_string()],
        crate::sweep::points::PointSet::columns(vec![points]),
        "figures",
    )
}

/// The rows of the Kf_low sweep, refined per instance (or at the fixed
/// `sweep_dt`), the step as the subtitles name it, and a line saying what
/// ran (with the refinement's summary) for the caller to show.
fn kf_rows(
    cfg: &Config,
    opts: &FigureOptions,
    expanded: &crate::sweep::expand::Expanded,
    backend: &dyn Backend,
    report: &dyn RunObserver,
) -> Result<(Vec<crate::sweep::refine::Refined>, String, String), Error> {
    use crate::sweep::refine::{self, RefineSettings, Refined};
    let batch = expanded.full_batch();
    let n = batch.instances.len();
    report.started(
        "Kf_low sweep",
        n as u64,
        batch.instance_steps() * if opts.sweep_dt.is_some() { 1 } else { 7 },
    );
    let Some(dt) = opts.sweep_dt else {
        let s = RefineSettings::new(&cfg.step, backend.is_f32());
        let rows = refine::run(backend, &batch, &s, &|k| report.advance(k), &|k| {
            report.grow(k)
        });
        report.finished();
        let rows = rows?.0;
        let t = crate::sweep::tally::Tally::of_rows(&rows, &batch.instances, &batch.sim, &s);
        let note = format!("{}; {}", t.step_label(), t.verdict());
        let line = format!(
            "figures: Kf_low sweep, {n} points on {}: {}",
            backend.describe(),
            t.summary_line()
        );
        return Ok((rows, note, line));
    };
    let results = backend.run(&batch, &|k| report.advance(k));
    report.finished();
    let rows = results?
        .into_iter()
        .map(|r| Refined::fixed(r, dt))
        .collect();
    let line = format!(
        "figures: Kf_low sweep, {n} points at dt = {dt} s on {}",
        backend.describe()
    );
    Ok((rows, format!("dt = {dt} s"), line))
}

/// Checks the options before anything is created.
pub fn check(cfg: &Config, opts: &FigureOptions) -> Result<(), ConfigError> {
    kf_sweep(cfg, opts).map(|_| ())
}

/// Refuses a directory that already holds figures, unless `force`.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "exists and is not a directory".into(),
        });
    }
    if dir.join("fig03.png").exists() && !force {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "holds figures of an earlier run (use --force to replace them)".into(),
        });
    }
    Ok(())
}

/// Leg 0's time series.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub t: Vec<f64>,
    pub dx_h: Vec<f64>,
    pub dy_h: Vec<f64>,
    pub tm1: Vec<f64>,
    pub tm2: Vec<f64>,
    pub result: Option<InstanceResult>,
}

/// Simulates `p` with the reference, recording leg 0.
pub fn trace(p: &Params, sim: &SimSettings) -> Trace {
    let mut tr = Trace::default();
    let r = reference::simulate_observed(p, sim, |rec| {
        let l = &rec.legs[0];
        tr.t.push(rec.t);
        tr.dx_h.push((l.hip_d.pos.x - l.hip.x).abs());
        tr.dy_h.push((l.hip_d.pos.y - l.hip.y).abs());
        tr.tm1.push(l.torques.applied.x);
        tr.tm2.push(l.torques.applied.y);
    });
    tr.result = Some(r);
    tr
}

/// At most about `max` points: all of them when there are few, else the
/// minimum and maximum of each bucket in time order (spikes survive).
pub fn decimate(t: &[f64], y: &[f64], max: usize) -> Vec<(f64, Option<f64>)> {
    let n = t.len().min(y.len());
    if n <= max {
        return (0..n).map(|i| (t[i], Some(y[i]))).collect();
    }
    let buckets = (max / 2).max(1);
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], Some(y[a])));
        if b != a {
            out.push((t[b], Some(y[b])));
        }
    }
    out
}

const MAX_POINTS: usize = 6000;

fn series(tr: &Trace, which: usize) -> &[f64] {
    match which {
        0 => &tr.dx_h,
        1 => &tr.dy_h,
        2 => &tr.tm1,
        _ => &tr.tm2,
    }
}

const TRACE_LABELS: [&str; 4] = ["|Δ1xH| (m)", "|Δ1yH| (m)", "T_m11 (N·m)", "T_m12 (N·m)"];

fn trace_figure(
    path: &Path,
    title: &str,
    subtitle: String,
    which: usize,
    traces: &[(&str, &Trace)],
) -> Result<(), Error> {
    let curves = traces
        .iter()
        .map(|(name, tr)| {
            let mut name = name.to_string();
            if let Some(r) = &tr.result {
                if let Some(t) = r.stopped_at {
                    name.push_str(&format!(" ({} at t = {t:.3} s)", r.status));
                }
            }
            Curve {
                name,
                points: decimate(&tr.t, series(tr, which), MAX_POINTS),
                markers: false,
            }
        })
        .collect();
    let fig = LineFigure {
        title: title.to_string(),
        subtitle: Some(subtitle),
        x_label: "t (s)".into(),
        x_log: false,
        panels: vec![Panel {
            y_label: TRACE_LABELS[which].into(),
            curves,
            diverged_x: vec![],
            fallen_x: vec![],
            flagged: vec![],
            y_log: false,
            y_from_zero: which < 2,
        }],
    };
    plot::line_figure(path, &fig)?;
    Ok(())
}

fn describe(p: &Params, sim: &SimSettings) -> String {
    format!(
        "leg 1 (index 0, left front); Kp = {}, Kd = {}, V_F = {} m/s, dt = {} s, {} + {} cycles",
        p.kp, p.kd, p.velocity, sim.dt, sim.warmup_cycles, sim.eval_cycles
    )
}

/// Draws Figs. 3–14 into `dir` (created if needed); returns the files and a
/// line saying how the Kf_low sweep of Figs. 7–10 ran (with the refinement's
/// summary), for the caller to show.
pub fn draw_all(
    cfg: &Config,
    opts: &FigureOptions,
    backend: &dyn Backend,
    dir: &Path,
    observer: &dyn RunObserver,
) -> Result<(Vec<String>, String), Error> {
    let expanded = kf_sweep(cfg, opts)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut files = Vec::new();
    // Fig. 1: the model schematic, from the animation's geometry
    files.extend(crate::report::animate::fig01(cfg, dir)?);

    // the three simulations behind the time-series figures
    let mut unsched = cfg.params.clone();
    unsched.kf_low = 0.9;
    unsched.kf_high = 0.9;
    let mut cyc = unsched.clone();
    cyc.profile = Profile::Cycloid;
    let mut sin = unsched.clone();
    sin.profile = Profile::Sinusoid;
    let mut sched = unsched.clone();
    sched.kf_low = 0.4;
    sched.kf_high = 0.9;
    sched.foot_threshold = 0.01;
    for p in [&cyc, &sin, &sched] {
        crate::model::validate::validate_params(p, &cfg.sim, "figures", None)?;
    }
    eprintln!("figures: time series (reference, dt = {} s)", cfg.sim.dt);
    let sim = &cfg.sim;
    let (t_cyc, (t_sin, (t_sched, t_unsched))) = rayon::join(
        || trace(&cyc, sim),
        || {
            rayon::join(
                || trace(&sin, sim),
                || {
                    rayon::join(
                        || trace(&sched, sim),
                        || {
                            if unsched.profile == Profile::Cycloid {
                                None
                            } else {
                                Some(trace(&unsched, sim))
                            }
                        },
                    )
                },
            )
        },
    );
    let t_unsched = t_unsched.as_ref().unwrap_or(&t_cyc);

    let titles_36 = [
        (3, "Fig. 3 Hip trajectory error |Δ1xH| vs. t for the cycloid and sinusoidal feet trajectories", 0),
        (4, "Fig. 4 Hip trajectory error |Δ1yH| vs. t for the cycloid and sinusoidal feet trajectories", 1),
        (5, "Fig. 5 Joint torque T_m11 vs. t for the cycloid and sinusoidal feet trajectories", 2),
        (6, "Fig. 6 Joint torque T_m12 vs. t for the cycloid and sinusoidal feet trajectories", 3),
    ];
    for (n, title, which) in titles_36 {
        let f = format!("fig{n:02}.png");
        trace_figure(
            &dir.join(&f),
            title,
            format!("Kf = 0.9 (no scheduling); {}", describe(&cyc, sim)),
            which,
            &[("cycloid", &t_cyc), ("sinusoid", &t_sin)],
        )?;
        files.extend(plot::written(&f));
    }

    // Figs. 7-10: the Kf_low sweep, refined per instance as the main job
    let points = expanded.points.all();
    let (rows, dt_note, summary) = kf_rows(cfg, opts, &expanded, backend, observer)?;
    let results: Vec<_> = rows.iter().map(|r| r.result).collect();
    crate::store::outdir::write_atomically(&dir.join("fig07-10.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(crate::store::results::results_header_with(
            &expanded.keys,
            opts.sweep_dt.is_none(),
        ))
        .map_err(|e| e.to_string())?;
        for (i, (p, r)) in points.iter().zip(&rows).enumerate() {
            c.write_record(crate::store::results::refined_row(i, p, r))
                .map_err(|e| e.to_string())?;
        }
        c.flush().map_err(|e| e.to_string())
    })?;
    files.push("fig07-10.csv".into());
    let flagged_rows: Vec<bool> = rows
        .iter()
        .map(|r| {
            r.evidence
                .is_some_and(|e| e.accuracy != crate::sweep::refine::Accuracy::WithinRtol)
        })
        .collect();
    let kf: Vec<f64> = points
        .iter()
        .map(|p| match p[0] {
            Value::Num(x) => x,
            _ => f64::NAN,
        })
        .collect();
    let stopped = |st: crate::backend::batch::Status| -> Vec<f64> {
        kf.iter()
            .zip(&results)
            .filter(|(_, r)| r.status == st)
            .map(|(x, _)| *x)
            .collect()
    };
    let diverged = stopped(crate::backend::batch::Status::Diverged);
    let fallen = stopped(crate::backend::batch::Status::Fallen);
    let sweep_fig = |n: usize, title: &str, names: [&str; 2]| -> Result<String, Error> {
        let panels = names
            .iter()
            .map(|name| {
                let k = crate::model::indices::INDEX_NAMES
                    .iter()
                    .position(|x| x == name)
                    .expect("index name");
                let points: Vec<(f64, Option<f64>)> = kf
                    .iter()
                    .zip(&results)
                    .map(|(x, r)| (*x, r.indices.map(|ix| ix.to_array()[k])))
                    .collect();
                let y_log = plot::wants_log(points.iter().filter_map(|p| p.1), 30.0);
                let flagged = points
                    .iter()
                    .zip(&flagged_rows)
                    .filter(|(_, f)| **f)
                    .map(|(p, _)| *p)
                    .collect();
                Panel {
                    y_label: if y_log {
                        format!("{} — log scale", plot::index_label(name))
                    } else {
                        plot::index_label(name)
                    },
                    curves: vec![Curve {
                        name: String::new(),
                        points,
                        markers: true,
                    }],
                    flagged,
                    diverged_x: diverged.clone(),
                    fallen_x: fallen.clone(),
                    y_log,
                    y_from_zero: false,
                }
            })
            .collect();
        let fig = LineFigure {
            title: title.to_string(),
            subtitle: Some(format!(
                "{} points, {dt_note}, {} + {} cycles, {}{}",
                kf.len(),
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
            )),
            x_label: "Kf_low".into(),
            x_log: false,
            panels,
        };
        let f = format!("fig{n:02}.png");
        plot::line_figure(&dir.join(&f), &fig)?;
        Ok(f)
    };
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
    for (n, title, names) in figs_710 {
        files.extend(plot::written(&sweep_fig(n, title, names)?));
    }

    // Figs. 11-14: scheduled against unscheduled
    let titles_1114 = [
        (11, "Fig. 11 Joint torque T_m11 vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 2),
        (12, "Fig. 12 Joint torque T_m12 vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 3),
        (13, "Fig. 13 Hip trajectory error |Δ1xH| vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 0),
        (14, "Fig. 14 Hip trajectory error |Δ1yH| vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 1),
    ];
    for (n, title, which) in titles_1114 {
        let f = format!("fig{n:02}.png");
        trace_figure(
            &dir.join(&f),
            title,
            format!("{}; {}", sched.profile, describe(&sched, sim)),
            which,
            &[
                ("scheduled {0.4, 0.9, 0.01}", &t_sched),
                ("no scheduling, Kf = 0.9", t_unsched),
            ],
        )?;
        files.extend(plot::written(&f));
    }
    Ok((files, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_spikes_and_order() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 10_000];
        y[5_001] = 9.0;
        let d = decimate(&t, &y, 100);
        assert!(d.len() <= 100);
        assert!(d.iter().any(|p| p.1 == Some(9.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
        assert_eq!(decimate(&t[..10], &y[..10], 100).len(), 10);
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
