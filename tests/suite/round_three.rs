//! "Nothing lost, round three" (issue 28), through the real binary and the
//! library: a plot of absurd values never hangs, "auto" has a bound on its
//! work, no config value reaches a panic, one thread rule.

use crate::common;

use std::path::Path;
use std::time::Duration;

use common::{hexsweep, manifest_of as manifest, stderr_of as stderr, sweep, write_file};

fn statuses(dir: &Path) -> Vec<String> {
    let mut rd = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = h.iter().position(|c| c == "status").unwrap();
    rd.records().map(|r| r.unwrap()[col].to_string()).collect()
}

const SHORT: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.2\neval_cycles = 0.2\n";

/// Item 1: the repro (E_av ≈ 3e307, T_L = inf at the paper's robot
/// with a stride of 1e-306 m) gives rows marked `diverged` with a warning,
/// never `ok`; the sweep completes with its manifest.
#[test]
fn overflowing_indices_are_diverged_rows_and_the_sweep_completes() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "c.toml",
        &format!(
            "{SHORT}[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = [0.4, 0.9]\n"
        ),
    );
    let out = dir.path().join("out");
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .args([
            "--no-step-check",
            "--set",
            "gait.step_length=1e-306",
            "--set",
            "gait.velocity=1e-306",
        ])
        .within(Duration::from_secs(60))
        .run();
    assert_eq!(statuses(&out), ["diverged", "diverged"]);
    assert!(
        stderr(&o).contains("2 of 2 rows diverged"),
        "{}",
        stderr(&o)
    );
    assert_eq!(manifest(&out)["diverged"], 2, "{}", manifest(&out));
}

/// Item 1: an axis whose values reach f64::MAX (body.kx up to 1e308) is
/// refused by the plot, not looped on: the sweep completes, its manifest
/// names the plots not drawn, and `plot` and `merge`-style redraws of the
/// folder finish too.
#[test]
fn an_axis_near_f64_max_is_a_plot_failure_not_a_hang() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "c.toml",
        &format!("{SHORT}[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"body.kx\" = [0.0, 1e308]\n"),
    );
    let out = dir.path().join("out");
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .arg("--no-step-check")
        .within(Duration::from_secs(60))
        .run();
    let m = manifest(&out);
    assert!(!m["missing_plots"].as_array().unwrap().is_empty(), "{m}");
    assert!(
        stderr(&o).contains("absurd or not finite"),
        "{}",
        stderr(&o)
    );
    let o = hexsweep("plot")
        .arg(&out)
        .within(Duration::from_secs(60))
        .output();
    assert!(!o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("not drawn"), "{}", stderr(&o));
}

