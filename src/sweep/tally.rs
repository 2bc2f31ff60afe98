//! What a refined (`sim.dt = "auto"`) run found, over its rows: instances
//! per verdict, per step (how many reported it, how many ran it, the
//! instance-steps, the wall time of this process), the worst estimates,
//! and each index's rows per verdict (the (row, index) pairs). Made from results.csv row by row (each
//! row's own work, and the steps it ran as its policy says), so a sweep,
//! its resume, its shards' merge and a replot all count the same.

use serde::{Deserialize, Serialize};

use crate::model::indices::{INDEX_NAMES, N_INDICES};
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

/// One index's rows per verdict, over the rows with values (status `ok`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IndexTally {
    /// The index (a name of `INDEX_NAMES`).
    pub index: String,
    /// Rows where this index is within rtol.
    pub within_rtol: u64,
    /// Rows where it needs a finer step.
    pub needs_finer_step: u64,
    /// Rows where it is erratic.
    pub erratic: u64,
}

impl IndexTally {
    /// The rows counted.
    pub fn rows(&self) -> u64 {
        self.within_rtol + self.needs_finer_step + self.erratic
    }

    /// The rows with verdict `v`.
    pub fn get(&self, v: Accuracy) -> u64 {
        match v {
            Accuracy::WithinRtol => self.within_rtol,
            Accuracy::NeedsFinerStep => self.needs_finer_step,
            Accuracy::Erratic => self.erratic,
        }
    }

    fn count(&mut self, v: Accuracy) -> &mut u64 {
        match v {
            Accuracy::WithinRtol => &mut self.within_rtol,
            Accuracy::NeedsFinerStep => &mut self.needs_finer_step,
            Accuracy::Erratic => &mut self.erratic,
        }
    }
}

/// The rows whose `Evidence::dt_needed` is one step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NeededStep {
    /// The step, s (a halving of `sim.dt_max`).
    pub dt: f64,
    /// The rows it would likely resolve.
    pub rows: u64,
}

