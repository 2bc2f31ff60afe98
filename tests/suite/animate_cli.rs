//! `hexsweep animate` through the real binary: the GIF (decoded with the
//! `gif` crate), the filmstrip (SVG parsed with roxmltree), a sweep's
//! instance, and the refusals of bad input.

use crate::common;

use std::path::{Path, PathBuf};

use common::{hexsweep, stderr_of};

/// 0.5 s of simulated time at dt = 1e-4.
const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.25\neval_cycles = 0.25\n";

fn config(dir: &Path) -> PathBuf {
    let p = dir.join("fast.toml");
    std::fs::write(&p, FAST).unwrap();
    p
}

/// The frames of a GIF composited as the viewer shows them (palette
/// indices), with the screen size and each frame's delay.
fn decode(path: &Path) -> (u16, u16, Vec<Vec<u8>>, Vec<u16>) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(path).unwrap())
        .expect("a GIF");
    let (w, h) = (d.width(), d.height());
    let mut canvas = vec![0u8; w as usize * h as usize];
    let (mut frames, mut delays) = (Vec::new(), Vec::new());
    while let Some(f) = d.read_next_frame().unwrap() {
        for y in 0..f.height as usize {
            for x in 0..f.width as usize {
                let v = f.buffer[y * f.width as usize + x];
                if Some(v) != f.transparent {
                    canvas[(y + f.top as usize) * w as usize + x + f.left as usize] = v;
                }
            }
        }
        frames.push(canvas.clone());
        delays.push(f.delay);
    }
    (w, h, frames, delays)
}

#[test]
fn a_short_walk_decodes_with_its_frames_size_and_delays() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(tmp.path());
    let out = tmp.path().join("walk.gif");
    let o = hexsweep("animate")
        .arg(&cfg)
        .args(["--fps", "10"])
        .out(&out)
        .run();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("6 frames") && stdout.contains("wall time"),
        "{stdout}"
    );
    let (w, h, frames, delays) = decode(&out);
    // 0.5 s at 10 fps in real time: t = 0, 0.1, ..., 0.5
    assert_eq!(frames.len(), 6);
    assert_eq!((w, h), (640, 366));
    assert!(delays.iter().all(|&d| d == 10), "{delays:?}");
    for (k, pair) in frames.windows(2).enumerate() {
        assert_ne!(pair[0], pair[1], "frames {k} and {} are the same", k + 1);
    }
    // a window at twice the speed, at 20 fps: 0.1 … 0.3 s in steps of 0.1 s
    let out2 = tmp.path().join("window.gif");
    hexsweep("animate")
        .arg(&cfg)
        .args([
            "--fps", "20", "--speed", "2", "--from", "0.1", "--to", "0.3",
        ])
        .args(["--leg", "4", "-o"])
        .arg(&out2)
        .run();
    let (_, _, frames, delays) = decode(&out2);
    assert_eq!(frames.len(), 3);
    assert!(delays.iter().all(|&d| d == 5), "{delays:?}");
    // an existing output is not replaced without --force
    hexsweep("animate").arg(&cfg).arg("-o").arg(&out2).fails(2);
}

#[test]
fn a_fallen_robot_ends_on_its_status_and_compare_stacks_panels() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(tmp.path());
    let out = tmp.path().join("fall.gif");
    let o = hexsweep("animate")
        .arg(&cfg)
        .args(["--fps", "10", "--compare", "control.kf_low=0,0.9"])
        .out(&out)
        .run();
    // Kf_low = 0 collapses the robot (tests/cli_simulate.rs); Kf_low = 0.9 walks
    let err = stderr_of(&o);
    assert!(
        err.contains("control.kf_low = 0;") && err.contains("FALLEN at t = "),
        "{err}"
    );
    assert!(!err.contains("control.kf_low = 0.9;"), "{err}");
    let (w, h, frames, _) = decode(&out);
    assert_eq!((w, h), (640, 2 * 270 + 42));
    // the walking robot runs the whole window on the shared time base
    assert_eq!(frames.len(), 6);
}

#[test]
fn frames_write_a_png_and_an_svg_filmstrip() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(tmp.path());
    let out = tmp.path().join("strip.png");
    hexsweep("animate")
        .arg(&cfg)
        .args(["--frames", "0.3,0.1"])
        .set("control.kf_low", "0.4")
        .out(&out)
        .run();
    let png = std::fs::read(&out).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let text = std::fs::read_to_string(out.with_extension("svg")).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the SVG parses");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let words: Vec<&str> = doc
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect();
    let all = words.join("|");
    for want in [
        "t = 0.100 s",
        "t = 0.300 s",
        "control.kf_low=0.4",
        "leg 0 (left front)",
        "0.1 m per 100 N",
    ] {
        assert!(all.contains(want), "{want} not in {all}");
    }
    assert!(
        all.find("t = 0.100 s") < all.find("t = 0.300 s"),
        "instants in order"
    );
}

#[test]
fn a_sweep_instance_is_animated_from_its_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("sweep.toml");
    std::fs::write(
        &cfg,
        format!("{FAST}[sweep.axes]\n\"control.kf_low\" = [0.0, 0.9]\n"),
    )
    .unwrap();
    let dir = tmp.path().join("out");
    common::sweep(&cfg, &dir)
        .backend("reference")
        .args(["-q", "--animate", "1"])
        .no_step_check()
        .run();
    let (_, _, frames, _) = decode(&dir.join("animate-1.gif"));
    assert_eq!(frames.len(), 13, "0.5 s at 25 fps");
    // instance 0 (Kf_low = 0) falls: its animation says so
    let o = hexsweep("animate")
        .arg(&dir)
        .args(["--id", "0", "--fps", "10"])
        .run();
    assert!(
        stderr_of(&o).contains("FALLEN at t = "),
        "{}",
        stderr_of(&o)
    );
    assert!(dir.join("animate-0.gif").exists());
    // an id past the sweep, and --id on a config file, are bad input
    for (input, id) in [
        (&dir, &["--id", "2"][..]),
        (&dir, &[]),
        (&cfg, &["--id", "0"]),
    ] {
        hexsweep("animate").arg(input).args(id).fails(2);
    }
}

#[test]
fn bad_input_is_one_line_exit_two_and_no_file() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(tmp.path());
    let out = tmp.path().join("never.gif");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "control.nope=1"], "control.nope"),
        (
            vec!["--compare", "control.kf_low=0.4"],
            "two or three values",
        ),
        (
            vec!["--compare", "control.kf_low=0.1,0.2,0.3,0.4"],
            "two or three values",
        ),
        (vec!["--compare", "control.kf_lo=0.1,0.2"], "control.kf_lo"),
        (vec!["--from", "0.3", "--to", "0.2"], "--from"),
        (vec!["--from", "0.5"], "--from"),
        (vec!["--fps", "0"], "--fps"),
        (vec!["--fps", "51"], "--fps"),
        (vec!["--speed", "0"], "--speed"),
        (vec!["--leg", "6"], "--leg"),
        (vec!["--frames", "0.1,x"], "--frames"),
        (vec!["--frames", "0.1,301"], "--frames"),
        (vec!["--speed", "100", "--to", "1000"], "--to"),
    ];
    for (extra, want) in cases {
        let o = hexsweep("animate")
            .arg(&cfg)
            .out(&out)
            .args(&extra)
            .output();
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(want),
            "{extra:?}: {err}"
        );
        assert!(!out.exists(), "{extra:?} wrote a file");
        assert!(!out.with_extension("png").exists() && !out.with_extension("svg").exists());
    }
}
