//! Output integrity under attack (issue 12), through the real binary: keys
//! reached twice, merges of misnamed shards, resumes over damaged files,
//! concurrent runs, foreign files, mixed engines, every kill window (by the
//! fault-injection hook HEXSWEEP_FAULT, not by timing), hostile sizes.

use crate::common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{
    chunked_sweep, hexsweep, manifest_of as manifest, names_in, stderr_of as stderr, sweep,
};

/// 10 instances at dt = 1e-4 (one collapses).
const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 10 }\n";

/// 24 instances of about 0.2 s each on the reference.
const SLOW: &str = "[sim]\ndt = 1e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.3, stop = 0.9, steps = 24 }\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    common::path_str(&common::write_file(dir, name, text))
}

/// The complete, uninterrupted results of FAST on `backend`.
fn reference_results(dir: &Path, cfg: &str, backend: &str) -> Vec<u8> {
    let full = dir.join(format!("full-{backend}"));
    chunked_sweep(cfg, &full, backend).run();
    std::fs::read(full.join("results.csv")).unwrap()
}

/// A run that aborts at a fault point (as a kill would).
fn killed_at(cfg: &str, out: &Path, backend: &str, point: &str, extra: &[&str]) {
    let o = chunked_sweep(cfg, out, backend)
        .args(extra)
        .env("HEXSWEEP_FAULT", point)
        .output();
    assert!(
        !o.status.success(),
        "{point}: the fault did not fire: {}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("HEXSWEEP_FAULT"),
        "{point}: {}",
        stderr(&o)
    );
}

/// Makes a folder (or a link) at a path.
type MakeDir<'a> = Box<dyn Fn(&Path) + 'a>;
/// Damages a file's bytes.
type Damage = fn(&mut Vec<u8>);

// 1 ---------------------------------------------------------------------

#[test]
fn a_key_reached_twice_is_a_config_error_naming_both_places() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write(
        dir.path(),
        "twice.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep.axes]\n\"control.kp\" = [1000, 2000]\ncontrol.kp = [3000]\n",
    );
    let o = chunked_sweep(&cfg, &out, "cpu").fails(2);
    let e = stderr(&o);
    assert!(
        e.contains("twice.toml")
            && e.contains("sweep.axes.\"control.kp\"")
            && e.contains("sweep.axes.control.kp"),
        "{e}"
    );
    assert!(!out.exists(), "nothing created");

    // --set of a swept key blames --set and names the axis
    let fast = write(dir.path(), "fast.toml", FAST);
    let o = chunked_sweep(&fast, &out, "cpu")
        .args(["--set", "control.kf_low=0.5"])
        .fails(2);
    let e = stderr(&o);
    assert!(
        e.contains("--set") && e.contains("control.kf_low") && e.contains("[sweep.axes]"),
        "{e}"
    );
    assert!(!out.exists());

    // a points column that is also an axis of the config
    let pts = write(dir.path(), "p.csv", "control.kf_low\n0.2\n0.4\n");
    let o = chunked_sweep(&fast, &out, "cpu")
        .arg("--points")
        .arg(&pts)
        .fails(2);
    let e = stderr(&o);
    assert!(
        e.contains("p.csv") && e.contains("fast.toml") && e.contains("control.kf_low"),
        "{e}"
    );
    assert!(!out.exists());

    // samples in grid mode is named, not ignored
    let grid = write(
        dir.path(),
        "grid.toml",
        &FAST.replace("mode = \"grid\"", "mode = \"grid\"\nsamples = 5"),
    );
    let o = chunked_sweep(&grid, &out, "cpu").fails(2);
    assert!(stderr(&o).contains("sweep.samples"), "{}", stderr(&o));
    // random axes need no steps
    let rnd = write(
        dir.path(),
        "rnd.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep]\nmode = \"random\"\nsamples = 3\n[sweep.axes]\n\"control.kf_low\" = { start = 0.3, stop = 0.9 }\n",
    );
    chunked_sweep(&rnd, &out, "cpu").run();
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(text.lines().count(), 4, "{text}");
}

