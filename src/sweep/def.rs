//! The `[sweep]` table of a config: its mode and axes, parsed and checked
//! (points: `points`; a points CSV: `points_csv`; the batch: `expand`).
//!
//! ```toml
//! [sweep]
//! mode = "grid"        # "grid" (Cartesian product), "random" or "lhs"
//! samples = 4096       # random and lhs only
//! seed = 1             # random and lhs only (default 0)
//! [sweep.axes]
//! "control.kf_low" = { start = 0.0, stop = 0.9, steps = 91 }    # inclusive linspace
//! "control.kp" = { start = 500, stop = 8000, steps = 16, scale = "log" }
//! "gait.profile" = ["cycloid", "sinusoid"]                        # explicit list
//! ```
//!
//! * Any per-instance key (every key of docs/MODEL.md §12 but `sim.*`) may
//!   be an axis.
//! * **Grid order** is row-major: the first axis varies slowest, the last
//!   fastest. Instance `id` is the row number in that order.
//! * `random`: a range axis is sampled uniformly in `[start, stop]`
//!   (log-uniformly with `scale = "log"`), a list axis uniformly among its
//!   values; a range takes no `steps` there (refused). `lhs`: a Latin hypercube of `samples` points
//!   (each axis cut in `samples` equal strata, one point per stratum, the
//!   strata of the axes paired by independent random permutations). Both are
//!   reproducible: the same seed gives the same points.
//!
//! Every error is a [`ConfigError`] naming the file, the key and the value.

use crate::error::ConfigError;
use crate::model::keys::key_kind;

mod axis;
use axis::parse_axis;
pub use axis::MAX_INSTANCES;
pub(crate) use axis::{linspace, Axis, AxisValues, Scale};

/// How the points of a sweep are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mode {
    Grid,
    Random { samples: usize, seed: u64 },
    Lhs { samples: usize, seed: u64 },
}

/// A parsed `[sweep]` table.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SweepDef {
    pub mode: Mode,
    pub axes: Vec<Axis>,
}

fn is_range_table(t: &toml::Table) -> bool {
    ["start", "stop", "steps", "scale"]
        .iter()
        .any(|k| t.contains_key(*k))
}

/// The entries of `[sweep.axes]`: (key, its spelling in the file, value).
type FlatAxes = Vec<(String, String, toml::Value)>;

/// Flattens `[sweep.axes]`: quoted dotted keys (`"control.kp" = ...`) and
/// nested tables (`control.kp = ...`, i.e. `control = { kp = ... }`) both
/// name `control.kp`. Each entry also gives the key as it is spelled in the
/// file (`sweep.axes."control.kp"`, `sweep.axes.control.kp`).
fn flatten_axes(prefix: &str, spelled: &str, t: &toml::Table, out: &mut FlatAxes) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let part = if k.contains('.') || k.is_empty() {
            format!("\"{k}\"")
        } else {
            k.clone()
        };
        let spell = format!("{spelled}.{part}");
        match v {
            toml::Value::Table(inner) if !is_range_table(inner) && key_kind(&key).is_none() => {
                flatten_axes(&key, &spell, inner, out)
            }
            _ => out.push((key, spell, v.clone())),
        }
    }
}

/// The swept keys of a raw `[sweep]` table (for conflict checks), with
/// their spelling in the file.
pub(crate) fn raw_axis_keys(t: &toml::Table) -> Vec<(String, String)> {
    let mut flat = Vec::new();
    if let Some(toml::Value::Table(a)) = t.get("axes") {
        flatten_axes("", "sweep.axes", a, &mut flat);
    }
    flat.into_iter().map(|(k, s, _)| (k, s)).collect()
}

impl SweepDef {
    /// Parses the raw `[sweep]` table of a config.
    pub(crate) fn from_table(t: &toml::Table, file: &str) -> Result<SweepDef, ConfigError> {
        for k in t.keys() {
            if !["mode", "samples", "seed", "axes"].contains(&k.as_str()) {
                return Err(ConfigError::key(
                    file,
                    format!("sweep.{k}"),
                    &t[k],
                    "unknown sweep key (expected mode, samples, seed or axes)",
                ));
            }
        }
        let mode = parse_mode(t, file)?;
        let flat = flat_axes(t, file)?;
        if mode == Mode::Grid {
            for k in ["samples", "seed"] {
                if let Some(v) = t.get(k) {
                    return Err(ConfigError::key(
                        file,
                        format!("sweep.{k}"),
                        v,
                        "only the random and lhs modes take samples and seed (this sweep is a grid: remove it, or set mode)",
                    ));
                }
            }
        }
        let def = SweepDef {
            mode,
            axes: parse_axes(flat, file, mode != Mode::Grid)?,
        };
        if def.mode == Mode::Grid {
            let n = def
                .axes
                .iter()
                .fold(1usize, |n, a| n.saturating_mul(a.len()));
            if n > MAX_INSTANCES {
                return Err(ConfigError::key(
                    file,
                    "sweep.axes",
                    n,
                    format!("the grid has more than {MAX_INSTANCES} instances"),
                ));
            }
        }
        Ok(def)
    }

