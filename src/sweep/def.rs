//! Sweeps: the `[sweep]` table of a config (or a points CSV) expanded into a
//! [`Batch`] of validated instances, and the sweep's results as CSV.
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
//!   values; `steps` is ignored. `lhs`: a Latin hypercube of `samples` points
//!   (each axis cut in `samples` equal strata, one point per stratum, the
//!   strata of the axes paired by independent random permutations). Both are
//!   reproducible: the same seed gives the same points.
//!
//! Every error is a [`ConfigError`] naming the file, the key and the value.

use std::fmt;

use serde::Serialize;

use crate::backend::batch::{Batch, InstanceResult};
use crate::error::ConfigError;
use crate::model::config::{parse_cli_value, Config};
use crate::model::indices::INDEX_NAMES;
use crate::model::keys::{key_kind, unknown_key_message, KeyKind};
use crate::model::params::{Profile, Value};
use crate::model::validate::validate_params;

/// The largest number of instances one sweep may expand into.
pub const MAX_INSTANCES: usize = 50_000_000;

/// Spacing of a range axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    Linear,
    Log,
}

/// The values of one axis.
#[derive(Clone, Debug, PartialEq)]
pub enum AxisValues {
    /// `steps` values from `start` to `stop`, both included.
    Range {
        start: f64,
        stop: f64,
        steps: usize,
        scale: Scale,
    },
    /// An explicit list.
    List(Vec<Value>),
}

/// One sweep axis: a config key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: AxisValues,
}