/// The share of the rows that need a finer step whose `sim.dt_min` the
/// messages name beside the finest (one pathological row can ask for 1e-12).
const NEEDED_SHARE: f64 = 0.9;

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
    /// Rows whose worst index needs a finer step (its differences shrink
    /// but are above rtol at `sim.dt_min`), or whose status still changes,
    /// or with fewer than three steps to compare.
    #[serde(alias = "unconverged")]
    pub needs_finer_step: u64,
    /// Rows with an erratic index: its differences do not shrink over the
    /// last levels (stopped early, or at `sim.dt_min`).
    #[serde(alias = "non_convergent")]
    pub erratic: u64,
    /// Of the rows not within rtol, those stopped before `sim.dt_min`
    /// (early stop: no level left would help them).
    #[serde(default)]
    pub stopped_early: u64,
    /// Rows whose status still changed at the last steps compared.
    pub(crate) status_changing: u64,
    /// Largest step first.
    pub levels: Vec<LevelTally>,
    /// The largest estimates (any verdict), largest first.
    pub worst: Vec<WorstRow>,
    /// Each index's rows per verdict, in the order of `INDEX_NAMES`.
    #[serde(default)]
    pub by_index: Vec<IndexTally>,
    /// The finest `Evidence::dt_needed` over the rows: a `sim.dt_min` that
    /// would likely resolve every index that needs a finer step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_needed: Option<f64>,
    /// The rows per `Evidence::dt_needed`, largest step first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dt_needed_rows: Vec<NeededStep>,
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
            by_index: INDEX_NAMES
                .iter()
                .map(|n| IndexTally {
                    index: n.to_string(),
                    ..IndexTally::default()
                })
                .collect(),
            ..Tally::default()
        }
    }

    /// The step settings the tally's rows were judged by.
    fn settings(&self) -> StepSettings {
        StepSettings {
            auto_dt: true,
            rtol: self.rtol,
            dt_max: self.dt_max,
            dt_min: self.dt_min,
        }
    }

    /// The (row, index) pairs counted, and those within rtol.
    pub fn pairs(&self) -> (u64, u64) {
        let all = self.by_index.iter().map(IndexTally::rows).sum();
        (all, self.by_index.iter().map(|t| t.within_rtol).sum())
    }

    /// The pairs with verdict `v`, with the indices that have them (most
    /// first, at most three named, `…` for more), e.g. `tau_p 6, T_L 3, …`.
    fn pairs_text(&self, v: Accuracy) -> (u64, String) {
        let mut by: Vec<(u64, &str)> = self
            .by_index
            .iter()
            .map(|t| (t.get(v), t.index.as_str()))
            .filter(|(c, _)| *c > 0)
            .collect();
        by.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(b.1)));
        let total = by.iter().map(|b| b.0).sum();
        let mut named: Vec<String> = by.iter().take(3).map(|(c, n)| format!("{n} {c}")).collect();
        if by.len() > 3 {
            named.push("…".into());
        }
        (total, named.join(", "))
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
            Accuracy::NeedsFinerStep => self.needs_finer_step += 1,
            Accuracy::Erratic => self.erratic += 1,
        }
        self.status_changing += u64::from(ev.status_changed);
        let s = self.settings();
        let finest = s.dt_max / f64::powi(2.0, s.last_level() as i32);
        if ev.accuracy != Accuracy::WithinRtol && r.dt > finest * (1.0 + 1e-9) {
            self.stopped_early += 1;
        }
        if r.result.is_ok() {
            if self.by_index.len() != N_INDICES {
                self.by_index = Tally::new(&s).by_index;
            }
            for (t, e) in self.by_index.iter_mut().zip(&ev.indices) {
                *t.count(e.verdict) += 1;
            }
        }
        if let Some(d) = ev.dt_needed {
            self.dt_needed = Some(self.dt_needed.map_or(d, |m| m.min(d)));
            self.need(d, 1);
        }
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

    fn need(&mut self, dt: f64, rows: u64) {
        match self.dt_needed_rows.iter_mut().find(|n| n.dt == dt) {
            Some(n) => n.rows += rows,
            None => {
                self.dt_needed_rows.push(NeededStep { dt, rows });
                self.dt_needed_rows.sort_by(|a, b| b.dt.total_cmp(&a.dt));
            }
        }
    }

    /// The largest step that would likely resolve at least `share` of the
    /// rows that need a finer step (None without per-step counts).
    pub fn dt_needed_for(&self, share: f64) -> Option<f64> {
        let total: u64 = self.dt_needed_rows.iter().map(|n| n.rows).sum();
        let mut seen = 0;
        self.dt_needed_rows.iter().find_map(|n| {
            seen += n.rows;
            (seen as f64 >= share * total as f64).then_some(n.dt)
        })
    }

    /// "sim.dt_min = X would likely resolve {what}", naming the step for
    /// `NEEDED_SHARE` of the rows when the finest is another.
    fn needed_text(&self, what: &str) -> Option<String> {
        let all = self.dt_needed?;
        Some(match self.dt_needed_for(NEEDED_SHARE) {
            Some(most) if most != all => format!(
                "sim.dt_min = {most:.2e} would likely resolve {:.0} % of {what} (all of them: {all:.2e})",
                NEEDED_SHARE * 100.0
            ),
            _ => format!("sim.dt_min = {all:.2e} would likely resolve {what}"),
        })
    }

    /// Drops steps no row ran.
    pub fn finish(&mut self) {
        self.levels.retain(|l| l.ran > 0);
    }

    /// The tally of several shards' rows together: counts and steps summed
    /// step by step, the worst rows of all.
    pub fn merged(parts: &[Tally]) -> Option<Tally> {
        let mut t = parts.first()?.clone();
        for p in &parts[1..] {
            t.rows += p.rows;
            t.within_rtol += p.within_rtol;
            t.needs_finer_step += p.needs_finer_step;
            t.erratic += p.erratic;
            t.stopped_early += p.stopped_early;
            t.dt_needed = match (t.dt_needed, p.dt_needed) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            for n in &p.dt_needed_rows {
                t.need(n.dt, n.rows);
            }
            if t.by_index.is_empty() {
                t.by_index = p.by_index.clone();
            } else if t.by_index.len() == p.by_index.len() {
                for (m, q) in t.by_index.iter_mut().zip(&p.by_index) {
                    m.within_rtol += q.within_rtol;
                    m.needs_finer_step += q.needs_finer_step;
                    m.erratic += q.erratic;
                }
            }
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

    /// One line for stderr, e.g. `dt auto: 161 of 181 rows within 1 % (dt
    /// 2.5e-5 … 1.5625e-6), 9 need a finer step, 11 erratic; (row, index)
    /// pairs: 1430 of 1448 within 1 %, 7 need a finer step (tau_p 4, …), 11
    /// erratic (tau_p 6, …); sim.dt_min = 3.9e-7 would likely resolve …`.
    pub fn summary_line(&self) -> String {
        let pc = percent(self.rtol);
        let mut s = format!(
            "dt auto: {} of {} rows within {pc}",
            self.within_rtol, self.rows
        );
        if let Some(r) = self.steps_text(|l| l.within_rtol > 0) {
            s.push_str(&format!(" (dt {r})"));
        }
        if self.needs_finer_step > 0 {
            s.push_str(&format!(", {} need a finer step", self.needs_finer_step));
        }
        if self.erratic > 0 {
            s.push_str(&format!(", {} erratic", self.erratic));
        }
        if self.stopped_early > 0 {
            s.push_str(&format!(
                " ({} stopped before sim.dt_min)",
                self.stopped_early
            ));
        }
        let (pairs, within) = self.pairs();
        if pairs > 0 && within < pairs {
            s.push_str(&format!(
                "; (row, index) pairs: {within} of {pairs} within {pc}"
            ));
            for v in [Accuracy::NeedsFinerStep, Accuracy::Erratic] {
                let (n, by) = self.pairs_text(v);
                if n > 0 {
                    let words = match v {
                        Accuracy::NeedsFinerStep => "need a finer step",
                        _ => v.words(),
                    };
                    s.push_str(&format!(", {n} {words} ({by})"));
                }
            }
        }
        if let Some(t) = self.needed_text("the rows with an index that needs a finer step") {
            s.push_str(&format!("; {t}"));
        }
        s
    }

    /// The rows not within rtol.
    fn flagged(&self) -> u64 {
        self.needs_finer_step + self.erratic
    }

    /// A short verdict for plot subtitles.
    pub fn verdict(&self) -> String {
        let flagged = self.flagged();
        if flagged == 0 {
            format!("dt auto: every row within {}", percent(self.rtol))
        } else {
            format!(
                "dt auto: {} of {} rows not within {} on every index (marked where the plotted index is not)",
                flagged,
                self.rows,
                percent(self.rtol)
            )
        }
    }

    /// The warning for rows that are not within rtol, or `None`.
    pub fn warning(&self) -> Option<String> {
        let flagged = self.flagged();
        (flagged > 0).then(|| {
            let (pairs, within) = self.pairs();
            let mut w = format!(
                "warning: {flagged} of {} rows are not within sim.rtol = {} on every index; {within} of {pairs} (row, index) pairs are",
                self.rows,
                percent(self.rtol),
            );
            let (finer, _) = self.pairs_text(Accuracy::NeedsFinerStep);
            if self.needs_finer_step > 0 {
                let (rows, verb) = rows_verb(self.needs_finer_step, "need", "needs");
                w.push_str(&format!(". {rows} ({finer} pairs) {verb} a finer step: their differences shrink but are still above rtol"));
                if let Some(t) = self.needed_text("the rows with such an index") {
                    w.push_str(&format!(" ({t}, from their observed rates)"));
                }
            }
            let (erratic, _) = self.pairs_text(Accuracy::Erratic);
            if self.erratic > 0 {
                let (rows, verb) = rows_verb(self.erratic, "are", "is");
                w.push_str(&format!(". {rows} ({erratic} pairs) {verb} erratic: their values come and go with the step without settling (or, for tau_p, hang on a torque spike at the evaluation window's edge, counted at one step and not at another); each such index is reported with the spread of its last values (or of the spike counted and left out) as its error bar (column <index>_err)"));
            }
            w.push_str(". Each is marked in results.csv (columns accuracy and <index>_verdict) and on the plots of that index");
            w
        })
    }
}

/// "1 row" with the singular verb, "N rows" with the plural.
fn rows_verb(n: u64, plural: &'static str, singular: &'static str) -> (String, &'static str) {
    match n {
        1 => ("1 row".to_string(), singular),
        _ => (format!("{n} rows"), plural),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_named_for_most_rows_is_not_one_rows_extreme() {
        let mut t = Tally {
            rtol: 0.01,
            needs_finer_step: 20,
            dt_needed: Some(3e-12),
            ..Tally::default()
        };
        for (dt, rows) in [(6.25e-6, 12), (3.125e-6, 6), (3e-12, 1), (7.8125e-7, 1)] {
            t.need(dt, rows);
        }
        let steps: Vec<f64> = t.dt_needed_rows.iter().map(|n| n.dt).collect();
        assert_eq!(steps, vec![6.25e-6, 3.125e-6, 7.8125e-7, 3e-12]);
        // 12 of 20 by 6.25e-6, 18 by 3.125e-6: 90 % of them
        assert_eq!(t.dt_needed_for(0.9), Some(3.125e-6));
        assert_eq!(t.dt_needed_for(0.5), Some(6.25e-6));
        assert_eq!(t.dt_needed_for(1.0), Some(3e-12));
        let line = t.summary_line();
        assert!(
            line.contains("sim.dt_min = 3.13e-6 would likely resolve 90 % of the rows with an index that needs a finer step (all of them: 3.00e-12)"),
            "{line}"
        );
        // shards merge their counts step by step
        let m = Tally::merged(&[t.clone(), t]).unwrap();
        assert_eq!(
            m.dt_needed_rows[0],
            NeededStep {
                dt: 6.25e-6,
                rows: 24
            }
        );
        assert_eq!(m.dt_needed_for(0.9), Some(3.125e-6));
    }
}
