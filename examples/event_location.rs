//! Event location at the collapse edge (issue 30, item 4): does splitting
//! a step at the instant a foot crosses the ground (touchdown, lift-off)
//! or the gain threshold y_F0 (Kf_low ↔ Kf_high) make the rows near the
//! collapse edge converge at a coarser step under the three-step rule of
//! `sim.dt = "auto"` (docs/MODEL.md §11)?
//!
//! Two integrators, both the reference's semi-implicit Euler in f64:
//!
//! - *plain*: `ReferenceSim::step_plain`, one update per step (the model's
//!   step before docs/MODEL.md §8 item 6);
//! - *event*: `ReferenceSim::step_with`, each step cut at the first
//!   instant a foot crosses y = 0 or y = y_F0 (or dips across and back, a
//!   graze), the forces, contacts and gains re-evaluated there, the rest of
//!   the step treated the same way (`model::events`, §8 item 6, the step
//!   every engine now takes). The index sums take each part with its
//!   duration.
//!
//! Region: the collapse edge of `tests/suite/refinement.rs` (48
//! instances), each run at the ladder 1e-4 … 1.5625e-6. The truth is the
//! batched f64 CPU engine (the reference's twin; the example prints how far
//! it is from the reference over the ladder) at 7.8125e-7, itself checked
//! against 3.90625e-7.
//!
//!     cargo run --release --example event_location [-- OPTIONS]
//!
//! Options: `--events both` (the event-located integrator; the only one
//! left), `--short` (the ladder to 3.125e-6), `--every N` (every N-th
//! instance only, a smoke test). A pair (row, index) is accepted at the
//! first level whose three-step comparison (all three runs ok) accepts it.

use std::time::Instant;

use rayon::prelude::*;

use hexsweep::backend::batch::{Backend, Batch, Status};
use hexsweep::backend::cpu::CpuBackend;
use hexsweep::backend::reference::{accumulate_part, ReferenceSim};
use hexsweep::catalogue::collapse_edge;
use hexsweep::model::indices::{IndexSums, INDEX_NAMES, N_INDICES};
use hexsweep::model::params::{Params, SimSettings, Windows};
use hexsweep::InstanceResult;

/// `sim.rtol` (the default).
const RTOL: f64 = 0.01;
/// The f64 noise floor, rtol/10.
const FLOOR: f64 = RTOL / 10.0;
/// The differences shrink when d₂ ≤ SHRINK·d₁ (`sweep::trend`).
const SHRINK: f64 = 0.8;
/// `sim.dt_max`.
const DT_MAX: f64 = 1e-4;
/// A pair is "off" when its relative error against the truth exceeds this.
const OFF: f64 = 0.02;

/// Which foot-height levels split a step: the model's (docs/MODEL.md §8
/// item 6) are the ground y = 0 and the gain threshold y_F0. (The ground
/// alone and the threshold alone were measured too, before item 6 went into
/// the model: both together certified the most.)
#[derive(Clone, Copy, Debug, PartialEq)]
enum Events {
    /// The ground y = 0 and the gain threshold y_F0.
    Both,
}

/// What one run gave: its status, its indices (ok only), the updates it
/// took (force evaluations, every part of a split step counted) and how
/// many steps it split.
#[derive(Clone, Copy, Debug)]
struct Run {
    status: Status,
    indices: Option<[f64; N_INDICES]>,
    updates: u64,
    splits: u64,
}

impl Run {
    /// A run of one update per step that ended as `r`.
    fn of(r: &InstanceResult, p: &Params, sim: &SimSettings) -> Run {
        let steps = Windows::new(p, sim).total();
        let updates = r
            .stopped_at
            .map_or(steps, |at| (at / sim.dt).round() as u64);
        Run {
            status: r.status,
            indices: r.indices.map(|i| i.to_array()),
            updates,
            splits: 0,
        }
    }
}

/// A run at `sim.dt` with the windows, statuses and index normalisation
/// of `reference::simulate_until`, each step located at its events
/// (`ReferenceSim::step_with`, docs/MODEL.md §8 item 6) or, plain, taken
/// whole (`ReferenceSim::step_plain`, the step before item 6).
fn run_ladder_step(p: &Params, sim: &SimSettings, located: bool) -> Run {
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    let mut sums = IndexSums::default();
    let (mut updates, mut splits) = (0, 0);
    for k in 0..w.total() {
        let eval = w.in_eval(k);
        let mut parts = 0;
        if located {
            s.step_with(|rec, h| {
                parts += 1;
                if eval {
                    accumulate_part(&mut sums, rec, h, h / sim.dt);
                }
            });
        } else {
            let rec = s.step_plain();
            parts = 1;
            if eval {
                accumulate_part(&mut sums, &rec, sim.dt, 1.0);
            }
        }
        updates += parts;
        splits += u64::from(parts > 1);
        let stop = [
            (!s.is_sane(), Status::Diverged),
            (s.clearance() < 0.0, Status::Fallen),
        ];
        if let Some(&(_, status)) = stop.iter().find(|x| x.0) {
            let indices = None;
            return Run {
                status,
                indices,
                updates,
                splits,
            };
        }
    }
    let end = w.total() as f64 * sim.dt;
    let r = InstanceResult::finished(sums.finish(p, sim, w.eval), 0.0, end);
    Run {
        updates,
        splits,
        ..Run::of(&r, p, sim)
    }
}

