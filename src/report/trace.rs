//! Time-series traces of one simulation (the data of the paper's Figs. 3–6
//! and 11–14): as CSV, or as the values themselves for many instances at
//! once (`record_many`).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::backend::batch::InstanceResult;
use crate::backend::reference::{simulate_until, ReferenceBackend, StepRecord};
use crate::error::SimError;
use crate::model::params::{Params, SimSettings};
use crate::model::N_LEGS;
use crate::sweep::refine::{Evidence, RefineSettings};

/// The per-leg quantities of a trace, in their order within a leg (docs/TRACE.md).
pub const LEG_COLUMNS: [&str; 19] = [
    "xHd", "yHd", "xH", "yH", "xFd", "yFd", "xF", "yF", "th1d", "th2d", "th1", "th2", "tauC1",
    "tauC2", "taum1", "taum2", "Fx", "Fy", "contact",
];

/// The number of values of a trace row: `t` and 19 per leg.
pub const WIDTH: usize = 1 + LEG_COLUMNS.len() * N_LEGS;

/// Column names: `t`, then per leg i the desired and actual hip and foot,
/// joint angles, τ_C, τ_m, ground force and contact flag.
pub fn header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for i in 0..N_LEGS {
        for name in LEG_COLUMNS {
            h.push(format!("{name}_{i}"));
        }
    }
    h
}

/// The values of a step record's row, in `header`'s order (the contact
/// flag as 1 or 0): what a trace holds, unrounded.
pub fn values(rec: &StepRecord) -> [f64; WIDTH] {
    let mut r = [0.0; WIDTH];
    r[0] = rec.t;
    for (i, l) in rec.legs.iter().enumerate() {
        let vals = [
            l.hip_d.pos.x,
            l.hip_d.pos.y,
            l.hip.x,
            l.hip.y,
            l.foot_d.pos.x,
            l.foot_d.pos.y,
            l.foot.x,
            l.foot.y,
            l.theta_d.x,
            l.theta_d.y,
            l.theta.x,
            l.theta.y,
            l.torques.demanded.x,
            l.torques.demanded.y,
            l.torques.applied.x,
            l.torques.applied.y,
            l.f_ground.x,
            l.f_ground.y,
            if l.in_contact { 1.0 } else { 0.0 },
        ];
        let at = 1 + i * LEG_COLUMNS.len();
        r[at..at + LEG_COLUMNS.len()].copy_from_slice(&vals);
    }
    r
}

/// One CSV row for a step record: `values`, each as the shortest text that
/// reads back to it (the contact flag `1` or `0`).
pub fn row(rec: &StepRecord) -> Vec<String> {
    values(rec).iter().map(|v| format!("{v}")).collect()
}

/// Every `every`-th step's values of the columns at `columns` (positions
/// in `header`), row after row, as a trace keeps them.
pub struct Recorder<'a> {
    /// Keep a step when its index is a multiple of this (≥ 1).
    pub every: u64,
    /// The kept columns, as positions in `header`.
    pub columns: &'a [usize],
    /// The values, `columns.len()` per kept step.
    pub data: Vec<f64>,
}

impl<'a> Recorder<'a> {
    /// A recorder of every `every`-th step (`every` ≥ 1).
    pub fn new(every: u64, columns: &'a [usize]) -> Self {
        Recorder {
            every: every.max(1),
            columns,
            data: Vec::new(),
        }
    }

    /// Keeps the step's values if its index is a multiple of `every`.
    pub fn observe(&mut self, rec: &StepRecord) {
        if rec.k.is_multiple_of(self.every) {
            let v = values(rec);
            self.data.extend(self.columns.iter().map(|&c| v[c]));
        }
    }

    /// The steps kept so far.
    pub fn rows(&self) -> usize {
        self.data.len() / self.columns.len().max(1)
    }
}

/// One instance's trace (`record_many`): its step, how it ended, and the
/// values of its kept steps (`columns` of them per step).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The step the instance was simulated at, s.
    pub dt: f64,
    /// Its indices and status, as `simulate` reports them.
    pub result: InstanceResult,
    /// The kept values, row after row (`columns` per kept step).
    pub data: Vec<f64>,
    /// The number of kept steps.
    pub rows: usize,
    /// What the refinement of `sim.dt = "auto"` found (its verdict, as a
    /// sweep's row has it); None at a fixed step.
    pub evidence: Option<Evidence>,
}

