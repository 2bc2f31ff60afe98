//! The `sweep`, `tune` and `figures` commands, through the real binary, on
//! tiny sweeps with the reference backend at dt = 1e-4.

use std::path::{Path, PathBuf};

use crate::common::{hexsweep, manifest_of as manifest, sweep, write_file as write};

/// Global settings of every test config: coarse and short.
const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n";

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

fn is_png(path: &Path) -> bool {
    let b = std::fs::read(path).unwrap_or_default();
    b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n")
}

const INDICES: [&str; hexsweep::model::indices::N_INDICES] = [
    "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF",
];

/// 6 instances: profile (2) x kf_low (3), kf_low = 0 collapses.
fn tiny_config(dir: &Path) -> PathBuf {
    write(
        dir,
        "tiny.toml",
        &format!(
            "{FAST}[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n\"control.kf_low\" = {{ start = 0.0, stop = 0.9, steps = 3 }}\n"
        ),
    )
}

#[test]
fn tiny_sweep_writes_results_manifest_and_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path());
    let out = tmp.path().join("out");
    let o = sweep(&cfg, &out)
        .backend("reference")
        .args(["--pareto", "eps_xH,E_av"])
        .run();
    let (h, rows) = read_csv(&out.join("results.csv"));
    let mut want = vec!["id", "gait.profile", "control.kf_low"];
    want.extend(INDICES);
    want.push("status");
    want.push("stopped_at");
    want.push("min_clearance");
    assert_eq!(h, want);
    assert_eq!(rows.len(), 6);
    // a stopped row has empty indices and the time it stopped; every row
    // its min_clearance, negative exactly when fallen
    for r in &rows {
        let stopped = r[11] != "ok";
        assert_eq!(r[3..11].iter().all(|c| c.is_empty()), stopped, "{r:?}");
        assert_eq!(!r[12].is_empty(), stopped, "{r:?}");
        let clear: f64 = r[13].parse().unwrap();
        assert_eq!(clear < 0.0, r[11] == "fallen", "{r:?}");
    }
    // grid order: first axis slowest
    let order: Vec<(String, String)> = rows.iter().map(|r| (r[1].clone(), r[2].clone())).collect();
    let expect: Vec<(String, String)> = [
        ("cycloid", "0"),
        ("cycloid", "0.45"),
        ("cycloid", "0.9"),
        ("sinusoid", "0"),
        ("sinusoid", "0.45"),
        ("sinusoid", "0.9"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(order, expect);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i.to_string());
        let status = &r[11];
        if status == "diverged" || status == "fallen" {
            assert!(r[3..11].iter().all(|v| v.is_empty()), "{r:?}");
        } else {
            assert_eq!(status, "ok");
            for v in &r[3..11] {
                let x: f64 = v.parse().unwrap();
                assert!(x.is_finite() && x >= 0.0, "{r:?}");
            }
        }
    }
    // Kf_low = 0 collapses the robot: fallen (a knee through the ground),
    // never zero
    assert_eq!(rows[0][11], "fallen");
    assert_eq!(rows[2][11], "ok");

    let m = manifest(&out);
    for key in [
        "config",
        "sweep",
        "backend",
        "hexsweep_version",
        "start",
        "end",
        "instances",
        "instance_steps",
        "wall_s",
        "instance_steps_per_s",
    ] {
        assert!(m.get(key).is_some(), "manifest lacks {key}: {m}");
    }
    assert_eq!(m["instances"], 6);
    assert_eq!(m["instance_steps"], 6 * 10_000);
    assert_eq!(m["config"]["sim.dt"], 1e-4);
    assert_eq!(m["config"]["control.kp"], 2000.0);
    assert!(m["backend"].as_str().unwrap().contains("reference"));
    assert!(m["start"].as_str().unwrap().ends_with('Z'));
    assert!(m["sweep"]["axes"]["control.kf_low"]["steps"] == 3);
    assert_eq!(m["dt"], 1e-4);
    assert_eq!(
        m["fallen"],
        rows.iter().filter(|r| r[11] == "fallen").count()
    );
    // the step check: every instance sampled (fewer than 32), rerun at dt/2
    // and dt/4, its verdict on stderr and in the manifest
    let sc = &m["step_check"];
    assert_eq!(sc["dt"], 1e-4);
    assert_eq!(sc["dts"], serde_json::json!([1e-4, 5e-5, 2.5e-5]));
    assert_eq!(sc["ids"], serde_json::json!([0, 1, 2, 3, 4, 5]));
    assert_eq!(sc["indices"].as_array().unwrap().len(), 8);
    for ix in sc["indices"].as_array().unwrap() {
        assert_eq!(ix["estimates"].as_array().unwrap().len(), 6);
        assert!(ix.get("median").is_some() && ix.get("max").is_some());
    }
    assert!(sc["status_changes"].is_u64());
    assert!(sc["non_convergent"].is_array());
    assert!(sc["converged"].is_boolean());
    assert!(sc["verdict"].as_str().unwrap().starts_with("step check"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("step check at dt = 0.0001 s (6 sampled"),
        "{err}"
    );

    for name in INDICES {
        assert!(is_png(&out.join(format!("{name}.png"))), "{name}.png");
        assert_valid_svg(&out.join(format!("{name}.svg")), "Kf_low");
    }
    assert_valid_svg(&out.join("pareto.svg"), "Pareto");
    assert!(is_png(&out.join("pareto.png")));
    let (ph, prows) = read_csv(&out.join("pareto.csv"));
    assert_eq!(ph, h);
    assert!(!prows.is_empty() && prows.len() <= 4);
    assert!(prows.iter().all(|r| r[11] == "ok"));
    // no temporary files left
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!n.ends_with(".part") && !n.ends_with(".tmp"), "{n}");
    }

    // the plots can be re-drawn from results.csv and the manifest alone
    std::fs::remove_file(out.join("E_av.png")).unwrap();
    hexsweep("plot").arg(&out).run();
    assert!(is_png(&out.join("E_av.png")));
    // ... or into another folder, leaving the run's own as they are
    let before = std::fs::read(out.join("E_av.png")).unwrap();
    let other = tmp.path().join("other");
    hexsweep("plot").arg(&out).out(&other).run();
    assert!(is_png(&other.join("E_av.png")));
    assert_valid_svg(&other.join("E_av.svg"), "Kf_low");
    assert!(!other.join("results.csv").exists());
    assert_eq!(std::fs::read(out.join("E_av.png")).unwrap(), before);
    let again = hexsweep("plot").arg(&out).out(&other).output();
    assert_eq!(
        again.status.code(),
        Some(2),
        "plots in OTHER are not replaced without --force"
    );
    hexsweep("plot").arg(&out).out(&other).arg("--force").run();
    let bad = hexsweep("plot")
        .arg(&out)
        .args(["--map", "control.kq"])
        .output();
    assert_eq!(bad.status.code(), Some(2));

    // an existing results directory is refused without --force (exit 2)...
    let again = sweep(&cfg, &out).backend("reference").output();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    // ...and replaced with it; pareto outputs of the old run go away
    sweep(&cfg, &out)
        .backend("reference")
        .arg("--force")
        .set("control.kf_high", "0.8")
        .run();
    assert!(!out.join("pareto.csv").exists());
    let m = manifest(&out);
    assert_eq!(m["config"]["control.kf_high"], 0.8);
}

