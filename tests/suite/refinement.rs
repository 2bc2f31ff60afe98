//! Per-instance step refinement (`sim.dt = "auto"`, issue 20): its
//! verdicts are honest against a run at an eighth of each row's step on a
//! region crossing the collapse edge, a status that changes is never
//! within rtol, the cpu and reference engines refine alike (the gpu engine
//! runs the same refinement), and a sweep whole, killed and resumed, or in
//! three shards merged writes the same results.csv byte for byte.

use crate::common::{self, hexsweep, stderr_of, sweep, write_file};
use hexsweep::backend::batch::{Backend, Batch, InstanceResult, RunContext, Status};
use hexsweep::backend::cpu::CpuBackend;
use hexsweep::backend::reference::ReferenceBackend;
use hexsweep::catalogue::collapse_edge;
use hexsweep::model::params::{Params, SimSettings};
use hexsweep::sweep::refine::{self, Accuracy, RefineSettings, Refined};

/// The rtol of these tests (the default).
const RTOL: f64 = 0.01;

fn settings(dt_min: f64) -> RefineSettings {
    RefineSettings {
        dt_max: 1e-4,
        dt_min,
        rtol: RTOL,
        noise_floor: RTOL / 10.0,
        early_stop: true,
    }
}

/// The largest relative difference over the indices of two ok results.
fn max_rel(a: &InstanceResult, b: &InstanceResult) -> f64 {
    let (x, y) = (a.indices.unwrap().to_array(), b.indices.unwrap().to_array());
    (0..hexsweep::model::indices::N_INDICES)
        .map(|k| (x[k] - y[k]).abs() / y[k].abs().max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

/// The refined rows of the collapse edge at dt_min 6.25e-6 and `rtol`.
fn refine_edge(early_stop: bool, rtol: f64) -> (Vec<Params>, SimSettings, Vec<Refined>) {
    let cpu = CpuBackend::new(0).unwrap();
    let (ps, sim) = collapse_edge();
    let s = RefineSettings {
        early_stop,
        rtol,
        noise_floor: rtol / 10.0,
        ..settings(6.25e-6)
    };
    let batch = Batch::new(sim.clone(), ps.clone());
    let (rows, _) = refine::run(&cpu, &batch, &s, RunContext::new(&|_| {}), &|_, _| {}).unwrap();
    (ps, sim, rows)
}

/// The rtol at which rows of the collapse edge stop early: at 1 % none
/// does since event location (docs/MODEL.md §8 item 6), as every erratic
/// spread there lies inside 1 % and such an index goes on.
const TIGHT: f64 = 2e-3;

/// Each ok row's indices (of the rows of `only`) at an eighth of its own
/// step (one batch per step).
fn at_an_eighth(
    ps: &[Params],
    sim: &SimSettings,
    rows: &[Refined],
    only: &[bool],
) -> Vec<Option<[f64; 8]>> {
    let cpu = CpuBackend::new(0).unwrap();
    let mut truth = vec![None; rows.len()];
    let mut steps: Vec<f64> = rows.iter().map(|r| r.dt).collect();
    steps.sort_by(|a, b| b.total_cmp(a));
    steps.dedup();
    for dt in steps {
        let ids: Vec<usize> = (0..rows.len())
            .filter(|&i| only[i] && rows[i].dt == dt && rows[i].result.is_ok())
            .collect();
        let fine = SimSettings {
            dt: dt / 8.0,
            ..sim.clone()
        };
        let batch = Batch::new(fine, ids.iter().map(|&i| ps[i].clone()).collect());
        for (&i, t) in ids.iter().zip(cpu.run(&batch, &|_| {}).unwrap()) {
            assert_eq!(t.status, Status::Ok, "row {i} at dt/8");
            truth[i] = Some(t.indices.unwrap().to_array());
        }
    }
    truth
}

/// What the pairs of the edge region show against dt/8, by verdict.
#[derive(Debug, Default)]
struct Honesty {
    within: usize,
    within_off: usize,
    erratic: usize,
    erratic_contained: usize,
    finer: usize,
    finer_estimate_within_3x: usize,
    early_stopped_pairs: usize,
    worst_within: f64,
}

/// Whether a row of `refine_edge` stopped before its dt_min (6.25e-6)
/// without being within rtol: stopped early.
fn stopped_early(r: &Refined) -> bool {
    r.evidence.unwrap().accuracy != Accuracy::WithinRtol && r.dt > 6.25e-6 * 1.5
}

/// Adds the pairs of `rows` (those of `only`) to `h` against `truth`:
/// a pair within `rtol` must be within 2·rtol of it, an erratic one's
/// half-range must contain it, a finer one's estimate is compared with
/// its true error.
fn tally(h: &mut Honesty, rows: &[Refined], truth: &[Option<[f64; 8]>], rtol: f64, only: &[bool]) {
    for (i, (r, t)) in rows.iter().zip(truth).enumerate() {
        let (Some(t), Some(x)) = (t, r.result.indices.map(|x| x.to_array())) else {
            continue;
        };
        if !only[i] {
            continue;
        }
        let ev = r.evidence.unwrap();
        let early = stopped_early(r);
        for k in 0..8 {
            let err = (x[k] - t[k]).abs() / t[k].abs().max(f64::MIN_POSITIVE);
            let est = ev.indices[k].err;
            h.early_stopped_pairs += usize::from(early);
            match ev.indices[k].verdict {
                Accuracy::WithinRtol => {
                    h.within += 1;
                    h.worst_within = h.worst_within.max(err);
                    if err > 2.0 * rtol {
                        h.within_off += 1;
                        eprintln!("row {i} index {k} (dt {}): true error {err:.4}", r.dt);
                    }
                }
                Accuracy::Erratic => {
                    h.erratic += 1;
                    // the spread is a half-range about the reported value
                    let e = est.unwrap_or(f64::INFINITY);
                    let held = (x[k] - t[k]).abs() <= e * x[k].abs();
                    h.erratic_contained += usize::from(held);
                    if !held {
                        eprintln!("row {i} index {k}: {} ± {e:.4} misses {}", x[k], t[k]);
                    }
                }
                Accuracy::NeedsFinerStep => {
                    h.finer += 1;
                    let e = est.unwrap();
                    h.finer_estimate_within_3x += usize::from(e >= err / 3.0 && e <= err * 3.0);
                }
            }
        }
    }
}

#[test]
fn pairs_within_rtol_hold_at_an_eighth_of_their_step() {
    let (ps, sim, rows) = refine_edge(true, RTOL);
    let verdict = |a| {
        rows.iter()
            .filter(|r| r.evidence.unwrap().accuracy == a)
            .count()
    };
    let (within, finer, erratic) = (
        verdict(Accuracy::WithinRtol),
        verdict(Accuracy::NeedsFinerStep),
        verdict(Accuracy::Erratic),
    );
    eprintln!(
        "edge region: rows {within} within rtol, {finer} need a finer step, {erratic} erratic"
    );
    // the region is hard: some rows are flagged, most are not
    assert!(finer + erratic > 0, "no row flagged on the collapse edge");
    assert!(within >= rows.len() / 3, "{within} of {}", rows.len());
    let all = vec![true; rows.len()];
    let truth = at_an_eighth(&ps, &sim, &rows, &all);
    let mut h = Honesty::default();
    tally(&mut h, &rows, &truth, RTOL, &all);
    eprintln!("honesty at rtol {RTOL}: {h:?}");
    // the early-stopped rows, at the rtol at which the edge has some
    let (_, _, tight) = refine_edge(true, TIGHT);
    let early: Vec<bool> = tight.iter().map(stopped_early).collect();
    let truth = at_an_eighth(&ps, &sim, &tight, &early);
    let mut e = Honesty::default();
    tally(&mut e, &tight, &truth, TIGHT, &early);
    eprintln!("honesty of the early-stopped rows at rtol {TIGHT}: {e:?}");
    assert!(h.within > 0 && e.early_stopped_pairs > 0, "{h:?} {e:?}");
    for h in [&h, &e] {
        assert!(h.within_off as f64 <= 0.02 * h.within as f64, "{h:?}");
    }
    let (held, all) = (
        h.erratic_contained + e.erratic_contained,
        h.erratic + e.erratic,
    );
    assert!(held as f64 >= 0.9 * all as f64, "{h:?} {e:?}");
}

/// Item 3: stopping a row that no level left would help (erratic wider
/// than rtol twice running, or shrinking too slowly to reach rtol) flags at most 2 % of the rows that would have been
/// within rtol had they gone on to dt_min, and saves instance-steps.
#[test]
fn an_early_stop_seldom_flags_a_row_that_would_be_within_rtol() {
    let (_, _, early) = refine_edge(true, TIGHT);
    let (_, _, full) = refine_edge(false, TIGHT);
    let acc = |r: &Refined| r.evidence.unwrap().accuracy;
    let flipped = early
        .iter()
        .zip(&full)
        .filter(|(e, f)| acc(f) == Accuracy::WithinRtol && acc(e) != Accuracy::WithinRtol)
        .count();
    let steps = |rows: &[Refined]| -> u64 { rows.iter().map(|r| r.instance_steps.unwrap()).sum() };
    let stopped = early.iter().zip(&full).filter(|(e, f)| e.dt > f.dt).count();
    eprintln!(
        "early stop: {stopped} of {} rows stopped early, {flipped} flipped from within rtol; instance-steps {} vs {}",
        early.len(),
        steps(&early),
        steps(&full)
    );
    assert!(stopped > 0, "no row stopped early on the collapse edge");
    assert!(
        flipped as f64 <= 0.02 * early.len() as f64,
        "{flipped} flipped"
    );
    assert!(steps(&early) < steps(&full));
}

#[test]
fn cpu_and_reference_refine_every_row_alike() {
    let (ps, sim) = collapse_edge();
    // a few rows: stable, the collapse edge, and fallen
    let pick: Vec<Params> = [0, 3, 5, 20, 40].iter().map(|&i| ps[i].clone()).collect();
    let sim = SimSettings {
        warmup_cycles: 0.5,
        eval_cycles: 0.5,
        ..sim
    };
    let s = settings(1.25e-5);
    let batch = Batch::new(sim, pick);
    let run = |b: &dyn Backend| -> Vec<Refined> {
        refine::run(b, &batch, &s, RunContext::new(&|_| {}), &|_, _| {})
            .unwrap()
            .0
    };
    let cpu = run(&CpuBackend::new(0).unwrap());
    let reference = run(&ReferenceBackend::new());
    for (i, (c, r)) in cpu.iter().zip(&reference).enumerate() {
        assert_eq!(c.dt, r.dt, "row {i}: step");
        assert_eq!(
            c.evidence.unwrap().accuracy,
            r.evidence.unwrap().accuracy,
            "row {i}: verdict"
        );
        assert_eq!(c.result.status, r.result.status, "row {i}: status");
    }
}

#[test]
fn the_gpu_engine_runs_the_same_refinement() {
    let Some(gpu) = common::gpu_backend(hexsweep::backend::options::Precision::F32) else {
        return;
    };
    let gpu = gpu.as_ref();
    let (ps, sim) = collapse_edge();
    let pick: Vec<Params> = [0, 5, 12, 40].iter().map(|&i| ps[i].clone()).collect();
    let sim = SimSettings {
        warmup_cycles: 0.5,
        eval_cycles: 0.5,
        ..sim
    };
    let s = settings(2.5e-5);
    let batch = Batch::new(sim, pick);
    let (g, levels) = refine::run(
        gpu,
        &batch,
        &RefineSettings {
            noise_floor: 2e-3,
            early_stop: true,
            ..s.clone()
        },
        RunContext::new(&|_| {}),
        &|_, _| {},
    )
    .unwrap();
    let (c, _) = refine::run(
        &CpuBackend::new(0).unwrap(),
        &batch,
        &s,
        RunContext::new(&|_| {}),
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(levels[0].dt, 1e-4);
    for (i, (g, c)) in g.iter().zip(&c).enumerate() {
        assert!(s.steps().contains(&g.dt), "row {i}: {}", g.dt);
        assert_eq!(g.result.status, c.result.status, "row {i}");
        if c.evidence.unwrap().accuracy == Accuracy::WithinRtol && g.result.is_ok() {
            // f32 rounding allowed for: the indices agree within 2·rtol
            assert!(max_rel(&g.result, &c.result) < 2.0 * RTOL, "row {i}");
        }
    }
}

/// A small refined sweep over the collapse edge (chunks of 4).
const SWEEP: &str = "[control]\nfoot_threshold = 0.01\nkf_high = 0.9\n\
    [sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 1.25e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
    [sweep.axes]\n\"control.kf_low\" = { start = 0.06, stop = 0.3, steps = 12 }\n";

#[test]
fn a_refined_sweep_whole_resumed_or_sharded_writes_the_same_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "auto.toml", SWEEP);
    let whole = tmp.path().join("whole");
    let o = sweep(&cfg, &whole).backend("cpu").chunk(4).run();
    let err = stderr_of(&o);
    assert!(
        err.contains("dt auto: ") && err.contains(" of 12 rows within 1 %"),
        "{err}"
    );
    let bytes = std::fs::read(whole.join("results.csv")).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let header = text.lines().next().unwrap();
    assert!(
        header.contains(
            ",dt,instance_steps,accuracy,err_est,err_index,nonconv,dt_needed,E_av_verdict,"
        ) && header.ends_with(",eps_yF_err"),
        "{header}"
    );
    // several steps reported: the refinement is per row
    let dts: std::collections::BTreeSet<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(13).unwrap())
        .collect();
    assert!(dts.len() >= 2, "{dts:?}");
    // killed after the first chunk, resumed with another --step-samples:
    // the decisions are each row's own, so nothing mixes
    let resumed = tmp.path().join("resumed");
    let o = sweep(&cfg, &resumed)
        .backend("cpu")
        .chunk(4)
        .args(["--step-samples", "4"])
        .env("HEXSWEEP_FAULT", "chunk-durable:1")
        .output();
    assert!(!o.status.success());
    assert!(!resumed.join("results.csv").exists());
    sweep(&cfg, &resumed)
        .backend("cpu")
        .chunk(4)
        .arg("--resume")
        .run();
    assert_eq!(
        std::fs::read(resumed.join("results.csv")).unwrap(),
        bytes,
        "resumed"
    );
    // three shards, merged
    let sharded = tmp.path().join("sharded");
    for k in 0..3 {
        sweep(&cfg, &sharded)
            .backend("cpu")
            .chunk(4)
            .arg("--shard")
            .arg(format!("{k}/3"))
            .run();
    }
    hexsweep("merge").arg(&sharded).run();
    assert_eq!(
        std::fs::read(sharded.join("results.csv")).unwrap(),
        bytes,
        "merged"
    );
    // the manifest counts each verdict and each step
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("manifest.json")).unwrap())
            .unwrap();
    let t = &m["dt_auto"];
    let n = |k: &str| t[k].as_u64().unwrap();
    assert_eq!(n("within_rtol") + n("needs_finer_step") + n("erratic"), 12);
    assert_eq!(t["levels"][0]["ran"], 12);
    assert!(m["dt"].is_null());
    let accuracy_col: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(15).unwrap())
        .collect();
    assert_eq!(
        accuracy_col.iter().filter(|a| **a == "within_rtol").count() as u64,
        n("within_rtol")
    );
    assert!(whole.join("dt.png").exists(), "the step map");
}

