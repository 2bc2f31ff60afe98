//! Event location at the collapse edge (issue 30, item 4): does splitting
//! a step at the instant a foot crosses the ground (touchdown, lift-off)
//! or the gain threshold y_F0 (Kf_low ↔ Kf_high) make the rows near the
//! collapse edge converge at a coarser step under the three-step rule of
//! `sim.dt = "auto"` (docs/MODEL.md §11)?
//!
//! Two integrators, both the reference's semi-implicit Euler in f64:
//!
//! - *plain*: `backend::reference::simulate`, one update per step;
//! - *event*: each step is first taken whole (a trial); when some foot's
//!   height crosses y = 0 or y = y_F0 inside it (or dips across and back,
//!   a graze), the step is cut at the first crossing θ·Δt, the forces,
//!   contacts and gains re-evaluated there, and the rest of the step
//!   treated the same way (at most `MAX_PARTS` parts). Within one update
//!   the accelerations are fixed by the start state, so the trial gives q̈
//!   and the state after any fraction θ of it exactly,
//!   q(θ) = q₀ + θΔt·(q̇₀ + θΔt·q̈): the cut costs nothing, the rest of the
//!   step one more update. θ is found by bisection on the foot height of
//!   q(θ), just past the level (on its new side). The index sums take each
//!   part with its duration (the squared errors, counted once per step,
//!   with the part's fraction of Δt).
//!
//! Region: the collapse edge of `tests/suite/refinement.rs` (48
//! instances), each run at the ladder 1e-4 … 1.5625e-6. The truth is the
//! batched f64 CPU engine (the reference's twin; the example prints how far
//! it is from the reference over the ladder) at 7.8125e-7, itself checked
//! against 3.90625e-7.
//!
//!     cargo run --release --example event_location [-- OPTIONS]
//!
//! Options: `--events LIST` (comma-separated from both, ground, gain:
//! which levels split a step, one event-located integrator each; default
//! both), `--short` (the ladder to 3.125e-6), `--every N` (every N-th
//! instance only, a smoke test). A pair (row, index) is accepted at the
//! first level whose three-step comparison (all three runs ok) accepts it.

use std::time::Instant;

use rayon::prelude::*;

use hexsweep::backend::batch::{Backend, Batch, Status};
use hexsweep::backend::cpu::CpuBackend;
use hexsweep::backend::reference::{accumulate_part, simulate, ReferenceSim};
use hexsweep::catalogue::collapse_edge;
use hexsweep::model::indices::{IndexSums, INDEX_NAMES, N_INDICES};
use hexsweep::model::kinematics::foot_from_hip;
use hexsweep::model::params::{Params, SimSettings, Windows};
use hexsweep::model::state::LegState;
use hexsweep::model::N_LEGS;
use hexsweep::InstanceResult;

/// `sim.rtol` (the default).
const RTOL: f64 = 0.01;
/// The f64 noise floor, rtol/10.
const FLOOR: f64 = RTOL / 10.0;
/// The differences shrink when d₂ ≤ SHRINK·d₁ (`sweep::trend`).
const SHRINK: f64 = 0.8;
/// `sim.dt_max`.
const DT_MAX: f64 = 1e-4;
/// The most parts one step is split into.
const MAX_PARTS: u32 = 8;
/// Crossings closer than this fraction of Δt to either end of a part split
/// nothing (a foot resting on a level, whose side flips with rounding,
/// would otherwise split every part: a sliding, Zeno-like chatter).
const EDGE: f64 = 1e-3;
/// A pair is "off" when its relative error against the truth exceeds this.
const OFF: f64 = 0.02;

/// Which foot-height levels split a step.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Events {
    /// The ground y = 0 and the gain threshold y_F0.
    Both,
    /// The ground only (touchdown and lift-off).
    Ground,
    /// The gain threshold only.
    Gain,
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