/// The three-step rule on values a, b, c (`sweep::trend::Trend`):
/// (accepted, shrinks and finite).
fn trend(a: f64, b: f64, c: f64) -> (bool, bool) {
    let scale = c.abs().max(f64::MIN_POSITIVE);
    let (d1, d2) = ((a - b).abs(), (b - c).abs());
    let (r1, r2) = (d1 / scale, d2 / scale);
    let finite = r1.is_finite() && r2.is_finite();
    let tiny = r1.max(r2) <= FLOOR;
    let shrinks = tiny || d2 <= SHRINK * d1;
    let accepted = tiny || (shrinks && r1 <= RTOL && r2 <= RTOL);
    (finite && accepted, finite && shrinks)
}

/// `sweep::refine::decide` on the runs `h` (coarsest first; `at_min`: the
/// last is at the cut): 'W' within rtol, 'F' needs a finer step, 'E'
/// erratic, or None to refine further.
fn decide(h: &[Run], at_min: bool) -> Option<char> {
    let n = h.len();
    if n < 3 {
        return at_min.then_some('F');
    }
    let (a, b, c) = (&h[n - 3], &h[n - 2], &h[n - 1]);
    if a.status != b.status || b.status != c.status {
        return at_min.then_some('F');
    }
    let (Some(va), Some(vb), Some(vc)) = (a.indices, b.indices, c.indices) else {
        return Some('W');
    };
    let (mut all, mut nonconv) = (true, false);
    for k in 0..N_INDICES {
        let (accepted, shrinks) = trend(va[k], vb[k], vc[k]);
        all &= accepted;
        nonconv |= !shrinks;
    }
    if all {
        return Some('W');
    }
    at_min.then_some(if nonconv { 'E' } else { 'F' })
}

/// A row refined on the ladder `hist` cut at level `cut`: its verdict,
/// the level it stopped at and the updates it took.
fn refine_row(hist: &[Run], cut: usize) -> (char, usize, u64) {
    let mut cost = 0;
    for k in 0..=cut {
        cost += hist[k].updates;
        if let Some(v) = decide(&hist[..=k], k == cut) {
            return (v, k, cost);
        }
    }
    unreachable!("the cut level decides")
}

/// The value of index `j` at the first level ≤ `cut` whose three-step
/// comparison (all three ok) accepts it.
fn first_accepted(hist: &[Run], cut: usize, j: usize) -> Option<f64> {
    (2..=cut).find_map(|k| {
        let v: Vec<f64> = hist[k - 2..=k]
            .iter()
            .map(|r| r.indices.map(|i| i[j]))
            .collect::<Option<_>>()?;
        trend(v[0], v[1], v[2]).0.then_some(v[2])
    })
}

/// |v − t|/|t|.
fn rel(v: f64, t: f64) -> f64 {
    (v - t).abs() / t.abs().max(f64::MIN_POSITIVE)
}

/// The largest relative error of a run's indices against the truth's
/// (None unless both are ok).
fn max_err(r: &Run, truth: &Run) -> Option<f64> {
    let (v, t) = (r.indices?, truth.indices?);
    Some((0..N_INDICES).map(|k| rel(v[k], t[k])).fold(0.0, f64::max))
}

/// One integrator's runs: its name and, per instance, the ladder
/// (coarsest first).
struct Results {
    name: String,
    ladder: Vec<Vec<Run>>,
}

