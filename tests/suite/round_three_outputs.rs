//! "Nothing lost, round three" (issue 28), other runs' files and the
//! outputs' messages, through the real binary: tune's rounds (item 7),
//! figures' ownership (8, 26), plot into another run's folder (9), a failed
//! plot's count (10), animate of a folder in use (21), a trace into a
//! missing folder (25).

use crate::common;

use std::path::Path;

use common::{
    code, hexsweep, manifest_of as manifest, names_in, path_str as s, stderr_of as stderr, sweep,
    write_file, TestCommand,
};

fn strings(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

const SHORT: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n";

/// A config of SHORT runs over these Kf_low values.
fn config(dir: &Path, name: &str, kf: &str) -> String {
    s(&write_file(
        dir,
        name,
        &format!("{SHORT}[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = {kf}\n"),
    ))
}

/// `tune CFG --backend cpu --refine N --out OUT`.
fn tune(cfg: &str, out: &Path, refine: &str) -> TestCommand {
    hexsweep("tune")
        .arg(cfg)
        .backend("cpu")
        .args(["--refine", refine])
        .out(out)
}

/// Item 7: a tune of 3 rounds, then `--refine 1 --force` with another
/// config, leaves no `round-3` of the old one; a round no record accounts
/// for is refused (exit 3) before anything runs, and without --force a
/// later round is refused (exit 2).
#[test]
fn tune_force_removes_the_earlier_tunes_later_rounds_and_only_those() {
    let tmp = tempfile::tempdir().unwrap();
    let a = config(tmp.path(), "a.toml", "[0.5, 0.7, 0.9]");
    let b = config(tmp.path(), "b.toml", "[0.4, 0.6, 0.8]");
    let d = tmp.path().join("d");
    tune(&a, &d, "2").run();
    assert!(d.join("round-2/results.csv").exists() && d.join("round-3/results.csv").exists());
    // without --force: refused (the first round holds results)
    assert_eq!(code(&tune(&b, &d, "1").output()), Some(2));
    tune(&b, &d, "1").arg("--force").run();
    assert!(!d.join("round-3").exists(), "{:?}", names_in(&d));
    assert!(d.join("round-2/manifest.json").exists());
    assert_eq!(manifest(&d)["config_file"], b.as_str());
    let o = hexsweep("plot").arg(d.join("round-3")).output();
    assert!(!o.status.success());
    // a folder by a round's name that no record accounts for
    let theirs = d.join("round-4");
    std::fs::create_dir(&theirs).unwrap();
    std::fs::write(theirs.join("notes.txt"), "mine").unwrap();
    let before = std::fs::read(d.join("results.csv")).unwrap();
    let o = tune(&a, &d, "0").arg("--force").fails(3);
    assert!(stderr(&o).contains("round-4"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("results.csv")).unwrap(), before);
    assert_eq!(
        std::fs::read_to_string(theirs.join("notes.txt")).unwrap(),
        "mine"
    );
    // a recorded round that holds a user's file: refused, nothing removed
    std::fs::remove_dir_all(&theirs).unwrap();
    std::fs::write(d.join("round-2/notes.txt"), "mine").unwrap();
    let o = tune(&a, &d, "0").arg("--force").fails(3);
    assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("results.csv")).unwrap(), before);
    assert!(d.join("round-2/manifest.json").exists());
    std::fs::remove_file(d.join("round-2/notes.txt")).unwrap();
    tune(&a, &d, "0").arg("--force").run();
    assert!(!d.join("round-2").exists(), "{:?}", names_in(&d));
    // a fresh first round beside an earlier tune's later round: no --force
    let e = tmp.path().join("e");
    std::fs::create_dir_all(e.join("round-2")).unwrap();
    let o = tune(&a, &e, "0").fails(2);
    assert!(stderr(&o).contains("round-2"), "{}", stderr(&o));
}

const FIG_SETS: [&str; 10] = [
    "--kf-steps",
    "2",
    "--sweep-dt",
    "1e-4",
    "--set",
    "sim.dt=1e-4",
    "--set",
    "sim.warmup_cycles=0.2",
    "--set",
    "sim.eval_cycles=0.2",
];

