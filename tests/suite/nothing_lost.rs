//! Nothing lost, nothing wrong, round two (issue 22, items 2 to 10),
//! through the real binary: each test asserts the data (results bytes,
//! the folder's files, the untouched foreign files), not only the exit.

use crate::common;

use std::path::{Path, PathBuf};

use common::{
    assert_ok as ok, chunked_sweep, code, hexsweep, manifest_of as manifest, names_in,
    path_str as s, stderr_of as stderr,
};

/// 10 instances at dt = 1e-4.
const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 10 }\n";

/// The same with 12 instances (another config).
const OTHER: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 12 }\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    s(&common::write_file(dir, name, text))
}

/// Every file of a folder (not its lock, which a run rewrites) with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names_in(dir)
        .into_iter()
        .filter(|n| dir.join(n).is_file() && n != ".hexsweep.lock")
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

fn mkfifo(p: &Path) {
    let st = std::process::Command::new("mkfifo")
        .arg(p)
        .status()
        .unwrap();
    assert!(st.success());
}

fn is_fifo(p: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt;
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_fifo())
}

// 2 ---------------------------------------------------------------------

#[test]
fn item2_an_unreadable_progress_record_is_refused_and_nothing_is_deleted() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let other = write(tmp.path(), "b.toml", OTHER);
    let out = tmp.path().join("out");
    let o = chunked_sweep(&cfg, &out, "reference")
        .env("HEXSWEEP_FAULT", "chunk-durable:2")
        .output();
    assert!(!o.status.success() && stderr(&o).contains("HEXSWEEP_FAULT"));
    let record = std::fs::read_to_string(out.join("progress.json")).unwrap();
    let no_field = {
        let mut v: serde_json::Value = serde_json::from_str(&record).unwrap();
        v.as_object_mut().unwrap().remove("fingerprint");
        v.to_string()
    };
    for (what, text) in [
        ("empty", String::new()),
        ("garbage", "{ not json".to_string()),
        ("truncated", record[..record.len() / 2].to_string()),
        ("a field missing", no_field),
    ] {
        std::fs::write(out.join("progress.json"), &text).unwrap();
        let before = snapshot(&out);
        // another config's --resume would have restarted from zero
        for c in [&other, &cfg] {
            let o = chunked_sweep(c, &out, "reference").arg("--resume").output();
            assert_eq!(code(&o), Some(3), "{what}: {}", stderr(&o));
            let last = stderr(&o).trim().lines().last().unwrap_or("").to_string();
            assert!(last.contains("progress.json"), "{what}: {}", stderr(&o));
            assert_eq!(snapshot(&out), before, "{what}: the folder changed");
        }
    }
    assert!(out.join("results.csv.partial").metadata().unwrap().len() > 0);
}

// 3 ---------------------------------------------------------------------

/// Shards 0/2 and 1/2 of FAST under `sh`, on the given backends.
fn shards(tmp: &Path, cfg: &str, name: &str, backends: [&str; 2]) -> PathBuf {
    let sh = tmp.join(name);
    for (k, b) in ["0/2", "1/2"].iter().zip(backends) {
        chunked_sweep(cfg, &sh, b).arg("--shard").arg(k).run();
    }
    sh
}