// 2 ---------------------------------------------------------------------

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn merge_identifies_shards_by_their_manifests_and_refuses_second_names() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let want = reference_results(dir.path(), &cfg, "cpu");
    let out = dir.path().join("out");
    for k in ["0/3", "1/3", "2/3"] {
        chunked_sweep(&cfg, &out, "cpu").arg("--shard").arg(k).run();
    }
    let one = out.join("shard-1-of-3");
    let mut second_names: Vec<(String, MakeDir)> = vec![
        (
            "shard-01-of-3".into(),
            Box::new(|p: &Path| copy_dir(&one, p)),
        ),
        (
            "shard-1-of-03".into(),
            Box::new(|p: &Path| copy_dir(&one, p)),
        ),
        (
            "shard-+2-of-03".into(),
            Box::new(|p: &Path| copy_dir(&one, p)),
        ),
    ];
    #[cfg(unix)]
    second_names.push((
        "shard-1-of-3-link".into(),
        Box::new(|p: &Path| std::os::unix::fs::symlink(&one, p).unwrap()),
    ));
    for (name, make) in &second_names {
        let p = out.join(name);
        make(&p);
        let o = hexsweep("merge").arg(&out).output();
        assert_eq!(o.status.code(), Some(3), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(name.as_str()), "{name}: {}", stderr(&o));
        assert!(
            !out.join("results.csv").exists(),
            "{name}: a failed merge leaves no results.csv"
        );
        assert!(!out.join("manifest.json").exists(), "{name}");
        let _ = std::fs::remove_dir_all(&p).or_else(|_| std::fs::remove_file(&p));
    }
    // a symlink under a shard's own name
    #[cfg(unix)]
    {
        let two = out.join("shard-2-of-3");
        std::fs::rename(&two, out.join("saved")).unwrap();
        std::os::unix::fs::symlink(&one, &two).unwrap();
        let o = hexsweep("merge").arg(&out).fails(3);
        assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
        assert!(!out.join("results.csv").exists());
        std::fs::remove_file(&two).unwrap();
        std::fs::rename(out.join("saved"), &two).unwrap();
    }
    // rows out of order in the last shard are found while the merge streams
    // its rows: the partly written file is removed, nothing looks complete
    let r2 = out.join("shard-2-of-3").join("results.csv");
    let good = std::fs::read_to_string(&r2).unwrap();
    // (the checksum of its manifest would refuse it first: a manifest
    // forged to the swapped file's checksum leaves it to the row check)
    let m2 = out.join("shard-2-of-3").join("manifest.json");
    let m2_good = std::fs::read_to_string(&m2).unwrap();
    let mut lines: Vec<&str> = good.lines().collect();
    lines.swap(1, 2);
    let swapped = lines.join("\n") + "\n";
    let mut v: serde_json::Value = serde_json::from_str(&m2_good).unwrap();
    v["results_sha256"] = {
        use sha2::Digest;
        let d = sha2::Sha256::digest(swapped.as_bytes());
        d.iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
            .into()
    };
    std::fs::write(&m2, v.to_string()).unwrap();
    std::fs::write(&r2, swapped).unwrap();
    let o = hexsweep("merge").arg(&out).fails(3);
    assert!(
        stderr(&o).contains("shard-2-of-3") && stderr(&o).contains("out of place: id 7"),
        "{}",
        stderr(&o)
    );
    for f in ["results.csv", "results.tmp", "manifest.json"] {
        assert!(!out.join(f).exists(), "{f} after a failed merge");
    }
    std::fs::write(&r2, good).unwrap();
    std::fs::write(&m2, m2_good).unwrap();
    hexsweep("merge").arg(&out).run();
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), want);
    let m = manifest(&out);
    assert_eq!(
        m["merged_from"],
        serde_json::json!(["shard-0-of-3", "shard-1-of-3", "shard-2-of-3"])
    );
    let ids: Vec<serde_json::Value> = m["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["ids"].clone())
        .collect();
    assert_eq!(
        ids,
        vec![
            serde_json::json!([0, 3]),
            serde_json::json!([3, 6]),
            serde_json::json!([6, 10])
        ]
    );
}

// 3 ---------------------------------------------------------------------

