//! Running a sweep end to end: the job (points, plot plan, Pareto request)
//! checked before anything is created, the batch run with a progress
//! report, and the outputs: `results.csv`, `manifest.json`, one PNG and SVG per
//! index, and `pareto.csv`/`pareto.png`.
//!
//! Outputs are written to temporary names and renamed at the end, the
//! manifest last, so an interrupted run leaves nothing that looks complete.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Instant, SystemTime};

use crate::backend::batch::{Backend, Batch, InstanceResult, Status};
use crate::error::{ConfigError, Error, IntegrityError};
use crate::model::config::{parse_cli_value, Config};
use crate::model::indices::INDEX_NAMES;
use crate::model::params::Value;
use crate::report::plot::{self, Curve, Heatmap, LineFigure, Panel, Scatter};
use crate::store::chunked;
use crate::store::shard::Shard;
use crate::sweep::def::{self, Mode, SweepDef};
use crate::sweep::expand::Expanded;
use crate::sweep::step_check;

/// What one axis of a job looks like to the plots.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisInfo {
    pub key: String,
    /// Distinct values in order (grid values, or first-seen order).
    pub values: Vec<Value>,
    pub log: bool,
    pub numeric: bool,
}

/// How the results are drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum PlotPlan {
    /// One line figure per index against axis `x`, one curve per value of
    /// `series` (if any); the other axes fixed.
    Lines {
        x: usize,
        series: Option<usize>,
        fixed: Vec<(usize, Value)>,
        /// Points are scattered samples (markers, sorted by x).
        scattered: bool,
    },
    /// One heat map per index over axes `x` and `y`; the others fixed.
    Heat {
        x: usize,
        y: usize,
        fixed: Vec<(usize, Value)>,
    },
    /// Scattered samples (random, lhs, points) over axes `x` and `y`,
    /// coloured by each index.
    Samples { x: usize, y: usize },
    /// Nothing to draw (with the reason).
    None(String),
}

/// A sweep, ready to run.
#[derive(Clone, Debug)]
pub struct Job {
    pub cfg: Config,
    pub file: String,
    /// The sweep definition as recorded in the manifest.
    pub definition: serde_json::Value,
    pub axes: Vec<AxisInfo>,
    pub expanded: Expanded,
    pub plan: PlotPlan,
    pub pareto: Option<(usize, usize)>,
}

/// Options of a sweep job (from the command line).
#[derive(Clone, Debug, Default)]
pub struct JobOptions {
    pub points: Option<PathBuf>,
    pub map: Option<String>,
    pub fix: Vec<String>,
    pub pareto: Option<String>,
    /// The `--set KEY=VALUE` overrides the config was loaded with (a swept
    /// key among them is an error: the axis would override it).
    pub sets: Vec<String>,
}

/// The distinct values of `values`, in first-seen order, in linear time.
pub fn distinct_values<'a>(values: impl IntoIterator<Item = &'a Value>) -> Vec<Value> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for v in values {
        let key = match v {
            // 0.0 and -0.0 are one value (as `==` has it)
            Value::Num(x) => (0u8, if *x == 0.0 { 0 } else { x.to_bits() }),
            Value::Profile(p) => (1u8, *p as u64),
        };
        if seen.insert(key) {
            out.push(v.clone());
        }
    }
    out
}

/// The largest number of instance-steps a sweep may hold (about 30 years
/// of the fastest backend): beyond it no machine can run it.
pub const MAX_SWEEP_INSTANCE_STEPS: f64 = 1e18;

/// Refuses a key reached twice: a `--set` of a swept key, or a points
/// column that is also a `[sweep.axes]` axis.
fn check_twice(
    cfg: &Config,
    file: &str,
    opts: &JobOptions,
    keys: &[String],
) -> Result<(), ConfigError> {
    for a in &opts.sets {
        let (k, raw) = crate::model::config::parse_assignment(a)?;
        if keys.contains(&k) {
            let whence = match &opts.points {
                Some(p) => format!("a column of {}", p.display()),
                None => format!("an axis of [sweep.axes] in {file}"),
            };
            return Err(ConfigError::key(
                "--set",
                &k,
                raw,
                format!(
                    "{k} is swept ({whence}): the sweep's values would override --set; remove one"
                ),
            ));
        }
    }
    if let (Some(p), Some(table)) = (&opts.points, cfg.sweep.as_ref()) {
        for (k, spell) in def::raw_axis_keys(table) {
            if keys.contains(&k) {
                return Err(ConfigError::key(
                    &p.display().to_string(),
                    &k,
                    "(header)",
                    format!("{k} is both a column here and an axis in {file} ({spell}); --points runs its rows and ignores [sweep]: remove one"),
                ));
            }
        }
    }
    Ok(())
}

impl Job {
    /// Builds and checks a job: every instance validated, `--map`, `--fix`
    /// and `--pareto` checked. Creates nothing.
    pub fn new(cfg: Config, file: &str, opts: &JobOptions) -> Result<Job, ConfigError> {
        let (definition, axes, expanded, grid) = match &opts.points {
            Some(path) => {
                let pfile = path.display().to_string();
                let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
                    file: pfile.clone(),
                    message: e.to_string(),
                })?;
                let pts = crate::sweep::points_csv::parse_points_csv(&text, &pfile)?;
                check_twice(&cfg, file, opts, &pts.keys)?;
                crate::sweep::expand::check_memory(
                    pts.points.len(),
                    pts.keys.len(),
                    &pfile,
                    "(rows)",
                )?;
                let ex = crate::sweep::expand::expand(&cfg, &pts.keys, pts.points, &pfile)?;
                let axes = pts
                    .keys
                    .iter()
                    .enumerate()
                    .map(|(a, k)| {
                        let values = distinct_values(ex.points.iter().map(|p| &p[a]));
                        AxisInfo {
                            key: k.clone(),
                            numeric: crate::model::keys::key_kind(k)
                                != Some(crate::model::keys::KeyKind::Profile),
                            values,
                            log: false,
                        }
                    })
                    .collect();
                let def = serde_json::json!({
                    "points": pfile,
                    "keys": pts.keys,
                    "rows": ex.points.len(),
                });
                (def, axes, ex, false)
            }
            None => {
                if let Some(t) = cfg.sweep.as_ref() {
                    let keys: Vec<String> =
                        def::raw_axis_keys(t).into_iter().map(|(k, _)| k).collect();
                    check_twice(&cfg, file, opts, &keys)?;
                }
                let (def, ex) = crate::sweep::expand::expand_config(&cfg, file)?;
                let axes = axis_infos(&def);
                let json = serde_json::to_value(cfg.sweep.as_ref()).unwrap_or_default();
                (json, axes, ex, def.mode == Mode::Grid)
            }
        };
        let work: f64 = (0..expanded.batch.instances.len())
            .map(|i| expanded.batch.windows(i).total() as f64)
            .sum();
        if work > MAX_SWEEP_INSTANCE_STEPS {
            return Err(ConfigError::key(
                file,
                "instance-steps",
                format!("{work:.3e}"),
                format!("more than {MAX_SWEEP_INSTANCE_STEPS:.0e}: no machine can run this sweep (fewer instances, fewer cycles or a larger sim.dt)"),
            ));
        }
        let fixes = parse_fixes(&opts.fix, &axes)?;
        let plan = plan_plots(&axes, grid, opts.map.as_deref(), &fixes)?;
        let pareto = match &opts.pareto {
            None => None,
            Some(s) => {
                let names: Vec<&str> = s.split(',').map(str::trim).collect();
                if names.len() != 2 {
                    return Err(ConfigError::key(
                        "--pareto",
                        "--pareto",
                        s,
                        "expected two indices, e.g. eps_xH,E_av",
                    ));
                }
                let a = crate::sweep::tune::index_position(names[0], "--pareto")?;
                let b = crate::sweep::tune::index_position(names[1], "--pareto")?;
                if a == b {
                    return Err(ConfigError::key(
                        "--pareto",
                        "--pareto",
                        s,
                        "expected two different indices",
                    ));
                }
                Some((a, b))
            }
        };
        Ok(Job {
            cfg,
            file: file.to_string(),
            definition,
            axes,
            expanded,
            plan,
            pareto,
        })
    }

    pub fn keys(&self) -> &[String] {
        &self.expanded.keys
    }
}

