//! `hexsweep animate`: the robot walking, as a GIF (or a PNG + SVG
//! filmstrip of chosen instants), simulated with the f64 reference and
//! drawn from the model's own forward kinematics (docs/ANIMATE.md).
//!
//! * [`geometry`]: the one geometry function, [`geometry::robot_geometry`];
//! * [`draw`]: plotters drawing of a pose, in pixels, on any backend;
//! * [`gif`]: the palette and the GIF encoder;
//! * [`figure`]: the paper's Fig. 1, the model schematic.
//!
//! Frames are sampled at the playback times while the reference runs: no
//! step is stored.

pub mod draw;
pub mod figure;
pub mod geometry;
pub mod gif;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::batch::Status;
use crate::config::{key_kind, parse_cli_value, Config, Params, SimSettings, Value};
use crate::error::ConfigError;
use crate::reference::ReferenceSim;
use crate::sweep_run::RunError;
use draw::{Panel, Style};
use geometry::{robot_geometry, Pose};

/// The highest frame rate (GIF delays are in hundredths of a second, and
/// viewers slow down delays under 2/100 s).
pub const MAX_FPS: u32 = 50;
/// The most frames one animation may hold.
pub const MAX_FRAMES: usize = 3000;
/// The latest simulated time an animation may reach (s).
pub const MAX_SIM_TIME: f64 = 300.0;
/// The most instants of a filmstrip.
pub const MAX_STILLS: usize = 12;
/// GIF panel size (px): one robot, and each panel of a comparison.
pub const PANEL: (u32, u32) = (640, 324);
pub const COMPARE_PANEL: (u32, u32) = (640, 270);
/// Filmstrip panel size (px).
pub const STILL: (u32, u32) = (480, 300);

/// The names of the legs (docs/MODEL.md §2).
pub const LEG_NAMES: [&str; 6] = [
    "left front",
    "left middle",
    "left rear",
    "right front",
    "right middle",
    "right rear",
];

/// What `hexsweep animate` was asked.
#[derive(Clone, Debug)]
pub struct Request {
    /// A TOML config, or a finished sweep's output folder (with `id`).
    pub target: PathBuf,
    /// The instance of a sweep folder.
    pub id: Option<usize>,
    pub sets: Vec<String>,
    pub out: Option<PathBuf>,
    pub force: bool,
    pub fps: u32,
    pub speed: f64,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub leg: usize,
    /// `--frames t1,t2,...`: a filmstrip instead of a GIF.
    pub frames: Option<String>,
    /// `--compare KEY=V1,V2[,V3]`.
    pub compare: Option<String>,
}

impl Default for Request {
    fn default() -> Self {
        Request {
            target: PathBuf::new(),
            id: None,
            sets: Vec::new(),
            out: None,
            force: false,
            fps: 25,
            speed: 1.0,
            from: None,
            to: None,
            leg: 0,
            frames: None,
            compare: None,
        }
    }
}

/// One robot to draw: its parameters, step and caption label.
#[derive(Clone, Debug)]
pub struct Source {
    pub label: String,
    pub params: Params,
    pub sim: SimSettings,
}

/// Why and when an instance stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub status: Status,
    pub at: f64,
}

impl Stop {
    /// "FALLEN at t = 1.234 s".
    pub fn text(&self) -> String {
        format!(
            "{} at t = {:.3} s",
            self.status.to_string().to_uppercase(),
            self.at
        )
    }
}

/// The poses of one robot at the requested times.
#[derive(Clone, Debug)]
pub struct Sampled {
    /// One pose per time reached (all of them unless it stopped).
    pub poses: Vec<Pose>,
    /// The last finite state, when it stopped.
    pub last: Option<Pose>,
    pub stop: Option<Stop>,
}

impl Sampled {
    /// The pose of frame j, and whether it is held after a stop.
    pub fn frame(&self, j: usize) -> (&Pose, Option<Stop>) {
        match self.poses.get(j) {
            Some(p) => (p, None),
            None => (
                self.last
                    .as_ref()
                    .or(self.poses.last())
                    .expect("a stopped run has a last pose"),
                self.stop,
            ),
        }
    }
}

