//! Shared test support: the catalogue of reference problems (the parity set),
//! the parity tolerances (named here, once), the comparison used by the
//! conformance suite of every backend, and the one way to run the real
//! binary (`command`).
#![allow(dead_code)]

use hexsweep::backend::batch::{Batch, InstanceResult, Status};
use hexsweep::model::indices::{INDEX_NAMES, N_INDICES, TAU_P};
use hexsweep::model::params::{Params, SimSettings};

/// Relative tolerance of every index but tau_p, f32 backends against the f64
/// reference.
pub const PARITY_REL_TOL: f64 = 2e-3;
/// Relative tolerance of tau_p (a maximum over impacts, sensitive to the
/// exact step at which a foot lands), f32 backends.
pub const TAU_P_REL_TOL: f64 = 5e-2;
/// An f32 backend's error on an ill-conditioned instance may reach this many
/// times the reference's own sensitivity to f32-sized input perturbations.
pub const F32_CONDITIONING_FACTOR: f64 = 4.0;

pub use hexsweep::catalogue::{parity_set, parity_sim};

use std::sync::OnceLock;

mod command;
pub use command::{chunked_sweep, hexsweep, sweep, TestCommand};

/// Relative size of the input perturbations that probe an instance's
/// conditioning: about the resolution of f32.
pub const PROBE_EPS: f64 = 1e-7;
/// Perturbed reference runs per probe.
pub const PROBE_RUNS: u64 = 8;

/// A parity problem: instances, their reference results, and how far the
/// reference's own indices move when the inputs are perturbed at f32
/// resolution (the worst relative change per index over PROBE_RUNS runs).
pub struct ParityCase {
    pub batch: Batch,
    pub reference: Vec<InstanceResult>,
    pub sensitivity: Vec<[f64; N_INDICES]>,
    /// The same for the interior and edge peaks of |τ_C| (docs/MODEL.md §11).
    pub peak_sensitivity: Vec<[f64; 2]>,
}

impl ParityCase {
    /// Draws `draw` instances, measures their conditioning, and splits them
    /// into the first `keep` well-conditioned ones and the ill-conditioned
    /// ones: an instance is ill-conditioned when perturbing its inputs at f32
    /// resolution moves one of its reference indices by more than half the
    /// f32 tolerance. No f32 engine can be held to 2e-3 on such an instance
    /// (its answer is not determined to that precision by f32 inputs); it is
    /// still checked, within a few times its own sensitivity.
    fn screened(batch: Batch, keep: usize) -> (ParityCase, ParityCase) {
        let ParityCase {
            batch,
            reference,
            sensitivity,
            peak_sensitivity,
        } = ParityCase::probed(batch);
        let well = |s: &[f64; N_INDICES]| {
            s.iter().enumerate().all(|(k, v)| {
                *v <= 0.5
                    * if k == TAU_P {
                        TAU_P_REL_TOL
                    } else {
                        PARITY_REL_TOL
                    }
            })
        };
        let (mut good, mut ill) = (Vec::new(), Vec::new());
        for (i, s) in sensitivity.iter().enumerate() {
            match (well(s), good.len() < keep) {
                (true, true) => good.push(i),
                (false, _) => ill.push(i),
                (true, false) => {} // enough well-conditioned ones
            }
        }
        let pick = |ids: &[usize]| ParityCase {
            batch: Batch::new(
                batch.sim.clone(),
                ids.iter().map(|&i| batch.instances[i].clone()).collect(),
            ),
            reference: ids.iter().map(|&i| reference[i]).collect(),
            sensitivity: ids.iter().map(|&i| sensitivity[i]).collect(),
            peak_sensitivity: ids.iter().map(|&i| peak_sensitivity[i]).collect(),
        };
        let (g, b) = (pick(&good), pick(&ill));
        assert_eq!(
            g.batch.instances.len(),
            keep,
            "too few well-conditioned instances drawn"
        );
        (g, b)
    }