/// Axis descriptions of a parsed sweep.
pub fn axis_infos(def: &SweepDef) -> Vec<AxisInfo> {
    def.axes
        .iter()
        .map(|a| {
            let values = distinct_values(a.grid_values().iter());
            AxisInfo {
                key: a.key.clone(),
                values,
                log: a.is_log(),
                numeric: a.is_numeric(),
            }
        })
        .collect()
}

/// "not a swept key", with the closest axis as a did-you-mean and the axes.
fn not_an_axis(k: &str, axes: &[AxisInfo]) -> String {
    let best = axes
        .iter()
        .map(|a| (a.key.as_str(), strsim::jaro_winkler(k, &a.key)))
        .filter(|(_, s)| *s > 0.8)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k);
    let list = axes
        .iter()
        .map(|a| a.key.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    match best {
        Some(b) => format!("not a swept key (did you mean `{b}`? axes: {list})"),
        None => format!("not a swept key (axes: {list})"),
    }
}

/// The values of an axis nearest to `x` (the one below and the one above).
fn nearest_values(axis: &AxisInfo, x: f64) -> String {
    let nums: Vec<f64> = axis
        .values
        .iter()
        .filter_map(|v| match v {
            Value::Num(y) => Some(*y),
            _ => None,
        })
        .collect();
    let below = nums
        .iter()
        .copied()
        .filter(|y| *y < x)
        .max_by(|a, b| a.total_cmp(b));
    let above = nums
        .iter()
        .copied()
        .filter(|y| *y > x)
        .min_by(|a, b| a.total_cmp(b));
    let near: Vec<String> = [below, above]
        .iter()
        .flatten()
        .map(|v| v.to_string())
        .collect();
    format!(
        "not a value of the axis; nearest: {} ({} values from {} to {})",
        near.join(" and "),
        nums.len(),
        nums.iter().copied().fold(f64::INFINITY, f64::min),
        nums.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    )
}