#[test]
fn item3_merge_checks_engines_versions_and_checksums_as_resume_does() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    // engines: reference and cpu shards are not merged without --allow-mixed
    let mixed = shards(tmp.path(), &cfg, "mixed", ["reference", "cpu"]);
    let o = hexsweep("merge").arg(&mixed).fails(3);
    assert!(stderr(&o).contains("--allow-mixed"), "{}", stderr(&o));
    assert!(!mixed.join("results.csv").exists());
    hexsweep("merge").arg(&mixed).arg("--allow-mixed").run();
    assert_eq!(manifest(&mixed)["backends"].as_array().unwrap().len(), 2);
    // versions: a shard of another hexsweep version
    let sh = shards(tmp.path(), &cfg, "sh", ["reference", "reference"]);
    let m1 = sh.join("shard-1-of-2/manifest.json");
    let good = std::fs::read_to_string(&m1).unwrap();
    std::fs::write(&m1, good.replace(env!("CARGO_PKG_VERSION"), "0.0.9")).unwrap();
    let o = hexsweep("merge").arg(&sh).fails(3);
    assert!(stderr(&o).contains("0.0.9"), "{}", stderr(&o));
    assert!(!sh.join("results.csv").exists());
    std::fs::write(&m1, good).unwrap();
    // checksums: a shard's results.csv edited after it finished
    let r1 = sh.join("shard-1-of-2/results.csv");
    let rows = std::fs::read_to_string(&r1).unwrap();
    assert!(rows.contains(",ok,"));
    std::fs::write(&r1, rows.replacen(",ok,", ",fallen,", 1)).unwrap();
    let o = hexsweep("merge").arg(&sh).fails(3);
    assert!(
        stderr(&o).contains("results.csv") && stderr(&o).contains("checksum"),
        "{}",
        stderr(&o)
    );
    assert!(!sh.join("results.csv").exists() && !sh.join("manifest.json").exists());
    std::fs::write(&r1, &rows).unwrap();
    hexsweep("merge").arg(&sh).run();
    let merged = std::fs::read(sh.join("results.csv")).unwrap();
    let m = manifest(&sh);
    assert_eq!(
        m["results_sha256"].as_str().unwrap(),
        sha256_hex(&merged),
        "the merge records its results' checksum"
    );
    // a finished folder edited: plot, animate and --resume refuse it
    let one = tmp.path().join("one");
    chunked_sweep(&cfg, &one, "reference").run();
    let r = one.join("results.csv");
    let text = std::fs::read_to_string(&r).unwrap();
    std::fs::write(&r, text.replacen(",ok,", ",fallen,", 1)).unwrap();
    let gif = tmp.path().join("x.png");
    for c in [
        hexsweep("plot").arg(&one),
        hexsweep("animate")
            .arg(&one)
            .args(["--id", "0", "--frames", "0.1"])
            .out(&gif),
    ] {
        let o = c.fails(3);
        assert!(stderr(&o).contains("checksum"), "{}", stderr(&o));
    }
    assert!(!gif.exists());
    let o = chunked_sweep(&cfg, &one, "reference")
        .arg("--resume")
        .fails(3);
    assert!(stderr(&o).contains("checksum"), "{}", stderr(&o));
}

fn sha256_hex(b: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(b)
        .iter()
        .map(|x| format!("{x:02x}"))
        .collect()
}

// 4 ---------------------------------------------------------------------

#[test]
fn item4_a_finished_points_sweep_is_self_contained() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "p.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n",
    );
    write(
        tmp.path(),
        "pts.csv",
        "control.kf_low\n0.0\n0.3\n0.6\n0.9\n",
    );
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    // the points path is recorded relative to the run's folder
    hexsweep("sweep")
        .arg(&cfg)
        .args(["--points", "pts.csv", "--out", "d"])
        .backend("reference")
        .no_step_check()
        .args(["--format", "svg"])
        .current_dir(tmp.path())
        .run();
    let d = tmp.path().join("d");
    let draw = |out: &str, cwd: &Path| {
        let plot = hexsweep("plot").arg(&d).out(out).args(["--format", "svg"]);
        plot.current_dir(cwd).run();
        std::fs::read(Path::new(out).join("E_av.svg")).unwrap()
    };
    let still = |out: &Path, cwd: &Path| {
        hexsweep("animate")
            .arg(&d)
            .args(["--id", "0", "--frames", "0.2", "--format", "svg"])
            .out(out)
            .current_dir(cwd)
            .run();
        std::fs::read(out.with_extension("svg")).unwrap()
    };
    let before = draw(&s(&tmp.path().join("p1")), tmp.path());
    let still_before = still(&tmp.path().join("s1.png"), tmp.path());
    // the points file reversed, then gone; plots drawn from elsewhere
    write(
        tmp.path(),
        "pts.csv",
        "control.kf_low\n0.9\n0.6\n0.3\n0.0\n",
    );
    assert_eq!(draw(&s(&tmp.path().join("p2")), &elsewhere), before);
    assert_eq!(still(&tmp.path().join("s2.png"), &elsewhere), still_before);
    std::fs::remove_file(tmp.path().join("pts.csv")).unwrap();
    assert_eq!(draw(&s(&tmp.path().join("p3")), &elsewhere), before);
    // the key columns edited: refused (the checksum, then the fingerprint)
    let r = d.join("results.csv");
    let text = std::fs::read_to_string(&r).unwrap();
    std::fs::write(&r, text.replacen("\n0,0,", "\n0,0.05,", 1)).unwrap();
    hexsweep("plot")
        .arg(&d)
        .out(tmp.path().join("p4"))
        .current_dir(&elsewhere)
        .fails(3);
    // (a manifest of a version before the checksum, which may lack it)
    let mut m = manifest(&d);
    m.as_object_mut().unwrap().remove("results_sha256");
    m["hexsweep_version"] = "0.0.9".into();
    std::fs::write(d.join("manifest.json"), m.to_string()).unwrap();
    let o = hexsweep("plot")
        .arg(&d)
        .out(tmp.path().join("p5"))
        .current_dir(&elsewhere)
        .fails(3);
    assert!(stderr(&o).contains("fingerprint"), "{}", stderr(&o));
}

