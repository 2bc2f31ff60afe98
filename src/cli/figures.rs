//! `hexsweep figures`: the paper's Figs. 3-14.

use super::shared::Result;
use std::path::PathBuf;

use hexsweep::backend::select::BackendChoice;
use hexsweep::model::config::Config;
use hexsweep::report::figures;

use super::shared::{backend_parser, EngineArgs};

#[derive(clap::Args, Debug)]
pub struct FiguresArgs {
    /// Output directory.
    #[arg(short = 'o', long, value_name = "DIR")]
    pub out: PathBuf,
    /// Base config (default: the paper's parameters).
    #[arg(long, value_name = "CONFIG")]
    pub config: Option<PathBuf>,
    /// Override a config key for every figure (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Backend of the Kf_low sweep of Figs. 7-10.
    #[arg(long, value_parser = backend_parser(), default_value = "auto")]
    pub backend: BackendChoice,
    /// Points of the Kf_low sweep (0 to 0.9 inclusive) of Figs. 7-10 (181:
    /// those of configs/fig7-10.toml).
    #[arg(long, default_value_t = 181, value_parser = clap::value_parser!(u64).range(2..))]
    pub kf_steps: u64,
    /// Time step of the Kf_low sweep of Figs. 7-10: "auto" (each instance
    /// refined, as sim.dt = "auto" and the main job) or seconds.
    #[arg(long, default_value = "auto", value_parser = parse_sweep_dt)]
    pub sweep_dt: SweepDt,
    /// Replace figures already in DIR.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

/// `--sweep-dt`: None for "auto".
#[derive(Clone, Copy, Debug)]
pub struct SweepDt(Option<f64>);

fn parse_sweep_dt(s: &str) -> std::result::Result<SweepDt, String> {
    if s == "auto" {
        return Ok(SweepDt(None));
    }
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v > 0.0)
        .map(|v| SweepDt(Some(v)))
        .ok_or_else(|| format!("{s}: expected \"auto\" or a positive number of seconds"))
}

pub fn cmd_figures(a: FiguresArgs) -> Result<()> {
    a.engine.check()?;
    let cfg = match &a.config {
        Some(p) => Config::load(p, &a.set)?,
        None => {
            let mut cfg = Config::default();
            for s in &a.set {
                cfg.apply_set(s)?;
            }
            cfg.validate("--set")?;
            cfg
        }
    };
    if let (Some(p), Some(_)) = (&a.config, &cfg.sweep) {
        eprintln!(
            "note: the [sweep] of {} is not used: figures runs its own Kf_low sweep of Figs. 7-10 (0 to 0.9, --kf-steps {} points), on the config's other settings",
            p.display(),
            a.kf_steps
        );
    }
    let opts = figures::FigureOptions {
        kf_steps: a.kf_steps as usize,
        sweep_dt: a.sweep_dt.0,
    };
    figures::check(&cfg, &opts)?;
    let earlier = figures::check_out_dir(&a.out, a.force)?;
    let job = figures::kf_job(&cfg, &opts)?;
    let b = super::shared::select_backend(a.backend, &a.engine.options())?;
    let printer = super::progress::Printer::new(false);
    // Figs. 7-10's sweep goes through the one sweep pipeline, in memory:
    // its rows only (no step check or spot checks, as before)
    let run = hexsweep::run_in_memory(
        &job,
        b.as_ref(),
        &hexsweep::RunOptions {
            step_samples: 0,
            verify: 0,
            label: Some("Kf_low sweep"),
            observer: Some(&printer),
            ..hexsweep::RunOptions::default()
        },
    )?;
    let kf = figures::KfRows::new(&job, run.refined, run.tally.as_ref(), &b.describe());
    let drawn = figures::draw_all(&cfg, &opts, &kf, &a.out, &earlier)?;
    eprintln!("{}", drawn.time_series);
    eprintln!("{}", drawn.sweep);
    println!("{}: {}", a.out.display(), drawn.files.join(", "));
    Ok(())
}