/// The table of the three-step rule at each cut, for one integrator,
/// against `truth` (per instance).
fn print_cuts(r: &Results, truth: &[Run], steps: &[f64], from: usize) {
    println!(
        "\n{}: the three-step rule with the ladder cut at dt_min",
        r.name
    );
    println!("    dt_min within   ok off2% wrong erratic pairs off2%   updates  splits");
    for (cut, dt_min) in steps.iter().enumerate().skip(from) {
        let (mut within, mut ok, mut off, mut nonconv, mut wrong) = (0, 0, 0, 0, 0);
        let (mut pairs, mut pairs_off, mut cost, mut splits) = (0, 0, 0u64, 0u64);
        for (i, hist) in r.ladder.iter().enumerate() {
            let (v, k, c) = refine_row(hist, cut);
            cost += c;
            splits += hist[..=k].iter().map(|h| h.splits).sum::<u64>();
            nonconv += usize::from(v == 'E');
            if v == 'W' {
                within += 1;
                wrong += usize::from(hist[k].status != truth[i].status);
                if let Some(e) = max_err(&hist[k], &truth[i]) {
                    ok += 1;
                    off += usize::from(e > OFF);
                }
            }
            for j in 0..N_INDICES {
                if let Some(v) = first_accepted(hist, cut, j) {
                    pairs += 1;
                    let t = truth[i].indices.map(|t| t[j]);
                    pairs_off += usize::from(t.is_some_and(|t| rel(v, t) > OFF));
                }
            }
        }
        println!(
            "{:>10.4e} {:>6} {:>4} {:>5} {:>5} {:>7} {:>5} {:>5} {:>9.3e} {:>7}",
            dt_min, within, ok, off, wrong, nonconv, pairs, pairs_off, cost as f64, splits
        );
    }
}

/// Median and max of `v` (NaN when empty).
fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    (at(v.len() / 2), at(v.len().wrapping_sub(1)))
}

/// A column of `print_errors`: its title, the ladders and the truths.
type Column<'a> = (&'a str, &'a [Vec<Run>], &'a [Run]);

/// Per index: median / max relative error against `truth` at ladder
/// level `level`, over the rows ok at both, for each of `cols`.
fn print_errors(cols: &[Column], level: usize, what: &str) {
    println!("\nper-index relative error {what}: median / max (rows ok at both)");
    let head: Vec<String> = cols.iter().map(|c| format!("{:>25}", c.0)).collect();
    println!("{:<7} {}", "index", head.join(""));
    for (j, name) in INDEX_NAMES.iter().enumerate() {
        let cells: Vec<String> = cols
            .iter()
            .map(|(_, ladder, truth)| {
                let errs: Vec<f64> = ladder
                    .iter()
                    .zip(*truth)
                    .filter_map(|(h, t)| Some(rel(h[level].indices?[j], t.indices?[j])))
                    .collect();
                let n = errs.len();
                let (m, x) = median_max(errs);
                format!("{m:>10.1e} / {x:>7.1e} ({n:>2})")
            })
            .collect();
        println!("{name:<7} {}", cells.join(""));
    }
}

/// The command line (see the module doc): the events of each event-located
/// integrator, whether the ladder is the short one, every how many
/// instances to run.
fn options() -> (Vec<Events>, bool, usize) {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| Some(args.get(args.iter().position(|a| a == flag)? + 1)?.clone());
    let parse = |e: &str| match e {
        "both" => Events::Both,
        other => panic!("--events takes both, not {other:?}"),
    };
    let events =
        value("--events").map_or(vec![Events::Both], |l| l.split(',').map(parse).collect());
    let every = value("--every").map_or(1, |n| n.parse().expect("--every N"));
    (events, args.iter().any(|a| a == "--short"), every)
}

/// The batched f64 CPU engine (the reference's twin, 1e-9 relative in the
/// conformance suite) on every instance at `dt`: the truths, and the check
/// of the plain ladder.
fn run_cpu(ps: &[Params], sim: &SimSettings, dt: f64) -> Vec<Run> {
    let cpu = CpuBackend::new(0).expect("the CPU engine");
    let sim = SimSettings { dt, ..sim.clone() };
    let res = cpu.run(&Batch::new(sim.clone(), ps.to_vec()), &|_| {});
    let res = res.expect("the CPU engine runs");
    res.iter()
        .zip(ps)
        .map(|(r, p)| Run::of(r, p, &sim))
        .collect()
}

/// One run: the instance, the integrator (None: plain) and the step.
type Job = (usize, Option<Events>, f64);

/// Runs every job in parallel; the runs in the order of `jobs`.
fn run_all(ps: &[Params], sim: &SimSettings, jobs: &[Job]) -> Vec<Run> {
    let run = |&(i, integrator, dt): &Job| {
        let sim = SimSettings { dt, ..sim.clone() };
        match integrator {
            None => run_ladder_step(&ps[i], &sim, false),
            Some(Events::Both) => run_ladder_step(&ps[i], &sim, true),
        }
    };
    jobs.par_iter().map(run).collect()
}

/// Per row: its gains, each integrator's statuses along the ladder, its
/// verdict and stopping step at the finest cut, and the truth's status.
fn print_rows(ps: &[Params], all: &[Results], steps: &[f64], truth: &[Run]) {
    let last = steps[steps.len() - 1];
    println!("\nper row: the statuses along the ladder (O ok, F fallen, D diverged), the verdict at dt_min = {last:e} (W within rtol, F needs a finer step, E erratic) and the step it stopped at; the truth's status");
    for (i, p) in ps.iter().enumerate() {
        let mut line = format!("{i:>2} kf_low {:.3} kf_high {:.1}", p.kf_low, p.kf_high);
        for r in all {
            let hist = &r.ladder[i];
            let st: String = hist
                .iter()
                .map(|h| format!("{:?}", h.status)[..1].to_string())
                .collect();
            let (v, k, _) = refine_row(hist, steps.len() - 1);
            line.push_str(&format!(" | {} {st} {v} {:.3e}", r.name, steps[k]));
        }
        println!("{line} | truth {:?}", truth[i].status);
    }
}

