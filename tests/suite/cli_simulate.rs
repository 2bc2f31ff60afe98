//! `hexsweep simulate` through the real binary.

use crate::common::{self, hexsweep, TestCommand};

/// `simulate CONFIG`, coarse and short.
fn fast(config: &str) -> TestCommand {
    hexsweep("simulate")
        .arg(config)
        .set("sim.dt", "1e-4")
        .set("sim.warmup_cycles", "0.5")
        .set("sim.eval_cycles", "0.5")
}

#[test]
fn json_has_exactly_the_eight_indices_status_stop_and_step() {
    let out = fast("configs/paper.toml").arg("--json").run();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let obj = v.as_object().unwrap();
    let keys: Vec<&str> = obj.keys().map(|k| k.as_str()).collect();
    // then the result's other fields (the stopping time: null when ok)
    assert_eq!(
        keys,
        [
            "E_av",
            "T_L",
            "F_L",
            "tau_p",
            "eps_xH",
            "eps_yH",
            "eps_xF",
            "eps_yF",
            "status",
            "stopped_at",
            "min_clearance",
            "dt"
        ]
    );
    assert!(keys[9..]
        .iter()
        .all(|k| obj[*k].is_null() || obj[*k].is_number()));
    assert_eq!(obj["status"], "ok");
    assert!(obj["stopped_at"].is_null());
    let clear = obj["min_clearance"].as_f64().unwrap();
    assert!(clear > 0.2 && clear < 0.9, "min_clearance {clear}");
    for k in &keys[..8] {
        let x = obj[*k].as_f64().unwrap();
        assert!(x.is_finite() && x > 0.0, "{k} = {x}");
    }
}

#[test]
fn set_overrides_change_the_result_and_fallen_gives_nulls() {
    let out = fast("configs/paper.toml")
        .arg("--json")
        .set("control.kf_low", "0.0")
        .run();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Kf_low = 0: the robot sinks until a knee goes through the ground
    assert_eq!(v["status"], "fallen");
    assert!(v["E_av"].is_null() && v["eps_yF"].is_null());
    let t = v["stopped_at"].as_f64().unwrap();
    assert!(t > 0.0 && t < 1.0, "stopped at {t}");
    assert!(v["min_clearance"].as_f64().unwrap() < 0.0);
}

#[test]
fn table_output_names_every_index() {
    let out = fast("configs/paper-scheduled.toml").run();
    let text = String::from_utf8(out.stdout).unwrap();
    for k in [
        "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF", "status",
    ] {
        assert!(text.contains(k), "{k} missing from\n{text}");
    }
    assert!(text.contains("ok"));
}

#[test]
fn trace_writes_a_csv_every_n_steps() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    fast("configs/paper.toml")
        .arg("--trace")
        .arg(&trace)
        .args(["--every", "50"])
        .run();
    let mut rd = csv::Reader::from_path(&trace).unwrap();
    let header = rd.headers().unwrap().clone();
    assert_eq!(&header[0], "t");
    assert_eq!(header.len(), 1 + 6 * 19);
    for col in [
        "xHd_0",
        "yH_5",
        "xF_2",
        "tauC1_0",
        "taum2_3",
        "Fy_4",
        "contact_1",
    ] {
        assert!(header.iter().any(|h| h == col), "{col}");
    }
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    // 1 cycle at dt = 1e-4: 10000 steps, every 50th
    assert_eq!(rows.len(), 200);
    let t1: f64 = rows[1][0].parse().unwrap();
    assert!((t1 - 50.0 * 1e-4).abs() < 1e-12);
    // some foot is in contact at some time, some is not
    let contact_cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("contact_"))
        .map(|(i, _)| i)
        .collect();
    let flags: Vec<&str> = rows
        .iter()
        .flat_map(|r| contact_cols.iter().map(|&c| &r[c]))
        .collect();
    assert!(flags.contains(&"1") && flags.contains(&"0"));
}

