//! A sweep's memory is bounded by its chunk and by what its plots draw, not
//! by its size (issue 12, item 8), through the real binary: the peak
//! resident memory each run records in its manifest (`peak_memory_bytes`,
//! the kernel's VmHWM) stays flat while the sweep grows sixteen-fold.

use crate::common;

use common::{hexsweep, write_file};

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

/// Runs the grid.
fn sweep(dir: &std::path::Path, n: usize) -> Run {
    let out = run_ok(
        dir,
        &format!("out{n}"),
        &grid(n),
        &["--chunk", "4096"],
        &[("MALLOC_ARENA_MAX", "1")],
    );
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

/// Writes `config` to `dir/name.toml` and runs it into `dir/name` on the
/// cpu, quietly, without the step check, with extra environment variables;
/// the folder.
fn run_ok(
    dir: &std::path::Path,
    name: &str,
    config: &str,
    extra: &[&str],
    env: &[(&str, &str)],
) -> std::path::PathBuf {
    let cfg = write_file(dir, &format!("{name}.toml"), config);
    let out = dir.join(name);
    common::sweep(&cfg, &out)
        .backend("cpu")
        .arg("-q")
        .args(extra)
        .no_step_check()
        .envs(env)
        .run();
    out
}

/// Every failure of a thinned figure is still counted and marked: 150,000
/// values of `ground.kx` for each of two profiles (a line figure draws every
/// 2nd value), thousands of them fallen; the Pareto figure's sample holds
/// both profiles and its counts are those of the whole sweep; a thinned
/// heat map counts the failures of all its rows.
#[test]
fn thinned_figures_count_and_mark_every_failure() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[sim]\ndt = 1e-3\nwarmup_cycles = 0.0\neval_cycles = 0.005\n[sweep.axes]\n";
    let out = run_ok(
        dir.path(),
        "lines",
        &format!("{base}\"ground.kx\" = {{ start = 1e4, stop = 1e9, steps = 150000, scale = \"log\" }}\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n"),
        &["--chunk", "16384", "--pareto", "eps_xH,E_av", "--format", "svg"],
        &[],
    );
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let failed: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(",fallen,") || l.contains(",diverged,"))
        .collect();
    let fallen_x: std::collections::HashSet<&str> = failed
        .iter()
        .filter(|l| l.contains(",fallen,"))
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert!(
        fallen_x.len() > 1000,
        "{} fallen values: the test needs failures",
        fallen_x.len()
    );
    let line = std::fs::read_to_string(out.join("E_av.svg")).unwrap();
    assert!(
        line.contains(&format!("fallen ({})", fallen_x.len())),
        "every value of ground.kx where an instance fell is a band of the line figure"
    );
    assert!(line.contains("every 2nd"), "the figure says it is thinned");
    let pareto = std::fs::read_to_string(out.join("pareto.svg")).unwrap();
    assert!(
        pareto.contains(&format!("{} diverged instances not shown", failed.len())),
        "the Pareto title counts every stopped instance"
    );
    assert!(
        pareto.contains("instances drawn"),
        "the Pareto figure says it is thinned"
    );
    for p in ["cycloid", "sinusoid"] {
        assert!(
            pareto.contains(&format!("gait.profile = {p}")),
            "{p}: both profiles are sampled"
        );
    }
    // a thinned heat map: its note counts the failures of all 360,000 rows
    let out = run_ok(
        dir.path(),
        "heat",
        &format!("{base}\"control.kp\" = {{ start = 1000, stop = 3000, steps = 600 }}\n\"ground.kx\" = {{ start = 1e4, stop = 1e9, steps = 600, scale = \"log\" }}\n"),
        &["--chunk", "16384", "--format", "png"],
        &[],
    );
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let count = |s: &str| text.lines().filter(|l| l.contains(s)).count();
    let (f, d) = (count(",fallen,"), count(",diverged,"));
    let m = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(f > 1000, "{f}");
    assert!(
        m.contains(&format!("of all 360000: {f} fallen, {d} diverged")),
        "{m}"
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
        common::sweep(&cfg, &out)
            .backend("cpu")
            .args(["--shard", k, "--step-samples", "2", "-q"])
            .run();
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
    hexsweep("merge").arg(&out).run();
    let merged = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(
        merged.contains("step check (3 shards): converged"),
        "{merged}"
    );
}
