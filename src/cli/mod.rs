//! The command line's definitions (clap); one module per command, and the
//! helpers the commands share (`shared`).

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use hexsweep::backend::select::BackendChoice;

pub mod animate;
pub mod bench;
pub mod figures;
pub mod info;
pub mod merge;
pub mod plot;
pub mod progress;
pub mod serve;
pub mod shared;
pub mod simulate;
pub mod sweep;
pub mod tune;
pub mod words;

pub use shared::Result;

use figures::FiguresArgs;
use shared::EngineArgs;
use simulate::SimulateArgs;
use sweep::SweepArgs;
use tune::TuneArgs;
use words::keys_help;

#[derive(Parser, Debug)]
#[command(
    name = "hexsweep",
    version,
    about = "Batched hexapod simulation: dense landscapes of walking-robot performance indices",
    after_help = EXIT_CODES
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Formats of every plot: png, svg or png,svg (SVG beside each PNG,
    /// text as text).
    #[arg(long, global = true, value_name = "png,svg", default_value = "png,svg",
          value_parser = hexsweep::report::plot::parse_formats)]
    pub format: hexsweep::report::plot::Formats,
}

/// The exit statuses, as `--help` states them.
pub const EXIT_CODES: &str =
    "Exit status: 0 ok; 1 runtime failure; 2 bad input (config, flags, values); \
3 integrity refusal (a folder in use by another run, a foreign or corrupt output, a mixed resume); \
130 interrupted (continue with --resume).";

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate one robot and print its eight indices.
    #[command(after_long_help = keys_help())]
    Simulate(SimulateArgs),
    /// Measure throughput (instance-steps per second) on the paper's robot.
    Bench {
        /// Backends to measure (repeatable; default: cpu, and gpu when an adapter exists).
        #[arg(long = "backend", value_parser = shared::backend_parser())]
        backends: Vec<BackendChoice>,
        /// Instance counts (repeatable; default 1, 64, 1024, 16384, 131072).
        #[arg(long = "instances", value_parser = clap::value_parser!(u64).range(1..))]
        instances: Vec<u64>,
        /// Steps per run.
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Step size.
        #[arg(long, default_value_t = 1e-5)]
        dt: f64,
        /// Timed runs per measurement (the best is kept).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        repeats: u64,
        /// One JSON object per measurement, one per line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// List the GPU adapters wgpu finds (the indices `--adapter` takes).
    Info {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run a sweep (the config's [sweep] table, or --points) and write
    /// results.csv, manifest.json and one PNG per index into DIR.
    #[command(after_long_help = keys_help())]
    Sweep(SweepArgs),
    /// Draw the paper's Figs. 1 and 3-14 into DIR.
    Figures(FiguresArgs),
    /// Animate one robot as a GIF (or two or three, stacked, with
    /// --compare), or draw a PNG + SVG filmstrip of chosen instants
    /// (--frames); see docs/ANIMATE.md.
    #[command(after_long_help = keys_help())]
    Animate(animate::AnimateArgs),
    /// Brute-force tuning over the config's [sweep] grid: the gains that
    /// minimise the hip error J = eps_xH^2 + eps_yH^2.
    #[command(after_long_help = keys_help())]
    Tune(TuneArgs),
    /// Merge the shards of a sweep (DIR/shard-K-of-N/) into DIR/results.csv
    /// (or results.parquet), manifest.json and the plots, after checking
    /// every shard is present, complete and made from the same config.
    Merge {
        /// The --out directory the shards were written under.
        dir: PathBuf,
        /// Merge shards computed on different engines (backend or
        /// precision); the manifest records each shard's.
        #[arg(long)]
        allow_mixed: bool,
        /// The merged results table's format: csv or parquet (default: the
        /// first shard's).
        #[arg(long, value_name = "FORMAT", value_parser = shared::format_parser())]
        output_format: Option<hexsweep::Format>,
    },
    /// Re-draw the plots of a finished sweep from DIR/manifest.json and
    /// DIR/results.csv (e.g. with another --map/--fix), without simulating.
    Plot {
        /// A sweep's output directory.
        dir: PathBuf,
        /// The axis (KEY) or two axes (KEY,KEY) to plot; others fixed.
        #[arg(long, value_name = "KEY[,KEY]")]
        map: Option<String>,
        /// The value at which a non-plotted axis is fixed (default: its first).
        #[arg(long, value_name = "KEY=VALUE")]
        fix: Vec<String>,
        /// Draw into this folder instead of DIR (DIR is left as it is).
        #[arg(short = 'o', long, value_name = "OTHER")]
        out: Option<PathBuf>,
        /// Replace plots already in OTHER.
        #[arg(long)]
        force: bool,
    },
    /// Serve a local page and read-only JSON API over a sweep folder on
    /// 127.0.0.1: a finished one, or one whose sweep is in progress (its
    /// durable rows, refreshed as chunks land). The URL is printed; Ctrl-C
    /// stops it, exit status 0.
    Serve {
        /// A sweep's output directory (never written).
        dir: PathBuf,
        /// The port (0: a free one).
        #[arg(long, default_value_t = 0)]
        port: u16,
        /// Listen on this address instead of 127.0.0.1 (a warning: anyone
        /// who reaches it can read the sweep).
        #[arg(long, value_name = "ADDR")]
        host: Option<std::net::IpAddr>,
        /// Open the page in the desktop's browser.
        #[arg(long)]
        open: bool,
        /// Above this many rows the page is sent bins per screen cell
        /// (count, mean, min, max) instead of every row.
        #[arg(long, value_name = "ROWS", default_value_t = hexsweep::serve::BIN_ABOVE)]
        bin_above: usize,
    },
}
