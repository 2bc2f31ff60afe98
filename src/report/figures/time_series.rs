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

fn describe(p: &Params, sim: &SimSettings) -> String {
    format!(
        "leg 1 (index 0, left front); Kp = {}, Kd = {}, V_F = {} m/s, dt = {} s, {} + {} cycles",
        p.kp, p.kd, p.velocity, sim.dt, sim.warmup_cycles, sim.eval_cycles
    )
}

/// The gains of the time-series figures: Kf = 0.9 unscheduled (the config's
/// profile, the cycloid and the sinusoid) and the scheduled
/// {Kf_low, Kf_high, y_F0} = {0.4, 0.9, 0.01}.
pub(super) struct Cases {
    unsched: Params,
    cyc: Params,
    sin: Params,
    sched: Params,
}

impl Cases {
    /// The cases on the config's parameters, each validated.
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
        for p in [&cyc, &sin, &sched] {
            crate::model::validate::validate_params(p, &cfg.sim, "figures", None)?;
        }
        Ok(Cases {
            unsched,
            cyc,
            sin,
            sched,
        })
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
    /// The cases simulated in parallel.
    pub(super) fn of(c: &Cases, sim: &SimSettings) -> Traces {
        let (cyc, (sin, (sched, unsched))) = rayon::join(
            || trace(&c.cyc, sim),
            || {
                rayon::join(
                    || trace(&c.sin, sim),
                    || {
                        rayon::join(
                            || trace(&c.sched, sim),
                            || {
                                (c.unsched.profile != Profile::Cycloid)
                                    .then(|| trace(&c.unsched, sim))
                            },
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
    sim: &SimSettings,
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
            format!("Kf = 0.9 (no scheduling); {}", describe(&cases.cyc, sim)),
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
    sim: &SimSettings,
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
            format!("{}; {}", sched.profile, describe(sched, sim)),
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
