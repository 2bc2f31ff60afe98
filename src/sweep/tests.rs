//! Tests of the sweep definition, its points and its expansion.

use super::def::*;
use super::expand::*;
use crate::error::ConfigError;
use crate::model::config::Config;
use crate::model::params::{Profile, Value};

fn def(text: &str) -> Result<SweepDef, ConfigError> {
    let cfg = Config::from_toml_str(text, "t.toml")?;
    SweepDef::from_table(cfg.sweep.as_ref().unwrap(), "t.toml")
}

fn nums(points: &[Vec<Value>], axis: usize) -> Vec<f64> {
    points
        .iter()
        .map(|p| match p[axis] {
            Value::Num(x) => x,
            _ => panic!("not a number"),
        })
        .collect()
}

#[test]
fn linspace_is_inclusive() {
    let v = linspace(0.0, 0.9, 91, Scale::Linear);
    assert_eq!(v.len(), 91);
    assert_eq!(v[0], 0.0);
    assert_eq!(v[90], 0.9);
    assert_eq!(v[30], 0.3);
    assert_eq!(v[1], 0.01);
    assert_eq!(linspace(2.0, 5.0, 1, Scale::Linear), vec![2.0]);
    assert_eq!(linspace(0.0, 1.0, 2, Scale::Linear), vec![0.0, 1.0]);
}

#[test]
fn log_scale_is_geometric() {
    let v = linspace(10.0, 1000.0, 3, Scale::Log);
    assert_eq!(v, vec![10.0, 100.0, 1000.0]);
    let v = linspace(500.0, 8000.0, 5, Scale::Log);
    for w in v.windows(3) {
        assert!((w[1] / w[0] - w[2] / w[1]).abs() < 1e-9);
    }
    assert_eq!(v[4], 8000.0);
}