    /// The number of instances (points).
    pub fn len(&self) -> usize {
        match self.mode {
            Mode::Grid => self.axes.iter().map(|a| a.len()).product(),
            Mode::Random { samples, .. } | Mode::Lhs { samples, .. } => samples,
        }
    }

    /// The swept keys, in axis order.
    pub fn keys(&self) -> Vec<String> {
        self.axes.iter().map(|a| a.key.clone()).collect()
    }
}

/// `sweep.mode` (default grid), with the samples and seed of a random or
/// lhs sweep.
fn parse_mode(t: &toml::Table, file: &str) -> Result<Mode, ConfigError> {
    let err = |v: &dyn std::fmt::Display| {
        ConfigError::key(
            file,
            "sweep.mode",
            v,
            "expected \"grid\", \"random\" or \"lhs\"",
        )
    };
    let mode_name = match t.get("mode") {
        None => "grid".to_string(),
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(err(v)),
    };
    Ok(match mode_name.as_str() {
        "grid" => Mode::Grid,
        "random" => Mode::Random {
            samples: samples(t, file, &mode_name)?,
            seed: seed(t, file)?,
        },
        "lhs" => Mode::Lhs {
            samples: samples(t, file, &mode_name)?,
            seed: seed(t, file)?,
        },
        other => return Err(err(&format!("\"{other}\""))),
    })
}

/// `sweep.samples`, which a random or lhs sweep needs.
fn samples(t: &toml::Table, file: &str, mode_name: &str) -> Result<usize, ConfigError> {
    match t.get("samples") {
        None => Err(ConfigError::key(
            file,
            "sweep.samples",
            "(missing)",
            format!("mode \"{mode_name}\" needs samples (a positive integer)"),
        )),
        Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_INSTANCES as u64 => {
            Ok(*n as usize)
        }
        Some(v) => Err(ConfigError::key(
            file,
            "sweep.samples",
            v,
            format!("expected an integer in [1, {MAX_INSTANCES}]"),
        )),
    }
}

/// `sweep.seed` of a random or lhs sweep (default 0).
fn seed(t: &toml::Table, file: &str) -> Result<u64, ConfigError> {
    match t.get("seed") {
        None => Ok(0),
        Some(toml::Value::Integer(n)) if *n >= 0 => Ok(*n as u64),
        Some(v) => Err(ConfigError::key(
            file,
            "sweep.seed",
            v,
            "expected a non-negative integer",
        )),
    }
}

/// The entries of `[sweep.axes]`, flattened (`flatten_axes`); at least one.
fn flat_axes(t: &toml::Table, file: &str) -> Result<FlatAxes, ConfigError> {
    let err = |v: &dyn std::fmt::Display, m: &str| ConfigError::key(file, "sweep.axes", v, m);
    let axes_table = match t.get("axes") {
        Some(toml::Value::Table(a)) => a,
        Some(v) => return Err(err(v, "expected a table of axes")),
        None => {
            return Err(err(
                &"(missing)",
                "a sweep needs at least one axis in [sweep.axes]",
            ))
        }
    };
    let mut flat = Vec::new();
    flatten_axes("", "sweep.axes", axes_table, &mut flat);
    if flat.is_empty() {
        return Err(err(&"{}", "a sweep needs at least one axis"));
    }
    Ok(flat)
}

/// The axes of the flattened entries, in order; refuses a key given twice
/// (under two spellings).
fn parse_axes(flat: FlatAxes, file: &str, sampled: bool) -> Result<Vec<Axis>, ConfigError> {
    let mut axes: Vec<Axis> = Vec::new();
    let mut spellings: Vec<String> = Vec::new();
    for (key, spell, raw) in flat {
        if let Some(i) = axes.iter().position(|a| a.key == key) {
            return Err(ConfigError::key(
                file,
                &spell,
                &raw,
                format!(
                    "the axis {key} is given twice: as {} and as {spell} (one key, one axis)",
                    spellings[i]
                ),
            ));
        }
        axes.push(parse_axis(&key, &raw, file, sampled)?);
        spellings.push(spell);
    }
    Ok(axes)
}
