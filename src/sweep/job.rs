//! A sweep job: the config, its points and validated batch, the plot plan
//! and the Pareto request, all checked before anything is created; its
//! fingerprint and the description of an instance for messages.

use std::path::PathBuf;

use crate::error::{Arg, ConfigError};
use crate::model::config::Config;
use crate::sweep::def::{self, Mode};
use crate::sweep::expand::Expanded;
use crate::sweep::policy::Policy;

use super::plan::{
    axis_infos, distinct_values, held_rows, parse_fixes, plan_plots, AxisInfo, PlotPlan,
};

/// A sweep, ready to run.
#[derive(Clone, Debug)]
pub struct Job {
    /// The base config (with `--set` applied), whose values the swept keys override.
    pub cfg: Config,
    /// The config file's path as messages and the manifest name it.
    pub file: String,
    /// The sweep definition as recorded in the manifest.
    pub definition: serde_json::Value,
    /// The swept axes as the plots see them, in the order of the sweep's keys.
    pub axes: Vec<AxisInfo>,
    /// The sweep's points, validated, with the instances made on demand.
    pub expanded: Expanded,
    /// What the plots draw (line figures, heat maps, a scatter, or nothing).
    pub plan: PlotPlan,
    /// `--pareto`: the two indices (positions in `INDEX_NAMES`) whose front is written.
    pub pareto: Option<(usize, usize)>,
}

/// Options of a sweep job (from the command line).
#[derive(Clone, Debug, Default)]
pub struct JobOptions {
    /// `--points`: a CSV whose rows (header: config keys) run instead of the `[sweep]` table.
    pub points: Option<PathBuf>,
    /// `--map`: the axis (`KEY`) or two axes (`KEY,KEY`) to plot, the others fixed.
    pub map: Option<String>,
    /// `--fix KEY=VALUE`: the value at which a non-plotted axis is fixed (default: its first).
    pub fix: Vec<String>,
    /// `--pareto IDX,IDX`: two indices to minimise, for pareto.csv and pareto.png.
    pub pareto: Option<String>,
    /// The `--set KEY=VALUE` overrides the config was loaded with (a swept
    /// key among them is an error: the axis would override it).
    pub sets: Vec<String>,
    /// The job runs as a shard (it draws no plots: the memory check does
    /// not count their rows).
    pub sharded: bool,
    /// The rows of `points`, already read (a finished folder's, from its
    /// results.csv key columns): `points` is then only the name recorded.
    pub points_table: Option<crate::sweep::points_csv::PointsCsv>,
}