#[test]
fn points_csv_runs_exactly_its_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "base.toml", FAST);
    let pts = write(
        tmp.path(),
        "pts.csv",
        "control.kf_low,control.kp\n0.9,2000\n0.4,3000\n",
    );
    let out = tmp.path().join("o");
    hexsweep("sweep")
        .arg(&cfg)
        .arg("--points")
        .arg(&pts)
        .out(&out)
        .backend("reference")
        .run();
    let (h, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(&h[..3], &["id", "control.kf_low", "control.kp"]);
    assert_eq!(rows.len(), 2);
    assert_eq!((rows[1][1].as_str(), rows[1][2].as_str()), ("0.4", "3000"));
    assert!(rows.iter().all(|r| r[11] == "ok"));
}

#[test]
fn bad_input_exits_2_and_leaves_no_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let base = write(tmp.path(), "base.toml", FAST);
    let cases: Vec<(String, Vec<String>, Vec<&str>)> = vec![
        (
            format!("{FAST}[sweep.axes]\n\"control.kf_lwo\" = [0.1]\n"),
            vec![],
            vec!["control.kf_lwo", "did you mean `control.kf_low`"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"sim.dt\" = [1e-4]\n"),
            vec![],
            vec!["sim.dt", "global"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"control.kp\" = {{ start = 1, stop = 2, steps = 0 }}\n"),
            vec![],
            vec!["steps"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"control.kp\" = {{ start = 0, stop = 2, steps = 3, scale = \"log\" }}\n"),
            vec![],
            vec!["log"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"control.kp\" = []\n"),
            vec![],
            vec!["control.kp"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"robot.m1\" = [1.0, -2.0]\n"),
            vec![],
            vec!["robot.m1 (instance 1)", "-2"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"control.kp\" = [1000, 2000]\n"),
            vec!["--pareto".into(), "eps_xH,E_avg".into()],
            vec!["E_avg"],
        ),
        (
            format!("{FAST}[sweep.axes]\n\"control.kp\" = [1000, 2000]\n"),
            vec!["--map".into(), "control.kd".into()],
            vec!["control.kd"],
        ),
        (FAST.to_string(), vec![], vec!["sweep"]),
    ];
    for (i, (text, extra, needles)) in cases.iter().enumerate() {
        let cfg = write(tmp.path(), &format!("bad{i}.toml"), text);
        let out = tmp.path().join(format!("out{i}"));
        let o = sweep(&cfg, &out).backend("reference").args(extra).output();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        for n in needles {
            assert!(err.contains(n), "case {i}: {err} lacks {n}");
        }
        assert!(!out.exists(), "case {i} left {}", out.display());
    }
    // bad points CSVs
    let csvs = [
        ("control.kp\nfast\n", "fast"),
        ("control.kp,control.kd\n1000\n", "missing"),
        ("control.kp\n1000,3\n", "extra"),
        ("control.kpp\n1000\n", "did you mean `control.kp`"),
    ];
    for (i, (text, needle)) in csvs.iter().enumerate() {
        let pts = write(tmp.path(), &format!("p{i}.csv"), text);
        let out = tmp.path().join(format!("pout{i}"));
        let o = hexsweep("sweep")
            .arg(&base)
            .arg("--points")
            .arg(&pts)
            .out(&out)
            .backend("reference")
            .output();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "csv {i}: {err}");
        assert!(
            err.contains(needle) && err.contains(&format!("p{i}.csv")),
            "csv {i}: {err}"
        );
        assert!(!out.exists());
    }
}

