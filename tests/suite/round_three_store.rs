//! "Nothing lost, round three" (issue 28), the store's items, through the
//! real binary: every folder hexsweep writes is one it reads (5), a points
//! file is its values, not its spelling (6), a stopped merge says to merge
//! again (16), a current manifest must hold its checksum (18), a merged step
//! check names the shards that ran none (19), a run whose lock was removed
//! publishes nothing (24), a merge mark accounts for its results.csv (27).

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

use common::{
    chunked_sweep, code, hexsweep, manifest_of as manifest, names_in, path_str as s,
    stderr_of as stderr, sweep, write_file,
};

/// 4 instances, short runs.
const SHORT: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n";

/// 6 instances of a grid.
const GRID: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 6 }\n";

const POINTS: &str = "control.kf_low\n0.1\n0.4\n0.7\n0.9\n";

/// The two shards of `cfg` in `dir`.
fn shards(cfg: &Path, dir: &Path) -> PathBuf {
    for k in ["0/2", "1/2"] {
        chunked_sweep(cfg, dir, "cpu").arg("--shard").arg(k).run();
    }
    dir.to_path_buf()
}

// 5 ---------------------------------------------------------------------

/// Item 5, a smaller analogue of 100 000 samples: a sweep whose step
/// check samples more instances than a manifest records the detail of
/// writes a bounded manifest (the counts over all of them), and plot,
/// --resume, --force and merge take the folder as hexsweep's own.
#[test]
fn item5_a_manifest_of_many_samples_is_bounded_and_read_back() {
    let tmp = tempfile::tempdir().unwrap();
    let n = 1200;
    let cfg = write_file(
        tmp.path(),
        "c.toml",
        &format!(
            "[sim]\ndt = 1e-4\nwarmup_cycles = 0.05\neval_cycles = 0.05\n[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = {{ start = 0.0, stop = 0.9, steps = {n} }}\n"
        ),
    );
    let sh = tmp.path().join("sh");
    let samples = format!("--step-samples={n}");
    for k in ["0/2", "1/2"] {
        sweep(&cfg, &sh)
            .backend("cpu")
            .arg("--shard")
            .arg(k)
            .arg(&samples)
            .args(["--chunk", "600"])
            .run();
    }
    let one = sh.join("shard-0-of-2");
    let m = manifest(&one);
    let check = &m["step_check"];
    assert_eq!(check["samples"], n / 2, "{check}");
    assert_eq!(check["ids"].as_array().unwrap().len(), 600);
    // 1000 detailed at most: the shard of 600 is whole; a whole sweep of 1200 is not
    let whole = tmp.path().join("whole");
    sweep(&cfg, &whole)
        .backend("cpu")
        .arg(&samples)
        .args(["--chunk", "1200"])
        .run();
    let check = &manifest(&whole)["step_check"];
    assert_eq!(check["samples"], n, "{}", check["detail"]);
    assert_eq!(check["ids"].as_array().unwrap().len(), 1000);
    assert!(check["detail"].as_str().unwrap().contains("of 1200"));
    // every command takes the folder as hexsweep's own
    hexsweep("plot").arg(&whole).run();
    let o = sweep(&cfg, &whole)
        .backend("cpu")
        .arg(&samples)
        .args(["--chunk", "1200", "--resume"])
        .run();
    assert!(stderr(&o).contains("already complete"), "{}", stderr(&o));
    hexsweep("merge").arg(&sh).run();
    let merged = manifest(&sh);
    let per_shard = merged["step_check"]["per_shard"].as_array().unwrap();
    assert_eq!(per_shard.len(), 2);
    assert!(per_shard.iter().all(|c| c["samples"] == n / 2));
    hexsweep("plot").arg(&sh).run();
}

// 6 ---------------------------------------------------------------------