#[test]
fn a_refined_pareto_front_carries_each_rows_own_verdicts() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "auto.toml", SWEEP);
    let out = tmp.path().join("p");
    sweep(&cfg, &out)
        .backend("cpu")
        .args(["--pareto", "eps_xH,E_av", "--format", "svg"])
        .run();
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let pareto = std::fs::read_to_string(out.join("pareto.csv")).unwrap();
    let header = pareto.lines().next().unwrap();
    assert_eq!(results.lines().next().unwrap(), header);
    assert!(
        header.contains(",tau_p_verdict,") && header.ends_with(",eps_yF_err"),
        "{header}"
    );
    // each row of the front is its results.csv row, byte for byte
    let rows: std::collections::HashSet<&str> = results.lines().skip(1).collect();
    let front: Vec<&str> = pareto.lines().skip(1).collect();
    assert!(!front.is_empty());
    for l in &front {
        assert!(rows.contains(l), "{l}");
    }
    // the manifest's per-index counts hold every ok row once per index
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let ok = results.lines().filter(|l| l.contains(",ok,")).count() as u64;
    let by_index = m["dt_auto"]["by_index"].as_array().unwrap();
    assert_eq!(by_index.len(), 8);
    for t in by_index {
        let verdicts = ["within_rtol", "needs_finer_step", "erratic"];
        let sum: u64 = verdicts.iter().map(|k| t[*k].as_u64().unwrap()).sum();
        assert_eq!(sum, ok, "{t}");
    }
}