/// Item 2: the bottom of the "auto" ladder bounds the work: dt_min =
/// 1e-300 is refused naming sim.dt_min, and a large worst case asks
/// first, stating the bound at dt_min, not the first level's work.
#[test]
fn auto_dt_work_is_bounded_by_dt_min() {
    let dir = tempfile::tempdir().unwrap();
    let grid = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.3, stop = 0.9, steps = 10 }\n";
    let tiny = write_file(
        dir.path(),
        "tiny.toml",
        &format!("[sim]\ndt = \"auto\"\ndt_min = 1e-300\n{grid}"),
    );
    let o = sweep(&tiny, dir.path().join("a"))
        .within(Duration::from_secs(30))
        .fails(2);
    assert!(stderr(&o).contains("sim.dt_min = 1e-300"), "{}", stderr(&o));
    assert!(!dir.path().join("a").exists());
    let o = hexsweep("simulate")
        .arg(&tiny)
        .within(Duration::from_secs(30))
        .fails(2);
    assert!(stderr(&o).contains("sim.dt_min"), "{}", stderr(&o));
    // 10 instances at dt_max 1e-4, 2 cycles of 1 s: 2e5 instance-steps at
    // the first level, 2.6e10 with every level down to 1.5e-9 s
    let deep = write_file(
        dir.path(),
        "deep.toml",
        &format!("[sim]\ndt = \"auto\"\ndt_min = 1e-9\n{grid}"),
    );
    let o = sweep(&deep, dir.path().join("b"))
        .backend("cpu")
        .within(Duration::from_secs(60))
        .fails(2);
    assert!(stderr(&o).contains("pass --yes"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("this sweep is 2.621e10 instance-steps"),
        "{}",
        stderr(&o)
    );
    // the opening line states the range
    let shallow = write_file(
        dir.path(),
        "shallow.toml",
        &format!(
            "[sim]\ndt = \"auto\"\ndt_min = 2.5e-5\nwarmup_cycles = 0.1\neval_cycles = 0.1\n{grid}"
        ),
    );
    let o = sweep(&shallow, dir.path().join("c"))
        .backend("cpu")
        .within(Duration::from_secs(120))
        .run();
    // 10 × 2000 steps, three levels in all: 7 × at least and at most
    assert!(
        stderr(&o).contains(
            "(140000 instance-steps: every level from sim.dt_max down to sim.dt_min = 2.5e-5 s"
        ),
        "{}",
        stderr(&o)
    );
    let o = sweep(&shallow, dir.path().join("d"))
        .backend("cpu")
        .args(["--set", "sim.dt_min=6.25e-6"])
        .within(Duration::from_secs(120))
        .run();
    // five levels: 7 × at least, 31 × at most
    assert!(
        stderr(&o).contains("(140000 to 620000 instance-steps: three levels at least, each level down to sim.dt_min = 6.25e-6 s at most"),
        "{}",
        stderr(&o)
    );
}

/// Item 3: masses whose mass matrix f64 cannot invert are refused (exit 2,
/// naming the keys), never a panic.
#[test]
fn tiny_masses_are_refused_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(dir.path(), "c.toml", SHORT);
    for cmd in ["simulate", "sweep"] {
        let out = dir.path().join(format!("out-{cmd}"));
        let c = hexsweep(cmd)
            .arg(&cfg)
            .set("robot.m1", "1e-300")
            .set("robot.m2", "1e-300");
        let c = if cmd == "sweep" { c.out(&out) } else { c };
        let o = c.within(Duration::from_secs(30)).output();
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("robot.m1/robot.m2"),
            "{cmd}: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{cmd}: {}", stderr(&o));
    }
}

/// Item 4: one thread rule, in the library: `select` refuses more than
/// MAX_THREADS_PER_CORE × the cores, whoever asks.
#[test]
fn the_thread_rule_is_the_librarys() {
    let cores = std::thread::available_parallelism().unwrap().get();
    let max = hexsweep::backend::options::MAX_THREADS_PER_CORE * cores;
    for choice in [
        hexsweep::BackendChoice::Cpu,
        hexsweep::BackendChoice::Reference,
    ] {
        let opts = |threads| hexsweep::BackendOptions {
            threads,
            ..Default::default()
        };
        match hexsweep::select(choice, &opts(max + 1)) {
            Err(hexsweep::SimError::Config(e)) => {
                assert!(
                    e.to_string().contains(&format!("threads = {}", max + 1)),
                    "{e}"
                )
            }
            Err(e) => panic!("{choice:?}: {e}"),
            Ok(_) => panic!("{choice:?}: {} threads taken", max + 1),
        }
        assert!(hexsweep::select(choice, &opts(max)).is_ok());
    }
    hexsweep("simulate")
        .args(["configs/paper.toml", "--threads"])
        .arg((max + 1).to_string())
        .fails(2);
}

/// Extreme values of every numeric key, one at a time.
const EXTREMES: [f64; 12] = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-30,
    1e-6,
    0.999_999,
    1e6,
    1e30,
    1e300,
    -1e300,
    f64::MAX,
];

/// A config at `SHORT` with `key = v` (and "auto" when `auto`), or None
/// when the key table refuses the value outright.
fn fuzzed(sets: &[(&str, f64)], auto: bool) -> Option<hexsweep::Config> {
    let text = match auto {
        true => SHORT.replace("dt = 1e-4", "dt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5"),
        false => SHORT.to_string(),
    };
    let mut cfg = hexsweep::Config::from_toml_str(&text, "fuzz.toml").unwrap();
    for (k, v) in sets {
        cfg.set(k, hexsweep::Value::Num(*v)).ok()?;
    }
    Some(cfg)
}