fn parse_fixes(fix: &[String], axes: &[AxisInfo]) -> Result<Vec<(usize, Value)>, ConfigError> {
    let mut out = Vec::new();
    for f in fix {
        let (k, raw) = f
            .split_once('=')
            .ok_or_else(|| ConfigError::key("--fix", f, "", "expected KEY=VALUE"))?;
        let (k, raw) = (k.trim(), raw.trim());
        let a = axes
            .iter()
            .position(|x| x.key == k)
            .ok_or_else(|| ConfigError::key("--fix", k, raw, not_an_axis(k, axes)))?;
        let v = parse_cli_value(k, raw).map_err(|m| ConfigError::key("--fix", k, raw, m))?;
        // the nearest value of the axis
        let chosen = match &v {
            Value::Num(x) => axes[a]
                .values
                .iter()
                .filter_map(|w| match w {
                    Value::Num(y) => Some((w.clone(), (y - x).abs())),
                    _ => None,
                })
                .min_by(|p, q| p.1.total_cmp(&q.1))
                .filter(|(_, d)| *d <= 1e-9 * x.abs().max(1.0))
                .map(|(w, _)| w),
            Value::Profile(_) => axes[a].values.iter().find(|w| **w == v).cloned(),
        };
        let chosen = chosen.ok_or_else(|| {
            if let Value::Num(x) = v {
                return ConfigError::key("--fix", k, raw, nearest_values(&axes[a], x));
            }
            ConfigError::key(
                "--fix",
                k,
                raw,
                format!(
                    "not a value of the axis (values: {})",
                    axes[a]
                        .values
                        .iter()
                        .take(8)
                        .map(|v| v.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        out.push((a, chosen));
    }
    Ok(out)
}

/// Chooses what to draw (see `PlotPlan`). Without `--map`: one varying
/// numeric axis (with at most one varying list of profiles) gives line
/// figures; two or more give heat maps over the first two varying numeric
/// axes, the others fixed at their first value or at `--fix`.
pub fn plan_plots(
    axes: &[AxisInfo],
    grid: bool,
    map: Option<&str>,
    fixes: &[(usize, Value)],
) -> Result<PlotPlan, ConfigError> {
    let fixed_except = |used: &[usize]| -> Vec<(usize, Value)> {
        (0..axes.len())
            .filter(|a| !used.contains(a))
            .map(|a| {
                let v = fixes
                    .iter()
                    .find(|(b, _)| *b == a)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_else(|| axes[a].values[0].clone());
                (a, v)
            })
            .collect()
    };
    let chosen: Vec<usize> = match map {
        Some(m) => {
            let keys: Vec<&str> = m.split(',').map(str::trim).collect();
            if keys.is_empty() || keys.len() > 2 {
                return Err(ConfigError::key(
                    "--map",
                    "--map",
                    m,
                    "expected KEY or KEY,KEY",
                ));
            }
            let mut idx = Vec::new();
            for k in keys {
                let a = axes
                    .iter()
                    .position(|x| x.key == k)
                    .ok_or_else(|| ConfigError::key("--map", k, m, not_an_axis(k, axes)))?;
                if idx.contains(&a) {
                    return Err(ConfigError::key("--map", k, m, "named twice"));
                }
                idx.push(a);
            }
            if idx.iter().all(|&a| !axes[a].numeric) {
                return Err(ConfigError::key(
                    "--map",
                    "--map",
                    m,
                    "needs at least one numeric axis",
                ));
            }
            idx
        }
        None => {
            let varying: Vec<usize> = (0..axes.len())
                .filter(|&a| axes[a].values.len() > 1)
                .collect();
            let num: Vec<usize> = varying
                .iter()
                .copied()
                .filter(|&a| axes[a].numeric)
                .collect();
            let cat: Vec<usize> = varying
                .iter()
                .copied()
                .filter(|&a| !axes[a].numeric)
                .collect();
            match (num.len(), cat.len()) {
                (0, _) => return Ok(PlotPlan::None("no numeric axis varies".into())),
                (1, _) => {
                    let mut v = vec![num[0]];
                    v.extend(cat.first());
                    v
                }
                _ => vec![num[0], num[1]],
            }
        }
    };
    if !grid {
        let x = chosen
            .iter()
            .copied()
            .find(|&a| axes[a].numeric)
            .unwrap_or(chosen[0]);
        let series = chosen.iter().copied().find(|&a| a != x && !axes[a].numeric);
        if chosen.len() == 2 && series.is_none() {
            return Ok(PlotPlan::Samples {
                x: chosen[0],
                y: chosen[1],
            });
        }
        // scattered samples: no other axis can be held fixed
        return Ok(PlotPlan::Lines {
            x,
            series,
            fixed: Vec::new(),
            scattered: true,
        });
    }
    Ok(match chosen.as_slice() {
        [x] => PlotPlan::Lines {
            x: *x,
            series: None,
            fixed: fixed_except(&[*x]),
            scattered: false,
        },
        [a, b] if axes[*a].numeric && axes[*b].numeric => PlotPlan::Heat {
            x: *a,
            y: *b,
            fixed: fixed_except(&[*a, *b]),
        },
        [a, b] => {
            let (x, s) = if axes[*a].numeric { (*a, *b) } else { (*b, *a) };
            PlotPlan::Lines {
                x,
                series: Some(s),
                fixed: fixed_except(&[x, s]),
                scattered: false,
            }
        }
        _ => PlotPlan::None("nothing chosen".into()),
    })
}

/// The progress report on stderr: an indicatif bar on a terminal, plain
/// lines (about every 5 % or 10 s) otherwise.
pub struct ProgressReport {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    instances: u64,
    done: AtomicU64,
    start: Instant,
    last_line: Mutex<(Instant, u64)>,
    quiet: bool,
}

impl ProgressReport {
    /// `total` instance-steps over `instances` instances.
    pub fn new(total: u64, instances: u64, label: &str) -> Self {
        let quiet = std::env::var_os("HEXSWEEP_NO_PROGRESS").is_some();
        let bar = if !quiet && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(total.max(1));
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar:.cyan/blue} {percent:>3}% {msg} (ETA {eta})",
            ) {
                b.set_style(style.progress_chars("█▉▊▋▌▍▎▏ "));
            }
            b.set_prefix(label.to_string());
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            Some(b)
        } else {
            None
        };
        ProgressReport {
            bar,
            total: total.max(1),
            instances,
            done: AtomicU64::new(0),
            start: Instant::now(),
            last_line: Mutex::new((Instant::now(), 0)),
            quiet,
        }
    }

    fn instances_done(&self, steps: u64) -> u64 {
        ((steps as u128 * self.instances as u128) / self.total as u128) as u64
    }

    /// Records `steps` more instance-steps done.
    pub fn advance(&self, steps: u64) {
        let done = self.done.fetch_add(steps, Ordering::Relaxed) + steps;
        let el = self.start.elapsed().as_secs_f64().max(1e-9);
        let inst = self.instances_done(done);
        if let Some(b) = &self.bar {
            b.set_position(done);
            b.set_message(format!(
                "{inst}/{} instances, {:.1} inst/s",
                self.instances,
                inst as f64 / el
            ));
        } else if !self.quiet {
            let mut last = self.last_line.lock().unwrap_or_else(|e| e.into_inner());
            let pct = done * 100 / self.total;
            let since = last.0.elapsed().as_secs_f64();
            if (pct >= last.1 + 5 && since >= 1.0) || since >= 10.0 || done >= self.total {
                *last = (Instant::now(), pct);
                let rate = inst as f64 / el;
                let left = if done > 0 {
                    el * (self.total - done.min(self.total)) as f64 / done as f64
                } else {
                    f64::NAN
                };
                eprintln!(
                    "progress: {inst}/{} instances ({pct}%), {rate:.1} inst/s, {:.0} s elapsed, ~{left:.0} s left",
                    self.instances, el
                );
            }
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// A summary of a finished run.
#[derive(Clone, Debug)]
pub struct Summary {
    pub instances: usize,
    pub diverged: usize,
    pub fallen: usize,
    /// The step check of the run (None with `--no-step-check`).
    pub step_check: Option<crate::sweep::step_check::StepCheck>,
    /// Warnings of the step check and the spot checks (also printed).
    pub warnings: Vec<String>,
    pub instance_steps: u64,
    /// The instance-steps this process computed (less after a resume).
    pub instance_steps_run: u64,
    pub wall_s: f64,
    pub files: Vec<String>,
    pub notes: Vec<String>,
    /// One result per instance, in sweep order.
    pub results: Vec<InstanceResult>,
}

const OUTPUTS: [&str; 5] = [
    "results.csv",
    "manifest.json",
    "pareto.csv",
    "pareto.png",
    "pareto.svg",
];

/// Whether `dir` holds the results of an earlier run.
pub fn holds_results(dir: &Path) -> bool {
    OUTPUTS[..2].iter().any(|f| dir.join(f).exists())
}

/// Whether a file name is one that this tool writes into an output folder.
pub fn is_own_output(name: &str) -> bool {
    OUTPUTS.contains(&name)
        || INDEX_NAMES
            .iter()
            .any(|n| name == format!("{n}.png") || name == format!("{n}.svg"))
        || name == chunked::PARTIAL
        || name == chunked::PROGRESS
}

/// The manifest of `dir` when it is one this tool wrote (a JSON object with
/// `hexsweep_version` and a known `command`): `Ok(None)` when there is none,
/// an integrity refusal when there is another file by that name.
pub fn own_manifest(dir: &Path) -> Result<Option<serde_json::Value>, IntegrityError> {
    let path = dir.join("manifest.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(IntegrityError::new(
                path.display(),
                format!("unreadable: {e}"),
            ))
        }
    };
    let m: Option<serde_json::Value> = serde_json::from_str(&text).ok();
    match m {
        Some(m)
            if m.get("hexsweep_version").is_some()
                && matches!(
                    m.get("command").and_then(|c| c.as_str()),
                    Some("sweep" | "merge" | "tune")
                ) =>
        {
            Ok(Some(m))
        }
        _ => Err(IntegrityError::new(
            path.display(),
            "was not written by hexsweep; it and the files it may list are left alone (remove them yourself to use this folder)",
        )),
    }
}

/// The files of an earlier run that `--force` may delete: the fixed outputs
/// and those its (own) manifest lists, but only names this tool writes, and
/// never the files of the job being run (its config or points file).
fn previous_outputs(dir: &Path, keep: &[PathBuf]) -> Result<Vec<PathBuf>, IntegrityError> {
    let manifest = own_manifest(dir)?;
    let progress = chunked::read_progress(dir).ok().flatten();
    if manifest.is_none() && progress.is_none() && dir.join("results.csv").exists() {
        return Err(IntegrityError::new(
            dir.join("results.csv").display(),
            "no manifest.json or progress.json of hexsweep accounts for it; --force will not delete it (remove it yourself)",
        ));
    }
    let mut names: Vec<String> = OUTPUTS.iter().map(|f| f.to_string()).collect();
    if let Some(files) = manifest
        .as_ref()
        .and_then(|m| m.get("files"))
        .and_then(|f| f.as_array())
    {
        names.extend(files.iter().filter_map(|f| f.as_str()).map(String::from));
    }
    let keep: Vec<PathBuf> = keep.iter().filter_map(|k| k.canonicalize().ok()).collect();
    let mut v = Vec::new();
    for n in names {
        if !is_own_output(&n) {
            continue;
        }
        let p = dir.join(&n);
        if p.canonicalize().is_ok_and(|c| keep.contains(&c)) {
            continue;
        }
        if !v.contains(&p) {
            v.push(p);
        }
    }
    Ok(v)
}

/// Checks the output directory before anything runs: an existing directory
/// with results, or with an interrupted run, is refused unless `force`.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "exists and is not a directory".into(),
        });
    }
    if !force && dir.join(chunked::PROGRESS).exists() {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message:
                "holds an interrupted run (continue it with --resume, or replace it with --force)"
                    .into(),
        });
    }
    if holds_results(dir) && !force {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "holds the results of an earlier run (use --force to replace them)".into(),
        });
    }
    Ok(())
}