/// Runs the reference and keeps the pose of the first step at or after
/// each of `times` (ascending), stopping as `reference::simulate_observed`
/// does (docs/MODEL.md §10).
pub fn sample(p: &Params, dt: f64, times: &[f64]) -> Sampled {
    let mut s = ReferenceSim::new(p, dt);
    let mut poses = Vec::with_capacity(times.len());
    while poses.len() < times.len() {
        let rec = s.step();
        while poses.len() < times.len() && rec.t >= times[poses.len()] - 0.5 * dt {
            poses.push(robot_geometry(p, &rec));
        }
        let at = (rec.k + 1) as f64 * dt;
        let status = if !s.is_sane() {
            Some(Status::Diverged)
        } else if s.clearance() < 0.0 {
            Some(Status::Fallen)
        } else {
            None
        };
        if let Some(status) = status {
            return Sampled {
                poses,
                last: Some(robot_geometry(p, &rec)),
                stop: Some(Stop { status, at }),
            };
        }
    }
    Sampled {
        poses,
        last: None,
        stop: None,
    }
}

/// What a frame's caption says.
pub struct CaptionInput<'a> {
    pub params: &'a Params,
    pub pose: &'a Pose,
    /// The swept or `--set` values of this robot.
    pub label: &'a str,
    /// The leg whose torques are shown.
    pub leg: usize,
    /// Set on the frames held after a stop.
    pub stop: Option<Stop>,
}