#[test]
fn figures_and_the_sweep_draw_figs_7_to_10_from_the_same_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let base = "[sim]\nwarmup_cycles = 0.25\neval_cycles = 0.25\ndt_min = 2.5e-5\n";
    let cfg = write_file(tmp.path(), "base.toml", base);
    let figs = tmp.path().join("figs");
    let o = hexsweep("figures")
        .out(&figs)
        .arg("--config")
        .arg(&cfg)
        .args(["--kf-steps", "3"])
        .backend("cpu")
        .run();
    assert!(stderr_of(&o).contains("dt auto: "), "{}", stderr_of(&o));
    let sweep_cfg = write_file(
        tmp.path(),
        "kf.toml",
        &format!(
            "[control]\nkf_high = 0.9\nfoot_threshold = 0.01\n{}[sim]\ndt = \"auto\"\n{}\n[sweep.axes]\n\"control.kf_low\" = [0.0, 0.45, 0.9]\n",
            "",
            &base["[sim]\n".len()..]
        ),
    );
    let out = tmp.path().join("sweep");
    sweep(&sweep_cfg, &out).backend("cpu").chunk(4).run();
    let a = std::fs::read_to_string(figs.join("fig07-10.csv")).unwrap();
    let b = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(a, b, "figures' rows and the sweep's");
}