/// A shard's parent folder must not hold the results of an unsharded run
/// (a later `merge` would replace them).
fn check_shard_parent(base: &Path) -> Result<(), IntegrityError> {
    let m = own_manifest(base)?;
    let merged = m
        .as_ref()
        .and_then(|m| m.get("command"))
        .and_then(|c| c.as_str())
        == Some("merge");
    if !merged
        && (m.is_some()
            || base.join("results.csv").exists()
            || base.join(chunked::PROGRESS).exists())
    {
        return Err(IntegrityError::new(
            base.display(),
            "holds the results of an unsharded run; its shards (and their merge) would replace them: give the shards a folder of their own",
        ));
    }
    Ok(())
}

/// How a sweep runs: durability, resumption, sharding, fallback.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Replace the results of an earlier run.
    pub force: bool,
    /// Continue an interrupted run (or start one if none is there).
    pub resume: bool,
    /// Instances per durable chunk (None: about `CHUNK_INSTANCE_STEPS`).
    pub chunk: Option<usize>,
    /// Run only this shard, into `DIR/shard-K-of-N`.
    pub shard: Option<Shard>,
    /// The backend that takes over the remaining chunks if `backend` fails.
    pub fallback: Option<&'a dyn Backend>,
    /// Set (by Ctrl-C) to stop after the current chunk.
    pub stop: Option<&'a AtomicBool>,
    /// The step-size check: instances sampled and rerun at dt/2 and dt/4
    /// (0: no check; `sim.dt = "auto"` samples `DEFAULT_SAMPLES` then).
    pub step_samples: usize,
    /// f32 spot checks: instances of an f32 run rerun on `verify_backend`
    /// (0: none).
    pub verify: usize,
    /// The f64 backend of the spot checks.
    pub verify_backend: Option<&'a dyn Backend>,
    /// Let `resume` continue on another engine (backend, precision) than
    /// the run was started on; the manifest then records each chunk's.
    pub allow_mixed: bool,
}

/// A sweep's instance `id` described by its swept values, for messages:
/// ` (control.kf_low = 0.215)`.
pub fn describe_instance(job: &Job, id: usize) -> String {
    match job.expanded.points.get(id) {
        Some(p) if !p.is_empty() => {
            let kv: Vec<String> = job
                .keys()
                .iter()
                .zip(p)
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            format!(" ({})", kv.join(", "))
        }
        _ => String::new(),
    }
}

/// Default chunk size, in instance-steps: a few seconds on a CPU, well under
/// a second on a GPU; each chunk is made durable before the next starts.
pub const CHUNK_INSTANCE_STEPS: u64 = 200_000_000;

/// A short hash of everything that determines a sweep's results: the
/// resolved config, the sweep definition, and every instance's swept values.
pub fn fingerprint(job: &Job) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(crate::store::manifest::resolved_config_json(&job.cfg).to_string());
    h.update(job.definition.to_string());
    for k in job.keys() {
        h.update(k.as_bytes());
        h.update([0]);
    }
    for pt in &job.expanded.points {
        for v in pt {
            h.update(v.to_string());
            h.update([0]);
        }
        h.update([1]);
    }
    h.finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Runs a checked job on `backend`, writing into `dir`.
pub fn run_job(
    job: &Job,
    backend: &dyn Backend,
    dir: &Path,
    force: bool,
) -> Result<Summary, Error> {
    run_job_with(
        job,
        backend,
        dir,
        &RunOptions {
            force,
            ..RunOptions::default()
        },
    )
}

