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

pub(crate) mod annotate;
pub mod draw;
pub mod figure;
pub(crate) mod geometry;
pub mod gif;
pub(crate) mod request;
mod sample;
pub mod style;

pub use request::Request;
pub(crate) use request::{out_path, parse_times, sources, Source};
pub use sample::sample;
pub(crate) use sample::{caption_lines, CaptionInput, Sampled, Stop};

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Arg, Error};
use crate::model::config::Config;
use request::{bad, check_flags, check_out};
use style::{Panel, Style};

pub(crate) use request::{MAX_FRAMES, MAX_SIM_TIME};

/// GIF panel size (px): one robot, and each panel of a comparison.
pub(crate) const PANEL: (u32, u32) = (640, 324);
pub(crate) const COMPARE_PANEL: (u32, u32) = (640, 270);
/// Filmstrip panel size (px).
pub(crate) const STILL: (u32, u32) = (480, 300);

/// What was written.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The files written: the GIF, or the filmstrip's PNG and SVG.
    pub files: Vec<PathBuf>,
    /// The frames of the GIF, or the instants of the filmstrip.
    pub frames: usize,
    /// The image's width, px.
    pub width: u32,
    /// The image's height, px.
    pub height: u32,
    /// The size of the files written, bytes, all together.
    pub bytes: u64,
    /// The wall time of the whole command (checks, simulation, encoding), s.
    pub wall_s: f64,
    /// Per robot: its label and its stop, if it stopped.
    pub runs: Vec<(String, Option<Stop>)>,
    /// Step-size warnings (`stability::batch_warning`), one per robot at most.
    pub warnings: Vec<String>,
    /// The labels of the robots whose step was chosen for them (a sweep
    /// row's own step, or refined with "auto"): each names its step.
    pub steps: Vec<String>,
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
    let files = out_files(&out, stills.is_some(), formats);
    for f in &files {
        check_out(f, req.force)?;
        // only a regular file is ever replaced (never a device or a pipe)
        crate::store::atomic::check_replaceable(f)?;
    }
    let times = frame_times(req, &srcs, stills.as_deref())?;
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
    let steps = srcs
        .iter()
        .filter(|s| s.own_step)
        .map(|s| s.label.clone())
        .collect();
    let robots = Robots {
        srcs: &srcs,
        sampled: &sampled,
        leg: req.leg,
    };
    let style = Style::default();
    let (frames, width, height) = match &stills {
        Some(t) => write_filmstrip(&robots, t.len(), &out, formats, &style)?,
        None => write_gif(&robots, req.fps, times.len(), &out, &style)?,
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
        steps,
    })
}

/// The files a request writes: the GIF, or the filmstrip in each format.
fn out_files(out: &Path, stills: bool, formats: crate::report::plot::Formats) -> Vec<PathBuf> {
    if !stills {
        return vec![out.to_path_buf()];
    }
    let mut f = Vec::new();
    if formats.png {
        f.push(out.to_path_buf());
    }
    if formats.svg {
        f.push(out.with_extension("svg"));
    }
    f
}

/// The simulated times drawn: the filmstrip's instants, or the GIF's frames
/// from `--from` to `--to` (default the longest run) at `--speed` / `--fps`;
/// none past `MAX_SIM_TIME`.
fn frame_times(req: &Request, srcs: &[Source], stills: Option<&[f64]>) -> Result<Vec<f64>, Error> {
    let total = srcs
        .iter()
        .map(|s| (s.sim.warmup_cycles + s.sim.eval_cycles) * s.params.cycle_time())
        .fold(0.0, f64::max);
    let times = match stills {
        Some(t) => t.to_vec(),
        None => {
            let from = req.from.unwrap_or(0.0);
            let to = req.to.unwrap_or(total);
            if from >= to {
                return Err(bad(
                    Arg::From,
                    from,
                    format!("must be before the end of the run, t = {to} s"),
                )
                .into());
            }
            let step = req.speed / req.fps as f64;
            let n = ((to - from) / step + 1e-9).floor() as usize + 1;
            if n > MAX_FRAMES {
                return Err(bad(
                    Arg::To,
                    to,
                    crate::error::text!(
                        format!("{n} frames, more than {MAX_FRAMES}: shorten the window ("),
                        Arg::From,
                        "/",
                        Arg::To,
                        "), raise ",
                        Arg::Speed,
                        " or lower ",
                        Arg::Fps
                    ),
                )
                .into());
            }
            (0..n).map(|j| from + j as f64 * step).collect()
        }
    };
    if let Some(&last) = times.last().filter(|&&t| t > MAX_SIM_TIME) {
        return Err(bad(
            if stills.is_some() {
                Arg::Frames
            } else {
                Arg::To
            },
            last,
            format!("simulates past {MAX_SIM_TIME} s: choose an earlier time"),
        )
        .into());
    }
    Ok(times)
}