// 5 ---------------------------------------------------------------------

#[test]
fn item5_tune_refine_prints_ids_of_the_saved_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "t.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = [0.5, 0.7, 0.9]\n\"control.kp\" = [1500, 2000, 2500]\n",
    );
    let d = tmp.path().join("d");
    let o = hexsweep("tune")
        .arg(&cfg)
        .backend("reference")
        .args(["--refine", "1", "--out"])
        .arg(&d)
        .args(["--top", "2"])
        .run();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let bests: Vec<(usize, String)> = text
        .lines()
        .filter_map(|l| l.strip_prefix("best point (instance "))
        .map(|l| {
            let (id, rest) = l.split_once(" of ").expect("the saved file is named");
            (id.parse().unwrap(), rest.trim_end_matches("):").to_string())
        })
        .collect();
    assert_eq!(bests.len(), 2, "{text}");
    assert_eq!(Path::new(&bests[0].1), d.join("results.csv"));
    assert_eq!(Path::new(&bests[1].1), d.join("round-2/results.csv"));
    // the printed values are those of that row of that file
    let block = text.split("best point (instance ").nth(2).unwrap();
    let printed = |key: &str| -> f64 {
        let l = block
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{key} = ")))
            .unwrap();
        l.split(" = ").nth(1).unwrap().trim().parse().unwrap()
    };
    let mut rd = csv::Reader::from_path(&bests[1].1).unwrap();
    let header = rd.headers().unwrap().clone();
    let row = rd.records().nth(bests[1].0).unwrap().unwrap();
    assert_eq!(row[0].parse::<usize>().unwrap(), bests[1].0);
    for key in ["control.kf_low", "control.kp"] {
        let col = header.iter().position(|h| h == key).unwrap();
        let saved: f64 = row[col].parse().unwrap();
        assert!(
            (saved - printed(key)).abs() <= 1e-6 * saved.abs().max(1.0),
            "{key}"
        );
    }
    assert_eq!(manifest(&d.join("round-2"))["instances"], 9);
}

// 6 ---------------------------------------------------------------------

#[test]
fn item6_force_replaces_only_regular_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "c.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n",
    );
    let fifo = tmp.path().join("pipe");
    mkfifo(&fifo);
    let real = tmp.path().join("real.csv");
    std::fs::write(&real, "mine").unwrap();
    let link = tmp.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    for p in [&fifo, &link] {
        let o = hexsweep("simulate")
            .arg(&cfg)
            .arg("--trace")
            .arg(p)
            .arg("--force")
            .fails(2);
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        hexsweep("animate")
            .arg(&cfg)
            .out(p)
            .args(["--force", "--to", "0.1"])
            .fails(2);
    }
    assert!(is_fifo(&fifo));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_to_string(&real).unwrap(), "mine");
    // `-` writes the trace through to the standard output
    let o = hexsweep("simulate")
        .arg(&cfg)
        .args(["--trace", "-", "--every", "500"])
        .run();
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("t,xHd_0,"));
    assert!(stderr(&o).contains("E_av"));
    // a regular file is still replaced
    hexsweep("simulate")
        .arg(&cfg)
        .arg("--trace")
        .arg(&real)
        .args(["--force", "--every", "500"])
        .run();
    assert!(std::fs::read_to_string(&real).unwrap().starts_with("t,"));
}

// 7 ---------------------------------------------------------------------

#[test]
fn item7_temporary_names_never_touch_the_users_files() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let cfg = write(
        t,
        "c.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n",
    );
    let mine = [
        "run.csv.part",
        "run.tmp",
        "walk.tmp",
        "strip.tmp",
        "strip.png.tmp",
        "strip.svg.tmp",
    ];
    for n in mine {
        std::fs::write(t.join(n), format!("user's {n}")).unwrap();
    }
    hexsweep("simulate")
        .arg(&cfg)
        .arg("--trace")
        .arg(t.join("run.csv"))
        .args(["--every", "500"])
        .run();
    hexsweep("animate")
        .arg(&cfg)
        .out(t.join("walk.gif"))
        .args(["--to", "0.08"])
        .run();
    hexsweep("animate")
        .arg(&cfg)
        .out(t.join("strip.png"))
        .args(["--frames", "0.1"])
        .run();
    for n in mine {
        assert_eq!(
            std::fs::read_to_string(t.join(n)).unwrap(),
            format!("user's {n}"),
            "{n}"
        );
    }
    // a sweep folder's figures and records, beside the user's files
    let d = t.join("d");
    std::fs::create_dir(&d).unwrap();
    let theirs = [
        "E_av.png.tmp",
        "E_av.tmp",
        "manifest.tmp",
        "progress.tmp",
        "results.csv.tmp",
    ];
    for n in theirs {
        std::fs::write(d.join(n), "theirs").unwrap();
    }
    let fast = write(t, "f.toml", FAST);
    chunked_sweep(&fast, &d, "reference").run();
    hexsweep("plot").arg(&d).run();
    for n in theirs {
        assert_eq!(std::fs::read_to_string(d.join(n)).unwrap(), "theirs", "{n}");
    }
    let left: Vec<String> = names_in(&d)
        .into_iter()
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    let names: Vec<String> = names_in(t)
        .into_iter()
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(names.is_empty(), "temporary files left: {names:?}");
}

