//! Robustness through the real binary: kill and resume, Ctrl-C, refusals,
//! large-run confirmation, shards and merge.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{chunked_sweep, hexsweep, path_str as s, stderr_of as stderr, sweep};

/// 24 instances of about 0.2 s each on the reference, in chunks of 2.
const SLOW: &str = "[sim]\ndt = 1e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.3, stop = 0.9, steps = 24 }\n";

/// 10 instances at dt = 1e-4 (one collapses).
const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 10 }\n";

fn config(dir: &Path, name: &str, text: &str) -> String {
    s(&common::write_file(dir, name, text))
}

/// Starts a slow sweep and waits until at least `chunks` chunks are durable.
// the child is returned to the caller, who kills and waits for it (and it
// is killed and waited for here when it makes no progress)
#[allow(clippy::zombie_processes)]
fn start_and_wait(cfg: &str, out: &Path, chunks: usize) -> std::process::Child {
    let mut child = chunked_sweep(cfg, out, "reference").spawn_quiet();
    let t = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(out.join("progress.json")) {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
                if v["done"].as_u64().unwrap_or(0) >= 2 * chunks as u64 {
                    return child;
                }
            }
        }
        if t.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("no progress");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn ids(path: &Path) -> Vec<usize> {
    let mut rd = csv::Reader::from_path(path).unwrap();
    rd.records()
        .map(|r| r.unwrap()[0].parse().unwrap())
        .collect()
}

#[test]
fn a_killed_sweep_resumes_to_the_uninterrupted_results() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "slow.toml", SLOW);
    let (full, killed) = (dir.path().join("full"), dir.path().join("killed"));
    chunked_sweep(&cfg, &full, "reference").run();

    let mut child = start_and_wait(&cfg, &killed, 2);
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !killed.join("results.csv").exists(),
        "nothing that looks complete"
    );
    assert!(killed.join("progress.json").exists());

    // without --resume the interrupted run is not overwritten
    let o = sweep(&cfg, &killed)
        .backend("reference")
        .no_step_check()
        .output();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    // --resume with another config is refused
    let o = sweep(&cfg, &killed)
        .backend("reference")
        .args(["--resume", "--set", "control.kp=3000"])
        .no_step_check()
        .output();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("another config"), "{}", stderr(&o));

    chunked_sweep(&cfg, &killed, "reference")
        .arg("--resume")
        .run();
    assert_eq!(
        ids(&killed.join("results.csv")),
        (0..24).collect::<Vec<_>>()
    );
    assert_eq!(
        std::fs::read(killed.join("results.csv")).unwrap(),
        std::fs::read(full.join("results.csv")).unwrap()
    );
    assert!(!killed.join("progress.json").exists());
    let o = sweep(&cfg, &killed)
        .arg("--resume")
        .no_step_check()
        .output();
    assert!(
        o.status.success() && stderr(&o).contains("already complete"),
        "{}",
        stderr(&o)
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_after_the_current_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "slow.toml", SLOW);
    let out = dir.path().join("out");
    let child = start_and_wait(&cfg, &out, 1);
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    assert!(!out.join("results.csv").exists());
    let done = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(out.join("progress.json")).unwrap(),
    )
    .unwrap()["done"]
        .as_u64()
        .unwrap();
    assert!(
        done < 24 && done.is_multiple_of(2),
        "stopped at a chunk boundary: {done}"
    );
    chunked_sweep(&cfg, &out, "reference").arg("--resume").run();
    assert_eq!(ids(&out.join("results.csv")), (0..24).collect::<Vec<_>>());
}

#[test]
fn a_large_sweep_needs_yes_without_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    // 10 instances × 3e9 steps
    let cfg = config(
        dir.path(),
        "huge.toml",
        "[sim]\ndt = 1e-6\nwarmup_cycles = 0\neval_cycles = 3000\n[sweep]\n[sweep.axes]\n\"control.kp\" = { start = 1000, stop = 3000, steps = 10 }\n",
    );
    let out = dir.path().join("out");
    let o = sweep(&cfg, &out).backend("cpu").no_step_check().fails(2);
    let err = stderr(&o);
    assert!(err.contains("about") && err.contains("--yes"), "{err}");
    assert!(!out.exists(), "no output directory left behind");
}

