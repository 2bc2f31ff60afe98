//! A sweep expanded into validated instances, built on demand: every
//! instance is checked once up front (in parallel, blocks in id order, so
//! the error names the first bad instance), and a chunk's parameters are
//! made only when the chunk runs. Memory stays bounded by the chunk, not
//! by the sweep.

use std::ops::Range;

use rayon::prelude::*;

use crate::backend::batch::{Batch, InstanceResult};
use crate::error::{Arg, ConfigError, Text};
use crate::model::config::Config;
use crate::model::indices::INDEX_NAMES;
use crate::model::params::{Params, SimSettings, Value, Windows};
use crate::model::stability::step_limit;
use crate::model::validate::{instance_key, validate_params};

use super::def::SweepDef;
use super::points::PointSet;

/// What the validating pass learns of every instance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExpandStats {
    /// Instance-steps at the config's `sim.dt` (saturating).
    pub instance_steps: u64,
    /// The same in floating point (never overflows).
    pub work: f64,
    /// The most steps one instance takes at the config's `sim.dt`.
    pub max_steps: u64,
    /// The smallest explicit stability limit, its instance and element.
    pub limit: Option<(f64, usize, &'static str)>,
    /// Instances whose limit is at or below the config's `sim.dt`.
    pub(crate) over_limit: usize,
}

impl ExpandStats {
    fn add(&mut self, o: &ExpandStats) {
        self.instance_steps = self.instance_steps.saturating_add(o.instance_steps);
        self.work += o.work;
        self.max_steps = self.max_steps.max(o.max_steps);
        self.over_limit += o.over_limit;
        if let Some(l) = o.limit {
            if self.limit.is_none_or(|m| l.0 < m.0) {
                self.limit = Some(l);
            }
        }
    }
}

/// A sweep ready to run: its keys, its points, the base config they apply
/// to, and what the validating pass found.
#[derive(Clone, Debug)]
pub struct Expanded {
    /// The swept keys, one per axis (or points column), in order.
    pub keys: Vec<String>,
    /// Every instance's swept values, by id (a grid or random design made on demand, a points
    /// file's columns held).
    pub points: PointSet,
    /// The config's parameters, settings and step check (no `[sweep]`).
    base: Config,
    /// The global settings of the config (`sim.dt`, the cycles), shared by every instance.
    pub sim: SimSettings,
    /// What the validating pass found: the work and the tightest stability limit.
    pub stats: ExpandStats,
}

/// Ids validated per block of the parallel pass.
const BLOCK: usize = 1 << 15;

impl Expanded {
    /// The number of instances.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// Whether the sweep has no instances.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Point `id`: its swept values.
    pub fn point(&self, id: usize) -> Vec<Value> {
        self.points.point(id)
    }

    fn apply(&self, point: &[Value]) -> Result<Params, (usize, String)> {
        let mut c = self.base.clone();
        for (a, (k, v)) in self.keys.iter().zip(point).enumerate() {
            c.set(k, v.clone()).map_err(|m| (a, m))?;
        }
        Ok(c.params)
    }

    /// Instance `id`'s parameters (validated when the sweep was expanded).
    pub fn instance(&self, id: usize) -> Params {
        self.apply(&self.point(id))
            .expect("an instance validated at expansion")
    }

    /// The parameters of `ids`, in order.
    pub fn instances(&self, ids: Range<usize>) -> Vec<Params> {
        ids.into_par_iter()
            .with_min_len(1024)
            .map(|id| self.instance(id))
            .collect()
    }

    /// The instances `ids` as a batch run with `sim`.
    pub fn batch(&self, ids: Range<usize>, sim: &SimSettings) -> Batch {
        Batch::new(sim.clone(), self.instances(ids))
    }

    /// Every instance as one batch at the config's settings (for the small
    /// in-memory runs: `tune`, the Python bindings without a folder).
    pub fn full_batch(&self) -> Batch {
        self.batch(0..self.len(), &self.sim)
    }

    /// The instance-steps of `ids` run with `sim`.
    pub fn steps(&self, ids: Range<usize>, sim: &SimSettings) -> u64 {
        ids.into_par_iter()
            .with_min_len(1024)
            .map(|id| Windows::new(&self.instance(id), sim).total())
            .reduce(|| 0, u64::saturating_add)
    }

    /// The warning for a run at `dt` above the explicit stability limit of
    /// some instances (found by the validating pass at the config's step).
    pub fn stability_warning(&self) -> Option<String> {
        let (dt_max, worst, element) = self.stats.limit?;
        let lim = crate::model::stability::StepLimit { element, dt_max };
        let step = match self.base.step.auto_dt {
            false => crate::model::stability::Over::Fixed(self.sim.dt),
            true => crate::model::stability::Over::Finest(self.base.step.finest_dt()),
        };
        crate::model::stability::limit_warning(step, &lim, worst, self.stats.over_limit, self.len())
    }