/// Runs a bad input, expecting exit status 2, a one-line error naming
/// `needles`, and no trace written.
fn assert_rejected(config_text: &str, sets: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::write_file(dir.path(), "bad.toml", config_text);
    let trace = dir.path().join("t.csv");
    let out = sets
        .iter()
        .fold(
            hexsweep("simulate").arg(&cfg).arg("--trace").arg(&trace),
            |c, s| c.args(["--set", s]),
        )
        .output();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(
        err.trim().lines().count(),
        1,
        "one-line error expected: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "error should mention {n:?}: {err}");
    }
    assert!(out.stdout.is_empty(), "nothing simulated");
    assert!(
        std::fs::read_dir(dir.path()).unwrap().count() == 1,
        "no output left behind"
    );
}

#[test]
fn unknown_key_is_rejected_with_a_suggestion() {
    assert_rejected(
        "[control]\nkf_lwo = 0.4\n",
        &[],
        &["bad.toml", "control.kf_lwo", "0.4", "control.kf_low"],
    );
    assert_rejected(
        "",
        &["control.kpp=10"],
        &["--set", "control.kpp", "control.kp"],
    );
    assert_rejected(
        "[nonsense]\nx = 1\n",
        &[],
        &["bad.toml", "nonsense.x", "unknown key"],
    );
}

#[test]
fn wrong_types_are_rejected() {
    assert_rejected(
        "[robot]\nm1 = \"heavy\"\n",
        &[],
        &["bad.toml", "robot.m1", "heavy", "number"],
    );
    assert_rejected(
        "[gait]\nprofile = \"square\"\n",
        &[],
        &["bad.toml", "gait.profile", "square"],
    );
    assert_rejected("", &["control.kp=fast"], &["--set", "control.kp", "fast"]);
    assert_rejected("[robot\nm1 = 1\n", &[], &["bad.toml", "invalid TOML"]);
}

#[test]
fn non_finite_and_impossible_values_are_rejected() {
    assert_rejected(
        "[robot]\nm1 = nan\n",
        &[],
        &["bad.toml", "robot.m1", "NaN", "finite"],
    );
    assert_rejected("", &["control.kp=inf"], &["control.kp", "inf", "finite"]);
    assert_rejected(
        "[robot]\nbody_mass = -88.0\n",
        &[],
        &["bad.toml", "robot.body_mass", "-88"],
    );
    assert_rejected("[sim]\ndt = 0.0\n", &[], &["bad.toml", "sim.dt", "0"]);
    assert_rejected("[sim]\ndt = -1e-4\n", &[], &["sim.dt", "-0.0001"]);
    assert_rejected(
        "[gait]\nduty_factor = 1.0\n",
        &[],
        &["bad.toml", "gait.duty_factor", "1", "(0, 1)"],
    );
    assert_rejected("", &["gait.duty_factor=0"], &["gait.duty_factor", "(0, 1)"]);
}

#[test]
fn a_trajectory_out_of_reach_is_rejected() {
    assert_rejected(
        "[gait]\nbody_height = 1.05\n",
        &[],
        &["bad.toml", "body_height=1.05", "out of the leg's reach"],
    );
    assert_rejected("", &["gait.step_length=2.5"], &["step_length=2.5", "reach"]);
}

#[test]
fn a_step_beyond_the_stability_limit_is_warned_about_before_running() {
    let out = hexsweep("simulate")
        .args(["configs/paper.toml", "--json"])
        .set("sim.dt", "5e-3")
        .run();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: sim.dt = 0.005") && err.contains("stability limit"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // the explosion throws a hip below the ground a step before anything
    // overflows: fallen (first event wins), or diverged (with event
    // location the robot still walks at 4e-3 s, docs/MODEL.md §11)
    assert!(v["status"] == "fallen" || v["status"] == "diverged", "{v}");
    assert!(v["E_av"].is_null());
    let quiet = hexsweep("simulate")
        .args(["configs/paper.toml", "--json"])
        .set("sim.dt", "1e-4")
        .set("sim.warmup_cycles", "0")
        .output();
    assert!(!String::from_utf8_lossy(&quiet.stderr).contains("warning"));
}