/// The largest number of instance-steps a sweep may hold (about 30 years
/// of the fastest backend): beyond it no machine can run it.
pub(crate) const MAX_SWEEP_INSTANCE_STEPS: f64 = 1e18;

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
                Arg::Set,
                &k,
                raw,
                crate::error::text!(
                    format!("{k} is swept ({whence}): the sweep's values would override "),
                    Arg::Set,
                    "; remove one"
                ),
            ));
        }
    }
    if let (Some(p), Some(table)) = (&opts.points, cfg.sweep.as_ref()) {
        for (k, spell) in def::raw_axis_keys(table) {
            if keys.contains(&k) {
                return Err(ConfigError::key(
                    p.display().to_string(),
                    &k,
                    "(header)",
                    crate::error::text!(
                        format!("{k} is both a column here and an axis in {file} ({spell}); "),
                        Arg::Points,
                        " runs its rows and ignores [sweep]: remove one"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A job's points as built: the definition the manifest records, the axes,
/// the validated batch and the plot plan.
type Built = (serde_json::Value, Vec<AxisInfo>, Expanded, PlotPlan);

impl Job {
    /// Builds and checks a job: every instance validated, `--map`, `--fix`
    /// and `--pareto` checked. Creates nothing.
    pub fn new(cfg: Config, file: &str, opts: &JobOptions) -> Result<Job, ConfigError> {
        let (definition, axes, expanded, plan) = match &opts.points {
            Some(path) => from_points(&cfg, file, opts, path)?,
            None => from_sweep_table(&cfg, file, opts)?,
        };
        let work = expanded.stats.work;
        if cfg.step.auto_dt {
            check_ladder_work(&cfg, file, &expanded)?;
        }
        if work > MAX_SWEEP_INSTANCE_STEPS {
            return Err(ConfigError::key(
                file,
                "instance-steps",
                format!("{work:.3e}"),
                format!("more than {MAX_SWEEP_INSTANCE_STEPS:.0e}: no machine can run this sweep (fewer instances, fewer cycles or a larger sim.dt)"),
            ));
        }
        let pareto = match &opts.pareto {
            None => None,
            Some(s) => Some(parse_pareto(s)?),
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

    /// How each row's step is chosen: the policy of the config's `sim.*`
    /// step keys (`sim.dt = "auto"`: the ladder).
    pub fn policy(&self) -> Policy {
        Policy::of(&self.cfg.step)
    }

    /// The most instance-steps a run of `steps` instance-steps at the job's
    /// `sim.dt` can take, as its policy bounds it (what the confirmation,
    /// the opening line and the validation use).
    pub fn work_bound(&self, steps: u64) -> u64 {
        self.policy().as_dyn().work_bound(steps)
    }

    /// The least instance-steps such a run takes, as its policy says.
    pub fn work_least(&self, steps: u64) -> u64 {
        self.policy().as_dyn().work_least(steps)
    }

    /// The swept keys, in the order of the sweep's axes (results.csv's key columns).
    pub fn keys(&self) -> &[String] {
        &self.expanded.keys
    }
}

/// Refuses a `sim.dt = "auto"` ladder whose worst case (every instance
/// refined down to `sim.dt_min`) no machine can run: one instance's steps
/// at the finest level, and the sweep's over every level.
fn check_ladder_work(cfg: &Config, file: &str, ex: &Expanded) -> Result<(), ConfigError> {
    use crate::model::validate::MAX_INSTANCE_STEPS;
    let finest = cfg.step.finest_dt();
    let one = ex.stats.max_steps as f64 * cfg.step.dt_max / finest;
    let all = ex.stats.work * cfg.step.work_factor();
    let why = if one > MAX_INSTANCE_STEPS {
        format!("an instance would take {one:.3e} steps at the finest step {finest:e} s: more than {MAX_INSTANCE_STEPS:.0e}, which no machine can run")
    } else if all > MAX_SWEEP_INSTANCE_STEPS {
        format!("the sweep would take up to {all:.3e} instance-steps with every instance refined down to {finest:e} s: more than {MAX_SWEEP_INSTANCE_STEPS:.0e}, which no machine can run")
    } else {
        return Ok(());
    };
    Err(ConfigError::key(
        file,
        "sim.dt_min",
        format!("{:e}", cfg.step.dt_min),
        format!("{why} (a larger sim.dt_min, fewer instances or fewer cycles)"),
    ))
}

/// The rows the plots of a job hold (none for a shard, which draws none).
fn plot_rows(opts: &JobOptions, n: usize, axes: &[AxisInfo], plan: &PlotPlan) -> usize {
    if opts.sharded {
        0
    } else {
        held_rows(n, axes, plan, opts.pareto.is_some())
    }
}

/// The plot plan of `--map` and `--fix` over the axes.
fn plan_of(opts: &JobOptions, axes: &[AxisInfo], grid: bool) -> Result<PlotPlan, ConfigError> {
    let fixes = parse_fixes(&opts.fix, axes)?;
    plan_plots(axes, grid, opts.map.as_deref(), &fixes)
}

/// A job of the rows of a points CSV (`--points`). The axes and the plot
/// plan first: the memory check counts the rows the plots draw, before any
/// instance is made.
fn from_points(
    cfg: &Config,
    file: &str,
    opts: &JobOptions,
    path: &std::path::Path,
) -> Result<Built, ConfigError> {
    let pfile = path.display().to_string();
    let pts = match &opts.points_table {
        Some(t) => t.clone(),
        None => {
            let input = std::fs::File::open(path).map_err(|e| ConfigError::Io {
                file: pfile.clone(),
                message: e.to_string().into(),
            })?;
            crate::sweep::points_csv::read_points_csv(std::io::BufReader::new(input), &pfile)?
        }
    };
    check_twice(cfg, file, opts, &pts.keys)?;
    let axes: Vec<AxisInfo> = pts
        .keys
        .iter()
        .zip(&pts.columns)
        .map(|(k, column)| AxisInfo {
            key: k.clone(),
            numeric: crate::model::keys::key_kind(k) != Some(crate::model::keys::KeyKind::Profile),
            values: distinct_values(column),
            log: false,
        })
        .collect();
    let plan = plan_of(opts, &axes, false)?;
    let n = pts.len();
    let keys = pts.keys;
    let points = crate::sweep::points::PointSet::columns(pts.columns);
    crate::sweep::expand::check_memory(
        &crate::sweep::expand::MemoryUse {
            chunk: crate::sweep::expand::MIN_CHUNK,
            plot_rows: plot_rows(opts, n, &axes, &plan),
            ..crate::sweep::expand::MemoryUse::new(n, keys.len(), points.held_bytes())
        },
        &pfile,
        "(rows)",
    )?;
    let ex = crate::sweep::expand::expand(cfg, &keys, points, &pfile)?;
    let def = serde_json::json!({
        "points": pfile,
        "keys": keys,
        "rows": ex.len(),
    });
    Ok((def, axes, ex, plan))
}

/// A job of the config's `[sweep]` table, its memory checked with no rows
/// drawn, then with the plan's, before any point is made.
fn from_sweep_table(cfg: &Config, file: &str, opts: &JobOptions) -> Result<Built, ConfigError> {
    if let Some(t) = cfg.sweep.as_ref() {
        let keys: Vec<String> = def::raw_axis_keys(t).into_iter().map(|(k, _)| k).collect();
        check_twice(cfg, file, opts, &keys)?;
    }
    let def = crate::sweep::expand::sweep_def(cfg, file)?;
    crate::sweep::expand::check_def_memory(&def, file, 0)?;
    let axes = axis_infos(&def);
    let plan = plan_of(opts, &axes, def.mode == Mode::Grid)?;
    crate::sweep::expand::check_def_memory(&def, file, plot_rows(opts, def.len(), &axes, &plan))?;
    let ex = crate::sweep::expand::expand(cfg, &def.keys(), def.point_set(), file)?;
    let json = serde_json::to_value(cfg.sweep.as_ref()).unwrap_or_default();
    Ok((json, axes, ex, plan))
}

/// `--pareto IDX,IDX`: the positions of two different indices.
fn parse_pareto(s: &str) -> Result<(usize, usize), ConfigError> {
    let names: Vec<&str> = s.split(',').map(str::trim).collect();
    if names.len() != 2 {
        return Err(ConfigError::key(
            Arg::Pareto,
            Arg::Pareto,
            s,
            "expected two indices, e.g. eps_xH,E_av",
        ));
    }
    let a = crate::model::indices::index_position(names[0], Arg::Pareto)?;
    let b = crate::model::indices::index_position(names[1], Arg::Pareto)?;
    if a == b {
        return Err(ConfigError::key(
            Arg::Pareto,
            Arg::Pareto,
            s,
            "expected two different indices",
        ));
    }
    Ok((a, b))
}

/// A sweep's instance `id` described by its swept values, for messages:
/// ` (control.kf_low = 0.215)`.
pub(crate) fn describe_instance(job: &Job, id: usize) -> String {
    match (id < job.expanded.len()).then(|| job.expanded.point(id)) {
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

/// A short hash of everything that determines a sweep's results: the
/// resolved config, the sweep definition, and every instance's swept values
/// (hashed as they are made, one at a time). A points file is hashed by
/// its values, not by its path: `pts.csv`, `./pts.csv` and its absolute
/// path are the same sweep.
pub fn fingerprint(job: &Job) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(crate::model::config::resolved_config_json(&job.cfg).to_string());
    let mut definition = job.definition.clone();
    if let Some(d) = definition.as_object_mut() {
        d.remove("points");
    }
    h.update(definition.to_string());
    for k in job.keys() {
        h.update(k.as_bytes());
        h.update([0]);
    }
    for pt in job.expanded.points.range(0..job.expanded.len()) {
        for v in &pt {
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
