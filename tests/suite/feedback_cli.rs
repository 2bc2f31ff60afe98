//! How long a sweep will take, and how its progress reads (the notebook
//! issue, round two, items 2 and 4, on the command line): `sweep
//! --dry-run` bounds the work before anything runs, and the progress lines
//! of a refined run never go back and end at 100 %.

use crate::common::{manifest_of as manifest, sweep, write_file as write};

/// A refined sweep: three levels at least (2e-4 .. 5e-5), five at most.
const AUTO: &str = "[sim]\ndt = \"auto\"\ndt_max = 2e-4\ndt_min = 1.25e-5\nrtol = 1e-6\nwarmup_cycles = 0.25\neval_cycles = 0.5\n[sweep.axes]\n\"control.kf_low\" = { start = 0.2, stop = 0.8, steps = 24 }\n";

#[test]
fn a_dry_run_bounds_the_work_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let cfg = write(t.path(), "auto.toml", AUTO);
    let out = t.path().join("out");
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .args(["--dry-run", "--json"])
        .run();
    assert!(!out.exists(), "a dry run creates no folder");
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (least, most) = (
        e["instance_steps_least"].as_u64().unwrap(),
        e["instance_steps_most"].as_u64().unwrap(),
    );
    assert_eq!(e["instances"], 24);
    assert!(least < most, "{e}");
    assert!(e["instance_steps_per_s"].as_f64().unwrap() > 1e4, "{e}");
    assert!(e["seconds_least"].as_f64().unwrap() < e["seconds_most"].as_f64().unwrap());
    // the text names the range, and the run falls within it
    let text = sweep(&cfg, &out).backend("cpu").arg("--dry-run").run();
    let line = String::from_utf8_lossy(&text.stdout).to_string();
    assert!(
        line.starts_with("dry run: 24 instances, ")
            && line.contains(" to ")
            && line.contains("nothing was computed or written"),
        "{line}"
    );
    sweep(&cfg, &out).backend("cpu").arg("--quiet").run();
    let m = manifest(&out);
    let ran = m["instance_steps_run"].as_u64().unwrap();
    assert!(least <= ran && ran <= most, "{least} <= {ran} <= {most}");
}

#[test]
fn progress_lines_never_go_back_and_end_at_100() {
    let t = tempfile::tempdir().unwrap();
    let cfg = write(t.path(), "auto.toml", AUTO);
    let out = t.path().join("out");
    // the reference backend: a few seconds, so that lines are printed
    let o = sweep(&cfg, &out).backend("reference").run();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let shares: Vec<u64> = err
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .filter_map(|l| l["progress: ".len()..].split('%').next()?.parse().ok())
        .collect();
    assert!(shares.len() >= 2, "{err}");
    assert!(shares.windows(2).all(|w| w[0] <= w[1]), "{shares:?}\n{err}");
    assert_eq!(*shares.last().unwrap(), 100, "{err}");
    assert!(
        shares[..shares.len() - 1].iter().all(|&p| p < 100),
        "{shares:?}"
    );
    assert!(err.contains(", level "), "the stage is named: {err}");
}