#[test]
fn resume_verifies_what_it_keeps_and_recomputes_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let want = reference_results(dir.path(), &cfg, "cpu");
    let damages: [(&str, Damage); 4] = [
        ("truncated mid-line", |t| {
            let n = t.len() - 7;
            t.truncate(n)
        }),
        ("a row deleted", |t| {
            let text = String::from_utf8(t.clone()).unwrap();
            let mut lines: Vec<&str> = text.lines().collect();
            lines.remove(2);
            *t = (lines.join("\n") + "\n").into_bytes();
        }),
        ("a value edited off the axis", |t| {
            let text = String::from_utf8(t.clone()).unwrap();
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let mut f: Vec<String> = lines[2].split(',').map(String::from).collect();
            f[1] = "0.55".into();
            lines[2] = f.join(",");
            *t = (lines.join("\n") + "\n").into_bytes();
        }),
        ("emptied", |t| t.clear()),
    ];
    for (what, damage) in damages {
        let out = dir.path().join(what.replace(' ', "-"));
        killed_at(&cfg, &out, "cpu", "chunk-durable:3", &[]);
        let p = out.join("results.csv.partial");
        let mut bytes = std::fs::read(&p).unwrap();
        damage(&mut bytes);
        std::fs::write(&p, &bytes).unwrap();
        let o = chunked_sweep(&cfg, &out, "cpu").arg("--resume").run();
        let got = std::fs::read(out.join("results.csv")).unwrap();
        assert!(!got.contains(&0), "{what}: NUL bytes");
        assert_eq!(got, want, "{what}");
        assert!(out.join("manifest.json").exists(), "{what}");
        assert!(!out.join("progress.json").exists(), "{what}");
        assert!(
            stderr(&o).contains("warning"),
            "{what}: the loss is said: {}",
            stderr(&o)
        );
    }
    // a kill after --force truncated the old run's partial file
    let out = dir.path().join("forced");
    killed_at(&cfg, &out, "cpu", "chunk-durable:3", &[]);
    killed_at(&cfg, &out, "cpu", "fresh-partial", &["--force"]);
    chunked_sweep(&cfg, &out, "cpu").arg("--resume").run();
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), want);
}

// 4 ---------------------------------------------------------------------

#[test]
fn a_second_run_into_a_folder_in_use_is_refused_naming_the_holder() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "slow.toml", SLOW);
    let out = dir.path().join("out");
    let mut child = sweep(&cfg, &out)
        .backend("reference")
        .chunk(2)
        .spawn_quiet();
    let t = Instant::now();
    while !out.join("progress.json").exists() {
        assert!(t.elapsed() < Duration::from_secs(60), "no progress");
        std::thread::sleep(Duration::from_millis(10));
    }
    for extra in [&["--resume"][..], &["--force"][..], &[][..]] {
        let o = chunked_sweep(&cfg, &out, "reference").args(extra).output();
        assert_eq!(o.status.code(), Some(3), "{extra:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("pid {}", child.id())),
            "{extra:?}: {}",
            stderr(&o)
        );
    }
    hexsweep("merge").arg(&out).fails(3);
    child.kill().unwrap();
    child.wait().unwrap();
    // the refused runs changed nothing: the first one's work resumes
    chunked_sweep(&cfg, &out, "reference").arg("--resume").run();
    let mut rd = csv::Reader::from_path(out.join("results.csv")).unwrap();
    let ids: Vec<usize> = rd
        .records()
        .map(|r| r.unwrap()[0].parse().unwrap())
        .collect();
    assert_eq!(ids, (0..24).collect::<Vec<_>>());
    assert!(!std::fs::read(out.join("results.csv")).unwrap().contains(&0));
    assert!(!out.join(".hexsweep.lock").exists());
}

// 5 ---------------------------------------------------------------------