/// Runs a checked job on `backend` into `dir` (or its shard's directory), in
/// durable chunks (`chunked::ChunkedRun`): a run killed at any point resumes
/// with `opts.resume`, and `results.csv` exists only once complete.
pub fn run_job_with(
    job: &Job,
    backend: &dyn Backend,
    base: &Path,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let dir_buf = match opts.shard {
        Some(sh) => base.join(sh.dir_name()),
        None => base.to_path_buf(),
    };
    let dir = dir_buf.as_path();
    let fp = fingerprint(job);
    if opts.shard.is_some() {
        check_shard_parent(base)?;
    }
    if dir.exists() && !dir.is_dir() {
        check_out_dir(dir, opts.force)?;
    }
    // the folder is this run's alone from here on
    let created = !dir.exists();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let lock = match crate::store::lock::lock_dir(dir) {
        Ok(l) => l,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            return Err(e.into());
        }
    };
    let interrupted = chunked::read_progress(dir).ok().flatten();
    if opts.resume {
        if interrupted.is_none() && holds_results(dir) {
            if dir.join("results.csv").exists() && dir.join("manifest.json").exists() {
                let m: serde_json::Value = std::fs::read_to_string(dir.join("manifest.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok())
                    .unwrap_or_default();
                if m.get("config_hash").and_then(|h| h.as_str()) != Some(fp.as_str()) {
                    return Err(IntegrityError::new(
                        dir.display(),
                        "holds the complete results of a different config or sweep; --resume refuses it (use --force to replace them)",
                    )
                    .into());
                }
                return Err(Error::AlreadyComplete(dir.display().to_string()));
            }
            // a results.csv without its manifest, or a manifest without its
            // results, and no record: not a state this tool leaves
            return Err(IntegrityError::new(
                dir.display(),
                "holds a results.csv or manifest.json without the other and no progress.json: not a run hexsweep can resume or prove; --resume will not replace it (use --force, or another folder)",
            )
            .into());
        }
    } else {
        check_out_dir(dir, opts.force)?;
        if interrupted.is_some() && !opts.force {
            return Err(Error::Io {
                path: dir.display().to_string(),
                message: "holds an interrupted run (continue it with --resume, or replace it with --force)".into(),
            });
        }
    }
    let cleanup = move || {
        if created {
            let _ = std::fs::remove_file(dir.join(chunked::PARTIAL));
            let _ = std::fs::remove_file(dir.join(chunked::PROGRESS));
            drop(lock);
            let _ = std::fs::remove_dir(dir); // only if now empty
        }
    };
    // an old run no longer looks complete once its manifest is gone
    let old = if opts.force {
        let mut keep = vec![PathBuf::from(&job.file)];
        if let Some(p) = job.definition.get("points").and_then(|p| p.as_str()) {
            keep.push(PathBuf::from(p));
        }
        previous_outputs(dir, &keep)?
    } else {
        Vec::new()
    };
    if opts.force {
        let _ = std::fs::remove_file(dir.join("manifest.json"));
        let _ = std::fs::remove_file(dir.join("results.csv"));
    }
    let full = &job.expanded.batch;
    let total = full.instances.len();
    let ids = match opts.shard {
        Some(sh) => sh.range(total),
        None => 0..total,
    };
    let describe = |id: usize| describe_instance(job, id);
    // sim.dt = "auto": the ladder on a sample of the whole sweep (every
    // shard samples the same instances, so every shard picks the same dt)
    let mut sim = full.sim.clone();
    let ladder_start = Instant::now();
    let ladder = if job.cfg.step.auto_dt {
        let n = if opts.step_samples > 0 {
            opts.step_samples
        } else {
            step_check::DEFAULT_SAMPLES
        };
        let l = step_check::choose_dt(
            backend,
            &job.expanded.points,
            &full.instances,
            &sim,
            &job.cfg.step,
            n,
        )
        .map_err(Error::Sim)?;
        eprintln!("{}", l.summary_line());
        sim.dt = l.dt;
        Some(l)
    } else {
        None
    };
    let ladder_s = ladder_start.elapsed().as_secs_f64();
    // a shard (or a run at the step "auto" chose) copies its instances; an
    // unsharded run at the config's step uses the job's own
    let own_batch;
    let batch: &Batch = if opts.shard.is_some() || sim != full.sim {
        own_batch = Batch::new(sim.clone(), full.instances[ids.clone()].to_vec());
        &own_batch
    } else {
        full
    };
    let points = &job.expanded.points[ids.clone()];
    let n = batch.instances.len();
    let steps = batch.instance_steps();
    let per_instance = (steps / n.max(1) as u64).max(1);
    let chunk = opts
        .chunk
        .unwrap_or_else(|| (CHUNK_INSTANCE_STEPS / per_instance).clamp(64, 1 << 20) as usize);
    let t0 = SystemTime::now();
    let start = Instant::now();
    let report = ProgressReport::new(
        steps,
        n as u64,
        if opts.shard.is_some() {
            "shard"
        } else {
            "sweep"
        },
    );
    let never = AtomicBool::new(false);
    let run = chunked::ChunkedRun {
        dir,
        header: crate::store::results::results_header(job.keys()),
        chunk,
        fingerprint: fp.clone(),
        allow_mixed: opts.allow_mixed,
    };
    let first = ids.start;
    let row =
        |i: usize, r: &InstanceResult| crate::store::results::results_row(first + i, &points[i], r);
    let outcome = run.run(
        backend,
        opts.fallback,
        batch,
        &row,
        opts.resume && interrupted.is_some(),
        opts.stop.unwrap_or(&never),
        &|s| report.advance(s),
    );
    report.finish();
    let (segments, computed) = match outcome {
        Ok(chunked::Outcome::Complete { segments, computed }) => (segments, computed),
        Ok(chunked::Outcome::Interrupted { done, total }) => {
            return Err(Error::Interrupted {
                dir: dir.display().to_string(),
                done,
                total,
            })
        }
        Err(Error::Sim(e)) if !opts.resume => {
            cleanup();
            return Err(e.into());
        }
        Err(e @ Error::Integrity(_)) => return Err(e),
        Err(e) => {
            return Err(Error::Io {
                path: dir.display().to_string(),
                message: e.to_string(),
            })
        }
    };
    // the work of this process alone (a resume recovers the rest)
    let steps_run: u64 = (n - computed.min(n)..n)
        .map(|i| batch.windows(i).total())
        .sum();
    let wall = start.elapsed().as_secs_f64();
    let t1 = SystemTime::now();
    let rpath = dir.join("results.csv");
    let text = std::fs::read_to_string(&rpath).map_err(|e| Error::io(&rpath, e))?;
    let table = crate::store::results::parse_results(&text, &rpath.display().to_string())?;
    if table.ids != ids.clone().collect::<Vec<_>>() {
        return Err(Error::Io {
            path: rpath.display().to_string(),
            message: "the ids written are not those of the sweep, each once, in order".into(),
        });
    }
    let results = table.results;
    // the step check (for "auto", the ladder's last rung is this dt's check)
    let check_start = Instant::now();
    let check = match (&ladder, opts.step_samples) {
        (Some(l), _) => Some(l.chosen().clone()),
        (None, 0) => None,
        (None, n) => Some(
            step_check::check_run(
                backend,
                points,
                &batch.instances,
                &results,
                first,
                &sim,
                job.cfg.step.rtol,
                n,
            )
            .map_err(Error::Sim)?,
        ),
    };
    let check_s = check_start.elapsed().as_secs_f64();
    let mut warnings = Vec::new();
    if let Some(c) = &check {
        eprintln!("{}", c.summary_line(&describe));
        warnings.extend(c.warning(&describe));
    }
    // f32 spot checks on an f64 backend
    let verify = match opts.verify_backend {
        Some(vb) if opts.verify > 0 && backend.is_f32() => {
            let local = step_check::sample_ids(points, opts.verify);
            let sids: Vec<usize> = local.iter().map(|&j| first + j).collect();
            let sample: Vec<_> = local.iter().map(|&j| batch.instances[j].clone()).collect();
            let mine: Vec<InstanceResult> = local.iter().map(|&j| results[j]).collect();
            let v = crate::sweep::verify::Verify::run(vb, &sim, sample, &sids, &mine)
                .map_err(Error::Sim)?;
            eprintln!("{}", v.summary_line());
            warnings.extend(v.warning());
            Some(v)
        }
        _ => None,
    };
    for w in &warnings {
        eprintln!("{w}");
    }
    let verdict = check.as_ref().map(|c| c.verdict());
    for f in old {
        if f.file_name().is_some_and(|n| n != "results.csv") {
            let _ = std::fs::remove_file(f);
        }
    }
    let mut files = vec!["results.csv".to_string()];
    let mut notes = Vec::new();
    // plots (a shard's are drawn by `merge`, over the whole sweep)
    if opts.shard.is_some() {
        notes.push("a shard: plots are drawn by `hexsweep merge`".into());
    } else {
        match draw_plots(job, &results, dir, sim.dt, verdict.as_deref()) {
            Ok(mut f) => files.append(&mut f),
            Err(Error::Plot(e)) => notes.push(format!("plots failed: {e}")),
            Err(e) => return Err(e),
        }
        if let PlotPlan::None(why) = &job.plan {
            notes.push(format!("no plots: {why}"));
        }
    }
    // pareto
    if let (Some((a, b)), None) = (job.pareto, opts.shard) {
        let front = crate::sweep::tune::pareto_front(&results, a, b);
        let pts: Vec<Vec<Value>> = front
            .iter()
            .map(|&i| job.expanded.points[i].clone())
            .collect();
        let res: Vec<InstanceResult> = front.iter().map(|&i| results[i]).collect();
        write_atomically(&dir.join("pareto.csv"), |w| {
            crate::store::results::write_results(w, job.keys(), &pts, &res, Some(&front))
                .map_err(|e| e.to_string())
        })?;
        files.push("pareto.csv".into());
        let sc: Scatter = crate::report::pareto::scatter(
            job.keys(),
            &job.expanded.points,
            &results,
            &front,
            a,
            b,
        );
        plot::scatter(&dir.join("pareto.png"), &sc)?;
        files.extend(plot::written("pareto.png"));
    }
    let count = |s: Status| results.iter().filter(|r| r.status == s).count();
    let (diverged, fallen) = (count(Status::Diverged), count(Status::Fallen));
    files.push("manifest.json".into());
    let step_json = check.as_ref().map(|c| {
        let mut v = c.to_json();
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "wall_s".into(),
                (if ladder.is_some() { ladder_s } else { check_s }).into(),
            );
        }
        v
    });
    let manifest = serde_json::json!({
        "hexsweep_version": env!("CARGO_PKG_VERSION"),
        "command": "sweep",
        "config_file": job.file,
        "config": crate::store::manifest::resolved_config_json(&job.cfg),
        "sweep": job.definition,
        "grid_order": "row-major: the first axis varies slowest",
        "swept_keys": job.keys(),
        "backend": backend.describe(),
        "config_hash": fp,
        "total_instances": total,
        "shard": opts.shard.map(|sh| serde_json::json!({"index": sh.index, "count": sh.count, "ids": [ids.start, ids.end]})),
        "start": crate::store::manifest::rfc3339(t0),
        "end": crate::store::manifest::rfc3339(t1),
        "instances": n,
        "dt": sim.dt,
        "diverged": diverged,
        "fallen": fallen,
        "step_check": step_json,
        "dt_auto": ladder,
        "verify": verify,
        "warnings": warnings,
        "instance_steps": steps,
        "wall_s": wall,
        "instance_steps_run": steps_run,
        "instance_steps_per_s": steps_run as f64 / wall.max(1e-9),
        "segments": segments_json(&segments, first),
        "files": files,
        "notes": notes,
    });
    chunked::fault("before-manifest");
    write_atomically(&dir.join("manifest.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &manifest).map_err(|e| e.to_string())?;
        w.write_all(b"\n").map_err(|e| e.to_string())
    })?;
    chunked::finish(dir).map_err(|e| Error::io(dir, e))?;
    Ok(Summary {
        instances: n,
        diverged,
        fallen,
        step_check: check,
        warnings,
        instance_steps: steps,
        instance_steps_run: steps_run,
        wall_s: wall,
        files,
        notes,
        results,
    })
}