/// The robots of a request, each sampled at the frame times.
struct Robots<'a> {
    srcs: &'a [Source],
    sampled: &'a [Sampled],
    /// The leg whose joint torques the captions show.
    leg: usize,
}

impl<'a> Robots<'a> {
    /// Each robot's panel at frame `j`.
    fn panels_at(&self, j: usize) -> Vec<Panel<'a>> {
        self.srcs
            .iter()
            .zip(self.sampled)
            .map(|(s, r)| {
                let (pose, stop) = r.frame(j);
                Panel {
                    params: &s.params,
                    pose,
                    caption: caption_lines(&CaptionInput {
                        params: &s.params,
                        pose,
                        label: &s.label,
                        leg: self.leg,
                        stop,
                    }),
                    status: stop.map(|s| s.text()),
                }
            })
            .collect()
    }
}

/// A filmstrip of `instants` in each format: one row per robot, one column
/// per instant (at most four columns for one robot). Returns the frames
/// and the size.
fn write_filmstrip(
    robots: &Robots,
    instants: usize,
    out: &Path,
    formats: crate::report::plot::Formats,
    style: &Style,
) -> Result<(usize, u32, u32), Error> {
    let cols = if robots.srcs.len() == 1 {
        instants.min(4)
    } else {
        instants
    };
    let mut panels = Vec::new();
    for k in 0..robots.srcs.len() {
        for j in 0..instants {
            panels.push(robots.panels_at(j).swap_remove(k));
        }
    }
    let (w, h) = draw::grid_size(panels.len(), cols, STILL, style);
    if formats.png {
        let (buf, w, h) = draw::render_rgb(&panels, cols, STILL, style).map_err(run_err)?;
        draw::write_png(out, &buf, w, h).map_err(run_err)?;
    }
    if formats.svg {
        let svg = draw::render_svg(&panels, cols, STILL, style).map_err(run_err)?;
        gif::write_file(&out.with_extension("svg"), svg.as_bytes())?;
    }
    Ok((instants, w, h))
}

/// The GIF of the robots stacked: frames up to the last robot's stop, then
/// one second held (at most `times` frames). Returns the frames and the
/// size.
fn write_gif(
    robots: &Robots,
    fps: u32,
    times: usize,
    out: &Path,
    style: &Style,
) -> Result<(usize, u32, u32), Error> {
    let hold = fps as usize;
    let n = robots
        .sampled
        .iter()
        .map(|r| r.poses.len() + if r.stop.is_some() { hold } else { 0 })
        .max()
        .unwrap_or(0)
        .clamp(1, times);
    let size = if robots.srcs.len() == 1 {
        PANEL
    } else {
        COMPARE_PANEL
    };
    let (w, h) = draw::grid_size(robots.srcs.len(), 1, size, style);
    let mut g = gif::GifBuilder::new(w, h, fps).map_err(run_err)?;
    for j in 0..n {
        let (buf, _, _) =
            draw::render_rgb(&robots.panels_at(j), 1, size, style).map_err(run_err)?;
        g.push_rgb(&buf).map_err(run_err)?;
    }
    let bytes = g.finish().map_err(run_err)?;
    gif::write_file(out, &bytes)?;
    Ok((n, w, h))
}

fn run_err(message: String) -> Error {
    Error::Output {
        path: "animate".into(),
        message: message.into(),
    }
}

/// Draws the paper's Fig. 1 into `dir` (for `hexsweep figures`).
pub fn fig01(cfg: &Config, dir: &Path) -> Result<Vec<String>, Error> {
    figure::draw_fig01(cfg, dir).map_err(|message| Error::Output {
        path: dir.join("fig01-model.png").display().to_string(),
        message: message.into(),
    })
}