/// The most work a fuzzed case runs (a longer valid one is validated and
/// expanded, as a real run would be, but not stepped here).
const FUZZ_STEPS: u64 = 200_000;

/// One fuzzed config through what `simulate` and `sweep` do: validation
/// and expansion, then (when short) the reference robot and a
/// two-instance sweep on the cpu backend. Returns whether it was valid
/// (false: refused with an error).
fn through_simulate_and_sweep(cfg: hexsweep::Config, cpu: &dyn hexsweep::Backend) -> bool {
    if cfg.validate("fuzz.toml").is_err() {
        return false;
    }
    let mut swept = cfg.clone();
    let axis = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kd\" = [10.0, 50.0]\n";
    swept.sweep = hexsweep::Config::from_toml_str(axis, "fuzz.toml")
        .unwrap()
        .sweep;
    let job = match hexsweep::Job::new(swept, "fuzz.toml", &hexsweep::JobOptions::default()) {
        Ok(job) => job,
        Err(e) => return e.to_string().is_empty(),
    };
    if job.work_bound(job.expanded.stats.instance_steps) > FUZZ_STEPS {
        return true;
    }
    let sim = cfg.sim.clone();
    if cfg.step.auto_dt {
        let s = hexsweep::RefineSettings::new(&cfg.step, false);
        hexsweep::refine_one(
            &hexsweep::ReferenceBackend::new(),
            &cfg.params,
            &sim,
            &s,
            None,
        )
        .unwrap();
    } else {
        let r = hexsweep::simulate_observed(&cfg.params, &sim, |_| {});
        if let Some(ix) = r.indices {
            assert!(ix
                .to_array()
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 1e30));
        }
    }
    let s = hexsweep::run_in_memory(&job, cpu, &hexsweep::RunOptions::default()).unwrap();
    assert_eq!(s.manifest.instances, 2);
    true
}

/// Item 3's class: no config value reaches a panic. Every numeric key at
/// every extreme value, and 300 seeded random pairs of them (tiny masses
/// together, a tiny stride with a tiny speed, ...), at a fixed step and at
/// "auto", through validation, the reference robot and a cpu sweep.
#[test]
fn no_config_value_reaches_a_panic() {
    use rand::{Rng, SeedableRng};
    let cpu = hexsweep::select(hexsweep::BackendChoice::Cpu, &Default::default()).unwrap();
    let keys: Vec<&str> = hexsweep::KEYS
        .iter()
        .map(|k| k.name)
        .filter(|k| *k != "gait.profile" && *k != "sim.dt")
        .collect();
    let mut cases: Vec<Vec<(&str, f64)>> = Vec::new();
    for k in &keys {
        for v in EXTREMES {
            cases.push(vec![(k, v)]);
        }
    }
    cases.push(vec![("robot.m1", 1e-300), ("robot.m2", 1e-300)]);
    cases.push(vec![
        ("gait.step_length", 1e-306),
        ("gait.velocity", 1e-306),
    ]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(28);
    for _ in 0..300 {
        let (a, b) = (
            rng.random_range(0..keys.len()),
            rng.random_range(0..keys.len()),
        );
        let (va, vb) = (
            EXTREMES[rng.random_range(0..EXTREMES.len())],
            EXTREMES[rng.random_range(0..EXTREMES.len())],
        );
        cases.push(vec![(keys[a], va), (keys[b], vb)]);
    }
    let (mut ran, mut refused) = (0, 0);
    for (i, sets) in cases.iter().enumerate() {
        for auto in [false, true] {
            let Some(cfg) = fuzzed(sets, auto) else {
                refused += 1;
                continue;
            };
            let cpu = cpu.as_ref();
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                through_simulate_and_sweep(cfg, cpu)
            })) {
                Ok(true) => ran += 1,
                Ok(false) => refused += 1,
                Err(_) => panic!("case {i} {sets:?} (auto {auto}) panicked"),
            }
        }
    }
    println!("fuzzed configs: {ran} ran, {refused} refused");
    assert!(ran > 200 && refused > 200, "{ran} ran, {refused} refused");
}

