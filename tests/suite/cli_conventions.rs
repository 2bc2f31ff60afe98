//! The command line's conventions (issue 12): exit codes in --help, errors
//! that blame the right source and stay on one line, did-you-mean and
//! nearest values for plots, --json summaries, tune's edge warning and
//! --refine.

use crate::common;

use std::path::Path;

use common::{hexsweep, stderr_of as stderr};

const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n";

fn write(dir: &Path, name: &str, text: &str) -> String {
    common::write_file(dir, name, text).display().to_string()
}

#[test]
fn help_states_the_exit_codes() {
    let o = hexsweep("--help").run();
    let h = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "0 ok",
        "1 runtime failure",
        "2 bad input",
        "3 integrity refusal",
        "130 interrupted",
    ] {
        assert!(h.contains(needle), "{needle}: {h}");
    }
}

#[test]
fn errors_blame_their_source_and_stay_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "c.toml", FAST);
    // a --set that makes a valid file wrong blames --set
    let o = hexsweep("simulate")
        .arg(&cfg)
        .set("control.kp", "-1")
        .fails(2);
    assert!(
        stderr(&o).starts_with("error: --set: control.kp = -1"),
        "{}",
        stderr(&o)
    );
    // a value with a newline: one line
    let o = hexsweep("simulate")
        .arg(&cfg)
        .set("control.kp", "1\n2")
        .fails(2);
    assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("1\\n2"), "{}", stderr(&o));
    // the TOML duplicate-key error names the key
    let dup = write(dir.path(), "dup.toml", "[control]\nkp = 1\nkp = 2\n");
    let o = hexsweep("simulate").arg(&dup).fails(2);
    assert!(
        stderr(&o).contains("dup.toml:3") && stderr(&o).contains("`control.kp`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn plot_suggests_keys_and_the_nearest_grid_values() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "g.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kp\" = [1000, 2000]\n\"control.kf_low\" = [0.3, 0.6, 0.9]\n"),
    );
    let out = dir.path().join("out");
    let o = hexsweep("sweep")
        .arg(&cfg)
        .arg("-o")
        .arg(&out)
        .backend("cpu")
        .arg("--json")
        .no_step_check()
        .run();
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["instances"], 6);
    assert!(summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "results.csv"));
    let before = std::fs::read(out.join("results.csv")).unwrap();
    let o = hexsweep("plot")
        .arg(&out)
        .args(["--map", "control.kpp"])
        .fails(2);
    assert!(
        stderr(&o).contains("did you mean `control.kp`"),
        "{}",
        stderr(&o)
    );
    let o = hexsweep("plot")
        .arg(&out)
        .args(["--map", "control.kp", "--fix", "control.kf_low=0.5"])
        .fails(2);
    assert!(
        stderr(&o).contains("nearest: 0.3 and 0.6"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), before);
}

#[test]
fn tune_speaks_json_warns_on_the_edge_and_refines() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "t.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kf_low\" = [0.5, 0.7, 0.9]\n\"control.kp\" = [1500, 2000, 2500]\n"),
    );
    let o = hexsweep("tune")
        .arg(&cfg)
        .backend("cpu")
        .args(["--json", "--refine", "1", "--top", "3"])
        .run();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rounds = v["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2);
    assert_eq!(rounds[0]["instances"], 9);
    assert_eq!(rounds[0]["ranking"].as_array().unwrap().len(), 3);
    assert!(v["best"]["J"].as_f64().unwrap() > 0.0);
    assert!(
        v["best"]["J"].as_f64().unwrap() <= rounds[0]["ranking"][0]["J"].as_f64().unwrap() + 1e-12
    );
    // the best gains of this grid are its largest: on the edge, said so
    assert_eq!(
        rounds[0]["best_on_edge"],
        serde_json::json!(["control.kf_low", "control.kp"])
    );
    assert!(
        stderr(&o).contains("edge of the grid: control.kp = 2500"),
        "{}",
        stderr(&o)
    );
    // the second round is finer around the best point
    let kps: Vec<f64> = rounds[1]["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["point"]["control.kp"].as_f64().unwrap())
        .collect();
    assert!(kps.contains(&2250.0), "{kps:?}");
}

#[test]
fn simulate_json_includes_the_stopping_time() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "c.toml", FAST);
    let o = hexsweep("simulate")
        .arg(&cfg)
        .arg("--json")
        .set("control.kf_low", "0.0")
        .run();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Kf_low = 0: a knee goes through the ground
    assert_eq!(v["status"], "fallen");
    assert!(v["E_av"].is_null());
    let t = v["stopped_at"].as_f64().unwrap();
    assert!(t > 0.0 && t < 1.0, "{v}");
}
