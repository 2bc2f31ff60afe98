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

pub mod annotate;
pub mod draw;
pub mod figure;
pub mod geometry;
pub mod gif;
mod request;
mod sample;
pub mod style;

pub use request::{out_path, parse_compare, parse_times, sources, Request, Source};
pub use sample::{caption_lines, sample, CaptionInput, Sampled, Stop, LEG_NAMES};

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::Error;
use crate::model::config::Config;
use request::{bad, check_flags, check_out};
use style::{Panel, Style};

pub use request::{MAX_FPS, MAX_FRAMES, MAX_SIM_TIME, MAX_STILLS};

/// GIF panel size (px): one robot, and each panel of a comparison.
pub const PANEL: (u32, u32) = (640, 324);
pub const COMPARE_PANEL: (u32, u32) = (640, 270);
/// Filmstrip panel size (px).
pub const STILL: (u32, u32) = (480, 300);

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
    /// Step-size warnings (`stability::batch_warning`), one per robot at most.
    pub warnings: Vec<String>,
}

/// Carries out a request: checks everything, simulates, writes the GIF or
/// the filmstrip.
pub fn run(req: &Request) -> Result<Summary, Error> {
    let start = Instant::now();
    check_flags(req)?;
    let stills = req.frames.as_deref().map(parse_times).transpose()?;
    let srcs = sources(req)?;
    let out = out_path(req);
    let formats = crate::report::plot::formats();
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
        // only a regular file is ever replaced (never a device or a pipe)
        crate::store::atomic::check_replaceable(f)?;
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
    let warnings = srcs
        .iter()
        .filter_map(|s| {
            crate::model::stability::batch_warning(std::slice::from_ref(&s.params), s.sim.dt)
        })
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
        warnings,
    })
}

fn run_err(message: String) -> Error {
    Error::Io {
        path: "animate".into(),
        message,
    }
}

/// Draws the paper's Fig. 1 into `dir` (for `hexsweep figures`).
pub fn fig01(cfg: &Config, dir: &Path) -> Result<Vec<String>, Error> {
    figure::draw_fig01(cfg, dir).map_err(|message| Error::Io {
        path: dir.join("fig01-model.png").display().to_string(),
        message,
    })
}