/// Item 11: `simulate --json` of a config at "auto" carries the step it
/// ran at and the refinement's verdict.
#[test]
fn simulate_json_carries_the_refinement_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "c.toml",
        "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5\nwarmup_cycles = 0.2\neval_cycles = 0.2\n[control]\nkf_low = 0.15\n",
    );
    let o = hexsweep("simulate")
        .arg(&cfg)
        .arg("--json")
        .within(Duration::from_secs(60))
        .run();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        ["within_rtol", "needs_finer_step", "erratic"].contains(&v["accuracy"].as_str().unwrap()),
        "{v}"
    );
    let dt = v["dt"].as_f64().unwrap();
    assert!([1e-4, 5e-5, 2.5e-5].contains(&dt), "{v}");
    assert!(
        v.get("err_est").is_some() && v.get("nonconv").is_some(),
        "{v}"
    );
    // a fixed step says its step, and has no verdict
    let fixed = write_file(dir.path(), "f.toml", SHORT);
    let o = hexsweep("simulate")
        .arg(&fixed)
        .arg("--json")
        .within(Duration::from_secs(60))
        .output();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["dt"], 1e-4, "{v}");
    assert!(v.get("accuracy").is_none(), "{v}");
}

fn column(dir: &Path, name: &str) -> Vec<String> {
    let mut rd = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = h.iter().position(|c| c == name).unwrap();
    rd.records().map(|r| r.unwrap()[col].to_string()).collect()
}

/// Item 12: `animate DIR --id N` of a refined sweep runs at the row's own
/// step (named with its verdict) and ends as the row did; `animate CONFIG`
/// at "auto" refines as `simulate` does and names the step it used.
#[test]
fn animate_uses_the_rows_own_step() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_file(
        dir.path(),
        "c.toml",
        "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 1.25e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
         [sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = [0.0, 0.12, 0.9]\n",
    );
    let out = dir.path().join("out");
    sweep(&cfg, &out)
        .backend("cpu")
        .arg("-q")
        .within(Duration::from_secs(120))
        .run();
    let (dts, statuses, verdicts) = (
        column(&out, "dt"),
        column(&out, "status"),
        column(&out, "accuracy"),
    );
    for id in 0..3 {
        let gif = dir.path().join(format!("a{id}.gif"));
        let o = hexsweep("animate")
            .arg(&out)
            .arg("--id")
            .arg(id.to_string())
            .args(["--fps", "5", "--out"])
            .arg(&gif)
            .within(Duration::from_secs(120))
            .run();
        let err = stderr(&o);
        let want = format!(
            "{} in the sweep at dt = {} s, {}",
            statuses[id], dts[id], verdicts[id]
        );
        assert!(err.contains(&want), "row {id}: want {want:?} in {err}");
        assert_eq!(
            err.contains("FALLEN at t = "),
            statuses[id] == "fallen",
            "row {id}: {err}"
        );
    }
    let one = write_file(
        dir.path(),
        "one.toml",
        "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5\nwarmup_cycles = 0.2\neval_cycles = 0.2\n",
    );
    let gif = dir.path().join("one.gif");
    let o = hexsweep("animate")
        .arg(&one)
        .args(["--fps", "5", "--out"])
        .arg(&gif)
        .within(Duration::from_secs(120))
        .run();
    assert!(stderr(&o).contains("(dt auto: "), "{}", stderr(&o));
}

