//! What a refined (`sim.dt = "auto"`) run found, over its rows: instances
//! per verdict, per step (how many reported it, how many ran it, the
//! instance-steps, the wall time of this process), the worst estimates and
//! the non-convergent indices. Made from results.csv row by row (each
//! row's own work, and the steps it ran as its policy says), so a sweep,
//! its resume, its shards' merge and a replot all count the same.

use serde::{Deserialize, Serialize};

use crate::model::indices::INDEX_NAMES;
use crate::model::params::StepSettings;
use crate::sweep::policy::StepRun;
use crate::sweep::refine::{Accuracy, LevelRun, Refined};
use crate::sweep::step_check::percent;

/// One step of the refinement.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LevelTally {
    /// The step of this level, s (`sim.dt_max`/2^k).
    pub dt: f64,
    /// Rows reported at this step (their finest).
    pub reported: u64,
    /// Of those, the rows within rtol.
    #[serde(default)]
    pub within_rtol: u64,
    /// Instances that ran this step.
    pub ran: u64,
    /// The instance-steps run at this step, over the instances that ran it.
    pub instance_steps: u64,
    /// Wall time of this step in the process that finished the run (None
    /// for the steps of recovered or merged rows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<f64>,
}

/// A row with a large estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstRow {
    /// The row's sweep id.
    pub id: usize,
    /// The index with the largest estimate (a name of `INDEX_NAMES`).
    pub index: String,
    /// Its estimated relative error (the row's `err_est`).
    pub estimate: f64,
    /// The row's verdict.
    pub accuracy: Accuracy,
    /// The step the row was reported at, s.
    pub dt: f64,
}

/// The rows kept as the worst.
pub(crate) const WORST_KEPT: usize = 5;

/// The refinement's tally over a run's rows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// The refinement's tolerance, `sim.rtol`.
    pub rtol: f64,
    /// The top of the ladder, `sim.dt_max`, s.
    pub dt_max: f64,
    /// The bottom of the ladder, `sim.dt_min`, s.
    pub dt_min: f64,
    /// The refined rows counted (every verdict).
    pub rows: u64,
    /// Rows accepted: all eight indices and the status agreed at the last three steps.
    pub within_rtol: u64,
    /// Rows not accepted at `sim.dt_min`: an estimate above rtol, a status still changing, or
    /// fewer than three steps to compare.
    pub unconverged: u64,
    /// Rows not accepted at `sim.dt_min` because some index's differences do not shrink there.
    pub non_convergent: u64,
    /// Rows whose status still changed at the last steps compared.
    pub(crate) status_changing: u64,
    /// Largest step first.
    pub levels: Vec<LevelTally>,
    /// The largest estimates (any verdict), largest first.
    pub worst: Vec<WorstRow>,
    /// Rows non-convergent in each index (most first).
    pub(crate) non_convergent_by_index: Vec<(String, u64)>,
    /// The instance-steps of every level of every row.
    pub instance_steps: u64,
}

impl Tally {
    /// An empty tally of rows judged by `s` (its tolerance and the
    /// ladder's ends).
    pub fn new(s: &StepSettings) -> Tally {
        Tally {
            rtol: s.rtol,
            dt_max: s.dt_max,
            dt_min: s.dt_min,
            ..Tally::default()
        }
    }

    /// The tally's entry of step `dt` (made, in order, largest first).
    fn level(&mut self, dt: f64) -> &mut LevelTally {
        let close = |l: &LevelTally| (l.dt - dt).abs() <= 1e-9 * dt;
        let k = match self.levels.iter().position(close) {
            Some(k) => k,
            None => {
                let k = self.levels.partition_point(|l| l.dt > dt);
                let new = LevelTally {
                    dt,
                    ..LevelTally::default()
                };
                self.levels.insert(k, new);
                k
            }
        };
        &mut self.levels[k]
    }

    /// Counts row `id`, which ran the steps `ran` (its policy's
    /// `StepPolicy::steps_run`, largest first, the last the row's own).
    /// The row's work is its own `instance_steps` (the sum of `ran` where
    /// the row does not say).
    pub fn add(&mut self, id: usize, r: &Refined, ran: &[StepRun]) {
        let Some(ev) = r.evidence else { return };
        self.rows += 1;
        match ev.accuracy {
            Accuracy::WithinRtol => self.within_rtol += 1,
            Accuracy::Unconverged => self.unconverged += 1,
            Accuracy::NonConvergent => self.non_convergent += 1,
        }
        self.status_changing += u64::from(ev.status_changed);
        if let Some(own) = ran.last() {
            let l = self.level(own.dt);
            l.reported += 1;
            l.within_rtol += u64::from(ev.accuracy == Accuracy::WithinRtol);
        }
        for s in ran {
            let l = self.level(s.dt);
            l.ran += 1;
            l.instance_steps += s.instance_steps;
        }
        let summed = ran.iter().map(|s| s.instance_steps).sum();
        self.instance_steps += r.instance_steps.unwrap_or(summed);
        for k in ev.non_convergent_names() {
            match self
                .non_convergent_by_index
                .iter_mut()
                .find(|(n, _)| n == k)
            {
                Some(e) => e.1 += 1,
                None => self.non_convergent_by_index.push((k.to_string(), 1)),
            }
        }
        if let (Some(e), Some(k)) = (ev.err_est, ev.err_index) {
            let w = WorstRow {
                id,
                index: INDEX_NAMES[k as usize].to_string(),
                estimate: e,
                accuracy: ev.accuracy,
                dt: r.dt,
            };
            let pos = self.worst.partition_point(|x| x.estimate >= e);
            if pos < WORST_KEPT {
                self.worst.insert(pos, w);
                self.worst.truncate(WORST_KEPT);
            }
        }
    }