// 8 ---------------------------------------------------------------------

#[test]
fn item8_a_merge_stopped_at_its_manifest_is_run_again() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let sh = shards(tmp.path(), &cfg, "sh", ["reference", "reference"]);
    let one = tmp.path().join("one");
    chunked_sweep(&cfg, &one, "reference").run();
    let whole = std::fs::read(one.join("results.csv")).unwrap();
    for round in 0..2 {
        // (the second time over a finished merge)
        let o = hexsweep("merge")
            .arg(&sh)
            .env("HEXSWEEP_FAULT", "merge-manifest")
            .output();
        assert!(
            !o.status.success() && stderr(&o).contains("HEXSWEEP_FAULT"),
            "{round}: {}",
            stderr(&o)
        );
        assert!(sh.join("results.csv").exists() && !sh.join("manifest.json").exists());
        // plot refuses a merge without manifest; merge runs it again
        hexsweep("plot").arg(&sh).fails(2);
        hexsweep("merge").arg(&sh).run();
        assert_eq!(std::fs::read(sh.join("results.csv")).unwrap(), whole);
        let m = manifest(&sh);
        assert_eq!(m["results_sha256"].as_str().unwrap(), sha256_hex(&whole));
        let stray: Vec<String> = names_in(&sh)
            .into_iter()
            .filter(|n| n.starts_with('.') || n.ends_with(".tmp"))
            .collect();
        assert!(stray.is_empty(), "{stray:?}");
        hexsweep("plot").arg(&sh).run();
    }
}

// 9 ---------------------------------------------------------------------

#[test]
fn item9_bench_refuses_what_does_not_fit() {
    for n in ["18446744073709551615", "1000000000000", "100000000"] {
        let o = hexsweep("bench")
            .backend("reference")
            .arg("--instances")
            .arg(n)
            .args(["--steps", "1"])
            .output();
        assert_eq!(code(&o), Some(2), "{n}: {}", stderr(&o));
        assert!(stderr(&o).contains("--instances"), "{}", stderr(&o));
        assert!(o.stdout.is_empty() || !String::from_utf8_lossy(&o.stdout).contains("reference "));
    }
    let o = hexsweep("bench")
        .backend("reference")
        .args(["--instances", "1000000", "--steps", "1"])
        .env("HEXSWEEP_MEMORY_LIMIT", "50000000")
        .fails(2);
    assert!(stderr(&o).contains("memory"), "{}", stderr(&o));
    let o = hexsweep("bench")
        .backend("reference")
        .args(["--instances", "2", "--steps", "10", "--json"])
        .run();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["instances"], 2);
}

// 10 --------------------------------------------------------------------

#[test]
fn item10_a_failed_plot_is_a_warning_recorded_in_the_manifest_for_sweep_and_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let one = tmp.path().join("full");
    chunked_sweep(&cfg, &one, "reference").run();
    let whole = std::fs::read(one.join("results.csv")).unwrap();
    // a pipe where a figure goes: it cannot be drawn
    let d = tmp.path().join("d");
    std::fs::create_dir(&d).unwrap();
    mkfifo(&d.join("E_av.png"));
    let sh = shards(tmp.path(), &cfg, "sh", ["reference", "reference"]);
    mkfifo(&sh.join("E_av.png"));
    for (o, dir) in [
        (chunked_sweep(&cfg, &d, "reference").output(), &d),
        (hexsweep("merge").arg(&sh).output(), &sh),
    ] {
        ok(&o);
        assert!(
            stderr(&o).contains("warning: plots failed"),
            "{}",
            stderr(&o)
        );
        assert_eq!(std::fs::read(dir.join("results.csv")).unwrap(), whole);
        let m = manifest(dir);
        let missing: Vec<&str> = m["missing_plots"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert!(missing.contains(&"E_av.png"), "{missing:?}");
        assert!(!m["files"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "E_av.png"));
        assert!(is_fifo(&dir.join("E_av.png")));
    }
}