/// A run with event location at `sim.dt`: the windows, statuses and index
/// normalisation of `reference::simulate_until`, each step by `event_step`.
fn run_event(p: &Params, sim: &SimSettings, events: Events) -> Run {
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    let mut sums = IndexSums::default();
    let (mut updates, mut splits) = (0, 0);
    for k in 0..w.total() {
        let into = w.in_eval(k).then_some(&mut sums);
        let step = event_step(&mut s, k as f64 * sim.dt, sim.dt, into, events);
        updates += step;
        splits += u64::from(step > 1);
        s.k += 1;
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

/// One step of `dt` from time `t0`, split at the first event of each part
/// (`first_event`); the parts' records go into `sums` when given. A part
/// stopped at θ of it is the trial's own update over θ·h (the same record
/// and accelerations): only the rest of the step costs another update.
/// Returns the updates (parts) it took.
fn event_step(
    s: &mut ReferenceSim,
    t0: f64,
    dt: f64,
    mut sums: Option<&mut IndexSums>,
    events: Events,
) -> u64 {
    let (mut t, mut left) = (t0, dt);
    for part in 1..=MAX_PARTS {
        let start = s.legs;
        let rec = s.advance(t, left);
        let theta = match part < MAX_PARTS {
            true => first_event(&s.p, &start, &s.legs, left, events, EDGE * dt / left),
            false => None,
        };
        let h = theta.map_or(left, |theta| theta * left);
        if let Some(x) = sums.as_deref_mut() {
            accumulate_part(x, &rec, h, h / dt);
        }
        if theta.is_none() {
            return u64::from(part);
        }
        // the update over h only (the contacts are the start's already)
        for (leg, a) in s.legs.iter_mut().zip(&start) {
            let qdd = (leg.qd - a.qd) / left;
            leg.qd = a.qd + qdd * h;
            leg.q = a.q + leg.qd * h;
        }
        t += h;
        left -= h;
    }
    unreachable!("the last part is never cut")
}

/// The foot height of leg state (q, q̇) advanced by `h` at the fixed
/// acceleration `qdd` (semi-implicit Euler: q + h·(q̇ + h·q̈)).
fn foot_height_after(p: &Params, leg: &LegState, qdd: &[f64; 4], h: f64) -> f64 {
    let q: [f64; 4] = std::array::from_fn(|c| leg.q[c] + h * (leg.qd[c] + h * qdd[c]));
    q[1] + foot_from_hip(p.l1, p.l2, q[2], q[3]).y
}

/// The earliest fraction θ ∈ (edge, 1 − edge) of a part of `h` seconds,
/// from the leg states `start` to `end` (a whole update), at which some
/// foot crosses a level of `events`, or None.
fn first_event(
    p: &Params,
    start: &[LegState; N_LEGS],
    end: &[LegState; N_LEGS],
    h: f64,
    events: Events,
    edge: f64,
) -> Option<f64> {
    // each level with its side: the ground's contact is y < 0, the gain's
    // Kf_low y ≤ y_F0
    let levels = [
        (events != Events::Gain, 0.0),
        (events != Events::Ground, p.foot_threshold),
    ];
    let on = |ground: bool, y: f64| match ground {
        true => y < 0.0,
        false => y <= p.foot_threshold,
    };
    let mut first: Option<f64> = None;
    for (a, b) in start.iter().zip(end) {
        let qdd: [f64; 4] = std::array::from_fn(|c| (b.qd[c] - a.qd[c]) / h);
        let y = |theta: f64| foot_height_after(p, a, &qdd, theta * h);
        let (y0, y1) = (y(0.0), y(1.0));
        for (ground, &(wanted, level)) in [true, false].into_iter().zip(&levels) {
            if !wanted {
                continue;
            }
            let side = |y: f64| on(ground, y);
            // a graze needs the foot within a millimetre of the level
            let near = (y0 - level).abs().min((y1 - level).abs()) < 1e-3;
            let hi = match side(y0) != side(y1) {
                true => Some(1.0),
                false if near => graze(y0, y(0.5), y1, level).filter(|&v| side(y(v)) != side(y0)),
                false => None,
            };
            let Some(hi) = hi else { continue };
            let theta = bisect(|v| side(y(v)) != side(y0), hi);
            if theta > edge && theta < 1.0 - edge && first.is_none_or(|f| theta < f) {
                first = Some(theta);
            }
        }
    }
    first
}

/// A graze: the foot height, nearly a quadratic in θ (fitted through its
/// values y0, ym, y1 at θ = 0, ½, 1), turns inside the part beyond `level`
/// and back. The turning fraction (NaN or outside (0, 1): None).
fn graze(y0: f64, ym: f64, y1: f64, level: f64) -> Option<f64> {
    let curve = 2.0 * (y1 + y0) - 4.0 * ym;
    let slope = y1 - y0 - curve;
    let turn = -slope / (2.0 * curve);
    let at = y0 + slope * turn + curve * turn * turn;
    let across = (y0 - level).signum() != (at - level).signum();
    (turn > 0.0 && turn < 1.0 && across).then_some(turn)
}

/// The smallest fraction in (0, hi] at which `past` holds, by bisection
/// (to 1e-12 of the part), `past(hi)` assumed; the fraction returned is on
/// the far side.
fn bisect(past: impl Fn(f64) -> bool, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if past(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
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
        "ground" => Events::Ground,
        "gain" => Events::Gain,
        other => panic!("--events takes both, ground, gain, not {other:?}"),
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
            None => Run::of(&simulate(&ps[i], &sim), &ps[i], &sim),
            Some(e) => run_event(&ps[i], &sim, e),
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