/// The caption lines of a frame: time and gait phase, the robot's values,
/// the chosen leg's torques, and the status of a stopped instance.
pub fn caption_lines(c: &CaptionInput) -> Vec<String> {
    let t = c.pose.t;
    let cycle = t / c.params.cycle_time();
    let swing = c.pose.swinging();
    let swing = if swing.is_empty() {
        "none".to_string()
    } else {
        swing
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let l = &c.pose.legs[c.leg];
    let mut v = vec![
        format!(
            "t = {t:.3} s   cycle {:.0}, phase {:.2}   legs in transfer: {swing}",
            cycle.floor(),
            cycle - cycle.floor()
        ),
        c.label.to_string(),
        format!(
            "leg {} ({}): τ_m1 = {:+.1} N·m (hip), τ_m2 = {:+.1} N·m (knee)",
            c.leg, LEG_NAMES[c.leg], l.torque.x, l.torque.y
        ),
    ];
    if let Some(s) = c.stop {
        v.push(s.text());
    }
    v
}

fn bad(flag: &str, value: impl std::fmt::Display, message: impl Into<String>) -> ConfigError {
    ConfigError::Key {
        file: "animate".into(),
        key: flag.into(),
        value: value.to_string(),
        message: message.into(),
    }
}

/// Parses `--compare KEY=V1,V2[,V3]`: the key and its 2 or 3 values.
pub fn parse_compare(s: &str) -> Result<(String, Vec<(String, Value)>), ConfigError> {
    let Some((key, vals)) = s.split_once('=') else {
        return Err(bad("--compare", s, "expected KEY=V1,V2[,V3]"));
    };
    let key = key.trim();
    if key_kind(key).is_none() {
        return Err(bad("--compare", s, crate::config::unknown_key_message(key)));
    }
    let vals: Vec<&str> = vals.split(',').map(str::trim).collect();
    if !(2..=3).contains(&vals.len()) || vals.iter().any(|v| v.is_empty()) {
        return Err(bad(
            "--compare",
            s,
            format!(
                "takes two or three values (got {}): KEY=V1,V2[,V3]",
                vals.len()
            ),
        ));
    }
    let parsed = vals
        .iter()
        .map(|v| {
            parse_cli_value(key, v)
                .map(|x| (v.to_string(), x))
                .map_err(|m| bad("--compare", s, m))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((key.to_string(), parsed))
}

/// Parses `--frames t1,t2,...` (seconds, ascending after sorting).
pub fn parse_times(s: &str) -> Result<Vec<f64>, ConfigError> {
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim) {
        match part.parse::<f64>() {
            Ok(t) if t.is_finite() && t >= 0.0 => v.push(t),
            _ => {
                return Err(bad(
                    "--frames",
                    s,
                    format!("`{part}` is not a time in seconds (>= 0)"),
                ))
            }
        }
    }
    if v.is_empty() || v.len() > MAX_STILLS {
        return Err(bad("--frames", s, format!("takes 1 to {MAX_STILLS} times")));
    }
    v.sort_by(f64::total_cmp);
    Ok(v)
}

/// The robots a request draws (one, or one per `--compare` value), after
/// every check on its input: nothing is simulated or written before.
pub fn sources(req: &Request) -> Result<Vec<Source>, RunError> {
    let (base, label) = if req.target.is_dir() {
        let Some(id) = req.id else {
            return Err(bad(
                "--id",
                req.target.display(),
                "animating a sweep folder needs --id N (the row of its results.csv)",
            )
            .into());
        };
        let (job, results, m) = crate::sweep_run::load_finished(&req.target, None, Vec::new())?;
        if id >= results.len() {
            return Err(bad(
                "--id",
                id,
                format!(
                    "the sweep has {} instances (0 to {})",
                    results.len(),
                    results.len() - 1
                ),
            )
            .into());
        }
        let mut cfg = job.cfg.clone();
        cfg.params = job.expanded.batch.instances[id].clone();
        cfg.sim = job.expanded.batch.sim.clone();
        if let Some(dt) = m.get("dt").and_then(|v| v.as_f64()) {
            cfg.sim.dt = dt;
        }
        cfg.sweep = None;
        for s in &req.sets {
            cfg.apply_set(s)?;
        }
        cfg.validate("--set")?;
        let values: Vec<String> = job
            .keys()
            .iter()
            .zip(&job.expanded.points[id])
            .map(|(k, v)| format!("{k} = {}", value_text(v)))
            .collect();
        let label = format!(
            "instance {id} ({} in the sweep): {}",
            results[id].status,
            values.join(", ")
        );
        (cfg, label)
    } else {
        if req.id.is_some() {
            return Err(bad(
                "--id",
                req.target.display(),
                "--id takes a sweep output folder, not a config file",
            )
            .into());
        }
        let cfg = Config::load(&req.target, &req.sets)?;
        let name = req
            .target
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let label = if req.sets.is_empty() {
            name
        } else {
            format!("{name}: {}", req.sets.join(", "))
        };
        (cfg, label)
    };
    let Some(cmp) = &req.compare else {
        return Ok(vec![Source {
            label,
            params: base.params,
            sim: base.sim,
        }]);
    };
    let (key, values) = parse_compare(cmp)?;
    values
        .into_iter()
        .map(|(raw, v)| {
            let mut c = base.clone();
            c.set(&key, v).map_err(|m| bad("--compare", cmp, m))?;
            c.validate("--compare")?;
            Ok(Source {
                label: format!("{key} = {raw}; {label}"),
                params: c.params,
                sim: c.sim,
            })
        })
        .collect()
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Num(x) => format!("{x}"),
        Value::Profile(p) => p.to_string(),
    }
}

/// What was written.
#[derive(Clone, Debug)]
pub struct Summary {
    pub files: Vec<PathBuf>,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub bytes: u64,
    pub wall_s: f64,
    /// Per robot: its label and its stop, if it stopped.
    pub runs: Vec<(String, Option<Stop>)>,
}

fn check_flags(req: &Request) -> Result<(), ConfigError> {
    if !(1..=MAX_FPS).contains(&req.fps) {
        return Err(bad("--fps", req.fps, format!("must be 1 to {MAX_FPS}")));
    }
    if !(req.speed.is_finite() && req.speed > 0.0 && req.speed <= 1000.0) {
        return Err(bad("--speed", req.speed, "must be in (0, 1000]"));
    }
    if req.leg >= 6 {
        return Err(bad("--leg", req.leg, "legs are 0 to 5"));
    }
    for (flag, v) in [("--from", req.from), ("--to", req.to)] {
        if let Some(t) = v {
            if !(t.is_finite() && t >= 0.0) {
                return Err(bad(flag, t, "must be a time in seconds (>= 0)"));
            }
        }
    }
    if let (Some(a), Some(b)) = (req.from, req.to) {
        if a >= b {
            return Err(bad("--from", a, format!("must be before --to = {b}")));
        }
    }
    if req.frames.is_some() && (req.from.is_some() || req.to.is_some()) {
        return Err(bad(
            "--frames",
            req.frames.as_deref().unwrap_or(""),
            "takes its own instants: leave out --from and --to",
        ));
    }
    Ok(())
}

fn check_out(path: &Path, force: bool) -> Result<(), ConfigError> {
    let io = |m: &str| ConfigError::Io {
        file: path.display().to_string(),
        message: m.into(),
    };
    if path.is_dir() {
        return Err(io("is a directory, not an output file"));
    }
    if path.exists() && !force {
        return Err(io(
            "exists: animate does not replace a file without --force",
        ));
    }
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => Err(io("its folder does not exist")),
        _ => Ok(()),
    }
}