    /// Adds this process's wall time per step.
    pub(crate) fn add_wall(&mut self, ran: &[LevelRun]) {
        for r in ran {
            if let Some(l) = self.levels.iter_mut().find(|l| l.dt == r.dt) {
                *l.wall_s.get_or_insert(0.0) += r.wall_s;
            }
        }
    }

    /// Sorts the non-convergent counts (most first) and drops steps no row
    /// ran.
    pub fn finish(&mut self) {
        self.non_convergent_by_index
            .sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        self.levels.retain(|l| l.ran > 0);
    }

    /// The tally of several shards' rows together: counts and steps summed
    /// step by step, the worst rows of all.
    pub fn merged(parts: &[Tally]) -> Option<Tally> {
        let mut t = parts.first()?.clone();
        for p in &parts[1..] {
            t.rows += p.rows;
            t.within_rtol += p.within_rtol;
            t.unconverged += p.unconverged;
            t.non_convergent += p.non_convergent;
            t.status_changing += p.status_changing;
            t.instance_steps += p.instance_steps;
            for l in &p.levels {
                match t.levels.iter_mut().find(|m| m.dt == l.dt) {
                    Some(m) => {
                        m.reported += l.reported;
                        m.within_rtol += l.within_rtol;
                        m.ran += l.ran;
                        m.instance_steps += l.instance_steps;
                        m.wall_s = match (m.wall_s, l.wall_s) {
                            (None, None) => None,
                            (a, b) => Some(a.unwrap_or(0.0) + b.unwrap_or(0.0)),
                        };
                    }
                    None => t.levels.push(l.clone()),
                }
            }
            t.worst.extend(p.worst.iter().cloned());
            for (k, c) in &p.non_convergent_by_index {
                match t.non_convergent_by_index.iter_mut().find(|(n, _)| n == k) {
                    Some(e) => e.1 += c,
                    None => t.non_convergent_by_index.push((k.clone(), *c)),
                }
            }
        }
        t.levels.sort_by(|a, b| b.dt.total_cmp(&a.dt));
        t.worst
            .sort_by(|a, b| b.estimate.total_cmp(&a.estimate).then(a.id.cmp(&b.id)));
        t.worst.truncate(WORST_KEPT);
        t.finish();
        Some(t)
    }

    /// The steps of the levels that `keep`, largest to smallest, e.g.
    /// `2.5e-5 … 1.5625e-6` (None when none does).
    fn steps_text(&self, keep: fn(&LevelTally) -> bool) -> Option<String> {
        let at: Vec<f64> = self
            .levels
            .iter()
            .filter(|l| keep(l))
            .map(|l| l.dt)
            .collect();
        match at.as_slice() {
            [] => None,
            [one] => Some(format!("{one:e}")),
            [a, .., b] => Some(format!("{a:e} … {b:e}")),
        }
    }

    /// The step figures name: `dt auto 2.5e-5 … 1.5625e-6 s` (the steps
    /// rows were reported at).
    pub(crate) fn step_label(&self) -> String {
        match self.steps_text(|l| l.reported > 0) {
            Some(r) => format!("dt auto {r} s"),
            None => "dt auto".into(),
        }
    }

    /// One line for stderr, e.g. `dt auto: 171 of 181 within 1 % (dt 1e-4 …
    /// 2.5e-5), 7 unconverged at dt_min, 3 non-convergent (tau_p)`.
    pub fn summary_line(&self) -> String {
        let mut s = format!(
            "dt auto: {} of {} within {}",
            self.within_rtol,
            self.rows,
            percent(self.rtol)
        );
        if let Some(r) = self.steps_text(|l| l.within_rtol > 0) {
            s.push_str(&format!(" (dt {r})"));
        }
        if self.unconverged > 0 {
            s.push_str(&format!(
                ", {} unconverged at dt_min {:e} s",
                self.unconverged,
                self.levels.last().map_or(self.dt_min, |l| l.dt)
            ));
        }
        if self.non_convergent > 0 {
            // the three most frequent indices, with their counts
            let mut by: Vec<String> = self
                .non_convergent_by_index
                .iter()
                .take(3)
                .map(|(n, c)| format!("{n} {c}"))
                .collect();
            if self.non_convergent_by_index.len() > 3 {
                by.push("…".into());
            }
            s.push_str(&format!(
                ", {} non-convergent ({})",
                self.non_convergent,
                by.join(", ")
            ));
        }
        s
    }

    /// A short verdict for plot subtitles.
    pub fn verdict(&self) -> String {
        let flagged = self.unconverged + self.non_convergent;
        if flagged == 0 {
            format!("dt auto: every row within {}", percent(self.rtol))
        } else {
            format!(
                "dt auto: {} of {} rows not within {} (marked)",
                flagged,
                self.rows,
                percent(self.rtol)
            )
        }
    }

    /// The warning for rows that are not within rtol, or `None`.
    pub fn warning(&self) -> Option<String> {
        let flagged = self.unconverged + self.non_convergent;
        (flagged > 0).then(|| {
            format!(
                "warning: {flagged} of {} rows are not within sim.rtol = {} ({} unconverged at sim.dt_min, {} non-convergent); each is marked in results.csv (column accuracy) and on the plots",
                self.rows,
                percent(self.rtol),
                self.unconverged,
                self.non_convergent
            )
        })
    }
}