/// Which engine computed which ids (ids of the whole sweep).
fn segments_json(segments: &[chunked::Segment], first: usize) -> serde_json::Value {
    segments
        .iter()
        .map(|s| serde_json::json!({"ids": [first + s.start, first + s.end], "backend": s.backend}))
        .collect::<Vec<_>>()
        .into()
}

/// Writes `path` atomically: `write` fills a buffer that `chunked::write_atomic`
/// puts in place (temporary file, fsync, rename).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut Vec<u8>) -> Result<(), String>,
) -> Result<(), Error> {
    let mut bytes = Vec::new();
    write(&mut bytes).map_err(|e| Error::io(path, e))?;
    chunked::write_atomic(path, &bytes).map_err(|e| Error::io(path, e))
}

fn symbol(name: &str) -> String {
    let l = plot::index_label(name);
    l.split(" (").next().unwrap_or(name).to_string()
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Num(x) => *x,
        Value::Profile(_) => f64::NAN,
    }
}

/// The subtitle of a sweep figure: the fixed values of the other axes, the
/// base keys that differ from the paper's defaults, and the time step.
fn fixed_note(job: &Job, fixed: &[(usize, Value)], dt: f64) -> Option<String> {
    let mut parts: Vec<String> = Vec::new();
    let fixed_parts: Vec<String> = fixed
        .iter()
        .filter(|(a, _)| job.axes[*a].values.len() > 1)
        .map(|(a, v)| format!("{} = {}", job.axes[*a].key, v))
        .collect();
    if !fixed_parts.is_empty() {
        parts.push(format!("other axes fixed at {}", fixed_parts.join(", ")));
    }
    let default = Config::default();
    let changed: Vec<String> = crate::model::keys::KEYS
        .iter()
        .map(|key| (key.name, key.kind))
        .filter(|(k, kind)| {
            *kind != crate::model::keys::KeyKind::Global
                && !job.keys().iter().any(|s| s == k)
                && (job.cfg.get(k) != default.get(k)
                    || (k.starts_with("control.") && *k != "control.tau_max")
                    || *k == "gait.profile")
        })
        .filter_map(|(k, _)| job.cfg.get(k).map(|v| format!("{} = {v}", short_key(k))))
        .collect();
    if !changed.is_empty() {
        parts.push(changed.join(", "));
    }
    parts.push(format!(
        "dt = {dt} s{}, {} + {} cycles",
        if job.cfg.step.auto_dt { " (auto)" } else { "" },
        job.cfg.sim.warmup_cycles,
        job.cfg.sim.eval_cycles
    ));
    Some(parts.join("; "))
}

fn short_key(k: &str) -> &str {
    k.split_once('.').map(|(_, b)| b).unwrap_or(k)
}

fn matches_fixed(point: &[Value], fixed: &[(usize, Value)]) -> bool {
    fixed.iter().all(|(a, v)| point[*a] == *v)
}