/// The output of a request: `--out`, else `DIR/animate-ID.gif` for a sweep
/// folder, else `walk.gif` (a filmstrip: the same name as `.png`).
pub fn out_path(req: &Request) -> PathBuf {
    let p = match (&req.out, req.id) {
        (Some(o), _) => o.clone(),
        (None, Some(id)) if req.target.is_dir() => req.target.join(format!("animate-{id}.gif")),
        _ => PathBuf::from("walk.gif"),
    };
    if req.frames.is_some() {
        p.with_extension("png")
    } else {
        p
    }
}

/// Carries out a request: checks everything, simulates, writes the GIF or
/// the filmstrip.
pub fn run(req: &Request) -> Result<Summary, RunError> {
    let start = Instant::now();
    check_flags(req)?;
    let stills = req.frames.as_deref().map(parse_times).transpose()?;
    let srcs = sources(req)?;
    let out = out_path(req);
    let formats = crate::plot::formats();
    let files: Vec<PathBuf> = if stills.is_some() {
        let mut f = Vec::new();
        if formats.png {
            f.push(out.clone());
        }
        if formats.svg {
            f.push(out.with_extension("svg"));
        }
        f
    } else {
        vec![out.clone()]
    };
    for f in &files {
        check_out(f, req.force)?;
    }
    let total = srcs
        .iter()
        .map(|s| (s.sim.warmup_cycles + s.sim.eval_cycles) * s.params.cycle_time())
        .fold(0.0, f64::max);
    let times = match &stills {
        Some(t) => t.clone(),
        None => {
            let from = req.from.unwrap_or(0.0);
            let to = req.to.unwrap_or(total);
            if from >= to {
                return Err(bad(
                    "--from",
                    from,
                    format!("must be before the end of the run, t = {to} s"),
                )
                .into());
            }
            let step = req.speed / req.fps as f64;
            let n = ((to - from) / step + 1e-9).floor() as usize + 1;
            if n > MAX_FRAMES {
                return Err(bad(
                    "--to",
                    to,
                    format!(
                        "{n} frames, more than {MAX_FRAMES}: shorten the window (--from/--to), raise --speed or lower --fps"
                    ),
                )
                .into());
            }
            (0..n).map(|j| from + j as f64 * step).collect()
        }
    };
    if let Some(&last) = times.last().filter(|&&t| t > MAX_SIM_TIME) {
        return Err(bad(
            if stills.is_some() { "--frames" } else { "--to" },
            last,
            format!("simulates past {MAX_SIM_TIME} s: choose an earlier time"),
        )
        .into());
    }
    // the robots, in parallel (rayon), each sampled at the frame times
    use rayon::prelude::*;
    let sampled: Vec<Sampled> = srcs
        .par_iter()
        .map(|s| sample(&s.params, s.sim.dt, &times))
        .collect();
    let runs = srcs
        .iter()
        .zip(&sampled)
        .map(|(s, r)| (s.label.clone(), r.stop))
        .collect();
    let panels_at = |j: usize| -> Vec<Panel> {
        srcs.iter()
            .zip(&sampled)
            .map(|(s, r)| {
                let (pose, stop) = r.frame(j);
                Panel {
                    params: &s.params,
                    pose,
                    caption: caption_lines(&CaptionInput {
                        params: &s.params,
                        pose,
                        label: &s.label,
                        leg: req.leg,
                        stop,
                    }),
                    status: stop.map(|s| s.text()),
                }
            })
            .collect()
    };
    let style = Style::default();
    let (frames, width, height) = if let Some(t) = &stills {
        // a filmstrip: one row per robot, one column per instant
        let cols = if srcs.len() == 1 {
            t.len().min(4)
        } else {
            t.len()
        };
        let mut panels = Vec::new();
        for k in 0..srcs.len() {
            for j in 0..t.len() {
                panels.push(panels_at(j).swap_remove(k));
            }
        }
        let (w, h) = draw::grid_size(panels.len(), cols, STILL, &style);
        if formats.png {
            let (buf, w, h) = draw::render_rgb(&panels, cols, STILL, &style).map_err(run_err)?;
            draw::write_png(&out, &buf, w, h).map_err(run_err)?;
        }
        if formats.svg {
            let svg = draw::render_svg(&panels, cols, STILL, &style).map_err(run_err)?;
            gif::write_file(&out.with_extension("svg"), svg.as_bytes())?;
        }
        (t.len(), w, h)
    } else {
        // frames up to the last robot's stop, then one second held
        let hold = req.fps as usize;
        let n = sampled
            .iter()
            .map(|r| r.poses.len() + if r.stop.is_some() { hold } else { 0 })
            .max()
            .unwrap_or(0)
            .clamp(1, times.len());
        let size = if srcs.len() == 1 {
            PANEL
        } else {
            COMPARE_PANEL
        };
        let (w, h) = draw::grid_size(srcs.len(), 1, size, &style);
        let mut g = gif::GifBuilder::new(w, h, req.fps).map_err(run_err)?;
        for j in 0..n {
            let (buf, _, _) = draw::render_rgb(&panels_at(j), 1, size, &style).map_err(run_err)?;
            g.push_rgb(&buf).map_err(run_err)?;
        }
        let bytes = g.finish().map_err(run_err)?;
        gif::write_file(&out, &bytes)?;
        (n, w, h)
    };
    let bytes = files
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    Ok(Summary {
        files,
        frames,
        width,
        height,
        bytes,
        wall_s: start.elapsed().as_secs_f64(),
        runs,
    })
}