    /// The reference results of `batch` and their sensitivity to input
    /// perturbations at f32 resolution (the worst over `PROBE_RUNS`).
    pub fn probed(batch: Batch) -> ParityCase {
        let reference = reference_results(&batch);
        let mut sensitivity = vec![[0.0f64; N_INDICES]; batch.instances.len()];
        let mut peak_sensitivity = vec![[0.0f64; 2]; batch.instances.len()];
        for run in 0..PROBE_RUNS {
            let probe = reference_results(&hexsweep::catalogue::perturbed(
                &batch,
                PROBE_EPS,
                1000 + run,
            ));
            for (i, (a, b)) in probe.iter().zip(&reference).enumerate() {
                let rel = match (a.indices, b.indices) {
                    (Some(a), Some(b)) => {
                        let (a, b) = (a.to_array(), b.to_array());
                        std::array::from_fn(|k| ((a[k] - b[k]) / b[k]).abs())
                    }
                    (None, None) => [0.0; N_INDICES],
                    _ => [f64::INFINITY; N_INDICES],
                };
                for k in 0..N_INDICES {
                    sensitivity[i][k] = sensitivity[i][k].max(rel[k]);
                }
                if let (Some(p), Some(q)) = (a.peaks, b.peaks) {
                    let rel = |x: f64, y: f64| ((x - y) / y).abs();
                    let s = &mut peak_sensitivity[i];
                    s[0] = s[0].max(rel(p.inner, q.inner));
                    s[1] = s[1].max(rel(p.edge, q.edge));
                }
            }
        }
        ParityCase {
            batch,
            reference,
            sensitivity,
            peak_sensitivity,
        }
    }
}

/// The parity set at dt = 1e-4: 64 well-conditioned instances (of 72 drawn)
/// and the ill-conditioned remainder of the draw.
pub fn parity_cases() -> &'static (ParityCase, ParityCase) {
    static CASES: OnceLock<(ParityCase, ParityCase)> = OnceLock::new();
    CASES.get_or_init(|| ParityCase::screened(hexsweep::catalogue::parity_batch(72), 64))
}

/// A few instances at dt = 1e-5: 4 well-conditioned of 5 drawn.
pub fn fine_cases() -> &'static (ParityCase, ParityCase) {
    static CASES: OnceLock<(ParityCase, ParityCase)> = OnceLock::new();
    CASES.get_or_init(|| ParityCase::screened(hexsweep::catalogue::fine_batch(5), 4))
}

/// Checks the ill-conditioned instances within `factor` times their own
/// sensitivity (and never tighter than the tolerance), printing them.
pub fn assert_within_conditioning(
    label: &str,
    got: &[InstanceResult],
    case: &ParityCase,
    tol: f64,
    tol_tau_p: f64,
    factor: f64,
) {
    for (i, (g, w)) in got.iter().zip(&case.reference).enumerate() {
        assert_eq!(
            g.status, w.status,
            "{label}: status of ill-conditioned instance {i}"
        );
        if let (Some(a), Some(b)) = (g.indices, w.indices) {
            let (a, b) = (a.to_array(), b.to_array());
            for k in 0..N_INDICES {
                let base = if k == TAU_P { tol_tau_p } else { tol };
                let allowed = base.max(factor * case.sensitivity[i][k]);
                let rel = ((a[k] - b[k]) / b[k]).abs();
                println!("{label}: ill-conditioned instance {i} {}: error {rel:.2e}, reference sensitivity {:.2e}", INDEX_NAMES[k], case.sensitivity[i][k]);
                assert!(
                    rel <= allowed,
                    "{label}: ill-conditioned instance {i} {}: {rel:.3e} > {allowed:.3e}",
                    INDEX_NAMES[k]
                );
            }
        }
    }
}

/// The reference results of a batch (instances in parallel).
pub fn reference_results(batch: &Batch) -> Vec<InstanceResult> {
    use hexsweep::Backend;
    hexsweep::backend::reference::ReferenceBackend::new()
        .run(batch, &|_| {})
        .expect("reference backend")
}

/// Worst relative error per index over the `ok` instances.
pub fn worst_relative_errors(got: &[InstanceResult], want: &[InstanceResult]) -> [f64; N_INDICES] {
    worst_relative_errors_at(got, want).0
}

