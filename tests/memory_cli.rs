//! A sweep's memory is bounded by its chunk and by what its plots draw, not
//! by its size (issue 12, item 8), through the real binary: the peak
//! resident memory each run records in its manifest (`peak_memory_bytes`,
//! the kernel's VmHWM) stays flat while the sweep grows sixteen-fold.

mod common;

use common::{run_hexsweep as run, stderr_of as stderr, write_file};

/// An `n` × `n` grid of about ten steps per instance.
fn grid(n: usize) -> String {
    format!(
        "[sim]\ndt = 1e-3\nwarmup_cycles = 0.0\neval_cycles = 0.01\n[sweep.axes]\n\"control.kp\" = {{ start = 1000, stop = 3000, steps = {n} }}\n\"control.kd\" = {{ start = 10, stop = 90, steps = {n} }}\n"
    )
}

struct Run {
    peak: u64,
    manifest: serde_json::Value,
    rows: usize,
    last_id: usize,
    heat_svg: String,
}

/// Runs the grid (`run_hexsweep` adds --no-step-check to sweeps).
fn sweep(dir: &std::path::Path, n: usize) -> Run {
    let cfg = write_file(dir, &format!("g{n}.toml"), &grid(n));
    let out = dir.join(format!("out{n}"));
    let o = run(
        &[
            "sweep",
            &cfg.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--chunk",
            "4096",
            "-q",
        ],
        &[("MALLOC_ARENA_MAX", "1")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let rows = text.lines().count() - 1;
    let last = text.lines().last().unwrap();
    Run {
        peak: manifest["peak_memory_bytes"]
            .as_u64()
            .expect("peak memory recorded"),
        manifest,
        rows,
        last_id: last.split(',').next().unwrap().parse().unwrap(),
        heat_svg: std::fs::read_to_string(out.join("E_av.svg")).unwrap(),
    }
}

#[test]
fn peak_memory_stays_flat_while_the_sweep_grows_sixteen_fold() {
    if !std::path::Path::new("/proc/self/status").exists() {
        eprintln!("skipping: no /proc/self/status to read the peak memory from");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // 160,000 instances: every one drawn; 640,000: every 2nd grid value of
    // each axis drawn, so both heat maps hold 160,000 cells
    let small = sweep(dir.path(), 400);
    let large = sweep(dir.path(), 800);
    assert_eq!((small.rows, small.last_id), (160_000, 159_999));
    assert_eq!((large.rows, large.last_id), (640_000, 639_999));
    assert_eq!(large.manifest["chunk"], 4096);
    assert_eq!(large.manifest["instances"], 640_000);
    assert!(!small.heat_svg.contains("every 2nd value"));
    assert!(
        large.heat_svg.contains("every 2nd value of"),
        "the thinned heat map says so"
    );
    let notes = large.manifest["notes"].to_string();
    assert!(notes.contains("plots thinned"), "{notes}");
    // holding every instance took about 1.3 kB each: 630 MB more for the
    // larger sweep; a chunk at a time, it is the same (139 MB for both on an
    // idle machine; one allocator arena keeps the rest steady under load)
    let (a, b) = (small.peak as f64 / 1e6, large.peak as f64 / 1e6);
    eprintln!("peak {a:.0} MB for 160,000 instances, {b:.0} MB for 640,000");
    assert!(
        b < a + 60.0,
        "peak {a:.0} MB for 160,000 instances, {b:.0} MB for 640,000"
    );
    assert!(b < 400.0, "peak {b:.0} MB");
}

/// Every failure of a thinned figure is still counted and marked: 300,000
/// values of one axis (a line figure draws every 2nd), about one in thirty
/// of them fallen; the Pareto figure's counts are those of the whole sweep.
#[test]
fn thinned_figures_count_and_mark_every_failure() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "kx.toml",
        "[sim]\ndt = 1e-3\nwarmup_cycles = 0.0\neval_cycles = 0.005\n[sweep.axes]\n\"ground.kx\" = { start = 1e4, stop = 1e9, steps = 300000, scale = \"log\" }\n",
    );
    let out = dir.path().join("out");
    let o = run(
        &[
            "sweep",
            &cfg.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--pareto",
            "eps_xH,E_av",
            "--format",
            "svg",
            "--chunk",
            "16384",
            "-q",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let count = |s: &str| text.lines().filter(|l| l.contains(s)).count();
    let (fallen, diverged) = (count(",fallen,"), count(",diverged,"));
    assert!(fallen > 1000, "{fallen} fallen: the test needs failures");
    let line = std::fs::read_to_string(out.join("E_av.svg")).unwrap();
    assert!(
        line.contains(&format!("fallen ({fallen})")),
        "every fallen instance is a band of the line figure"
    );
    assert!(
        line.contains("every 2nd value of"),
        "the figure says it is thinned"
    );
    let pareto = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    assert!(
        pareto.contains(&format!(
            "{} diverged instances not shown",
            fallen + diverged
        )),
        "the Pareto title counts every stopped instance"
    );
    // the title wraps after "every"
    assert!(
        pareto.contains("2nd instance drawn"),
        "the Pareto figure says it is thinned"
    );
}

/// A shard with no instances (more shards than instances) has an empty,
/// converged step check: the merge's verdict is that of the others.
#[test]
fn an_empty_shard_does_not_spoil_the_merged_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "two.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.0\neval_cycles = 0.01\nrtol = 0.9\n[sweep.axes]\n\"control.kp\" = [1000, 2000]\n",
    );
    let out = dir.path().join("out");
    for k in ["0/3", "1/3", "2/3"] {
        let o = common::run_as_given(&[
            "sweep",
            &cfg.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--backend",
            "cpu",
            "--shard",
            k,
            "--step-samples",
            "2",
            "-q",
        ]);
        assert!(o.status.success(), "{k}: {}", stderr(&o));
    }
    let empty: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("shard-0-of-3").join("manifest.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(empty["instances"], 0);
    assert_eq!(
        empty["step_check"]["converged"], true,
        "{}",
        empty["step_check"]
    );
    let o = common::run_as_given(&["merge", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(
        merged.contains("step check (3 shards): converged"),
        "{merged}"
    );
}