fn index(h: &[String], name: &str) -> usize {
    h.iter().position(|x| x == name).unwrap()
}

/// docs/MODEL.md §14: the trends of a small kf_low sweep (Kf_high = 0.9,
/// y_F0 = 0.01, dt = 1e-4, one cycle of warm-up and one of evaluation).
#[test]
fn kf_low_sweep_shows_the_model_trends() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "kf.toml",
        "[sim]\ndt = 1e-4\nwarmup_cycles = 1\neval_cycles = 1\n[control]\nkf_high = 0.9\nfoot_threshold = 0.01\n[sweep.axes]\n\"control.kf_low\" = [0.2, 0.4, 0.6, 0.8, 0.9]\n",
    );
    let out = tmp.path().join("o");
    sweep(&cfg, &out).backend("reference").run();
    let (h, rows) = read_csv(&out.join("results.csv"));
    assert!(rows.iter().all(|r| r[index(&h, "status")] == "ok"));
    let col = |name: &str| -> Vec<f64> {
        let i = index(&h, name);
        rows.iter().map(|r| r[i].parse().unwrap()).collect()
    };
    let tau = col("tau_p");
    assert!(
        tau[0] < tau[1] && tau[1] < tau[2] && tau[2] < tau[3],
        "tau_p {tau:?}"
    );
    let eyh = col("eps_yH");
    assert!(eyh[0] > eyh[1] && eyh[1] > eyh[2], "eps_yH {eyh:?}");
    // 0.9 (row 4) against 0.4 (row 1)
    for e in ["eps_xH", "eps_yH", "eps_xF", "eps_yF"] {
        let v = col(e);
        assert!(v[4] < v[1], "{e} {v:?}");
    }
    for e in ["E_av", "T_L", "tau_p"] {
        let v = col(e);
        assert!(v[4] > v[1], "{e} {v:?}");
    }
}