/// Draws the plot plan; returns the files written.
pub fn draw_plots(
    job: &Job,
    results: &[InstanceResult],
    dir: &Path,
    dt: f64,
    verdict: Option<&str>,
) -> Result<Vec<String>, Error> {
    let points = &job.expanded.points;
    // every subtitle ends with the step check's verdict, when there is one
    let note = |base: Option<String>| -> Option<String> {
        match (base, verdict) {
            (Some(b), Some(v)) => Some(format!("{b}; {v}")),
            (None, Some(v)) => Some(v.to_string()),
            (b, None) => b,
        }
    };
    let fallen = |r: &InstanceResult| r.status == Status::Fallen;
    let mut files = Vec::new();
    match &job.plan {
        PlotPlan::None(_) => {}
        PlotPlan::Lines {
            x,
            series,
            fixed,
            scattered,
        } => {
            let ax = &job.axes[*x];
            let series_values: Vec<Option<Value>> = match series {
                Some(s) => job.axes[*s].values.iter().cloned().map(Some).collect(),
                None => vec![None],
            };
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let mut curves = Vec::new();
                let mut diverged = Vec::new();
                let mut fell = Vec::new();
                for sv in &series_values {
                    let mut pts: Vec<(f64, Option<f64>)> = points
                        .iter()
                        .zip(results)
                        .filter(|(p, _)| matches_fixed(p, fixed))
                        .filter(|(p, _)| match (series, sv) {
                            (Some(s), Some(v)) => p[*s] == *v,
                            _ => true,
                        })
                        .map(|(p, r)| {
                            let xv = num(&p[*x]);
                            let yv = r.indices.map(|ix| ix.to_array()[k]);
                            if yv.is_none() {
                                if fallen(r) {
                                    fell.push(xv);
                                } else {
                                    diverged.push(xv);
                                }
                            }
                            (xv, yv)
                        })
                        .collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    curves.push(Curve {
                        name: match sv {
                            Some(v) => v.to_string(),
                            None => String::new(),
                        },
                        markers: *scattered || pts.len() <= 40,
                        points: pts,
                    });
                }
                for v in [&mut diverged, &mut fell] {
                    v.sort_by(|a, b| a.total_cmp(b));
                    v.dedup();
                }
                let sym = plot::index_label(name);
                let sym = sym.split(" (").next().unwrap_or(name).to_string();
                let x_sym = plot::key_label(&ax.key);
                let y_log = plot::wants_log(
                    curves
                        .iter()
                        .flat_map(|c: &Curve| c.points.iter().filter_map(|p| p.1)),
                    30.0,
                );
                let fig = LineFigure {
                    title: format!("{sym} vs {}", x_sym.split(" (").next().unwrap_or(&ax.key)),
                    subtitle: note(fixed_note(job, fixed, dt)),
                    x_label: x_sym,
                    x_log: ax.log,
                    panels: vec![Panel {
                        y_label: if y_log {
                            format!("{} — log scale", plot::index_label(name))
                        } else {
                            plot::index_label(name)
                        },
                        curves,
                        diverged_x: diverged,
                        fallen_x: fell,
                        y_log,
                        y_from_zero: false,
                    }],
                };
                let f = format!("{name}.png");
                plot::line_figure(&dir.join(&f), &fig)?;
                files.extend(plot::written(&f));
            }
        }
        PlotPlan::Samples { x, y } => {
            let (ax, ay) = (&job.axes[*x], &job.axes[*y]);
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let pts = points
                    .iter()
                    .zip(results)
                    .map(|(p, r)| (num(&p[*x]), num(&p[*y]), r.indices.map(|i| i.to_array()[k])))
                    .collect();
                let xl = plot::key_label(&ax.key);
                let yl = plot::key_label(&ay.key);
                let cs = plot::ColourScatter {
                    title: format!(
                        "{} over {} × {} ({} samples)",
                        symbol(name),
                        xl.split(" (").next().unwrap_or(&ax.key),
                        yl.split(" (").next().unwrap_or(&ay.key),
                        points.len()
                    ),
                    subtitle: note(fixed_note(job, &[], dt)),
                    x_label: xl,
                    y_label: yl,
                    z_label: plot::index_label(name),
                    x_log: ax.log,
                    y_log: ay.log,
                    points: pts,
                    fallen: results.iter().map(fallen).collect(),
                };
                let f = format!("{name}.png");
                plot::colour_scatter(&dir.join(&f), &cs)?;
                files.extend(plot::written(&f));
            }
        }
        PlotPlan::Heat { x, y, fixed } => {
            let (ax, ay) = (&job.axes[*x], &job.axes[*y]);
            let xs: Vec<f64> = ax.values.iter().map(num).collect();
            let ys: Vec<f64> = ay.values.iter().map(num).collect();
            // grid value -> its column (row), in constant time per point
            let index_of = |values: &[Value]| -> std::collections::HashMap<u64, usize> {
                values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let x = num(v);
                        ((if x == 0.0 { 0.0f64 } else { x }).to_bits(), i)
                    })
                    .rev()
                    .collect()
            };
            let (xi, yi) = (index_of(&ax.values), index_of(&ay.values));
            let cell = |m: &std::collections::HashMap<u64, usize>, v: &Value| {
                let x = num(v);
                m.get(&(if x == 0.0 { 0.0f64 } else { x }).to_bits())
                    .copied()
            };
            for (k, name) in INDEX_NAMES.iter().enumerate() {
                let mut z = vec![None; xs.len() * ys.len()];
                let mut fell = vec![false; xs.len() * ys.len()];
                for (p, r) in points.iter().zip(results) {
                    if !matches_fixed(p, fixed) {
                        continue;
                    }
                    let ix = cell(&xi, &p[*x]);
                    let iy = cell(&yi, &p[*y]);
                    if let (Some(ix), Some(iy)) = (ix, iy) {
                        z[iy * xs.len() + ix] = r.indices.map(|i| i.to_array()[k]);
                        fell[iy * xs.len() + ix] = fallen(r);
                    }
                }
                let sym = plot::index_label(name);
                let sym = sym.split(" (").next().unwrap_or(name).to_string();
                let xl = plot::key_label(&ax.key);
                let yl = plot::key_label(&ay.key);
                let hm = Heatmap {
                    title: format!(
                        "{sym} over {} × {}",
                        xl.split(" (").next().unwrap_or(&ax.key),
                        yl.split(" (").next().unwrap_or(&ay.key)
                    ),
                    subtitle: note(fixed_note(job, fixed, dt)),
                    x_label: xl,
                    y_label: yl,
                    z_label: plot::index_label(name),
                    xs: xs.clone(),
                    ys: ys.clone(),
                    x_log: ax.log,
                    y_log: ay.log,
                    z,
                    fallen: fell,
                };
                let f = format!("{name}.png");
                plot::heatmap(&dir.join(&f), &hm)?;
                files.extend(plot::written(&f));
            }
        }
    }
    Ok(files)
}

/// Re-draws the plots of a finished sweep from its `manifest.json` and
/// `results.csv` (e.g. with another `--map`/`--fix`), without simulating.
/// Returns the files drawn.
pub fn replot(dir: &Path, map: Option<String>, fix: Vec<String>) -> Result<Vec<String>, Error> {
    replot_into(dir, dir, map, fix)
}