/// Worst relative error per index over the `ok` instances, and the
/// instance it is at.
fn worst_relative_errors_at(
    got: &[InstanceResult],
    want: &[InstanceResult],
) -> ([f64; N_INDICES], [Option<usize>; N_INDICES]) {
    let (mut worst, mut at) = ([0.0f64; N_INDICES], [None; N_INDICES]);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        if let (Some(gi), Some(wi)) = (g.indices, w.indices) {
            for (k, (a, b)) in gi.to_array().iter().zip(wi.to_array()).enumerate() {
                let rel = (a - b).abs() / b.abs().max(1e-300);
                let rel = if rel.is_nan() { f64::INFINITY } else { rel };
                if rel > worst[k] || at[k].is_none() {
                    (worst[k], at[k]) = (rel.max(worst[k]), Some(i));
                }
            }
        }
    }
    (worst, at)
}

/// Asserts that statuses agree and every index of every `ok` instance is
/// within `tol` relative (tau_p within `tol_tau_p`), printing the worst
/// relative error per index.
pub fn assert_parity(
    label: &str,
    got: &[InstanceResult],
    want: &[InstanceResult],
    tol: f64,
    tol_tau_p: f64,
) {
    assert_eq!(got.len(), want.len(), "{label}: result count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.status, w.status, "{label}: status of instance {i}");
        if g.status == Status::Diverged {
            assert!(
                g.indices.is_none(),
                "{label}: diverged instance {i} has indices"
            );
        }
    }
    let (worst, at) = worst_relative_errors_at(got, want);
    let line: Vec<String> = INDEX_NAMES
        .iter()
        .zip(worst)
        .map(|(n, e)| format!("{n}={e:.2e}"))
        .collect();
    println!(
        "{label}: worst relative error per index: {}",
        line.join(" ")
    );
    for (k, name) in INDEX_NAMES.iter().enumerate() {
        let t = if k == TAU_P { tol_tau_p } else { tol };
        assert!(
            worst[k] <= t,
            "{label}: {name} relative error {:.3e} > {t:.1e} (instance {:?})",
            worst[k],
            at[k]
        );
    }
}

/// Asserts that every `ok` instance of `case` carries its interior and
/// edge peaks of |τ_C| (docs/MODEL.md §11), each within `tol` relative of
/// the reference's plus `factor` times its own sensitivity (a peak over a
/// few steps near a touchdown can hang on the chatter of a foot), and that
/// its tau_p lies between them: the interior peak ≤ tau_p ≤ the larger.
pub fn assert_peaks_match(
    label: &str,
    got: &[InstanceResult],
    case: &ParityCase,
    tol: f64,
    factor: f64,
) {
    let mut worst = [0.0f64; 2];
    for (i, (g, w)) in got.iter().zip(&case.reference).enumerate() {
        let Some(ix) = g.indices else { continue };
        let (Some(gp), Some(wp)) = (g.peaks, w.peaks) else {
            panic!("{label}: ok instance {i} has no edge peaks");
        };
        for (k, (a, b)) in [(gp.inner, wp.inner), (gp.edge, wp.edge)]
            .into_iter()
            .enumerate()
        {
            let (e, t) = (
                (a - b).abs() / wp.inner.max(wp.edge),
                tol + factor * case.peak_sensitivity[i][k],
            );
            assert!(e <= t, "{label}: instance {i}: peak {k} (0 interior, 1 edge) {a} against {b}, {e:.2e} > {t:.2e}");
            worst[k] = worst[k].max(e);
        }
        assert!(
            gp.inner <= ix.tau_p && ix.tau_p <= gp.inner.max(gp.edge),
            "{label}: instance {i}: tau_p {} outside its interior and edge peaks {gp:?}",
            ix.tau_p
        );
    }
    println!(
        "{label}: worst relative error of the interior and edge peaks: {:.2e} {:.2e}",
        worst[0], worst[1]
    );
}