    /// What holding every instance and result takes (`tune`, the Python
    /// bindings, which return them all).
    pub fn memory_all_kept(&self) -> MemoryUse {
        MemoryUse {
            keep_results: true,
            ..MemoryUse::new(self.len(), self.keys.len(), self.points.held_bytes())
        }
    }
}

/// Checks every point against the config's base parameters (the error
/// names the first bad instance by its id) and returns the sweep, whose
/// instances are then made on demand.
pub fn expand(
    cfg: &Config,
    keys: &[String],
    points: PointSet,
    file: &str,
) -> Result<Expanded, ConfigError> {
    let ex = Expanded {
        keys: keys.to_vec(),
        points,
        base: Config {
            params: cfg.params.clone(),
            sim: cfg.sim.clone(),
            step: cfg.step.clone(),
            sweep: None,
        },
        sim: cfg.sim.clone(),
        stats: ExpandStats::default(),
    };
    let n = ex.len();
    // "auto" starts each instance below its limit: only a limit at or below
    // the finest level is over
    let over_at = match cfg.step.auto_dt {
        true => cfg.step.finest_dt(),
        false => ex.sim.dt,
    };
    let blocks: Vec<Result<ExpandStats, ConfigError>> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut s = ExpandStats::default();
            for id in b * BLOCK..((b + 1) * BLOCK).min(n) {
                let pt = ex.point(id);
                let p = ex.apply(&pt).map_err(|(a, m)| {
                    ConfigError::key(file, instance_key(&ex.keys[a], Some(id)), &pt[a], m)
                })?;
                validate_params(&p, &ex.sim, file, Some(id))?;
                let steps = Windows::new(&p, &ex.sim).total();
                s.instance_steps = s.instance_steps.saturating_add(steps);
                s.work += steps as f64;
                s.max_steps = s.max_steps.max(steps);
                let l = step_limit(&p);
                if over_at >= l.dt_max {
                    s.over_limit += 1;
                }
                if s.limit.is_none_or(|m| l.dt_max < m.0) {
                    s.limit = Some((l.dt_max, id, l.element));
                }
            }
            Ok(s)
        })
        .collect();
    let mut stats = ExpandStats::default();
    for b in blocks {
        stats.add(&b?);
    }
    Ok(Expanded { stats, ..ex })
}

/// Expands the `[sweep]` table of a config.
#[cfg(test)]
pub(crate) fn expand_config(cfg: &Config, file: &str) -> Result<(SweepDef, Expanded), ConfigError> {
    let def = sweep_def(cfg, file)?;
    check_def_memory(&def, file, 0)?;
    let ex = expand(cfg, &def.keys(), def.point_set(), file)?;
    Ok((def, ex))
}

/// The `[sweep]` table of a config, parsed.
pub(crate) fn sweep_def(cfg: &Config, file: &str) -> Result<SweepDef, ConfigError> {
    let table = cfg.sweep.as_ref().ok_or_else(|| {
        ConfigError::key(
            file,
            "sweep",
            "(missing)",
            crate::error::text!("no [sweep] table (or give ", (Arg::Points, "FILE.csv"), ")"),
        )
    })?;
    SweepDef::from_table(table, file)
}

/// Refuses a sweep whose run (the smallest chunk, `plot_rows` rows drawn)
/// cannot fit in memory: checked before any point is made (the run checks
/// again with its own chunk).
pub(crate) fn check_def_memory(
    def: &SweepDef,
    file: &str,
    plot_rows: usize,
) -> Result<(), ConfigError> {
    check_memory(
        &MemoryUse {
            chunk: MIN_CHUNK,
            plot_rows,
            ..MemoryUse::new(def.len(), def.axes.len(), def.held_bytes())
        },
        file,
        "sweep.axes",
    )
}

/// Bytes one instance of a running chunk holds: its parameters, its point,
/// its result (the backend's and the copy read back), its row of
/// results.csv being written (with slack for the allocator).
pub(crate) fn bytes_per_instance(axes: usize) -> u64 {
    use std::mem::size_of;
    let b = size_of::<Params>()
        + size_of::<Vec<Value>>()
        + axes * size_of::<Value>()
        + 2 * size_of::<InstanceResult>()
        + 24 * (INDEX_NAMES.len() + axes + 3)
        + 64;
    (b as u64) * 3 / 2
}

/// Bytes one row drawn by the plots holds while they are drawn: the row,
/// its share of each index's series, the SVG's text (measured: a 640,000-
/// instance grid thinned to 160,000 drawn rows peaks at 139 MB).
pub(crate) const PLOT_ROW_BYTES: u64 = 800;

/// The process itself (code, libraries, the GPU driver's buffers), about.
pub(crate) const BASE_BYTES: u64 = 50_000_000;