#[test]
fn item10_resume_of_a_shard_folder_names_what_it_holds_and_json_speaks() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let sh = tmp.path().join("sh");
    chunked_sweep(&cfg, &sh, "reference")
        .args(["--shard", "1/3"])
        .run();
    let one = sh.join("shard-1-of-3");
    let before = snapshot(&one);
    let o = chunked_sweep(&cfg, &one, "reference")
        .arg("--resume")
        .fails(3);
    assert!(
        stderr(&o).contains("shard 1/3") && stderr(&o).contains("whole sweep"),
        "{}",
        stderr(&o)
    );
    assert_eq!(snapshot(&one), before);
    // --json --resume of a finished folder prints its summary
    let o = chunked_sweep(&cfg, &sh, "reference")
        .args(["--resume", "--json", "--shard", "1/3"])
        .run();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["already_complete"], true);
    assert_eq!(v["instances"], manifest(&one)["instances"]);
    assert_eq!(snapshot(&one), before);
}

#[test]
fn item10_plot_takes_the_lock_and_names_a_file_out() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let d = tmp.path().join("d");
    chunked_sweep(&cfg, &d, "reference")
        .args(["--format", "svg"])
        .run();
    let busy = tmp.path().join("busy");
    std::fs::create_dir(&busy).unwrap();
    std::fs::write(busy.join("E_av.svg"), "the run's").unwrap();
    {
        // a run in progress holds these folders' locks
        let _a = hexsweep::store::lock::lock_dir(&d).unwrap();
        let _b = hexsweep::store::lock::lock_dir(&busy).unwrap();
        let o = hexsweep("plot").arg(&d).fails(3);
        assert!(stderr(&o).contains("in use"), "{}", stderr(&o));
        hexsweep("plot").arg(&d).out(tmp.path().join("p")).fails(3);
        let d2 = tmp.path().join("d2");
        std::fs::create_dir(&d2).unwrap();
        for f in ["results.csv", "manifest.json"] {
            std::fs::copy(d.join(f), d2.join(f)).unwrap();
        }
        hexsweep("plot").arg(&d2).out(&busy).arg("--force").fails(3);
        assert_eq!(
            std::fs::read_to_string(busy.join("E_av.svg")).unwrap(),
            "the run's"
        );
    }
    // --out naming a file: bad input naming it
    let file = write(tmp.path(), "file", "mine");
    let o = hexsweep("plot").arg(&d).out(&file).fails(2);
    assert!(stderr(&o).contains(&file), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

#[test]
fn item10_grid_values_that_collide_after_rounding_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "g.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kp\" = { start = 1000, stop = 1000.0000000001, steps = 3 }\n",
    );
    let out = tmp.path().join("out");
    let o = chunked_sweep(&cfg, &out, "reference").fails(2);
    assert!(
        stderr(&o).contains("control.kp") && stderr(&o).contains("12 significant digits"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn item10_points_errors_name_the_line_of_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "p.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n",
    );
    let pts = write(
        tmp.path(),
        "pts.csv",
        "# one\n# two\ncontrol.kf_low\n0.5\nabc\n",
    );
    let out = tmp.path().join("out");
    let o = chunked_sweep(&cfg, &out, "reference")
        .arg("--points")
        .arg(&pts)
        .fails(2);
    assert!(stderr(&o).contains("line 5"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn item10_step_samples_says_why_it_samples_more() {
    let o = hexsweep("sweep").arg("--help").no_step_check().output();
    let help = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        help.contains("extremes") && help.contains("more than N"),
        "{help}"
    );
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/SWEEPS.md")).unwrap();
    assert!(doc.contains("extremes are always sampled"));
}

#[test]
fn item10_a_huge_foreign_manifest_is_not_read_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "a.toml", FAST);
    let d = tmp.path().join("d");
    std::fs::create_dir(&d).unwrap();
    let mut big = String::from("{\"command\": \"sweep\", \"x\": [");
    while big.len() < 20 << 20 {
        big.push_str("0,0,0,0,0,0,0,0,0,0,");
    }
    big.push_str("0]}");
    std::fs::write(d.join("manifest.json"), &big).unwrap();
    let o = chunked_sweep(&cfg, &d, "reference").arg("--force").fails(3);
    assert!(stderr(&o).contains("MiB"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("manifest.json")).unwrap(),
        big
    );
}