/// Whether a test that needs a GPU adapter should fail (CI=true) or skip.
pub fn require_adapter_or_skip(why: &str) -> bool {
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI=true and no GPU adapter: {why}");
    }
    eprintln!("skipping: no GPU adapter ({why})");
    false
}

/// Six stable instances of the parity set.
pub fn stable_instances() -> Vec<Params> {
    parity_set(6, 11)
}

/// The stable instances with two unstable ones inserted (returned indices):
/// one collapses (kf_low = 0: a knee goes through the ground, `fallen`), one
/// explodes (a body damper far too stiff for dt = 1e-4, Δt·B/m ≫ 2: the
/// state grows without bound, `fallen` or `diverged`; a ground too stiff
/// no longer explodes, since event location cuts each step at the
/// touchdown).
pub fn mixed_batch() -> (Batch, Vec<usize>) {
    let mut mixed = stable_instances();
    mixed.insert(
        1,
        Params {
            kf_low: 0.0,
            ..Params::default()
        },
    );
    mixed.insert(
        5,
        Params {
            body_bx: 1e7,
            ..Params::default()
        },
    );
    (Batch::new(parity_sim(), mixed), vec![1, 5])
}

/// The unstable instances stop with the reference's status (no indices, a
/// stopping time close to the reference's) and the others' results are
/// exactly those of the stable instances run alone.
pub fn assert_divergence_isolated(
    together: &[InstanceResult],
    alone: &[InstanceResult],
    reference: &[InstanceResult],
    unstable: &[usize],
) {
    for (n, &i) in unstable.iter().enumerate() {
        assert_ne!(reference[i].status, Status::Ok, "reference instance {i}");
        if n == 0 {
            // the collapse: a knee through the ground
            assert_eq!(
                together[i].status, reference[i].status,
                "instance {i}: {:?}",
                together[i]
            );
        } else {
            // the explosion grows ~100-fold a step: in f64 a hip is thrown
            // below the ground (fallen) a step before anything overflows,
            // while in f32 the same update already overflows (diverged)
            assert_ne!(together[i].status, Status::Ok, "instance {i}");
        }
        assert!(together[i].indices.is_none());
        let (t, t_ref) = (
            together[i].stopped_at.unwrap(),
            reference[i].stopped_at.unwrap(),
        );
        assert!(
            t > 0.0 && (t - t_ref).abs() <= 0.05 * t_ref + 1e-3,
            "instance {i} diverged at {t} s, the reference at {t_ref} s"
        );
    }
    let others: Vec<InstanceResult> = together
        .iter()
        .enumerate()
        .filter(|(i, _)| !unstable.contains(i))
        .map(|(_, r)| *r)
        .collect();
    assert_eq!(
        others, alone,
        "the stable instances' results must not change"
    );
}

/// The collapse edge at dt = 1e-5 (Kf_high = 0.9, y_F0 = 0.01, one cycle of
/// warm-up and one of evaluation): Kf_low 0, 0.07 and 0.08 fall (a knee
/// goes through the ground), 0.1 stumbles but stays up, 0.4 and 0.9 walk.
pub const FALLEN_KF_LOW: [f64; 6] = [0.0, 0.07, 0.08, 0.1, 0.4, 0.9];

/// The batch of `FALLEN_KF_LOW` (the paper's robot otherwise).
pub fn fallen_batch() -> Batch {
    let sim = SimSettings {
        dt: 1e-5,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    };
    let ps = FALLEN_KF_LOW
        .iter()
        .map(|&kf_low| Params {
            kf_low,
            kf_high: 0.9,
            foot_threshold: 0.01,
            ..Params::default()
        })
        .collect();
    Batch::new(sim, ps)
}

/// The reference's results on `fallen_batch`, computed once.
pub fn fallen_reference() -> &'static [InstanceResult] {
    static R: std::sync::OnceLock<Vec<InstanceResult>> = std::sync::OnceLock::new();
    R.get_or_init(|| reference_results(&fallen_batch()))
}