#[test]
fn grid_order_is_row_major_first_axis_slowest() {
    let d = def(
        "[sweep.axes]\n\"control.kp\" = [1, 2]\n\"control.kd\" = { start = 10, stop = 30, steps = 3 }\n",
    )
    .unwrap();
    assert_eq!(d.keys(), vec!["control.kp", "control.kd"]);
    let p = d.points();
    assert_eq!(p.len(), 6);
    assert_eq!(nums(&p, 0), vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
    assert_eq!(nums(&p, 1), vec![10.0, 20.0, 30.0, 10.0, 20.0, 30.0]);
}

#[test]
fn nested_axis_keys_name_the_same_key() {
    let d = def("[sweep.axes]\ncontrol.kp = [1, 2]\n").unwrap();
    assert_eq!(d.keys(), vec!["control.kp"]);
}

#[test]
fn list_axes_hold_profiles_and_numbers() {
    let d = def(
        "[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n\"control.kf_low\" = [0.2, 0.4]\n",
    )
    .unwrap();
    let p = d.points();
    assert_eq!(p.len(), 4);
    assert_eq!(p[0][0], Value::Profile(Profile::Cycloid));
    assert_eq!(p[3][0], Value::Profile(Profile::Sinusoid));
    assert_eq!(nums(&p, 1), vec![0.2, 0.4, 0.2, 0.4]);
    assert!(!d.axes[0].is_numeric() && d.axes[1].is_numeric());
}

#[test]
fn random_is_reproducible_and_in_range() {
    let text = "[sweep]\nmode = \"random\"\nsamples = 200\nseed = 7\n[sweep.axes]\n\"control.kp\" = { start = 500, stop = 8000, scale = \"log\" }\n\"control.kf_low\" = { start = 0.1, stop = 0.9 }\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n";
    let a = def(text).unwrap().points();
    let b = def(text).unwrap().points();
    assert_eq!(a, b);
    assert_eq!(a.len(), 200);
    let other = def(&text.replace("seed = 7", "seed = 8")).unwrap().points();
    assert_ne!(a, other);
    let kp = nums(&a, 0);
    assert!(kp.iter().all(|&v| (500.0..=8000.0).contains(&v)));
    // log-uniform: about half the samples below the geometric mean 2000
    let below = kp.iter().filter(|&&v| v < 2000.0).count();
    assert!((70..130).contains(&below), "{below}");
    let kf = nums(&a, 1);
    assert!(kf.iter().all(|&v| (0.1..=0.9).contains(&v)));
    let cyc = a
        .iter()
        .filter(|p| p[2] == Value::Profile(Profile::Cycloid))
        .count();
    assert!((70..130).contains(&cyc), "{cyc}");
}

#[test]
fn lhs_puts_one_point_in_each_stratum() {
    let text = "[sweep]\nmode = \"lhs\"\nsamples = 10\nseed = 3\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 1.0 }\n\"control.kd\" = { start = 0.0, stop = 10.0 }\n";
    let p = def(text).unwrap().points();
    for (axis, width) in [(0, 0.1), (1, 1.0)] {
        let mut strata: Vec<usize> = nums(&p, axis)
            .iter()
            .map(|v| (v / width) as usize)
            .collect();
        strata.sort();
        assert_eq!(strata, (0..10).collect::<Vec<_>>());
    }
    assert_eq!(p, def(text).unwrap().points());
}

fn bad(text: &str, needles: &[&str]) {
    let e = def(text).unwrap_err().to_string();
    assert!(e.contains("t.toml"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{e} lacks {n}");
    }
}

#[test]
fn bad_sweeps_are_config_errors_naming_key_and_value() {
    bad(
        "[sweep.axes]\n\"control.kf_lwo\" = [0.1]\n",
        &["control.kf_lwo", "did you mean `control.kf_low`"],
    );
    bad(
        "[sweep.axes]\n\"sim.dt\" = [1e-4, 1e-5]\n",
        &["sim.dt", "global"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 0 }\n",
        &["control.kp", "steps", "0"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 2.5 }\n",
        &["steps", "2.5"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 3, scale = \"ln\" }\n",
        &["scale", "ln"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = { start = 0, stop = 2, steps = 3, scale = \"log\" }\n",
        &["control.kp", "log", "start > 0"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = []\n",
        &["control.kp", "at least one"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = [1, \"x\"]\n",
        &["control.kp", "x"],
    );
    bad(
        "[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"square\"]\n",
        &["gait.profile", "square"],
    );
    bad(
        "[sweep.axes]\n\"control.kp\" = { start = 1, steps = 3 }\n",
        &["stop", "missing"],
    );
    bad(
        "[sweep]\nmode = \"sobol\"\n[sweep.axes]\n\"control.kp\" = [1]\n",
        &["sweep.mode", "sobol"],
    );
    bad(
        "[sweep]\nmode = \"random\"\n[sweep.axes]\n\"control.kp\" = [1]\n",
        &["sweep.samples"],
    );
    bad("[sweep]\nmode = \"grid\"\n", &["sweep.axes"]);
    bad("[sweep]\nmodes = \"grid\"\n", &["sweep.modes"]);
}

#[test]
fn expansion_validates_every_instance_by_id() {
    let text = "[sweep.axes]\n\"robot.m1\" = [1.0, -1.0]\n";
    let cfg = Config::from_toml_str(text, "t.toml").unwrap();
    let e = expand_config(&cfg, "t.toml").unwrap_err().to_string();
    assert!(
        e.contains("robot.m1 (instance 1)") && e.contains("-1"),
        "{e}"
    );
    let cfg = Config::from_toml_str(
        "[sweep.axes]\n\"control.kf_low\" = [0.2, 0.4]\n[sim]\ndt = 1e-4\n",
        "t.toml",
    )
    .unwrap();
    let (_, ex) = expand_config(&cfg, "t.toml").unwrap();
    assert_eq!(ex.len(), 2);
    assert_eq!(ex.instance(1).kf_low, 0.4);
    assert_eq!(ex.sim.dt, 1e-4);
    // every other key keeps its base value
    assert_eq!(ex.instance(1).kp, 2000.0);
}

#[test]
fn the_parallel_check_names_the_first_bad_instance_of_any_block() {
    // ids 40000 on are bad (a later block than the first), and so are many
    // after them: the error names 40000, whichever block finishes first
    let text = "[sweep.axes]\n\"robot.m1\" = [1.0, -1.0]\n\"control.kd\" = { start = 10, stop = 90, steps = 40000 }\n";
    let cfg = Config::from_toml_str(text, "t.toml").unwrap();
    let e = expand_config(&cfg, "t.toml").unwrap_err().to_string();
    assert!(e.contains("robot.m1 (instance 40000)"), "{e}");
}

#[test]
fn what_the_check_learns_is_what_the_whole_batch_says() {
    // a stiff corner of the grid exceeds the step's stability limit
    let text = "[sim]\ndt = 1e-3\nwarmup_cycles = 0.5\neval_cycles = 0.5\n[sweep.axes]\n\"control.kp\" = { start = 500, stop = 8000, steps = 7, scale = \"log\" }\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n\"gait.velocity\" = [1.0, 1.7]\n";
    let cfg = Config::from_toml_str(text, "t.toml").unwrap();
    let (_, ex) = expand_config(&cfg, "t.toml").unwrap();
    let full = ex.full_batch();
    assert_eq!(full.instances.len(), 28);
    assert_eq!(ex.stats.instance_steps, full.instance_steps());
    assert_eq!(ex.stats.work, full.instance_steps() as f64);
    assert_eq!(ex.steps(3..9, &ex.sim), {
        let b = ex.batch(3..9, &ex.sim);
        b.instance_steps()
    });
    let want = crate::model::stability::batch_warning(&full.instances, ex.sim.dt);
    assert!(want.is_some(), "{:?}", ex.stats);
    assert_eq!(ex.stability_warning(), want);
    for id in [0, 13, 27] {
        assert_eq!(ex.instance(id), full.instances[id]);
    }
}