fn run_err(message: String) -> RunError {
    RunError::Io {
        path: "animate".into(),
        message,
    }
}

/// Draws the paper's Fig. 1 into `dir` (for `hexsweep figures`).
pub fn fig01(cfg: &Config, dir: &Path) -> Result<Vec<String>, RunError> {
    figure::draw_fig01(cfg, dir).map_err(|message| RunError::Io {
        path: dir.join("fig01-model.png").display().to_string(),
        message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fallen_robot_ends_on_a_caption_with_its_status() {
        // Kf_low = 0 collapses the robot (tests/cli_simulate.rs)
        let p = Params {
            kf_low: 0.0,
            ..Params::default()
        };
        let times: Vec<f64> = (0..=40).map(|j| j as f64 * 0.05).collect();
        let r = sample(&p, 1e-4, &times);
        let stop = r.stop.expect("Kf_low = 0 falls");
        assert_eq!(stop.status, Status::Fallen);
        assert!(r.poses.len() < times.len());
        let (pose, held) = r.frame(times.len() - 1);
        let lines = caption_lines(&CaptionInput {
            params: &p,
            pose,
            label: "control.kf_low = 0",
            leg: 0,
            stop: held,
        });
        let last = lines.last().unwrap();
        assert!(last.starts_with("FALLEN at t = "), "{lines:?}");
        assert!(last.contains(&format!("{:.3}", stop.at)));
        // a frame before the fall carries no status
        let (pose, held) = r.frame(0);
        assert!(held.is_none());
        let lines = caption_lines(&CaptionInput {
            params: &p,
            pose,
            label: "x",
            leg: 3,
            stop: held,
        });
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("t = 0.000 s"), "{lines:?}");
        assert!(lines[2].starts_with("leg 3 (right front)"), "{lines:?}");
    }

    #[test]
    fn an_upright_robot_is_sampled_at_every_time() {
        let p = Params::default();
        let times = [0.0, 0.1, 0.25, 0.5];
        let r = sample(&p, 1e-4, &times);
        assert!(r.stop.is_none());
        assert_eq!(r.poses.len(), 4);
        for (pose, t) in r.poses.iter().zip(times) {
            assert!((pose.t - t).abs() < 0.51e-4, "{} vs {t}", pose.t);
        }
    }

    #[test]
    fn compare_takes_two_or_three_values_of_a_known_key() {
        assert_eq!(parse_compare("control.kf_low=0.4,0.9").unwrap().1.len(), 2);
        assert_eq!(
            parse_compare("gait.profile=cycloid,sinusoid,cycloid")
                .unwrap()
                .1
                .len(),
            3
        );
        for bad in [
            "control.kf_low=0.4",
            "control.kf_low=0.1,0.2,0.3,0.4",
            "control.kf_lo=0.4,0.9",
            "control.kf_low",
            "control.kf_low=0.4,x",
        ] {
            assert!(parse_compare(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_times("0.5, 0.1").unwrap(), vec![0.1, 0.5]);
        assert!(parse_times("a").is_err() && parse_times("-1").is_err());
    }
}