/// `figures --out OUT --backend cpu`, small and short.
fn figures(out: &Path) -> TestCommand {
    hexsweep("figures").out(out).backend("cpu").args(FIG_SETS)
}

/// Item 8: `figures --force` replaces only what the record of an earlier
/// `figures` run accounts for; a user's file by an output name, or a
/// link, is refused (exit 2) before anything is written.
#[test]
fn figures_force_replaces_only_what_its_record_accounts_for() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, link) in [
        ("fig03.png", false),
        ("fig07-10.csv", false),
        ("fig05.svg", true),
    ] {
        let d = tmp.path().join(format!("user-{name}"));
        std::fs::create_dir(&d).unwrap();
        if link {
            std::os::unix::fs::symlink(tmp.path().join("elsewhere"), d.join(name)).unwrap();
        } else {
            std::fs::write(d.join(name), "mine").unwrap();
        }
        for force in [true, false] {
            let o = figures(&d)
                .args(if force { &["--force"][..] } else { &[] })
                .output();
            assert_eq!(code(&o), Some(2), "{name} {force}: {}", stderr(&o));
            assert!(stderr(&o).contains(name), "{}", stderr(&o));
            assert_eq!(names_in(&d), [name], "nothing written beside {name}");
        }
        if !link {
            assert_eq!(std::fs::read_to_string(d.join(name)).unwrap(), "mine");
        }
    }
    // its own figures: a record of them, replaced with --force
    let d = tmp.path().join("figs");
    figures(&d).run();
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join(".hexsweep-figures.json")).unwrap())
            .unwrap();
    let names = strings(&record["names"]);
    assert!(names.contains(&"fig03.png".to_string()) && names.contains(&"fig07-10.csv".into()));
    assert_eq!(code(&figures(&d).output()), Some(2));
    figures(&d).arg("--force").run();
    // a user's file among them is still refused
    std::fs::write(d.join("fig01-model.png"), "mine").unwrap();
    let mut rec = record.clone();
    rec["names"] = serde_json::json!(names
        .iter()
        .filter(|n| !n.starts_with("fig01"))
        .collect::<Vec<_>>());
    std::fs::write(d.join(".hexsweep-figures.json"), rec.to_string()).unwrap();
    let before = std::fs::read(d.join("fig03.png")).unwrap();
    figures(&d).arg("--force").fails(2);
    assert_eq!(std::fs::read(d.join("fig03.png")).unwrap(), before);
}

/// Item 26: `figures --config configs/fig7-10.toml` takes its settings
/// and says its `[sweep]` is not used (nothing about `--points`).
#[test]
fn figures_takes_a_configs_settings_and_says_its_sweep_is_not_used() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("figs");
    let o = hexsweep("figures")
        .out(&d)
        .args(["--config", "configs/fig7-10.toml"])
        .backend("cpu")
        .args(FIG_SETS)
        .run();
    let err = stderr(&o);
    assert!(
        err.contains("[sweep] of configs/fig7-10.toml is not used"),
        "{err}"
    );
    assert!(!err.contains("--points"), "{err}");
    assert!(d.join("fig07-10.csv").exists());
}

/// Item 9: `plot A --out B`, B another run's folder, is refused (exit 3),
/// `--force` or not, and B is left as it was.
#[test]
fn plot_into_another_runs_folder_is_refused_force_or_not() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    sweep(config(tmp.path(), "a.toml", "[0.5, 0.9]"), &a)
        .backend("cpu")
        .no_step_check()
        .run();
    sweep(config(tmp.path(), "b.toml", "[0.4, 0.6, 0.8]"), &b)
        .backend("cpu")
        .no_step_check()
        .run();
    let before: Vec<(String, Vec<u8>)> = names_in(&b)
        .into_iter()
        .map(|n| (n.clone(), std::fs::read(b.join(&n)).unwrap()))
        .collect();
    for extra in [&["--force"][..], &[]] {
        let o = hexsweep("plot").arg(&a).out(&b).args(extra).fails(3);
        assert!(
            stderr(&o).contains("another run's results"),
            "{}",
            stderr(&o)
        );
    }
    let after: Vec<(String, Vec<u8>)> = names_in(&b)
        .into_iter()
        .map(|n| (n.clone(), std::fs::read(b.join(&n)).unwrap()))
        .collect();
    assert_eq!(before, after);
    // into a folder of its own, and into itself, it draws
    hexsweep("plot").arg(&a).out(tmp.path().join("p")).run();
    hexsweep("plot").arg(&a).out(&a).arg("--force").run();
}

