//! The time series of Figs. 3–6 and 11–14: leg 0 of the reference
//! simulation, decimated, against t.

use std::path::Path;

use crate::backend::batch::InstanceResult;
use crate::backend::reference;
use crate::error::Error;
use crate::model::config::Config;
use crate::model::params::{Params, Profile, SimSettings};
use crate::report::plot::{self, Curve, LineFigure, Panel};

/// Leg 0's time series.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub t: Vec<f64>,
    pub(crate) dx_h: Vec<f64>,
    pub(crate) dy_h: Vec<f64>,
    pub(crate) tm1: Vec<f64>,
    pub(crate) tm2: Vec<f64>,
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
pub(crate) fn decimate(t: &[f64], y: &[f64], max: usize) -> Vec<(f64, Option<f64>)> {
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

fn describe(case: &Case) -> String {
    let (p, sim) = (&case.p, &case.sim);
    format!(
        "leg 1 (index 0, left front); Kp = {}, Kd = {}, V_F = {} m/s, {}, {} + {} cycles",
        p.kp,
        p.kd,
        p.velocity,
        case.step(),
        sim.warmup_cycles,
        sim.eval_cycles
    )
}

/// One robot of the time-series figures at its own step: the config's
/// fixed `sim.dt`, or with `sim.dt = "auto"` refined on the reference as
/// `simulate` refines it (its verdict then named in the subtitle).
pub(super) struct Case {
    p: Params,
    sim: SimSettings,
    verdict: Option<&'static str>,
}

impl Case {
    fn new(p: Params, cfg: &Config) -> Result<Case, Error> {
        crate::model::validate::validate_params(&p, &cfg.sim, "figures", None)?;
        let mut sim = cfg.sim.clone();
        let mut verdict = None;
        if cfg.step.auto_dt {
            let s = crate::sweep::refine::RefineSettings::new(&cfg.step, false);
            let r = crate::sweep::refine::refine_one(
                &reference::ReferenceBackend::new(),
                &p,
                &sim,
                &s,
                None,
            )?;
            sim.dt = r.dt;
            verdict = r.evidence.map(|e| e.accuracy.as_str());
        }
        Ok(Case { p, sim, verdict })
    }

    /// `dt = 1e-4 s`, or `dt = 2.5e-5 s (auto, within_rtol)`.
    pub(super) fn step(&self) -> String {
        match self.verdict {
            Some(v) => format!("dt = {} s (auto, {v})", self.sim.dt),
            None => format!("dt = {} s", self.sim.dt),
        }
    }
}

/// The gains of the time-series figures: Kf = 0.9 unscheduled (the config's
/// profile, the cycloid and the sinusoid) and the scheduled
/// {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}.
pub(super) struct Cases {
    unsched: Case,
    cyc: Case,
    sin: Case,
    sched: Case,
}

impl Cases {
    /// The cases on the config's parameters, each validated (and refined,
    /// with "auto").
    pub(super) fn of(cfg: &Config) -> Result<Cases, Error> {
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
        let cyc = Case::new(cyc, cfg)?;
        let unsched = match unsched.profile {
            Profile::Cycloid => Case {
                p: unsched,
                sim: cyc.sim.clone(),
                verdict: cyc.verdict,
            },
            _ => Case::new(unsched, cfg)?,
        };
        Ok(Cases {
            unsched,
            cyc,
            sin: Case::new(sin, cfg)?,
            sched: Case::new(sched, cfg)?,
        })
    }

    /// How the time series ran, in one line.
    pub(super) fn summary(&self) -> String {
        format!(
            "figures: time series (reference; cycloid {}, sinusoid {}, scheduled {})",
            self.cyc.step(),
            self.sin.step(),
            self.sched.step()
        )
    }
}

/// The simulations behind the time-series figures; the unscheduled one is
/// the cycloid's when the config's profile is the cycloid.
pub(super) struct Traces {
    cyc: Trace,
    sin: Trace,
    sched: Trace,
    unsched: Option<Trace>,
}

impl Traces {
    /// The cases simulated in parallel, each at its own step.
    pub(super) fn of(c: &Cases) -> Traces {
        let run = |k: &Case| trace(&k.p, &k.sim);
        let (cyc, (sin, (sched, unsched))) = rayon::join(
            || run(&c.cyc),
            || {
                rayon::join(
                    || run(&c.sin),
                    || {
                        rayon::join(
                            || run(&c.sched),
                            || (c.unsched.p.profile != Profile::Cycloid).then(|| run(&c.unsched)),
                        )
                    },
                )
            },
        );
        Traces {
            cyc,
            sin,
            sched,
            unsched,
        }
    }

    fn unsched(&self) -> &Trace {
        self.unsched.as_ref().unwrap_or(&self.cyc)
    }
}

/// Figs. 3–6: the cycloid against the sinusoid, unscheduled.
pub(super) fn draw_figs_3_6(
    dir: &Path,
    cases: &Cases,
    traces: &Traces,
) -> Result<Vec<String>, Error> {
    let titles_36 = [
        (3, "Fig. 3 Hip trajectory error |Δ1xH| vs. t for the cycloid and sinusoidal feet trajectories", 0),
        (4, "Fig. 4 Hip trajectory error |Δ1yH| vs. t for the cycloid and sinusoidal feet trajectories", 1),
        (5, "Fig. 5 Joint torque T_m11 vs. t for the cycloid and sinusoidal feet trajectories", 2),
        (6, "Fig. 6 Joint torque T_m12 vs. t for the cycloid and sinusoidal feet trajectories", 3),
    ];
    let mut files = Vec::new();
    for (n, title, which) in titles_36 {
        let f = format!("fig{n:02}.png");
        trace_figure(
            &dir.join(&f),
            title,
            format!(
                "Kf = 0.9 (no scheduling); {}; sinusoid {}",
                describe(&cases.cyc),
                cases.sin.step()
            ),
            which,
            &[("cycloid", &traces.cyc), ("sinusoid", &traces.sin)],
        )?;
        files.extend(plot::written(&f));
    }
    Ok(files)
}

/// Figs. 11–14: scheduled against unscheduled.
pub(super) fn draw_figs_11_14(
    dir: &Path,
    cases: &Cases,
    traces: &Traces,
) -> Result<Vec<String>, Error> {
    let titles_1114 = [
        (11, "Fig. 11 Joint torque T_m11 vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 2),
        (12, "Fig. 12 Joint torque T_m12 vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 3),
        (13, "Fig. 13 Hip trajectory error |Δ1xH| vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 0),
        (14, "Fig. 14 Hip trajectory error |Δ1yH| vs. t, with {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}", 1),
    ];
    let sched = &cases.sched;
    let mut files = Vec::new();
    for (n, title, which) in titles_1114 {
        let f = format!("fig{n:02}.png");
        trace_figure(
            &dir.join(&f),
            title,
            format!(
                "{}; {}; unscheduled {}",
                sched.p.profile,
                describe(sched),
                cases.unsched.step()
            ),
            which,
            &[
                ("scheduled {0.4, 0.9, 0.01}", &traces.sched),
                ("no scheduling, Kf = 0.9", traces.unsched()),
            ],
        )?;
        files.extend(plot::written(&f));
    }
    Ok(files)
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
}