/// Item 6: `pts.csv`, `./pts.csv` and the absolute path are one sweep:
/// an interrupted run resumes under another spelling, a finished one is
/// complete under a third, and shards launched from different working
/// folders with different spellings merge.
#[test]
fn item6_a_points_file_is_its_values_not_its_spelling() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path().canonicalize().unwrap();
    let cfg = write_file(&t, "c.toml", SHORT);
    let pts = write_file(&t, "pts.csv", POINTS);
    let sub = t.join("sub");
    std::fs::create_dir(&sub).unwrap();
    // `sweep CFG --points POINTS --out OUT`, run in `cwd`
    let points = |cwd: &Path, cfg: &str, points: &str, out: &str| {
        hexsweep("sweep")
            .arg(cfg)
            .args(["--points", points])
            .out(out)
            .backend("cpu")
            .chunk(2)
            .no_step_check()
            .current_dir(cwd)
    };
    let o = points(&t, "c.toml", "pts.csv", "out")
        .env("HEXSWEEP_FAULT", "chunk-durable:1")
        .output();
    assert!(
        !o.status.success() && stderr(&o).contains("HEXSWEEP_FAULT"),
        "{}",
        stderr(&o)
    );
    assert!(t.join("out/progress.json").exists());
    points(&t, "c.toml", "./pts.csv", "out")
        .arg("--resume")
        .run();
    assert!(t.join("out/manifest.json").exists());
    let o = points(&t, "c.toml", &s(&pts), "out").arg("--resume").run();
    assert!(stderr(&o).contains("already complete"), "{}", stderr(&o));
    // the same rows from the whole run and from two shards launched elsewhere
    let sh = s(&t.join("sh"));
    points(&t, "c.toml", "pts.csv", &sh)
        .args(["--shard", "0/2"])
        .run();
    points(&sub, &s(&cfg), "../pts.csv", &sh)
        .args(["--shard", "1/2"])
        .run();
    hexsweep("merge").arg(&sh).run();
    assert_eq!(
        std::fs::read(t.join("sh/results.csv")).unwrap(),
        std::fs::read(t.join("out/results.csv")).unwrap()
    );
}

// 16 --------------------------------------------------------------------

/// Item 16: after a merge stopped at its manifest, plot, --resume and
/// --force all say to run `merge` again (which finishes it).
#[test]
fn item16_a_stopped_merge_says_to_merge_again() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "g.toml", GRID);
    let sh = shards(&cfg, &tmp.path().join("sh"));
    let o = hexsweep("merge")
        .arg(&sh)
        .env("HEXSWEEP_FAULT", "merge-manifest")
        .output();
    assert!(
        !o.status.success() && stderr(&o).contains("HEXSWEEP_FAULT"),
        "{}",
        stderr(&o)
    );
    assert!(sh.join("results.csv").exists() && !sh.join("manifest.json").exists());
    let again = format!("run `hexsweep merge {}` again", s(&sh));
    let o = hexsweep("plot").arg(&sh).fails(2);
    assert!(
        stderr(&o).contains(&again) && !stderr(&o).contains("No such file"),
        "{}",
        stderr(&o)
    );
    for flag in ["--resume", "--force"] {
        let o = chunked_sweep(&cfg, &sh, "cpu").arg(flag).output();
        assert_eq!(code(&o), Some(3), "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains(&again), "{flag}: {}", stderr(&o));
        assert!(
            !stderr(&o).contains("use --force"),
            "{flag}: {}",
            stderr(&o)
        );
    }
    // a shard of the sweep may still be run again beside the stopped merge
    chunked_sweep(&cfg, &sh, "cpu")
        .args(["--shard", "1/2", "--resume"])
        .run();
    hexsweep("merge").arg(&sh).run();
    hexsweep("plot").arg(&sh).run();
}

// 18 --------------------------------------------------------------------