/// Item 10: a failed plot counts only the figures this process drew: a
/// stale `eps_xH.png` is not listed as the run's, is in `missing_plots`,
/// and is named in a note.
#[test]
fn a_failed_plot_counts_only_the_figures_it_drew() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    std::fs::create_dir(&d).unwrap();
    // T_L.png cannot be written (a folder): the drawing stops there
    std::fs::create_dir(d.join("T_L.png")).unwrap();
    std::fs::write(d.join("eps_xH.png"), "old").unwrap();
    let o = sweep(config(tmp.path(), "c.toml", "[0.5, 0.9]"), &d)
        .backend("cpu")
        .no_step_check()
        .run();
    let m = manifest(&d);
    let files = strings(&m["files"]);
    let missing = strings(&m["missing_plots"]);
    assert!(files.contains(&"E_av.png".to_string()), "{files:?}");
    assert!(!files.contains(&"eps_xH.png".to_string()), "{files:?}");
    for f in ["T_L.png", "eps_xH.png", "eps_xH.svg"] {
        assert!(missing.contains(&f.to_string()), "{f}: {missing:?}");
    }
    let notes = strings(&m["notes"]).join("\n");
    assert!(notes.contains("stale plots: eps_xH.png"), "{notes}");
    assert!(
        stderr(&o).contains("stale plots: eps_xH.png"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(d.join("eps_xH.png")).unwrap(),
        "old"
    );
}

/// Item 21: `animate DIR --id N` of a folder a run holds says it is in use
/// by that run (its pid), as `plot` does, and does not advise --resume.
#[test]
fn animate_of_a_folder_in_use_names_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    sweep(config(tmp.path(), "c.toml", "[0.5, 0.9]"), &d)
        .backend("cpu")
        .no_step_check()
        .run();
    // as a run in progress leaves it: no manifest yet, the lock held
    std::fs::rename(d.join("manifest.json"), tmp.path().join("m.json")).unwrap();
    let _lock = hexsweep::store::lock::lock_dir(&d).unwrap();
    let o = hexsweep("animate").arg(&d).args(["--id", "0"]).fails(3);
    let err = stderr(&o);
    let pid = format!(
        "in use by another hexsweep run (pid {})",
        std::process::id()
    );
    assert!(err.contains(&pid), "{err}");
    assert!(!err.contains("--resume"), "{err}");
    assert!(!d.join("animate-0.gif").exists());
}

/// Item 25: `simulate --trace /missing/x.csv` is bad input (exit 2) naming
/// the path given and the missing folder, never a temporary file, and
/// before anything is simulated.
#[test]
fn a_trace_into_a_missing_folder_is_bad_input_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = s(&write_file(tmp.path(), "c.toml", SHORT));
    let missing = tmp.path().join("missing-dir");
    let trace = missing.join("x.csv");
    let o = hexsweep("simulate")
        .arg(&cfg)
        .arg("--trace")
        .arg(&trace)
        .fails(2);
    let err = stderr(&o);
    assert!(err.contains(&s(&trace)), "{err}");
    assert!(
        err.contains(&format!("its folder {} does not exist", s(&missing))),
        "{err}"
    );
    // never the temporary name beside it (.x.csv.<pid>.<random>.tmp)
    assert!(!err.contains(".x.csv."), "{err}");
    assert!(!missing.exists());
}