#[test]
fn only_files_this_tool_wrote_are_deleted_or_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // the config lives in the output folder; a foreign manifest lists it
    let cfg = write(&out, "fast.toml", FAST);
    write(&out, "notes.txt", "mine");
    let foreign = "{\"files\": [\"fast.toml\", \"notes.txt\", \"results.csv\"]}";
    write(&out, "manifest.json", foreign);
    write(&out, "results.csv", "not hexsweep's");
    chunked_sweep(&cfg, &out, "cpu").arg("--force").fails(3);
    assert_eq!(
        std::fs::read_to_string(out.join("manifest.json")).unwrap(),
        foreign
    );
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv")).unwrap(),
        "not hexsweep's"
    );
    assert!(out.join("fast.toml").exists() && out.join("notes.txt").exists());

    // hexsweep's own manifest, edited to list the config and other files
    std::fs::remove_file(out.join("manifest.json")).unwrap();
    std::fs::remove_file(out.join("results.csv")).unwrap();
    chunked_sweep(&cfg, &out, "cpu").run();
    let mut m = manifest(&out);
    m["files"] = serde_json::json!(["results.csv", "fast.toml", "notes.txt", "eps_xH.png"]);
    std::fs::write(out.join("manifest.json"), m.to_string()).unwrap();
    chunked_sweep(&cfg, &out, "cpu").arg("--force").run();
    assert_eq!(
        std::fs::read_to_string(out.join("fast.toml")).unwrap(),
        FAST
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    let done = std::fs::read(out.join("results.csv")).unwrap();

    // a shard into a folder holding a finished unsharded run; then merge
    chunked_sweep(&cfg, &out, "cpu")
        .args(["--shard", "0/2"])
        .fails(3);
    assert!(!out.join("shard-0-of-2").exists());
    hexsweep("merge").arg(&out).fails(3);
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), done);
    assert_eq!(manifest(&out)["command"], "sweep");

    // --resume over a results.csv that no record or manifest accounts for
    let lone = dir.path().join("lone");
    std::fs::create_dir_all(&lone).unwrap();
    write(&lone, "results.csv", "precious");
    chunked_sweep(&cfg, &lone, "cpu").arg("--resume").fails(3);
    assert_eq!(
        std::fs::read_to_string(lone.join("results.csv")).unwrap(),
        "precious"
    );
    assert_eq!(names_in(&lone), vec!["results.csv"]);

    // simulate --trace does not replace a file without --force
    let trace = dir.path().join("trace.csv");
    std::fs::write(&trace, "precious").unwrap();
    let sim = write(
        dir.path(),
        "one.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n",
    );
    hexsweep("simulate")
        .arg(&sim)
        .arg("--trace")
        .arg(&trace)
        .fails(2);
    assert_eq!(std::fs::read_to_string(&trace).unwrap(), "precious");
    hexsweep("simulate")
        .arg(&sim)
        .arg("--trace")
        .arg(&trace)
        .arg("--force")
        .run();
    assert!(std::fs::read_to_string(&trace).unwrap().starts_with("t"));
}

// 6 ---------------------------------------------------------------------

#[test]
fn resume_on_another_engine_is_refused_unless_allowed_and_then_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("out");
    killed_at(&cfg, &out, "reference", "chunk-durable:2", &[]);
    let before = std::fs::read(out.join("results.csv.partial")).unwrap();
    let o = chunked_sweep(&cfg, &out, "cpu").arg("--resume").fails(3);
    assert!(
        stderr(&o).contains("started on reference"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(out.join("results.csv.partial")).unwrap(),
        before
    );
    assert!(!out.join("results.csv").exists());
    chunked_sweep(&cfg, &out, "cpu")
        .args(["--resume", "--allow-mixed"])
        .run();
    let m = manifest(&out);
    let seg = m["segments"].as_array().unwrap();
    assert_eq!(seg.len(), 2, "{seg:?}");
    assert_eq!(seg[0]["ids"], serde_json::json!([0, 4]));
    assert!(seg[0]["backend"].as_str().unwrap().starts_with("reference"));
    assert_eq!(seg[1]["ids"], serde_json::json!([4, 10]));
    assert!(seg[1]["backend"].as_str().unwrap().starts_with("cpu"));
    // the rows of the reference run are kept byte for byte
    let got = std::fs::read(out.join("results.csv")).unwrap();
    assert!(got.starts_with(&before));
}

// 7 ---------------------------------------------------------------------