/// Items 13 and 22: a list axis with a value twice is refused as colliding
/// range values are; a random or lhs range with `steps` is refused as a
/// grid with `samples` is.
#[test]
fn duplicate_list_values_and_sampled_steps_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, want) in [
        (
            "dup.toml",
            "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = [0.3, 0.3, 0.5]\n",
            "values 0 and 1 of the list are both 0.3",
        ),
        (
            "dupp.toml",
            "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"sinusoid\", \"cycloid\"]\n",
            "values 0 and 2 of the list",
        ),
        (
            "rnd.toml",
            "[sweep]\nmode = \"random\"\nsamples = 4\n[sweep.axes]\n\"control.kf_low\" = { start = 0.1, stop = 0.9, steps = 5 }\n",
            "take no steps",
        ),
        (
            "lhs.toml",
            "[sweep]\nmode = \"lhs\"\nsamples = 4\n[sweep.axes]\n\"control.kf_low\" = { start = 0.1, stop = 0.9, steps = 5 }\n",
            "take no steps",
        ),
    ] {
        let cfg = write_file(dir.path(), name, text);
        let out = dir.path().join(format!("out-{name}"));
        let o = sweep(&cfg, &out).within(Duration::from_secs(30)).output();
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{name}: {}", stderr(&o));
        assert!(!out.exists(), "{name}");
    }
}

/// Item 17: with "auto", the stability warning names sim.dt_min and only
/// when every level down to the finest is above an instance's limit.
#[test]
fn the_auto_stability_warning_names_dt_min() {
    let dir = tempfile::tempdir().unwrap();
    // ground.ky = 1e11 sets a limit near 1e-5 s: below dt_max (1e-4, not
    // warned: the ladder starts under it), above the finest at dt_min 1e-6
    let text = |dt_min: &str| {
        format!(
            "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = {dt_min}\nwarmup_cycles = 0.05\neval_cycles = 0.05\n[ground]\nky = 1e11\n"
        )
    };
    let deep = write_file(dir.path(), "deep.toml", &text("1e-6"));
    let o = hexsweep("simulate")
        .arg(&deep)
        .within(Duration::from_secs(120))
        .output();
    assert!(!stderr(&o).contains("stability limit"), "{}", stderr(&o));
    let shallow = write_file(dir.path(), "shallow.toml", &text("5e-5"));
    let o = hexsweep("simulate")
        .arg(&shallow)
        .within(Duration::from_secs(120))
        .output();
    let err = stderr(&o);
    assert!(
        err.contains("every step down to sim.dt_min (the finest, 5e-5 s) is at or above the explicit stability limit")
            && err.contains("need a finer step"),
        "{err}"
    );
}

/// Item 12: with "auto", tune's line of the paper's gains names the step
/// it was refined to and its verdict, and `figures --config` runs its time
/// series at each robot's refined step, saying so.
#[test]
fn tune_and_figures_name_each_robots_own_step_at_auto() {
    let dir = tempfile::tempdir().unwrap();
    let auto = "[sim]\ndt = \"auto\"\ndt_max = 1e-4\ndt_min = 2.5e-5\nwarmup_cycles = 0.2\neval_cycles = 0.2\n";
    let cfg = write_file(
        dir.path(),
        "tune.toml",
        &format!(
            "{auto}[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kp\" = [1000.0, 3000.0]\n"
        ),
    );
    let o = hexsweep("tune")
        .arg(&cfg)
        .backend("cpu")
        .within(Duration::from_secs(120))
        .run();
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let line = out
        .lines()
        .find(|l| l.contains("paper's gains"))
        .unwrap_or_default();
    assert!(
        ["within_rtol", "needs_finer_step", "erratic"]
            .iter()
            .any(|v| line.contains(&format!(" s, {v}):"))),
        "{out}"
    );
    let figs = dir.path().join("figs");
    let fig_cfg = write_file(dir.path(), "figs.toml", auto);
    let o = hexsweep("figures")
        .out(&figs)
        .arg("--config")
        .arg(&fig_cfg)
        .backend("cpu")
        .args(["--kf-steps", "2", "--sweep-dt", "1e-4"])
        .within(Duration::from_secs(300))
        .run();
    let err = stderr(&o);
    assert!(
        err.contains("figures: time series (reference; cycloid dt = "),
        "{err}"
    );
    assert_eq!(err.matches("(auto, ").count(), 3, "{err}");
}