impl Axis {
    /// The axis' grid values, in order.
    pub fn grid_values(&self) -> Vec<Value> {
        match &self.values {
            AxisValues::List(v) => v.clone(),
            AxisValues::Range {
                start,
                stop,
                steps,
                scale,
            } => linspace(*start, *stop, *steps, *scale)
                .into_iter()
                .map(Value::Num)
                .collect(),
        }
    }
    /// Whether the axis is log-scaled.
    pub fn is_log(&self) -> bool {
        matches!(
            self.values,
            AxisValues::Range {
                scale: Scale::Log,
                ..
            }
        )
    }
    /// Whether its values are numbers (a range, or a list of numbers).
    pub fn is_numeric(&self) -> bool {
        key_kind(&self.key) != Some(KeyKind::Profile)
    }
    /// The number of grid values.
    pub fn len(&self) -> usize {
        match &self.values {
            AxisValues::List(v) => v.len(),
            AxisValues::Range { steps, .. } => *steps,
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Inclusive linspace (geometric with `Scale::Log`). The ends are exact, and
/// interior values are rounded to 12 significant digits so that, e.g.,
/// 0.1·3 prints as 0.3.
pub fn linspace(start: f64, stop: f64, steps: usize, scale: Scale) -> Vec<f64> {
    if steps == 1 {
        return vec![start];
    }
    let n = (steps - 1) as f64;
    (0..steps)
        .map(|i| {
            if i == 0 {
                return start;
            }
            if i == steps - 1 {
                return stop;
            }
            let f = i as f64 / n;
            let v = match scale {
                Scale::Linear => start + (stop - start) * f,
                Scale::Log => (start.ln() + (stop.ln() - start.ln()) * f).exp(),
            };
            round12(v)
        })
        .collect()
}

fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// How the points of a sweep are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Grid,
    Random { samples: usize, seed: u64 },
    Lhs { samples: usize, seed: u64 },
}

/// A parsed `[sweep]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepDef {
    pub mode: Mode,
    pub axes: Vec<Axis>,
}

fn err(file: &str, key: &str, value: impl fmt::Display, message: impl Into<String>) -> ConfigError {
    ConfigError::Key {
        file: file.to_string(),
        key: key.to_string(),
        value: value.to_string(),
        message: message.into(),
    }
}

fn toml_num(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn is_range_table(t: &toml::Table) -> bool {
    ["start", "stop", "steps", "scale"]
        .iter()
        .any(|k| t.contains_key(*k))
}

/// Flattens `[sweep.axes]`: quoted dotted keys (`"control.kp" = ...`) and
/// nested tables (`control.kp = ...`, i.e. `control = { kp = ... }`) both
/// name `control.kp`. Each entry also gives the key as it is spelled in the
/// file (`sweep.axes."control.kp"`, `sweep.axes.control.kp`).
fn flatten_axes(
    prefix: &str,
    spelled: &str,
    t: &toml::Table,
    out: &mut Vec<(String, String, toml::Value)>,
) {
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
pub fn raw_axis_keys(t: &toml::Table) -> Vec<(String, String)> {
    let mut flat = Vec::new();
    if let Some(toml::Value::Table(a)) = t.get("axes") {
        flatten_axes("", "sweep.axes", a, &mut flat);
    }
    flat.into_iter().map(|(k, s, _)| (k, s)).collect()
}

impl SweepDef {
    /// Parses the raw `[sweep]` table of a config.
    pub fn from_table(t: &toml::Table, file: &str) -> Result<SweepDef, ConfigError> {
        for k in t.keys() {
            if !["mode", "samples", "seed", "axes"].contains(&k.as_str()) {
                return Err(err(
                    file,
                    &format!("sweep.{k}"),
                    &t[k],
                    "unknown sweep key (expected mode, samples, seed or axes)",
                ));
            }
        }
        let mode_name = match t.get("mode") {
            None => "grid".to_string(),
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(err(
                    file,
                    "sweep.mode",
                    v,
                    "expected \"grid\", \"random\" or \"lhs\"",
                ))
            }
        };
        let samples = || -> Result<usize, ConfigError> {
            match t.get("samples") {
                None => Err(err(
                    file,
                    "sweep.samples",
                    "(missing)",
                    format!("mode \"{mode_name}\" needs samples (a positive integer)"),
                )),
                Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_INSTANCES as u64 => {
                    Ok(*n as usize)
                }
                Some(v) => Err(err(
                    file,
                    "sweep.samples",
                    v,
                    format!("expected an integer in [1, {MAX_INSTANCES}]"),
                )),
            }
        };
        let seed = || -> Result<u64, ConfigError> {
            match t.get("seed") {
                None => Ok(0),
                Some(toml::Value::Integer(n)) if *n >= 0 => Ok(*n as u64),
                Some(v) => Err(err(
                    file,
                    "sweep.seed",
                    v,
                    "expected a non-negative integer",
                )),
            }
        };
        let mode = match mode_name.as_str() {
            "grid" => Mode::Grid,
            "random" => Mode::Random {
                samples: samples()?,
                seed: seed()?,
            },
            "lhs" => Mode::Lhs {
                samples: samples()?,
                seed: seed()?,
            },
            other => {
                return Err(err(
                    file,
                    "sweep.mode",
                    format!("\"{other}\""),
                    "expected \"grid\", \"random\" or \"lhs\"",
                ))
            }
        };
        let axes_table = match t.get("axes") {
            Some(toml::Value::Table(a)) => a,
            Some(v) => return Err(err(file, "sweep.axes", v, "expected a table of axes")),
            None => {
                return Err(err(
                    file,
                    "sweep.axes",
                    "(missing)",
                    "a sweep needs at least one axis in [sweep.axes]",
                ))
            }
        };
        let mut flat = Vec::new();
        flatten_axes("", "sweep.axes", axes_table, &mut flat);
        if flat.is_empty() {
            return Err(err(
                file,
                "sweep.axes",
                "{}",
                "a sweep needs at least one axis",
            ));
        }
        if mode == Mode::Grid {
            for k in ["samples", "seed"] {
                if let Some(v) = t.get(k) {
                    return Err(err(
                        file,
                        &format!("sweep.{k}"),
                        v,
                        "only the random and lhs modes take samples and seed (this sweep is a grid: remove it, or set mode)",
                    ));
                }
            }
        }
        let mut axes: Vec<Axis> = Vec::new();
        let mut spellings: Vec<String> = Vec::new();
        for (key, spell, raw) in flat {
            if let Some(i) = axes.iter().position(|a| a.key == key) {
                return Err(err(
                    file,
                    &spell,
                    &raw,
                    format!(
                        "the axis {key} is given twice: as {} and as {spell} (one key, one axis)",
                        spellings[i]
                    ),
                ));
            }
            axes.push(parse_axis(&key, &raw, file, mode != Mode::Grid)?);
            spellings.push(spell);
        }
        let def = SweepDef { mode, axes };
        if def.mode == Mode::Grid {
            let mut n: usize = 1;
            for a in &def.axes {
                n = n.saturating_mul(a.len());
            }
            if n > MAX_INSTANCES {
                return Err(err(
                    file,
                    "sweep.axes",
                    n,
                    format!("the grid has more than {MAX_INSTANCES} instances"),
                ));
            }
        }
        Ok(def)
    }

    /// The swept keys, in axis order.
    pub fn keys(&self) -> Vec<String> {
        self.axes.iter().map(|a| a.key.clone()).collect()
    }

    /// The points of the sweep: one value per axis, in sweep order.
    pub fn points(&self) -> Vec<Vec<Value>> {
        match self.mode {
            Mode::Grid => grid_points(&self.axes),
            Mode::Random { samples, seed } => random_points(&self.axes, samples, seed),
            Mode::Lhs { samples, seed } => lhs_points(&self.axes, samples, seed),
        }
    }
}

/// `sampled`: a random or lhs sweep, whose ranges need no `steps`.
fn parse_axis(
    key: &str,
    raw: &toml::Value,
    file: &str,
    sampled: bool,
) -> Result<Axis, ConfigError> {
    let name = format!("sweep.axes.\"{key}\"");
    let kind = match key_kind(key) {
        None => return Err(err(file, &name, raw, unknown_key_message(key))),
        Some(KeyKind::Global) => {
            return Err(err(
                file,
                &name,
                raw,
                "a global key (sim.*) is shared by every instance and cannot be a sweep axis",
            ))
        }
        Some(k) => k,
    };
    match raw {
        toml::Value::Array(items) => {
            if items.is_empty() {
                return Err(err(
                    file,
                    &name,
                    raw,
                    "an axis list needs at least one value",
                ));
            }
            let mut values = Vec::with_capacity(items.len());
            for item in items {
                let v = match (kind, item) {
                    (KeyKind::Profile, toml::Value::String(s)) => {
                        Profile::parse(s).map(Value::Profile)
                    }
                    (KeyKind::Number, x) => toml_num(x).filter(|v| v.is_finite()).map(Value::Num),
                    _ => None,
                };
                match v {
                    Some(v) => values.push(v),
                    None => {
                        return Err(err(
                            file,
                            &name,
                            item,
                            if kind == KeyKind::Profile {
                                "expected \"cycloid\" or \"sinusoid\""
                            } else {
                                "expected a finite number"
                            },
                        ))
                    }
                }
            }
            Ok(Axis {
                key: key.to_string(),
                values: AxisValues::List(values),
            })
        }
        toml::Value::Table(t) => {
            if kind == KeyKind::Profile {
                return Err(err(
                    file,
                    &name,
                    raw,
                    "gait.profile takes a list, e.g. [\"cycloid\", \"sinusoid\"]",
                ));
            }
            for k in t.keys() {
                if !["start", "stop", "steps", "scale"].contains(&k.as_str()) {
                    return Err(err(
                        file,
                        &format!("{name}.{k}"),
                        &t[k],
                        "unknown range key (expected start, stop, steps, scale)",
                    ));
                }
            }
            let num = |field: &str| -> Result<f64, ConfigError> {
                match t.get(field) {
                    None => Err(err(
                        file,
                        &format!("{name}.{field}"),
                        "(missing)",
                        "a range needs start, stop and steps",
                    )),
                    Some(v) => toml_num(v).filter(|x| x.is_finite()).ok_or_else(|| {
                        err(
                            file,
                            &format!("{name}.{field}"),
                            v,
                            "expected a finite number",
                        )
                    }),
                }
            };
            let start = num("start")?;
            let stop = num("stop")?;
            let steps = match t.get("steps") {
                // a sampled axis is drawn from its range; two grid values
                // (its ends) describe it to the plots
                None if sampled => 2,
                None => {
                    return Err(err(
                        file,
                        &format!("{name}.steps"),
                        "(missing)",
                        "a range needs start, stop and steps (steps may be left out in random and lhs modes)",
                    ))
                }
                Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_INSTANCES as u64 => {
                    *n as usize
                }
                Some(v) => {
                    return Err(err(
                        file,
                        &format!("{name}.steps"),
                        v,
                        format!("steps must be an integer in [1, {MAX_INSTANCES}]"),
                    ))
                }
            };
            let scale = match t.get("scale") {
                None => Scale::Linear,
                Some(toml::Value::String(s)) if s == "linear" || s == "lin" => Scale::Linear,
                Some(toml::Value::String(s)) if s == "log" => Scale::Log,
                Some(v) => {
                    return Err(err(
                        file,
                        &format!("{name}.scale"),
                        v,
                        "expected \"linear\" or \"log\"",
                    ))
                }
            };
            if scale == Scale::Log && (start <= 0.0 || stop <= 0.0) {
                return Err(err(
                    file,
                    &name,
                    raw,
                    "a log-scaled axis needs start > 0 and stop > 0",
                ));
            }
            Ok(Axis {
                key: key.to_string(),
                values: AxisValues::Range {
                    start,
                    stop,
                    steps,
                    scale,
                },
            })
        }
        other => {
            let v = parse_single(kind, other);
            match v {
                Some(v) => Ok(Axis {
                    key: key.to_string(),
                    values: AxisValues::List(vec![v]),
                }),
                None => Err(err(
                    file,
                    &name,
                    other,
                    "expected a list [..] or a range { start, stop, steps [, scale] }",
                )),
            }
        }
    }
}

fn parse_single(kind: KeyKind, v: &toml::Value) -> Option<Value> {
    match (kind, v) {
        (KeyKind::Profile, toml::Value::String(s)) => Profile::parse(s).map(Value::Profile),
        (KeyKind::Number, x) => toml_num(x).filter(|v| v.is_finite()).map(Value::Num),
        _ => None,
    }
}

/// Cartesian product, first axis slowest.
fn grid_points(axes: &[Axis]) -> Vec<Vec<Value>> {
    let values: Vec<Vec<Value>> = axes.iter().map(|a| a.grid_values()).collect();
    let n: usize = values.iter().map(|v| v.len()).product();
    let mut out = Vec::with_capacity(n);
    let mut idx = vec![0usize; axes.len()];
    for _ in 0..n {
        out.push(
            idx.iter()
                .zip(&values)
                .map(|(&i, v)| v[i].clone())
                .collect(),
        );
        for a in (0..axes.len()).rev() {
            idx[a] += 1;
            if idx[a] < values[a].len() {
                break;
            }
            idx[a] = 0;
        }
    }
    out
}

/// SplitMix64: a small, well-mixed, reproducible generator (the sweep needs
/// reproducibility, not cryptographic quality).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

/// The axis value at fraction `u` in [0, 1) of its range (or of its list).
fn value_at(axis: &Axis, u: f64) -> Value {
    match &axis.values {
        AxisValues::List(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        AxisValues::Range {
            start, stop, scale, ..
        } => Value::Num(match scale {
            Scale::Linear => start + (stop - start) * u,
            Scale::Log => (start.ln() + (stop.ln() - start.ln()) * u).exp(),
        }),
    }
}

fn random_points(axes: &[Axis], samples: usize, seed: u64) -> Vec<Vec<Value>> {
    let mut rng = SplitMix64::new(seed);
    (0..samples)
        .map(|_| axes.iter().map(|a| value_at(a, rng.next_f64())).collect())
        .collect()
}

fn lhs_points(axes: &[Axis], samples: usize, seed: u64) -> Vec<Vec<Value>> {
    let mut rng = SplitMix64::new(seed);
    let n = samples;
    let columns: Vec<Vec<Value>> = axes
        .iter()
        .map(|a| {
            let mut perm: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                perm.swap(i, j);
            }
            perm.iter()
                .map(|&s| value_at(a, (s as f64 + rng.next_f64()) / n as f64))
                .collect()
        })
        .collect();
    (0..n)
        .map(|i| columns.iter().map(|c| c[i].clone()).collect())
        .collect()
}

/// Points read from a CSV whose header names config keys.
#[derive(Clone, Debug, PartialEq)]
pub struct PointsCsv {
    pub keys: Vec<String>,
    pub points: Vec<Vec<Value>>,
}

/// Parses a points CSV: a header of per-instance config keys, then one row
/// per instance. `file` names it in errors.
pub fn parse_points_csv(text: &str, file: &str) -> Result<PointsCsv, ConfigError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let mut records = rdr.records();
    let header = match records.next() {
        None => {
            return Err(err(
                file,
                "(header)",
                "",
                "empty points file: expected a header of config keys",
            ))
        }
        Some(Err(e)) => return Err(err(file, "(header)", "", format!("unreadable CSV: {e}"))),
        Some(Ok(h)) => h,
    };
    let mut keys = Vec::new();
    for (col, k) in header.iter().enumerate() {
        let kk = match key_kind(k) {
            None => {
                return Err(err(
                    file,
                    &format!("header column {}", col + 1),
                    k,
                    unknown_key_message(k),
                ))
            }
            Some(KeyKind::Global) => {
                return Err(err(
                    file,
                    &format!("header column {}", col + 1),
                    k,
                    "a global key (sim.*) cannot vary per instance",
                ))
            }
            Some(kind) => kind,
        };
        let _ = kk;
        if keys.iter().any(|x: &String| x == k) {
            return Err(err(
                file,
                &format!("header column {}", col + 1),
                k,
                "duplicate key",
            ));
        }
        keys.push(k.to_string());
    }
    if keys.is_empty() || (keys.len() == 1 && keys[0].is_empty()) {
        return Err(err(
            file,
            "(header)",
            "",
            "expected a header of config keys",
        ));
    }
    let mut points = Vec::new();
    for (r, rec) in records.enumerate() {
        let line = r + 2;
        let rec = rec.map_err(|e| {
            err(
                file,
                &format!("line {line}"),
                "",
                format!("unreadable CSV: {e}"),
            )
        })?;
        if rec.len() != keys.len() {
            return Err(err(
                file,
                &format!("line {line}"),
                rec.iter().collect::<Vec<_>>().join(","),
                format!(
                    "{} fields, expected {} ({})",
                    rec.len(),
                    keys.len(),
                    if rec.len() < keys.len() {
                        "missing fields"
                    } else {
                        "extra fields"
                    }
                ),
            ));
        }
        let mut row = Vec::with_capacity(keys.len());
        for (k, field) in keys.iter().zip(rec.iter()) {
            let v = parse_cli_value(k, field)
                .and_then(|v| match v {
                    Value::Num(x) if !x.is_finite() => Err("must be finite".to_string()),
                    v => Ok(v),
                })
                .map_err(|m| err(file, &format!("{k} (line {line})"), field, m))?;
            row.push(v);
        }
        points.push(row);
    }
    if points.is_empty() {
        return Err(err(
            file,
            "(rows)",
            "",
            "the points file has a header but no rows",
        ));
    }
    Ok(PointsCsv { keys, points })
}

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
                .map_err(|m| err(file, &format!("{k} (instance {i})"), v, m))?;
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
        err(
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
            return Err(err(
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

/// The columns of results.csv.
pub fn results_header(keys: &[String]) -> Vec<String> {
    let mut h = vec!["id".to_string()];
    h.extend(keys.iter().cloned());
    h.extend(INDEX_NAMES.iter().map(|s| s.to_string()));
    h.push("status".into());
    h.push("stopped_at".into());
    h.push("min_clearance".into());
    h
}

/// One row of results.csv; a stopped (diverged or fallen) instance's
/// indices are empty, and so is an `ok` instance's `stopped_at`.
pub fn results_row(id: usize, point: &[Value], r: &InstanceResult) -> Vec<String> {
    let mut row = vec![id.to_string()];
    row.extend(point.iter().map(|v| v.to_string()));
    match &r.indices {
        Some(ix) => row.extend(ix.to_array().iter().map(|v| format!("{v}"))),
        None => row.extend(std::iter::repeat_n(String::new(), INDEX_NAMES.len())),
    }
    row.push(r.status.as_str().into());
    row.push(r.stopped_at.map(|t| format!("{t}")).unwrap_or_default());
    row.push(if r.min_clearance.is_finite() {
        format!("{}", r.min_clearance)
    } else {
        String::new()
    });
    row
}

/// Writes results.csv (header and every row, in sweep order).
pub fn write_results<W: std::io::Write>(
    w: W,
    keys: &[String],
    points: &[Vec<Value>],
    results: &[InstanceResult],
    ids: Option<&[usize]>,
) -> csv::Result<()> {
    let mut c = csv::Writer::from_writer(w);
    c.write_record(results_header(keys))?;
    for (n, (pt, r)) in points.iter().zip(results).enumerate() {
        let id = ids.map(|ids| ids[n]).unwrap_or(n);
        c.write_record(results_row(id, pt, r))?;
    }
    c.flush()?;
    Ok(())
}

/// The index (of `INDEX_NAMES`) called `name`, or a ConfigError.
pub fn index_position(name: &str, what: &str) -> Result<usize, ConfigError> {
    INDEX_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
        err(
            what,
            name,
            name,
            format!("unknown index (expected one of {})", INDEX_NAMES.join(", ")),
        )
    })
}

/// The non-dominated ok instances for two minimised indices, sorted by the
/// first. Returns instance positions.
pub fn pareto_front(results: &[InstanceResult], a: usize, b: usize) -> Vec<usize> {
    let mut pts: Vec<(usize, f64, f64)> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.indices.map(|ix| {
                let v = ix.to_array();
                (i, v[a], v[b])
            })
        })
        .filter(|(_, x, y)| x.is_finite() && y.is_finite())
        .collect();
    pts.sort_by(|p, q| p.1.total_cmp(&q.1).then(p.2.total_cmp(&q.2)));
    let mut front = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    for (i, x, y) in pts {
        let keep = match best {
            None => true,
            Some((bx, by)) => y < by || (y == by && x == bx),
        };
        if keep {
            front.push(i);
            best = Some((x, y));
        }
    }
    front
}