/// Item 18: a manifest of this version without `results_sha256` (removed
/// or null) is refused, exit 3, by plot, --resume and merge; only a
/// manifest of a version before the checksum may lack it.
#[test]
fn item18_a_current_manifest_must_hold_its_checksum() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "g.toml", GRID);
    let d = tmp.path().join("d");
    chunked_sweep(&cfg, &d, "cpu").run();
    let good = std::fs::read_to_string(d.join("manifest.json")).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Map<String, serde_json::Value>)| {
        let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
        f(v.as_object_mut().unwrap());
        std::fs::write(d.join("manifest.json"), v.to_string()).unwrap();
    };
    type Edit = fn(&mut serde_json::Map<String, serde_json::Value>);
    let removals: [(&str, Edit); 2] = [
        ("removed", |m| {
            m.remove("results_sha256");
        }),
        ("null", |m| {
            m.insert("results_sha256".into(), serde_json::Value::Null);
        }),
    ];
    for (how, f) in removals {
        edit(&f);
        let o = hexsweep("plot").arg(&d).output();
        assert_eq!(code(&o), Some(3), "{how}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("results_sha256"),
            "{how}: {}",
            stderr(&o)
        );
        let o = chunked_sweep(&cfg, &d, "cpu").arg("--resume").output();
        assert_eq!(code(&o), Some(3), "{how}: {}", stderr(&o));
    }
    // a manifest of a version before the checksum is read unverified
    edit(&|m| {
        m.remove("results_sha256");
        m.insert("hexsweep_version".into(), "0.0.9".into());
    });
    hexsweep("plot").arg(&d).run();
    // a shard's
    let sh = shards(&cfg, &tmp.path().join("sh"));
    let m1 = sh.join("shard-1-of-2/manifest.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&m1).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("results_sha256");
    std::fs::write(&m1, v.to_string()).unwrap();
    let o = hexsweep("merge").arg(&sh).fails(3);
    assert!(stderr(&o).contains("results_sha256"), "{}", stderr(&o));
    assert!(!sh.join("results.csv").exists());
}

// 19 --------------------------------------------------------------------

/// Item 19: shards with and without the step check merge into a verdict
/// that names the shard that ran none, never counting it "not converged".
#[test]
fn item19_a_merged_step_check_names_the_shards_without_one() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "g.toml", GRID);
    let sh = tmp.path().join("sh");
    sweep(&cfg, &sh)
        .backend("cpu")
        .chunk(2)
        .args(["--shard", "0/2", "--step-samples", "2"])
        .run();
    chunked_sweep(&cfg, &sh, "cpu")
        .args(["--shard", "1/2"])
        .run();
    let ran = manifest(&sh.join("shard-0-of-2"))["step_check"]["converged"]
        .as_bool()
        .unwrap();
    hexsweep("merge").arg(&sh).run();
    let check = &manifest(&sh)["step_check"];
    let verdict = check["verdict"].as_str().unwrap();
    assert!(
        verdict.starts_with("step check (1 of 2 shards)")
            && verdict.ends_with("; not run on shard-1-of-2"),
        "{verdict}"
    );
    if ran {
        assert!(!verdict.contains("not converged"), "{verdict}");
    } else {
        assert!(verdict.contains(": 1 not converged"), "{verdict}");
    }
    assert_eq!(check["not_run_on"], serde_json::json!(["shard-1-of-2"]));
    // neither ran one: no verdict at all
    let none = shards(&cfg, &tmp.path().join("none"));
    hexsweep("merge").arg(&none).run();
    assert!(manifest(&none)["step_check"].is_null());
}

// 24 --------------------------------------------------------------------