#[test]
fn tune_prints_the_best_point() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "tune.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kp\" = {{ start = 1000, stop = 4000, steps = 2, scale = \"log\" }}\n\"control.kf_low\" = [0.0, 0.9]\n"),
    );
    let o = hexsweep("tune").arg(&cfg).backend("reference").run();
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("best point"), "{s}");
    assert!(
        s.contains("control.kp = ") && s.contains("control.kf_low = 0.9"),
        "{s}"
    );
    assert!(
        s.contains("1 fallen or diverged (excluded)")
            || s.contains("2 fallen or diverged (excluded)"),
        "{s}"
    );
    assert!(s.contains("paper's gains"), "{s}");
}

#[test]
fn figures_draws_figs_3_to_14() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("figs");
    hexsweep("figures")
        .out(&out)
        .backend("reference")
        .args(["--kf-steps", "4"])
        .set("sim.dt_min", "2.5e-5")
        .set("sim.dt", "1e-4")
        .set("sim.warmup_cycles", "0.5")
        .set("sim.eval_cycles", "0.5")
        .run();
    assert!(
        is_png(&out.join("fig01-model.png")),
        "Fig. 1, the model schematic"
    );
    for n in 3..=14 {
        let p = out.join(format!("fig{n:02}.png"));
        assert!(is_png(&p), "{}", p.display());
        assert_valid_svg(&p.with_extension("svg"), "");
    }
    let (_, rows) = read_csv(&out.join("fig07-10.csv"));
    assert_eq!(rows.len(), 4);
    // a second run without --force is refused
    let again = hexsweep("figures").out(&out).backend("reference").output();
    assert_eq!(again.status.code(), Some(2));
}

#[test]
fn no_step_check_skips_it_and_auto_dt_chooses_the_step() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "auto.toml",
        "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
         [sweep.axes]\n\"control.kf_low\" = [0.4, 0.9]\n",
    );
    let out = tmp.path().join("auto");
    let o = sweep(&cfg, &out).backend("cpu").run();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("dt auto: ") && err.contains(" of 2 rows within 1 %"),
        "{err}"
    );
    assert!(!err.contains("step check"), "{err}");
    let m = manifest(&out);
    assert_eq!(m["config"]["sim.dt"], "auto");
    // each row refined on its own: 1e-4, 5e-5, 2.5e-5 at least (three
    // steps to compare), recorded per row and counted in the manifest
    let t = &m["dt_auto"];
    assert_eq!(t["rows"], 2, "{t}");
    assert_eq!(t["levels"][0]["dt"], 1e-4);
    assert_eq!(t["levels"][0]["ran"], 2);
    assert_eq!(t["levels"].as_array().unwrap().len(), 3, "{t}");
    assert!(m["dt"].is_null() && m["step_check"].is_null());
    let (h, rows) = read_csv(&out.join("results.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for r in &rows {
        assert_eq!(r[col("dt")], "0.000025", "{r:?}");
        assert!(
            ["within_rtol", "needs_finer_step", "erratic"].contains(&r[col("accuracy")].as_str())
        );
    }
    let fixed = write(
        tmp.path(),
        "fixed.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kf_low\" = [0.4, 0.9]\n"),
    );
    let out = tmp.path().join("nocheck");
    let o = sweep(&fixed, &out).backend("cpu").no_step_check().run();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("step check"));
    let m = manifest(&out);
    assert!(m["step_check"].is_null());
    assert!(m["dt_auto"].is_null());
}