#[test]
fn slurm_and_kubernetes_shards_merge_to_the_unsharded_results() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "fast.toml", FAST);
    let full = dir.path().join("full");
    sweep(&cfg, &full).backend("cpu").no_step_check().run();
    for (name, vars) in [
        ("slurm", vec![("SLURM_ARRAY_TASK_COUNT", "3")]),
        ("k8s", vec![("HEXSWEEP_SHARDS", "3")]),
    ] {
        let out = dir.path().join(name);
        for k in ["0", "1", "2"] {
            let mut env = vars.clone();
            env.push((
                if name == "slurm" {
                    "SLURM_ARRAY_TASK_ID"
                } else {
                    "JOB_COMPLETION_INDEX"
                },
                k,
            ));
            let o = chunked_sweep(&cfg, &out, "cpu").envs(&env).run();
            let said = if name == "slurm" {
                "Slurm"
            } else {
                "Kubernetes"
            };
            assert!(stderr(&o).contains(said), "{}", stderr(&o));
        }
        hexsweep("merge").arg(&out).run();
        assert_eq!(
            std::fs::read(out.join("results.csv")).unwrap(),
            std::fs::read(full.join("results.csv")).unwrap(),
            "{name}"
        );
        assert!(out.join("eps_xH.png").exists());
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(m["instances"], 10);
    }
}

fn merge_error(dir: &Path) -> String {
    let o = hexsweep("merge").arg(dir).output();
    assert!(!o.status.success());
    stderr(&o)
}

#[test]
fn a_missing_duplicated_or_foreign_shard_fails_the_merge() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "fast.toml", FAST);
    let out: PathBuf = dir.path().join("out");
    for k in ["0/3", "1/3"] {
        sweep(&cfg, &out)
            .backend("cpu")
            .arg("--shard")
            .arg(k)
            .no_step_check()
            .run();
    }
    let err = merge_error(&out);
    assert!(err.contains("missing shard shard-2-of-3"), "{err}");

    // duplicated: shard 1's results copied in as shard 2
    let two = out.join("shard-2-of-3");
    std::fs::create_dir_all(&two).unwrap();
    std::fs::copy(
        out.join("shard-1-of-3/results.csv"),
        two.join("results.csv"),
    )
    .unwrap();
    let m = std::fs::read_to_string(out.join("shard-1-of-3/manifest.json")).unwrap();
    std::fs::write(
        two.join("manifest.json"),
        m.replace("\"index\": 1", "\"index\": 2"),
    )
    .unwrap();
    let err = merge_error(&out);
    assert!(
        err.contains("shard-2-of-3") && err.contains("duplicated"),
        "{err}"
    );

    // foreign: shard 2 made from another config
    std::fs::remove_dir_all(&two).unwrap();
    sweep(&cfg, &out)
        .backend("cpu")
        .args(["--shard", "2/3", "--set", "control.kp=2500"])
        .no_step_check()
        .run();
    let err = merge_error(&out);
    assert!(err.contains("shard-2-of-3 is foreign"), "{err}");

    // a shard of another split
    std::fs::remove_dir_all(&two).unwrap();
    sweep(&cfg, &out)
        .backend("cpu")
        .args(["--shard", "2/3"])
        .no_step_check()
        .run();
    sweep(&cfg, &out)
        .backend("cpu")
        .args(["--shard", "0/2"])
        .no_step_check()
        .run();
    let err = merge_error(&out);
    assert!(err.contains("different splits"), "{err}");
    std::fs::remove_dir_all(out.join("shard-0-of-2")).unwrap();
    hexsweep("merge").arg(&out).run();
}

#[test]
fn bad_shard_specs_are_rejected_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("out");
    for (args, env) in [
        (vec!["--shard", "3/3"], vec![]),
        (vec![], vec![("JOB_COMPLETION_INDEX", "1")]),
        (vec![], vec![("SLURM_ARRAY_TASK_ID", "x")]),
    ] {
        sweep(&cfg, &out)
            .backend("cpu")
            .args(args)
            .no_step_check()
            .envs(&env)
            .fails(2);
        assert!(!out.exists());
    }
}