/// The tuning objective of `hexsweep tune`: J = eps_xH² + eps_yH², the
/// square of the summed RMS hip errors in x and in y (the paper's "mean
/// square error of the hip trajectory"). `None` for a diverged instance.
pub fn tune_objective(r: &InstanceResult) -> Option<f64> {
    r.indices
        .map(|ix| ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh)
        .filter(|j| j.is_finite())
}

/// A value as JSON (numbers as numbers, a profile as its name).
pub fn value_json(v: &Value) -> serde_json::Value {
    match v {
        Value::Num(x) => serde_json::Value::from(*x),
        Value::Profile(p) => serde_json::Value::from(p.as_str()),
    }
}

/// Every key of the config with its (base) value, in the order of docs/MODEL.md
/// §12.
pub fn resolved_config_json(cfg: &Config) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for k in crate::model::keys::KEYS.iter().map(|key| key.name) {
        if k == "sim.dt" && cfg.step.auto_dt {
            m.insert(k.to_string(), "auto".into());
        } else if let Some(v) = cfg.get(k) {
            m.insert(k.to_string(), value_json(&v));
        }
    }
    serde_json::Value::Object(m)
}

/// RFC 3339 UTC (`2026-12-13T06:00:00.123Z`) of a system time.
pub fn rfc3339(t: std::time::SystemTime) -> String {
    let d = t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs() as i64;
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // civil_from_days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = if month <= 2 { y + 1 } else { y };
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60,
        d.subsec_millis()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::indices::Indices;

    fn def(text: &str) -> Result<SweepDef, ConfigError> {
        let cfg = Config::from_toml_str(text, "t.toml")?;
        SweepDef::from_table(cfg.sweep.as_ref().unwrap(), "t.toml")
    }

    fn nums(points: &[Vec<Value>], axis: usize) -> Vec<f64> {
        points
            .iter()
            .map(|p| match p[axis] {
                Value::Num(x) => x,
                _ => panic!("not a number"),
            })
            .collect()
    }

    #[test]
    fn linspace_is_inclusive() {
        let v = linspace(0.0, 0.9, 91, Scale::Linear);
        assert_eq!(v.len(), 91);
        assert_eq!(v[0], 0.0);
        assert_eq!(v[90], 0.9);
        assert_eq!(v[30], 0.3);
        assert_eq!(v[1], 0.01);
        assert_eq!(linspace(2.0, 5.0, 1, Scale::Linear), vec![2.0]);
        assert_eq!(linspace(0.0, 1.0, 2, Scale::Linear), vec![0.0, 1.0]);
    }

    #[test]
    fn log_scale_is_geometric() {
        let v = linspace(10.0, 1000.0, 3, Scale::Log);
        assert_eq!(v, vec![10.0, 100.0, 1000.0]);
        let v = linspace(500.0, 8000.0, 5, Scale::Log);
        for w in v.windows(3) {
            assert!((w[1] / w[0] - w[2] / w[1]).abs() < 1e-9);
        }
        assert_eq!(v[4], 8000.0);
    }

    #[test]
    fn grid_order_is_row_major_first_axis_slowest() {
        let d = def(
            "[sweep.axes]\n\"control.kp\" = [1, 2]\n\"control.kd\" = { start = 10, stop = 30, steps = 3 }\n",
        )
        .unwrap();
        assert_eq!(d.keys(), vec!["control.kp", "control.kd"]);
        let p = d.points();
        assert_eq!(p.len(), 6);
        assert_eq!(nums(&p, 0), vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
        assert_eq!(nums(&p, 1), vec![10.0, 20.0, 30.0, 10.0, 20.0, 30.0]);
    }

    #[test]
    fn nested_axis_keys_name_the_same_key() {
        let d = def("[sweep.axes]\ncontrol.kp = [1, 2]\n").unwrap();
        assert_eq!(d.keys(), vec!["control.kp"]);
    }

    #[test]
    fn list_axes_hold_profiles_and_numbers() {
        let d = def(
            "[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n\"control.kf_low\" = [0.2, 0.4]\n",
        )
        .unwrap();
        let p = d.points();
        assert_eq!(p.len(), 4);
        assert_eq!(p[0][0], Value::Profile(Profile::Cycloid));
        assert_eq!(p[3][0], Value::Profile(Profile::Sinusoid));
        assert_eq!(nums(&p, 1), vec![0.2, 0.4, 0.2, 0.4]);
        assert!(!d.axes[0].is_numeric() && d.axes[1].is_numeric());
    }

    #[test]
    fn random_is_reproducible_and_in_range() {
        let text = "[sweep]\nmode = \"random\"\nsamples = 200\nseed = 7\n[sweep.axes]\n\"control.kp\" = { start = 500, stop = 8000, steps = 2, scale = \"log\" }\n\"control.kf_low\" = { start = 0.1, stop = 0.9, steps = 2 }\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n";
        let a = def(text).unwrap().points();
        let b = def(text).unwrap().points();
        assert_eq!(a, b);
        assert_eq!(a.len(), 200);
        let other = def(&text.replace("seed = 7", "seed = 8")).unwrap().points();
        assert_ne!(a, other);
        let kp = nums(&a, 0);
        assert!(kp.iter().all(|&v| (500.0..=8000.0).contains(&v)));
        // log-uniform: about half the samples below the geometric mean 2000
        let below = kp.iter().filter(|&&v| v < 2000.0).count();
        assert!((70..130).contains(&below), "{below}");
        let kf = nums(&a, 1);
        assert!(kf.iter().all(|&v| (0.1..=0.9).contains(&v)));
        let cyc = a
            .iter()
            .filter(|p| p[2] == Value::Profile(Profile::Cycloid))
            .count();
        assert!((70..130).contains(&cyc), "{cyc}");
    }

    #[test]
    fn lhs_puts_one_point_in_each_stratum() {
        let text = "[sweep]\nmode = \"lhs\"\nsamples = 10\nseed = 3\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 1.0, steps = 2 }\n\"control.kd\" = { start = 0.0, stop = 10.0, steps = 2 }\n";
        let p = def(text).unwrap().points();
        for (axis, width) in [(0, 0.1), (1, 1.0)] {
            let mut strata: Vec<usize> = nums(&p, axis)
                .iter()
                .map(|v| (v / width) as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(p, def(text).unwrap().points());
    }

    fn bad(text: &str, needles: &[&str]) {
        let e = def(text).unwrap_err().to_string();
        assert!(e.contains("t.toml"), "{e}");
        for n in needles {
            assert!(e.contains(n), "{e} lacks {n}");
        }
    }

    #[test]
    fn bad_sweeps_are_config_errors_naming_key_and_value() {
        bad(
            "[sweep.axes]\n\"control.kf_lwo\" = [0.1]\n",
            &["control.kf_lwo", "did you mean `control.kf_low`"],
        );
        bad(
            "[sweep.axes]\n\"sim.dt\" = [1e-4, 1e-5]\n",
            &["sim.dt", "global"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 0 }\n",
            &["control.kp", "steps", "0"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 2.5 }\n",
            &["steps", "2.5"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = { start = 1, stop = 2, steps = 3, scale = \"ln\" }\n",
            &["scale", "ln"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = { start = 0, stop = 2, steps = 3, scale = \"log\" }\n",
            &["control.kp", "log", "start > 0"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = []\n",
            &["control.kp", "at least one"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = [1, \"x\"]\n",
            &["control.kp", "x"],
        );
        bad(
            "[sweep.axes]\n\"gait.profile\" = [\"cycloid\", \"square\"]\n",
            &["gait.profile", "square"],
        );
        bad(
            "[sweep.axes]\n\"control.kp\" = { start = 1, steps = 3 }\n",
            &["stop", "missing"],
        );
        bad(
            "[sweep]\nmode = \"sobol\"\n[sweep.axes]\n\"control.kp\" = [1]\n",
            &["sweep.mode", "sobol"],
        );
        bad(
            "[sweep]\nmode = \"random\"\n[sweep.axes]\n\"control.kp\" = [1]\n",
            &["sweep.samples"],
        );
        bad("[sweep]\nmode = \"grid\"\n", &["sweep.axes"]);
        bad("[sweep]\nmodes = \"grid\"\n", &["sweep.modes"]);
    }

    #[test]
    fn expansion_validates_every_instance_by_id() {
        let text = "[sweep.axes]\n\"robot.m1\" = [1.0, -1.0]\n";
        let cfg = Config::from_toml_str(text, "t.toml").unwrap();
        let e = expand_config(&cfg, "t.toml").unwrap_err().to_string();
        assert!(
            e.contains("robot.m1 (instance 1)") && e.contains("-1"),
            "{e}"
        );
        let cfg = Config::from_toml_str(
            "[sweep.axes]\n\"control.kf_low\" = [0.2, 0.4]\n[sim]\ndt = 1e-4\n",
            "t.toml",
        )
        .unwrap();
        let (_, ex) = expand_config(&cfg, "t.toml").unwrap();
        assert_eq!(ex.batch.instances.len(), 2);
        assert_eq!(ex.batch.instances[1].kf_low, 0.4);
        assert_eq!(ex.batch.sim.dt, 1e-4);
        // every other key keeps its base value
        assert_eq!(ex.batch.instances[1].kp, 2000.0);
    }

    #[test]
    fn points_csv_parses_rows_in_order() {
        let p = parse_points_csv(
            "control.kp, gait.profile\n1000,cycloid\n2000, sinusoid\n",
            "p.csv",
        )
        .unwrap();
        assert_eq!(p.keys, vec!["control.kp", "gait.profile"]);
        assert_eq!(
            p.points,
            vec![
                vec![Value::Num(1000.0), Value::Profile(Profile::Cycloid)],
                vec![Value::Num(2000.0), Value::Profile(Profile::Sinusoid)]
            ]
        );
    }

    fn bad_csv(text: &str, needles: &[&str]) {
        let e = parse_points_csv(text, "p.csv").unwrap_err().to_string();
        assert!(e.contains("p.csv"), "{e}");
        for n in needles {
            assert!(e.contains(n), "{e} lacks {n}");
        }
    }

    #[test]
    fn bad_points_csv_are_config_errors() {
        bad_csv(
            "control.kpp\n1\n",
            &["control.kpp", "did you mean `control.kp`"],
        );
        bad_csv("sim.dt\n1e-4\n", &["sim.dt", "global"]);
        bad_csv(
            "control.kp\nabc\n",
            &["control.kp (line 2)", "abc", "number"],
        );
        bad_csv("control.kp,control.kd\n1\n", &["line 2", "missing"]);
        bad_csv("control.kp\n1,2\n", &["line 2", "extra"]);
        bad_csv("control.kp\n", &["no rows"]);
        bad_csv("", &["empty"]);
        bad_csv(
            "gait.profile\nsquare\n",
            &["gait.profile (line 2)", "square"],
        );
        bad_csv("control.kp,control.kp\n1,2\n", &["duplicate"]);
        bad_csv("control.kp\ninf\n", &["finite"]);
    }

    #[test]
    fn pareto_front_keeps_non_dominated_ok_instances() {
        let r = |a: f64, b: f64| {
            let mut v = [1.0; 8];
            v[0] = a;
            v[4] = b;
            InstanceResult::ok(Indices::from_array(v), 0.3)
        };
        let results = vec![
            r(1.0, 5.0),
            r(2.0, 2.0),
            r(3.0, 3.0), // dominated by (2, 2)
            InstanceResult::diverged(0.1, 0.2),
            r(4.0, 1.0),
            r(2.0, 2.0), // equal to a front point: kept
        ];
        assert_eq!(pareto_front(&results, 4, 0), vec![4, 1, 5, 0]);
        assert_eq!(pareto_front(&results, 0, 4), vec![0, 1, 5, 4]);
    }

    #[test]
    fn results_rows_leave_diverged_indices_empty() {
        let row = results_row(3, &[Value::Num(0.5)], &InstanceResult::diverged(0.2, 0.1));
        assert_eq!(row[0], "3");
        assert_eq!(row[1], "0.5");
        assert!(row[2..10].iter().all(|s| s.is_empty()));
        assert_eq!(row[10], "diverged");
        assert_eq!(row[11], "0.2");
        assert_eq!(row[12], "0.1");
        assert_eq!(results_header(&["control.kp".into()]).len(), 13);
    }

    #[test]
    fn rfc3339_formats_utc() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_797_148_800_123);
        assert_eq!(rfc3339(t), "2026-12-13T08:00:00.123Z");
        assert_eq!(rfc3339(std::time::UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
    }
}