/// What `record_many` keeps: every `every`-th step's values of `columns`
/// (positions in `header`), on `threads` threads (0: rayon's global pool,
/// all cores), answering `stop`.
#[derive(Clone, Debug, Default)]
pub struct Recording<'a> {
    /// Keep every `every`-th step (≥ 1).
    pub every: u64,
    /// The kept columns, as positions in `header`.
    pub columns: &'a [usize],
    /// Threads to simulate on (0: rayon's global pool, all cores).
    pub threads: usize,
    /// Set to stop: the traces end with `SimError::Stopped`.
    pub stop: Option<Arc<AtomicBool>>,
}

/// The traces of `instances`, each as `simulate` makes one: the f64
/// reference stepped one step at a time, the values `how` names kept, bit
/// for bit those of a trace of the same instance alone. With `refine`
/// (`sim.dt = "auto"`) each instance first has its own step refined on the
/// reference. Instances run in parallel (rayon); a stop ends it with
/// `SimError::Stopped` within about a millisecond.
pub fn record_many(
    instances: &[Params],
    sim: &SimSettings,
    refine: Option<&RefineSettings>,
    how: &Recording,
) -> Result<Vec<Trace>, SimError> {
    use rayon::prelude::*;
    let reference = ReferenceBackend::new();
    let stop = how.stop.as_deref();
    let one = |p: &Params| {
        let mut sim = sim.clone();
        let mut evidence = None;
        if let Some(s) = refine {
            if stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
                return Err(SimError::Stopped);
            }
            let r = crate::sweep::refine::refine_one(&reference, p, &sim, s, stop)?;
            sim.dt = r.dt;
            evidence = r.evidence;
        }
        let mut rec = Recorder::new(how.every, how.columns);
        let result = simulate_until(p, &sim, stop, |r| rec.observe(r))?;
        let rows = rec.rows();
        Ok(Trace {
            dt: sim.dt,
            result,
            data: rec.data,
            rows,
            evidence,
        })
    };
    let all = || instances.par_iter().map(one).collect();
    crate::backend::options::check_threads(how.threads)?;
    match how.threads {
        0 => all(),
        n => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| SimError::Unavailable(format!("cannot start {n} threads: {e}")))?
            .install(all),
    }
}

/// Writes traces every `every` steps to a CSV writer.
pub struct TraceWriter<W: Write> {
    csv: csv::Writer<W>,
    every: u64,
}

impl<W: Write> TraceWriter<W> {
    /// A writer of `w` that records every `every`-th step (at least 1); writes the CSV header now.
    pub fn new(w: W, every: u64) -> csv::Result<Self> {
        let mut csv = csv::Writer::from_writer(w);
        csv.write_record(header())?;
        Ok(TraceWriter {
            csv,
            every: every.max(1),
        })
    }
    /// Writes `rec` as one row if its step k is a multiple of `every`; other steps are skipped.
    pub fn observe(&mut self, rec: &StepRecord) -> csv::Result<()> {
        if rec.k.is_multiple_of(self.every) {
            self.csv.write_record(row(rec))?;
        }
        Ok(())
    }
    /// Flushes the CSV and returns the underlying writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.csv.flush()?;
        self.csv.into_inner().map_err(|e| e.into_error())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    use std::time::Instant;

    use crate::backend::batch::{Backend, Batch, RunContext};
    use crate::backend::reference::{simulate_observed, ReferenceBackend};
    use crate::error::SimError;
    use crate::model::params::{Params, SimSettings};

    fn short(steps: u64) -> SimSettings {
        let p = Params::default();
        SimSettings {
            dt: 1e-4,
            warmup_cycles: 0.0,
            eval_cycles: steps as f64 * 1e-4 / p.cycle_time(),
        }
    }