/// Instances a chunk holds at least (the default chunk is larger).
pub(crate) const MIN_CHUNK: usize = 64;

/// Instances a chunk holds at most (the default chunk is smaller): about
/// 340 MB, and enough threads to fill a large GPU.
pub(crate) const MAX_CHUNK: usize = 1 << 18;

/// Rows the plots keep at most: a heat map's cells, a figure's points,
/// the scatter's samples (the rest is thinned evenly, and the figure says
/// so).
pub(crate) const PLOT_ROWS: usize = 250_000;

/// What a sweep's run holds in memory, about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryUse {
    /// The instances of the sweep.
    pub instances: usize,
    /// The swept keys, that is the values each point holds.
    pub axes: usize,
    /// Bytes that grow with the sweep (a Latin hypercube's permutations,
    /// a points file's values).
    pub held: u64,
    /// The largest chunk (instances in memory at once).
    pub chunk: usize,
    /// Every result kept to the end (the Python bindings, `tune`).
    pub keep_results: bool,
    /// Rows the plots draw (at most `PLOT_ROWS`).
    pub plot_rows: usize,
}

impl MemoryUse {
    /// The memory of `instances` points of `axes` values each, with `held` bytes that grow with the
    /// sweep; the chunk at its largest, no results kept and no plots.
    pub fn new(instances: usize, axes: usize, held: u64) -> MemoryUse {
        MemoryUse {
            instances,
            axes,
            held,
            chunk: MAX_CHUNK,
            keep_results: false,
            plot_rows: 0,
        }
    }

    /// Bytes, about: the process, the chunk, the plots' rows, what grows
    /// with the sweep, and every result when they are kept.
    pub fn bytes(&self) -> u64 {
        let per = bytes_per_instance(self.axes);
        let chunk = self.chunk.min(self.instances) as u64;
        let plots = self.plot_rows.min(PLOT_ROWS).min(self.instances) as u64;
        let kept = if self.keep_results {
            (self.instances as u64).saturating_mul(per)
        } else {
            0
        };
        BASE_BYTES
            .saturating_add(chunk.saturating_mul(per))
            .saturating_add(plots.saturating_mul(PLOT_ROW_BYTES))
            .saturating_add(self.held)
            .saturating_add(kept)
    }
}

/// The memory this process may use: `HEXSWEEP_MEMORY_LIMIT` (bytes) if set,
/// else the machine's available memory (`MemAvailable` of /proc/meminfo),
/// else none known.
pub fn memory_limit() -> Option<u64> {
    if let Some(v) = std::env::var("HEXSWEEP_MEMORY_LIMIT")
        .ok()
        .and_then(|v| v.trim().parse().ok())
    {
        return Some(v);
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The peak resident memory of this process so far (`VmHWM` of
/// /proc/self/status), in bytes, where the system says.
pub(crate) fn peak_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Bytes in a human unit.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else {
        format!("{:.0} kB", (b / 1e3).max(1.0))
    }
}

/// Refuses a sweep whose run would not fit in memory (the cap on the
/// instance count is what this machine can hold).
pub fn check_memory(m: &MemoryUse, file: &str, key: &str) -> Result<(), ConfigError> {
    let need = m.bytes();
    if let Some(have) = memory_limit() {
        if need > have {
            // the advice for the largest part
            let per = bytes_per_instance(m.axes);
            let parts = [
                (
                    m.chunk.min(m.instances) as u64 * per,
                    crate::error::text!("a smaller ", Arg::Chunk, " holds fewer instances at once"),
                ),
                (
                    m.plot_rows.min(m.instances) as u64 * PLOT_ROW_BYTES,
                    crate::error::text!(
                        "the plots hold their rows: ",
                        Arg::Map,
                        "/",
                        Arg::Fix,
                        " draw fewer, or run it as shards (",
                        (Arg::Shard, "K/N"),
                        " draws none)"
                    ),
                ),
                (
                    m.held,
                    "the Latin hypercube's permutations, a points file or a long grid axis grow with it: split it into several sweeps".into(),
                ),
                (
                    if m.keep_results {
                        (m.instances as u64).saturating_mul(per)
                    } else {
                        0
                    },
                    "every result is kept: run it as a sweep into a folder (results stream to disk), or split it".into(),
                ),
            ];
            let hint = parts
                .into_iter()
                .max_by_key(|p| p.0)
                .map_or_else(|| "split it".into(), |p| p.1);
            return Err(ConfigError::key(
                file,
                key,
                format!("{} instances", m.instances),
                Text::from(format!(
                    "needs about {} of memory and this machine has {} available: ",
                    human_bytes(need),
                    human_bytes(have)
                ))
                .append(hint),
            ));
        }
    }
    Ok(())
}
