//! A sweep expanded into a validated batch, and the memory it needs.

use crate::backend::batch::{Batch, InstanceResult};
use crate::error::ConfigError;
use crate::model::config::Config;
use crate::model::indices::INDEX_NAMES;
use crate::model::params::Value;
use crate::model::validate::validate_params;

use super::def::{Mode, SweepDef};

/// A sweep ready to run: its keys, its points and the validated batch.
#[derive(Clone, Debug)]
pub struct Expanded {
    pub keys: Vec<String>,
    pub points: Vec<Vec<Value>>,
    pub batch: Batch,
}

/// Applies each point to the config's base parameters and validates every
/// instance (the error names it by its id).
pub fn expand(
    cfg: &Config,
    keys: &[String],
    points: Vec<Vec<Value>>,
    file: &str,
) -> Result<Expanded, ConfigError> {
    let mut instances = Vec::with_capacity(points.len());
    for (i, pt) in points.iter().enumerate() {
        let mut c = Config {
            params: cfg.params.clone(),
            sim: cfg.sim.clone(),
            step: cfg.step.clone(),
            sweep: None,
        };
        for (k, v) in keys.iter().zip(pt) {
            c.set(k, v.clone())
                .map_err(|m| ConfigError::key(file, format!("{k} (instance {i})"), v, m))?;
        }
        validate_params(&c.params, &cfg.sim, file, Some(i))?;
        instances.push(c.params);
    }
    Ok(Expanded {
        keys: keys.to_vec(),
        points,
        batch: Batch::new(cfg.sim.clone(), instances),
    })
}

/// Expands the `[sweep]` table of a config.
pub fn expand_config(cfg: &Config, file: &str) -> Result<(SweepDef, Expanded), ConfigError> {
    let table = cfg.sweep.as_ref().ok_or_else(|| {
        ConfigError::key(
            file,
            "sweep",
            "(missing)",
            "no [sweep] table (or give --points FILE.csv)",
        )
    })?;
    let def = SweepDef::from_table(table, file)?;
    let n = match def.mode {
        Mode::Grid => def.axes.iter().map(|a| a.len()).product(),
        Mode::Random { samples, .. } | Mode::Lhs { samples, .. } => samples,
    };
    check_memory(n, def.axes.len(), file, "sweep.axes")?;
    let ex = expand(cfg, &def.keys(), def.points(), file)?;
    Ok((def, ex))
}

/// Bytes a sweep holds per instance: its parameters, its point, its result
/// and its row of results.csv read back for the plots (with slack for the
/// allocator).
pub fn bytes_per_instance(axes: usize) -> u64 {
    use std::mem::size_of;
    let b = size_of::<crate::model::params::Params>()
        + size_of::<Vec<Value>>()
        + axes * size_of::<Value>()
        + 2 * size_of::<InstanceResult>()
        + 24 * (INDEX_NAMES.len() + axes + 3)
        + 64;
    (b as u64) * 3 / 2
}

/// The memory a sweep of `n` instances over `axes` axes needs, about.
pub fn memory_estimate(n: usize, axes: usize) -> u64 {
    (n as u64).saturating_mul(bytes_per_instance(axes))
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

/// Refuses a sweep whose instances would not fit in memory (the cap on
/// the instance count is what this machine can hold).
pub fn check_memory(n: usize, axes: usize, file: &str, key: &str) -> Result<(), ConfigError> {
    let need = memory_estimate(n, axes);
    if let Some(have) = memory_limit() {
        if need > have {
            return Err(ConfigError::key(
                file,
                key,
                format!("{n} instances"),
                format!(
                    "needs about {} of memory and this machine has {} available: split it with --shard K/N (each shard holds all points; run fewer instances per sweep)",
                    human_bytes(need),
                    human_bytes(have)
                ),
            ));
        }
    }
    Ok(())
}