/// The statuses of the collapse edge equal the reference's (and are the
/// expected ones), on f64 backends at the same stopping step; the `ok`
/// instances are unchanged by the fallen ones beside them in the batch.
pub fn assert_fallen_match(
    label: &str,
    b: &dyn hexsweep::backend::batch::Backend,
    f64_exact: bool,
) {
    let batch = fallen_batch();
    let want = fallen_reference();
    let expected = [
        Status::Fallen,
        Status::Fallen,
        Status::Fallen,
        Status::Ok,
        Status::Ok,
        Status::Ok,
    ];
    let want_status: Vec<Status> = want.iter().map(|r| r.status).collect();
    assert_eq!(want_status, expected, "reference statuses");
    let got = b.run(&batch, &|_| {}).expect("run");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(
            g.status, w.status,
            "{label}: status of Kf_low = {}",
            FALLEN_KF_LOW[i]
        );
        if g.status == Status::Fallen {
            assert!(g.indices.is_none());
            assert!(g.min_clearance < 0.0, "{label}: {g:?}");
            let (t, tw) = (g.stopped_at.unwrap(), w.stopped_at.unwrap());
            if f64_exact {
                // the cuts at events carry each engine's rounding (the CPU's
                // moving frame, the reference's world frame): the fall may
                // come a step apart
                let steps = ((t - tw) / batch.sim.dt).round().abs();
                assert!(
                    steps <= 2.0,
                    "{label}: stopping step of Kf_low = {}: {t} s, reference {tw} s",
                    FALLEN_KF_LOW[i]
                );
            } else {
                assert!(
                    (t - tw).abs() < 0.01,
                    "{label}: stopped at {t} s, reference {tw} s"
                );
            }
        } else {
            assert!(g.min_clearance > 0.0, "{label}: {g:?}");
            let rel = (g.min_clearance - w.min_clearance).abs() / w.min_clearance;
            // an extremum over the run, like tau_p: in f32 held to tau_p's
            // tolerance (the stumbling Kf_low = 0.1 chatters on the ground)
            let tol = if f64_exact { 1e-3 } else { TAU_P_REL_TOL };
            assert!(
                rel < tol,
                "{label}: min_clearance {} vs {}",
                g.min_clearance,
                w.min_clearance
            );
        }
    }
    // the ok instances alone give the same results, bit for bit
    let ok: Vec<usize> = (0..got.len())
        .filter(|&i| got[i].status == Status::Ok)
        .collect();
    let alone = b
        .run(
            &Batch::new(
                batch.sim.clone(),
                ok.iter().map(|&i| batch.instances[i].clone()).collect(),
            ),
            &|_| {},
        )
        .expect("run");
    for (j, &i) in ok.iter().enumerate() {
        assert_eq!(
            got[i], alone[j],
            "{label}: Kf_low = {} changed by its neighbours",
            FALLEN_KF_LOW[i]
        );
    }
}

/// A path as an argument.
pub fn path_str(p: &std::path::Path) -> String {
    p.display().to_string()
}

/// Asserts a run exited 0, showing its status and stderr otherwise.
pub fn assert_ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        stderr_of(o)
    );
}

/// The exit status of a run.
pub fn code(o: &std::process::Output) -> Option<i32> {
    o.status.code()
}

/// A folder's manifest.json, parsed.
pub fn manifest_of(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

/// The stderr of a run, as text.
pub fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// The names in a folder, sorted.
pub fn names_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Writes `text` to `dir/name` and returns the path (a config, a points CSV).
pub fn write_file(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The GPU engine in `precision` on the best adapter, or None (skipped, or a
/// failure under CI=true) when there is none.
pub fn gpu_backend(
    precision: hexsweep::backend::options::Precision,
) -> Option<Box<dyn hexsweep::backend::batch::Backend>> {
    let opts = hexsweep::backend::options::BackendOptions {
        precision,
        ..Default::default()
    };
    match hexsweep::backend::gpu::GpuBackend::new(&opts) {
        Ok(b) => {
            eprintln!("{}", hexsweep::backend::batch::Backend::describe(&b));
            Some(Box::new(b))
        }
        Err(e) => {
            require_adapter_or_skip(&e.to_string());
            None
        }
    }
}