#[test]
fn every_kill_window_resumes_without_recomputing_finished_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let want = reference_results(dir.path(), &cfg, "cpu");
    for point in [
        "before-rename",
        "after-rename",
        "before-manifest",
        "chunk-torn:3",
        "chunk-written:3",
    ] {
        let out = dir.path().join(point.replace(':', "-"));
        killed_at(&cfg, &out, "cpu", point, &[]);
        // not mistaken for a finished run, nor overwritten without a word
        let o = chunked_sweep(&cfg, &out, "cpu").output();
        assert_eq!(o.status.code(), Some(2), "{point}: {}", stderr(&o));
        assert!(stderr(&o).contains("--resume"), "{point}: {}", stderr(&o));
        chunked_sweep(&cfg, &out, "cpu").arg("--resume").run();
        assert_eq!(
            std::fs::read(out.join("results.csv")).unwrap(),
            want,
            "{point}"
        );
        let m = manifest(&out);
        let run_now = m["instance_steps_run"].as_u64().unwrap();
        let all = m["instance_steps"].as_u64().unwrap();
        if point.starts_with("chunk") {
            // chunks 0 and 1 were durable: only the rest ran again
            assert!(run_now > 0 && run_now < all, "{point}: {run_now} of {all}");
        } else {
            assert_eq!(run_now, 0, "{point}: nothing recomputed");
        }
        assert!(!out.join("progress.json").exists(), "{point}");
        assert!(!out.join("results.csv.partial").exists(), "{point}");
        assert!(out.join("eps_xH.png").exists(), "{point}: plots drawn");
    }
}

// 9 ---------------------------------------------------------------------

#[test]
fn sizes_no_machine_can_run_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write(dir.path(), "fast.toml", FAST);
    for set in ["sim.eval_cycles=922337203685477.6", "sim.dt=1e-300"] {
        let o = chunked_sweep(&cfg, &out, "cpu")
            .arg("--set")
            .arg(set)
            .arg("--yes")
            .output();
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("no machine can run"),
            "{set}: {}",
            stderr(&o)
        );
        assert!(!out.exists(), "{set}");
    }
    let one = write(dir.path(), "one.toml", "");
    let o = hexsweep("simulate")
        .arg(&one)
        .args(["--set", "sim.dt=1e-300"])
        .fails(2);
    assert!(o.stdout.is_empty());
}

// 10 --------------------------------------------------------------------

#[test]
fn a_large_points_csv_is_read_in_linear_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write(
        dir.path(),
        "base.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n",
    );
    let mut text = String::from("control.kp\n");
    let n = 200_000;
    for i in 0..n {
        text.push_str(&format!("{}\n", 1000.0 + i as f64 * 0.01));
    }
    let pts = write(dir.path(), "many.csv", &text);
    // a bad --map is found after the points are read and their axes built
    let t = Instant::now();
    let o = chunked_sweep(&cfg, &out, "cpu")
        .arg("--points")
        .arg(&pts)
        .args(["--map", "control.kq"])
        .output();
    let secs = t.elapsed().as_secs_f64();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("control.kq") && stderr(&o).contains("control.kp"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    assert!(secs < 60.0, "{n} points took {secs:.1} s to read");
}

// 11 --------------------------------------------------------------------

#[test]
fn hostile_chunk_and_thread_counts_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write(dir.path(), "fast.toml", FAST);
    killed_at(&cfg, &out, "cpu", "chunk-durable:1", &[]);
    let before = std::fs::read(out.join("results.csv.partial")).unwrap();
    sweep(&cfg, &out)
        .backend("cpu")
        .args(["--resume", "--chunk", "18446744073709551615"])
        .no_step_check()
        .fails(2);
    assert_eq!(
        std::fs::read(out.join("results.csv.partial")).unwrap(),
        before
    );
    let t = Instant::now();
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .args(["--resume", "--threads", "100000"])
        .no_step_check()
        .fails(2);
    assert!(
        stderr(&o).contains("--threads") && stderr(&o).contains("cores"),
        "{}",
        stderr(&o)
    );
    assert!(t.elapsed() < Duration::from_secs(20));
    assert_eq!(
        std::fs::read(out.join("results.csv.partial")).unwrap(),
        before
    );
    // and a sane run still resumes
    hexsweep("sweep")
        .arg(&cfg)
        .arg("-o")
        .arg(&out)
        .backend("cpu")
        .args(["--resume", "-j", "2", "-q"])
        .no_step_check()
        .run();
    let _ = PathBuf::new();
}

