//! `hexsweep animate`: one robot (or two or three under --compare) as a GIF,
//! or a PNG + SVG filmstrip of chosen instants (docs/ANIMATE.md).

use std::path::PathBuf;

use hexsweep::report::animate::{self, Request};

use super::shared::Result;

#[derive(clap::Args, Debug)]
pub struct AnimateArgs {
    /// A TOML config, or a finished sweep's output folder (with --id).
    pub target: PathBuf,
    /// The instance of the sweep folder to animate (its id in results.csv).
    #[arg(long, value_name = "N")]
    pub id: Option<usize>,
    /// Override a config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output file (default walk.gif, or DIR/animate-N.gif for a sweep
    /// folder; a filmstrip is written as .png and .svg).
    #[arg(short = 'o', long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Frames per second of playback (1 to 50).
    #[arg(long, value_name = "N", default_value_t = 25)]
    pub fps: u32,
    /// Playback speed: simulated seconds per second of playback.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub speed: f64,
    /// Start of the time window (simulated s; default 0).
    #[arg(long, value_name = "T")]
    pub from: Option<f64>,
    /// End of the time window (simulated s; default the config's run).
    #[arg(long, value_name = "T")]
    pub to: Option<f64>,
    /// The leg whose joint torques the caption shows (0 to 5).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub leg: usize,
    /// A filmstrip of these instants (PNG + SVG) instead of a GIF.
    #[arg(long, value_name = "T1,T2,...")]
    pub frames: Option<String>,
    /// The same robot under two or three values of one key, stacked.
    #[arg(long, value_name = "KEY=V1,V2[,V3]")]
    pub compare: Option<String>,
}

impl From<AnimateArgs> for Request {
    fn from(a: AnimateArgs) -> Request {
        Request {
            target: a.target,
            id: a.id,
            sets: a.set,
            out: a.out,
            force: a.force,
            fps: a.fps,
            speed: a.speed,
            from: a.from,
            to: a.to,
            leg: a.leg,
            frames: a.frames,
            compare: a.compare,
        }
    }
}

/// Runs an animation request; the closing line goes to stderr when
/// `quiet_stdout` (after `sweep --json`, whose stdout is one JSON object).
pub fn cmd_animate(req: Request, quiet_stdout: bool) -> Result {
    let s = animate::run(&req)?;
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    // the step each robot ran at, where it was chosen for it
    for label in &s.steps {
        eprintln!("animate: {label}");
    }
    for (label, stop) in &s.runs {
        if let Some(stop) = stop {
            eprintln!("{label}: {}", stop.text());
        }
    }
    let names: Vec<String> = s.files.iter().map(|f| f.display().to_string()).collect();
    let line = format!(
        "{}: {} frame{}, {}x{} px, {:.1} KiB, wall time {:.2} s",
        names.join(", "),
        s.frames,
        if s.frames == 1 { "" } else { "s" },
        s.width,
        s.height,
        s.bytes as f64 / 1024.0,
        s.wall_s
    );
    if quiet_stdout {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
    Ok(())
}