/// As `replot`, drawing into `out` (another folder) instead of `dir`.
pub fn replot_into(
    dir: &Path,
    out: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<Vec<String>, Error> {
    let (job, results, m) = load_finished(dir, map, fix)?;
    let verdict = m
        .get("step_check")
        .and_then(|c| c.get("verdict"))
        .and_then(|v| v.as_str());
    let dt = m
        .get("dt")
        .and_then(|v| v.as_f64())
        .unwrap_or(job.cfg.sim.dt);
    if out != dir {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    }
    draw_plots(&job, &results, out, dt, verdict)
}

/// A finished sweep of `dir`: its job (from `manifest.json`, with `map`
/// and `fix` for the plots), its results (`results.csv`) and the manifest.
pub fn load_finished(
    dir: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<(Job, Vec<InstanceResult>, serde_json::Value), Error> {
    let mpath = dir.join("manifest.json");
    let mfile = mpath.display().to_string();
    let text = std::fs::read_to_string(&mpath).map_err(|e| Error::Input {
        path: mfile.clone(),
        message: e.to_string(),
    })?;
    let m: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::input(&mpath, format!("invalid JSON: {e}")))?;
    let mut cfg = Config::default();
    if let Some(obj) = m.get("config").and_then(|c| c.as_object()) {
        for (k, v) in obj {
            if k == "sim.dt" && v.as_str() == Some("auto") {
                cfg.set_dt_auto();
                continue;
            }
            let value = match v {
                serde_json::Value::Number(n) => n.as_f64().map(Value::Num),
                serde_json::Value::String(s) => {
                    crate::model::params::Profile::parse(s).map(Value::Profile)
                }
                _ => None,
            };
            let value = value.ok_or_else(|| ConfigError::key(&mfile, k, v, "unexpected value"))?;
            cfg.set(k, value)
                .map_err(|msg| ConfigError::key(&mfile, k, v, msg))?;
        }
    }
    let sweep = m.get("sweep").cloned().unwrap_or_default();
    let mut opts = JobOptions {
        map,
        fix,
        ..JobOptions::default()
    };
    if let Some(p) = sweep.get("points").and_then(|p| p.as_str()) {
        opts.points = Some(PathBuf::from(p));
    } else {
        let table: toml::Table = serde_json::from_value(sweep.clone())
            .map_err(|e| ConfigError::key(&mfile, "sweep", &sweep, e.to_string()))?;
        cfg.sweep = Some(table);
    }
    let job = Job::new(cfg, &mfile, &opts)?;
    let rpath = dir.join("results.csv");
    let rfile = rpath.display().to_string();
    let text = std::fs::read_to_string(&rpath).map_err(|e| Error::Input {
        path: rfile.clone(),
        message: e.to_string(),
    })?;
    let results = crate::store::results::parse_results(&text, &rfile)?.results;
    if results.len() != job.expanded.points.len() {
        return Err(ConfigError::key(
            &rfile,
            "(rows)",
            results.len(),
            format!(
                "the manifest's sweep has {} instances",
                job.expanded.points.len()
            ),
        )
        .into());
    }
    Ok((job, results, m))
}

/// The axes (of three or more values) on whose first or last value the
/// point `id` lies: `(key, "first" | "last")`.
pub fn edge_axes(job: &Job, id: usize) -> Vec<(String, String)> {
    job.axes
        .iter()
        .enumerate()
        .filter(|(_, a)| a.numeric && a.values.len() >= 3)
        .filter_map(|(k, a)| {
            let v = &job.expanded.points[id][k];
            if Some(v) == a.values.first() {
                Some((a.key.clone(), "first".to_string()))
            } else if Some(v) == a.values.last() {
                Some((a.key.clone(), "last".to_string()))
            } else {
                None
            }
        })
        .collect()
}

/// A `[sweep]` grid around the point `id`: each numeric axis narrowed to
/// the values next to the point's (as many values as before, at least 3,
/// on the same scale), every other axis fixed at the point's value.
pub fn refined_grid(job: &Job, id: usize) -> toml::Table {
    let mut axes = toml::Table::new();
    for (k, a) in job.axes.iter().enumerate() {
        let v = &job.expanded.points[id][k];
        let entry = match (v, a.numeric) {
            (Value::Num(x), true) if a.values.len() >= 2 => {
                let nums: Vec<f64> = a.values.iter().map(num).collect();
                let lo = nums.iter().copied().filter(|y| y < x).fold(*x, |m, y| {
                    if m == *x {
                        y
                    } else {
                        m.max(y)
                    }
                });
                let hi = nums.iter().copied().filter(|y| y > x).fold(*x, |m, y| {
                    if m == *x {
                        y
                    } else {
                        m.min(y)
                    }
                });
                let mut t = toml::Table::new();
                t.insert("start".into(), toml::Value::Float(lo));
                t.insert("stop".into(), toml::Value::Float(hi));
                t.insert(
                    "steps".into(),
                    toml::Value::Integer(a.values.len().max(3) as i64),
                );
                if a.log {
                    t.insert("scale".into(), toml::Value::String("log".into()));
                }
                toml::Value::Table(t)
            }
            (Value::Num(x), _) => toml::Value::Array(vec![toml::Value::Float(*x)]),
            (Value::Profile(p), _) => {
                toml::Value::Array(vec![toml::Value::String(p.as_str().into())])
            }
        };
        axes.insert(a.key.clone(), entry);
    }
    let mut t = toml::Table::new();
    t.insert("axes".into(), toml::Value::Table(axes));
    t
}

/// One row of `hexsweep tune`'s ranking.
#[derive(Clone, Debug)]
pub struct Ranked {
    pub id: usize,
    pub objective: f64,
}

/// Ranks ok instances by the tuning objective (`crate::sweep::tune::tune_objective`),
/// best first; diverged instances are excluded.
pub fn rank(results: &[InstanceResult]) -> Vec<Ranked> {
    let mut v: Vec<Ranked> = results
        .iter()
        .enumerate()
        .filter_map(|(id, r)| {
            crate::sweep::tune::tune_objective(r).map(|objective| Ranked { id, objective })
        })
        .collect();
    v.sort_by(|a, b| a.objective.total_cmp(&b.objective).then(a.id.cmp(&b.id)));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes(specs: &[(&str, usize, bool)]) -> Vec<AxisInfo> {
        specs
            .iter()
            .map(|(k, n, numeric)| AxisInfo {
                key: k.to_string(),
                values: (0..*n)
                    .map(|i| {
                        if *numeric {
                            Value::Num(i as f64)
                        } else {
                            Value::Profile(if i == 0 {
                                crate::model::params::Profile::Cycloid
                            } else {
                                crate::model::params::Profile::Sinusoid
                            })
                        }
                    })
                    .collect(),
                log: false,
                numeric: *numeric,
            })
            .collect()
    }

    #[test]
    fn plans_follow_the_axes() {
        let a = axes(&[("control.kf_low", 5, true)]);
        assert!(matches!(
            plan_plots(&a, true, None, &[]).unwrap(),
            PlotPlan::Lines {
                x: 0,
                series: None,
                ..
            }
        ));
        let a = axes(&[("gait.profile", 2, false), ("control.kf_low", 5, true)]);
        assert!(matches!(
            plan_plots(&a, true, None, &[]).unwrap(),
            PlotPlan::Lines {
                x: 1,
                series: Some(0),
                ..
            }
        ));
        let a = axes(&[
            ("control.kp", 3, true),
            ("control.kd", 3, true),
            ("control.kf_low", 3, true),
        ]);
        match plan_plots(&a, true, None, &[]).unwrap() {
            PlotPlan::Heat { x: 0, y: 1, fixed } => assert_eq!(fixed, vec![(2, Value::Num(0.0))]),
            p => panic!("{p:?}"),
        }
        match plan_plots(
            &a,
            true,
            Some("control.kf_low,control.kp"),
            &[(1, Value::Num(2.0))],
        )
        .unwrap()
        {
            PlotPlan::Heat { x: 2, y: 0, fixed } => assert_eq!(fixed, vec![(1, Value::Num(2.0))]),
            p => panic!("{p:?}"),
        }
        // scattered samples over two numeric axes: coloured scatter
        assert_eq!(
            plan_plots(&a, false, None, &[]).unwrap(),
            PlotPlan::Samples { x: 0, y: 1 }
        );
        let e = plan_plots(&a, true, Some("control.kq,control.kp"), &[]).unwrap_err();
        assert!(e.to_string().contains("control.kq"), "{e}");
    }

    #[test]
    fn fixes_must_name_an_axis_value() {
        let a = axes(&[("control.kp", 3, true), ("control.kd", 3, true)]);
        assert_eq!(
            parse_fixes(&["control.kd=2".into()], &a).unwrap(),
            vec![(1, Value::Num(2.0))]
        );
        let e = parse_fixes(&["control.kd=1.5".into()], &a)
            .unwrap_err()
            .to_string();
        assert!(e.contains("nearest: 1 and 2"), "{e}");
        let e = parse_fixes(&["control.kdd=2".into()], &a)
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `control.kd`"), "{e}");
        assert!(parse_fixes(&["control.kf=2".into()], &a).is_err());
        let e = plan_plots(&a, true, Some("control.kpp"), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `control.kp`"), "{e}");
    }

    #[test]
    fn ranking_excludes_diverged_and_sorts() {
        let r = |e: f64| {
            let mut v = [1.0; 8];
            v[4] = e;
            v[5] = 0.0;
            InstanceResult::ok(crate::model::indices::Indices::from_array(v), 0.3)
        };
        let res = vec![r(3.0), InstanceResult::diverged(0.1, 0.2), r(1.0), r(2.0)];
        let ids: Vec<usize> = rank(&res).iter().map(|x| x.id).collect();
        assert_eq!(ids, vec![2, 3, 0]);
        assert_eq!(rank(&res)[0].objective, 1.0);
    }
}