fn main() {
    let (events, short, every) = options();
    let (ps, sim) = collapse_edge();
    let ps: Vec<Params> = ps.into_iter().step_by(every).collect();
    let n_levels: usize = if short { 6 } else { 7 };
    let steps: Vec<f64> = (0..n_levels)
        .map(|k| DT_MAX / f64::powi(2.0, k as i32))
        .collect();
    // the truth: the cpu engine at 7.8125e-7 (checked against 3.90625e-7)
    let truth_dt = DT_MAX / 128.0;
    // every instance starts at dt_max: its stability limit is above it
    assert!(hexsweep::batch_warning(&ps, DT_MAX).is_none());
    let t0 = Instant::now();
    let truth = run_cpu(&ps, &sim, truth_dt);
    let finer = run_cpu(&ps, &sim, truth_dt / 2.0);
    let cpu_ladder: Vec<Vec<Run>> = steps.iter().map(|&dt| run_cpu(&ps, &sim, dt)).collect();
    let cpu_s = t0.elapsed().as_secs_f64();
    let mut integrators = vec![None];
    integrators.extend(events.iter().map(|&e| Some(e)));
    let mut jobs: Vec<Job> = Vec::new();
    for i in 0..ps.len() {
        for &m in &integrators {
            jobs.extend(steps.iter().map(|&dt| (i, m, dt)));
        }
    }
    let t1 = Instant::now();
    let runs = run_all(&ps, &sim, &jobs);
    let wall = t1.elapsed().as_secs_f64();
    // the runs of integrator m: jobs are instance-major, then integrator, then step
    let results: Vec<Results> = integrators
        .iter()
        .enumerate()
        .map(|(m, integrator)| Results {
            name: integrator.map_or("plain".into(), |e| format!("event-{e:?}").to_lowercase()),
            ladder: (0..ps.len())
                .map(|i| {
                    let at = (i * integrators.len() + m) * steps.len();
                    runs[at..at + steps.len()].to_vec()
                })
                .collect(),
        })
        .collect();
    check_cpu(&results[0].ladder, &cpu_ladder, &truth, &finer);
    report(&ps, &results, &steps, &truth, truth_dt);
    let (n, total) = (runs.len(), t0.elapsed().as_secs_f64());
    let updates: u64 = runs.iter().map(|r| r.updates).sum();
    println!("\n{n} reference runs, {updates} updates, {wall:.1} s; cpu engine {cpu_s:.1} s; total {total:.1} s");
}

/// How far the cpu engine's ladder is from the plain reference's (status
/// mismatches, largest relative index difference), and the truth from a
/// run at half its step.
fn check_cpu(reference: &[Vec<Run>], cpu: &[Vec<Run>], truth: &[Run], finer: &[Run]) {
    println!("cpu engine against the plain reference: status mismatches, largest relative index difference (row), per level");
    for k in 0..cpu.len() {
        let (mut mismatched, mut worst) = (0, (0.0f64, 0));
        for (i, hist) in reference.iter().enumerate() {
            mismatched += usize::from(hist[k].status != cpu[k][i].status);
            let d = max_err(&hist[k], &cpu[k][i]).unwrap_or(0.0);
            if d > worst.0 {
                worst = (d, i);
            }
        }
        let (d, i) = worst;
        println!("  level {k}: {mismatched} mismatches, {d:.1e} (row {i})");
    }
    let ladder: Vec<Vec<Run>> = truth.iter().map(|r| vec![*r]).collect();
    print_errors(&[("truth vs its dt/2", &ladder, finer)], 0, "of the truth");
}

/// Prints every table: the cuts, the per-index errors, the rows.
fn report(ps: &[Params], results: &[Results], steps: &[f64], truth: &[Run], truth_dt: f64) {
    let n = ps.len();
    println!(
        "\ncollapse edge, {n} instances, rtol {RTOL}, truth: the cpu engine (f64) at {truth_dt:e}"
    );
    let from = steps.iter().position(|&d| d <= 1.25e-5).unwrap_or(0);
    for r in results {
        print_cuts(r, truth, steps, from);
    }
    let cols: Vec<Column> = results
        .iter()
        .map(|r| (r.name.as_str(), r.ladder.as_slice(), truth))
        .collect();
    for level in [2, 3] {
        print_errors(&cols, level, &format!("at dt = {:e}", steps[level]));
    }
    print_rows(ps, results, steps, truth);
}
