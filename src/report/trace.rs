//! Time-series traces of one simulation (the data of the paper's Figs. 3–6
//! and 11–14), as CSV.

use std::io::Write;

use crate::backend::reference::StepRecord;
use crate::model::N_LEGS;

/// Column names: `t`, then per leg i the desired and actual hip and foot,
/// joint angles, τ_C, τ_m, ground force and contact flag.
pub fn header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for i in 0..N_LEGS {
        for name in [
            "xHd", "yHd", "xH", "yH", "xFd", "yFd", "xF", "yF", "th1d", "th2d", "th1", "th2",
            "tauC1", "tauC2", "taum1", "taum2", "Fx", "Fy", "contact",
        ] {
            h.push(format!("{name}_{i}"));
        }
    }
    h
}

/// One CSV row for a step record.
pub fn row(rec: &StepRecord) -> Vec<String> {
    let mut r = Vec::with_capacity(1 + 19 * N_LEGS);
    r.push(format!("{}", rec.t));
    for l in &rec.legs {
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
        ];
        r.extend(vals.iter().map(|v| format!("{v}")));
        r.push(if l.in_contact { "1" } else { "0" }.to_string());
    }
    r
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