// 8 ---------------------------------------------------------------------

#[test]
fn a_sweep_is_held_a_chunk_at_a_time_and_refused_only_when_that_cannot_fit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // 25 million instances: once a 10 GB expansion, now a chunk at a time
    let cfg = write(
        dir.path(),
        "big.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep.axes]\n\"control.kp\" = { start = 1000, stop = 3000, steps = 5000 }\n\"control.kd\" = { start = 10, stop = 90, steps = 5000 }\n",
    );
    // under 1 GB it is accepted: every instance checked, then the estimate
    // (memory in MB) and the confirmation, which a run without a terminal
    // needs --yes for
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .no_step_check()
        .env("HEXSWEEP_MEMORY_LIMIT", "1000000000")
        .output();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("pass --yes"), "{e}");
    let mb = memory_mb(&e).unwrap_or_else(|| panic!("no memory estimate in {e}"));
    assert!(mb < 500.0, "{mb} MB for a run held a chunk at a time: {e}");
    assert!(!out.exists());
    // under 100 MB the plots' rows alone do not fit: refused at once,
    // before any instance is made, naming the need and what is available
    let t = Instant::now();
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .arg("--yes")
        .no_step_check()
        .env("HEXSWEEP_MEMORY_LIMIT", "100000000")
        .output();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("25000000 instances")
            && e.contains("MB of memory")
            && e.contains("100 MB available"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    assert!(!out.exists());
    // a Latin hypercube holds its strata (4 bytes per axis per instance):
    // 50 million over two axes is 400 MB, refused under 500 MB with the reason
    let lhs = write(
        dir.path(),
        "lhs.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep]\nmode = \"lhs\"\nsamples = 50000000\n[sweep.axes]\n\"control.kp\" = { start = 1000, stop = 3000 }\n\"control.kd\" = { start = 10, stop = 90 }\n",
    );
    let o = sweep(&lhs, &out)
        .backend("cpu")
        .arg("--yes")
        .no_step_check()
        .env("HEXSWEEP_MEMORY_LIMIT", "500000000")
        .output();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("50000000 instances") && e.contains("permutations"),
        "{e}"
    );
    assert!(!out.exists());
    // a shard draws no plots: its check does not count their rows (a
    // 300,000-value axis whose plots would hold 200 MB runs as a shard under
    // 150 MB; unsharded it is refused, with the advice to shard it)
    let long = write(
        dir.path(),
        "long.toml",
        "[sim]\ndt = 1e-3\nwarmup_cycles = 0.0\neval_cycles = 0.01\n[sweep.axes]\n\"control.kp\" = { start = 1000, stop = 3000, steps = 300000 }\n",
    );
    let big_chunks = |extra: &[&str]| {
        sweep(&long, &out)
            .backend("cpu")
            .chunk(4096)
            .args(extra)
            .no_step_check()
            .env("HEXSWEEP_MEMORY_LIMIT", "150000000")
    };
    let o = big_chunks(&[]).fails(2);
    assert!(
        stderr(&o).contains("--shard K/N draws none"),
        "{}",
        stderr(&o)
    );
    big_chunks(&["--shard", "0/2"]).run();
    assert_eq!(manifest(&out.join("shard-0-of-2"))["instances"], 150_000);
    std::fs::remove_dir_all(&out).unwrap();
    // a small sweep states its estimate
    let fast = write(dir.path(), "fast.toml", FAST);
    let o = chunked_sweep(&fast, &out, "cpu").run();
    assert!(stderr(&o).contains("of memory"), "{}", stderr(&o));
}

/// The first "about X MB of memory" (or kB, GB) of `text`, in MB.
fn memory_mb(text: &str) -> Option<f64> {
    text.split("about ").find_map(|t| {
        let (num, rest) = t.split_once(' ')?;
        let scale = [
            ("kB of memory", 1e-3),
            ("MB of memory", 1.0),
            ("GB of memory", 1e3),
        ]
        .iter()
        .find(|(u, _)| rest.starts_with(u))?
        .1;
        num.parse::<f64>().ok().map(|v| v * scale)
    })
}