    #[test]
    fn a_csv_row_is_the_values_as_shortest_text() {
        let mut n = 0;
        simulate_observed(&Params::default(), &short(40), |rec| {
            let v = super::values(rec);
            let r = super::row(rec);
            assert_eq!(r.len(), super::WIDTH);
            for (x, s) in v.iter().zip(&r) {
                assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits());
            }
            // the contact flags are written 1 or 0
            for leg in 0..6 {
                assert!(matches!(r[19 * leg + 19].as_str(), "0" | "1"));
            }
            n += 1;
        });
        assert_eq!(n, 40);
    }

    #[test]
    fn record_many_keeps_each_instance_trace_bit_for_bit() {
        let stiff = Params {
            kp: 2500.0,
            ..Params::default()
        };
        // no low-force gain: it falls at about 0.29 s
        let weak = Params {
            kf_low: 0.0,
            ..Params::default()
        };
        let instances = vec![Params::default(), stiff, weak];
        let sim = short(3000);
        let cols = [0, 3, 4, 19, 60, 114];
        let how = super::Recording {
            every: 7,
            columns: &cols,
            threads: 2,
            stop: None,
        };
        let got = super::record_many(&instances, &sim, None, &how).unwrap();
        for (p, t) in instances.iter().zip(&got) {
            let mut want = Vec::new();
            let r = simulate_observed(p, &sim, |rec| {
                if rec.k % 7 == 0 {
                    let v = super::values(rec);
                    want.extend(cols.iter().map(|&c| v[c]));
                }
            });
            assert_eq!(t.result, r);
            assert_eq!(t.rows * cols.len(), want.len());
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&t.data), bits(&want));
            assert_eq!(t.dt, sim.dt);
            // a fixed step: no refinement, no verdict
            assert_eq!(t.evidence, None);
        }
        // the weak robot falls: its trace is shorter
        assert!(got[2].rows < got[0].rows, "{} {}", got[2].rows, got[0].rows);
    }

    #[test]
    fn a_set_stop_flag_ends_the_reference_and_the_traces_at_once() {
        let stop = Arc::new(AtomicBool::new(true));
        // about 1e9 steps: hours, were it not stopped
        let long = short(1_000_000_000);
        let t = Instant::now();
        let how = super::Recording {
            every: 1,
            columns: &[0],
            threads: 0,
            stop: Some(stop.clone()),
        };
        let r = super::record_many(&[Params::default()], &long, None, &how);
        assert!(matches!(r, Err(SimError::Stopped)));
        let b = ReferenceBackend::new();
        let batch = Batch::new(long.clone(), vec![Params::default(); 3]);
        let ctx = RunContext::new(&|_| {}).stopping_on(Some(&*stop));
        assert!(matches!(b.run_in(&batch, ctx), Err(SimError::Stopped)));
        let cpu = crate::backend::cpu::CpuBackend::new(1).unwrap();
        assert!(matches!(cpu.run_in(&batch, ctx), Err(SimError::Stopped)));
        assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
    }

    #[test]
    fn a_stop_during_a_long_instance_is_answered_within_milliseconds() {
        let long = Batch::new(short(1_000_000_000), vec![Params::default()]);
        let stop = Arc::new(AtomicBool::new(false));
        let cpu = crate::backend::cpu::CpuBackend::new(1).unwrap();
        let reference = ReferenceBackend::new();
        for b in [&cpu as &dyn Backend, &reference] {
            stop.store(false, std::sync::atomic::Ordering::SeqCst);
            let setter = {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    std::thread::sleep(std::time::Duration::from_millis(200));
                    stop.store(true, std::sync::atomic::Ordering::SeqCst);
                    Instant::now()
                })
            };
            let r = b.run_in(&long, RunContext::new(&|_| {}).stopping_on(Some(&*stop)));
            let ended = Instant::now();
            let set = setter.join().unwrap();
            assert!(matches!(r, Err(SimError::Stopped)), "{}", b.describe());
            let late = ended.saturating_duration_since(set).as_secs_f64();
            assert!(
                late < 0.1,
                "{}: answered {late} s after the stop",
                b.describe()
            );
        }
    }

    #[test]
    fn every_column_is_documented() {
        let doc = include_str!("../../docs/TRACE.md");
        assert_eq!(super::header().len(), 115);
        for name in super::header() {
            let base = name.split('_').next().unwrap();
            let documented = if name == "t" {
                doc.contains("| `t` |")
            } else {
                doc.contains(&format!("`{base}_i`"))
            };
            assert!(documented, "trace column {name} is not in docs/TRACE.md");
        }
    }
}