#[test]
fn a_refined_landscape_maps_its_steps_and_marks_its_doubtful_cells() {
    // Kf_low 0 collapses the robot (fallen at every step): the step map
    // colours it by its step, the index maps draw it dark grey
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(
        tmp.path(),
        "land.toml",
        "[control]\nfoot_threshold = 0.01\n[sim]\ndt = \"auto\"\ndt_min = 2.5e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
         [sweep.axes]\n\"control.kf_low\" = [0.0, 0.12, 0.5]\n\"control.kf_high\" = [0.5, 0.9]\n",
    );
    let out = tmp.path().join("land");
    sweep(&cfg, &out)
        .backend("cpu")
        .chunk(4)
        .args(["--format", "png,svg"])
        .run();
    let svg = std::fs::read_to_string(out.join("dt.svg")).unwrap();
    assert!(
        svg.contains("step dt chosen per instance"),
        "the step map's label"
    );
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let flagged = text
        .lines()
        .skip(1)
        .filter(|l| !l.contains(",within_rtol,"))
        .count();
    let e_av = std::fs::read_to_string(out.join("E_av.svg")).unwrap();
    if flagged > 0 {
        assert!(
            e_av.contains(&format!("not within rtol ({flagged})")),
            "{flagged} flagged"
        );
    } else {
        assert!(!e_av.contains("not within rtol"));
    }
    assert!(e_av.contains("fallen (2)"), "the two Kf_low = 0 cells");
}