/// Runs a sweep paused at `point` (HEXSWEEP_PAUSE), removes the folder's
/// lock file there, and lets it go on.
fn sweep_losing_its_lock(cfg: &Path, out: &Path, point: &str, extra: &[&str]) -> Output {
    let flag = out.with_extension("paused");
    let mut child = sweep(cfg, out)
        .backend("cpu")
        .chunk(2)
        .args(extra)
        .no_step_check()
        .env("HEXSWEEP_PAUSE", format!("{point}:{}", s(&flag)))
        .spawn();
    let t = Instant::now();
    while !flag.exists() {
        if let Some(st) = child.try_wait().unwrap() {
            panic!(
                "ended ({st}) before {point}: {}",
                stderr(&child.wait_with_output().unwrap())
            );
        }
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "never reached {point}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::fs::remove_file(out.join(".hexsweep.lock")).unwrap();
    std::fs::remove_file(&flag).unwrap();
    child.wait_with_output().unwrap()
}

/// Item 24: a run whose lock file was removed while it ran (another run
/// could then take the folder) publishes nothing: neither its results.csv
/// (before the rename) nor its manifest (before writing it); exit 3. The
/// folder is then resumed.
#[test]
fn item24_a_run_whose_lock_was_removed_publishes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "g.toml", GRID);
    for point in ["before-rename", "before-manifest"] {
        let d = tmp.path().join(point);
        let o = sweep_losing_its_lock(&cfg, &d, point, &[]);
        assert_eq!(code(&o), Some(3), "{point}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("removed or replaced"),
            "{point}: {}",
            stderr(&o)
        );
        assert!(
            !d.join("manifest.json").exists(),
            "{point}: {:?}",
            names_in(&d)
        );
        assert_eq!(
            d.join("results.csv").exists(),
            point == "before-manifest",
            "{point}: {:?}",
            names_in(&d)
        );
        assert!(
            d.join("progress.json").exists(),
            "{point}: {:?}",
            names_in(&d)
        );
        chunked_sweep(&cfg, &d, "cpu").arg("--resume").run();
        assert!(d.join("manifest.json").exists());
        assert!(
            !d.join("progress.json").exists(),
            "{point}: {:?}",
            names_in(&d)
        );
        hexsweep("plot").arg(&d).run();
    }
    // the same for a merge: its manifest is not written
    let sh = shards(&cfg, &tmp.path().join("sh"));
    let flag = tmp.path().join("merge.paused");
    let mut child = hexsweep("merge")
        .arg(&sh)
        .env("HEXSWEEP_PAUSE", format!("merge-manifest:{}", s(&flag)))
        .spawn();
    let t = Instant::now();
    while !flag.exists() {
        assert!(child.try_wait().unwrap().is_none(), "merge ended early");
        assert!(t.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(10));
    }
    std::fs::remove_file(sh.join(".hexsweep.lock")).unwrap();
    std::fs::remove_file(&flag).unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    assert!(!sh.join("manifest.json").exists());
    hexsweep("merge").arg(&sh).run();
}

// 27 --------------------------------------------------------------------

/// Item 27: a merge mark that does not account for the results.csv beside
/// it (empty, or another file's size and checksum) does not let merge
/// replace that file; the mark of a stopped merge still does.
#[test]
fn item27_a_merge_mark_accounts_for_its_results() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_file(tmp.path(), "g.toml", GRID);
    let sh = shards(&cfg, &tmp.path().join("sh"));
    let user = "id,mine\n0,precious\n";
    std::fs::write(sh.join("results.csv"), user).unwrap();
    let marks = [
        String::new(),
        "1234".into(),
        r#"{"pid":1,"results":[{"bytes":3,"sha256":"00"}]}"#.into(),
    ];
    for mark in &marks {
        std::fs::write(sh.join(".hexsweep-merge"), mark).unwrap();
        let o = hexsweep("merge").arg(&sh).output();
        assert_eq!(code(&o), Some(3), "{mark}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("does not account"),
            "{mark}: {}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read_to_string(sh.join("results.csv")).unwrap(),
            user
        );
        // plot does not call it a merge to run again
        let o = hexsweep("plot").arg(&sh).output();
        assert!(!stderr(&o).contains("merge"), "{mark}: {}", stderr(&o));
    }
    // a merge stopped before its manifest, then again over a finished merge
    std::fs::remove_file(sh.join("results.csv")).unwrap();
    std::fs::remove_file(sh.join(".hexsweep-merge")).unwrap();
    for _ in 0..2 {
        let o = hexsweep("merge")
            .arg(&sh)
            .env("HEXSWEEP_FAULT", "merge-manifest")
            .output();
        assert!(!o.status.success() && stderr(&o).contains("HEXSWEEP_FAULT"));
        let mark = std::fs::read_to_string(sh.join(".hexsweep-merge")).unwrap();
        assert!(mark.contains("sha256"), "{mark}");
        hexsweep("merge").arg(&sh).run();
        assert!(!sh.join(".hexsweep-merge").exists());
    }
}