#[test]
fn a_step_check_that_fails_warns_naming_the_worst_instance() {
    // Kf_low 0.25..0.65 at dt = 2e-4: E_av is off by more than 1 % (at 1e-4
    // event location keeps every index within 0.5 %)
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "coarse.toml",
        "[control]\nkf_high = 0.9\nfoot_threshold = 0.01\n[sim]\ndt = 2e-4\n\
         [sweep.axes]\n\"control.kf_low\" = { start = 0.25, stop = 0.65, steps = 17 }\n",
    );
    let out = tmp.path().join("o");
    let o = sweep(&cfg, &out).backend("cpu").run();
    let err = String::from_utf8_lossy(&o.stderr);
    let warn: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("warning: step check"))
        .collect();
    assert_eq!(warn.len(), 1, "{err}");
    assert!(
        warn[0].contains("> rtol") && warn[0].contains("control.kf_low = "),
        "{}",
        warn[0]
    );
    let m = manifest(&out);
    assert_eq!(m["step_check"]["converged"], false);
    assert!(m["step_check"]["verdict"]
        .as_str()
        .unwrap()
        .contains("not converged at dt = 0.0002"));
    assert_eq!(m["warnings"].as_array().unwrap().len(), 1);
}

#[test]
fn merged_shards_keep_each_step_check_and_the_fallen_count() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "s.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kf_low\" = [0.0, 0.3, 0.6, 0.9]\n"),
    );
    let out = tmp.path().join("o");
    for k in 0..2 {
        sweep(&cfg, &out)
            .backend("cpu")
            .arg("--shard")
            .arg(format!("{k}/2"))
            .run();
    }
    hexsweep("merge").arg(&out).run();
    let m = manifest(&out);
    let (_, rows) = read_csv(&out.join("results.csv"));
    let fallen = rows.iter().filter(|r| r[10] == "fallen").count();
    assert!(fallen >= 1, "Kf_low = 0 falls: {rows:?}");
    assert_eq!(m["fallen"], fallen);
    let per = m["step_check"]["per_shard"].as_array().unwrap();
    assert_eq!(per.len(), 2);
    assert_eq!(per[0]["ids"], serde_json::json!([0, 1]));
    assert_eq!(per[1]["ids"], serde_json::json!([2, 3]));
    assert!(m["step_check"]["verdict"]
        .as_str()
        .unwrap()
        .starts_with("step check (2 shards)"));
    assert_eq!(m["dt"], 1e-4);
}

/// An SVG that an XML parser reads, with its text as text (the title's
/// words among the <text> elements).
fn assert_valid_svg(path: &Path, word: &str) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc =
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let texts: Vec<String> = doc
        .descendants()
        .filter(|n| n.tag_name().name() == "text")
        .filter_map(|n| n.text().map(String::from))
        .collect();
    assert!(
        texts.iter().any(|t| t.contains(word)),
        "{}: no <text> with {word}: {texts:?}",
        path.display()
    );
}

#[test]
fn format_png_only_writes_no_svg() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "s.toml",
        &format!("{FAST}[sweep.axes]\n\"control.kf_low\" = [0.4, 0.9]\n"),
    );
    let out = tmp.path().join("o");
    sweep(&cfg, &out)
        .backend("cpu")
        .no_step_check()
        .args(["--format", "png"])
        .run();
    assert!(out.join("E_av.png").exists());
    assert!(!out.join("E_av.svg").exists());
    let bad = sweep(&cfg, &out).args(["--format", "pdf"]).output();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("pdf"));
}
