//! One axis of the `[sweep]` table: its values (a list, each value once,
//! or a range `{ start, stop, steps [, scale] }`, no `steps` in the random
//! and lhs modes), parsed and checked, and the linspace of a range.

use crate::error::ConfigError;
use crate::model::keys::{key_kind, unknown_key_message, KeyKind};
use crate::model::params::{Profile, Value};

use serde::Serialize;

/// The largest number of instances one sweep may expand into.
pub const MAX_INSTANCES: usize = 50_000_000;

/// Spacing of a range axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Scale {
    Linear,
    Log,
}

/// The values of one axis.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum AxisValues {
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
pub(crate) struct Axis {
    pub key: String,
    pub values: AxisValues,
}

impl Axis {
    /// The axis' grid values, in order.
    pub(crate) fn grid_values(&self) -> Vec<Value> {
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
    pub(crate) fn is_log(&self) -> bool {
        matches!(
            self.values,
            AxisValues::Range {
                scale: Scale::Log,
                ..
            }
        )
    }
    /// Whether its values are numbers (a range, or a list of numbers).
    pub(crate) fn is_numeric(&self) -> bool {
        key_kind(&self.key) != Some(KeyKind::Profile)
    }
    /// The number of grid values.
    pub fn len(&self) -> usize {
        match &self.values {
            AxisValues::List(v) => v.len(),
            AxisValues::Range { steps, .. } => *steps,
        }
    }
}

/// Inclusive linspace (geometric with `Scale::Log`). The ends are exact, and
/// interior values are rounded to 12 significant digits so that, e.g.,
/// 0.1·3 prints as 0.3. A grid whose values would collide after that
/// rounding is refused when the `[sweep]` table is read (`first_collision`).
pub(crate) fn linspace(start: f64, stop: f64, steps: usize, scale: Scale) -> Vec<f64> {
    (0..steps)
        .map(|i| linspace_value(start, stop, steps, scale, i))
        .collect()
}

/// Value `i` of `linspace(start, stop, steps, scale)`.
pub(crate) fn linspace_value(start: f64, stop: f64, steps: usize, scale: Scale, i: usize) -> f64 {
    if i == 0 || steps == 1 {
        return start;
    }
    if i == steps - 1 {
        return stop;
    }
    let f = i as f64 / (steps - 1) as f64;
    let v = match scale {
        Scale::Linear => start + (stop - start) * f,
        Scale::Log => (start.ln() + (stop.ln() - start.ln()) * f).exp(),
    };
    round12(v)
}

/// The first two neighbouring values of a grid range that are equal (after
/// the rounding to 12 significant digits), computed one at a time:
/// `(i, value)` for values `i` and `i + 1`.
pub(crate) fn first_collision(
    start: f64,
    stop: f64,
    steps: usize,
    scale: Scale,
) -> Option<(usize, f64)> {
    if steps < 2 {
        return None;
    }
    // neighbours further apart than the rounding can move them never
    // collide: only a range that fine is scanned
    let n = (steps - 1) as f64;
    let apart = match scale {
        Scale::Linear => {
            (stop - start).abs() / n / start.abs().max(stop.abs()).max(f64::MIN_POSITIVE)
        }
        Scale::Log => ((stop.ln() - start.ln()).abs() / n).exp_m1(),
    };
    if apart > 1e-10 {
        return None;
    }
    let mut prev = linspace_value(start, stop, steps, scale, 0);
    for i in 1..steps {
        let v = linspace_value(start, stop, steps, scale, i);
        if v == prev {
            return Some((i - 1, v));
        }
        prev = v;
    }
    None
}

fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// A TOML number (an integer or a float) as f64.
pub(super) fn toml_num(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The axis being parsed, for its errors: the file and the axis' name
/// (`sweep.axes."control.kp"`).
struct AxisAt<'a> {
    file: &'a str,
    name: String,
}

impl AxisAt<'_> {
    /// An error about the axis' value.
    fn err(&self, value: impl std::fmt::Display, message: impl Into<String>) -> ConfigError {
        ConfigError::key(self.file, &self.name, value, message.into() as String)
    }

    /// An error about one field of its range (`….steps`).
    fn field_err(
        &self,
        field: &str,
        value: impl std::fmt::Display,
        message: impl Into<String>,
    ) -> ConfigError {
        ConfigError::key(
            self.file,
            format!("{}.{field}", self.name),
            value,
            message.into() as String,
        )
    }
}

/// `sampled`: a random or lhs sweep, whose ranges need no `steps`.
pub(super) fn parse_axis(
    key: &str,
    raw: &toml::Value,
    file: &str,
    sampled: bool,
) -> Result<Axis, ConfigError> {
    let at = AxisAt {
        file,
        name: format!("sweep.axes.\"{key}\""),
    };
    let kind = match key_kind(key) {
        None => return Err(at.err(raw, unknown_key_message(key))),
        Some(KeyKind::Global) => {
            return Err(at.err(
                raw,
                "a global key (sim.*) is shared by every instance and cannot be a sweep axis",
            ))
        }
        Some(k) => k,
    };
    let values = match raw {
        toml::Value::Array(items) => AxisValues::List(parse_list(&at, kind, items, raw)?),
        toml::Value::Table(_) if kind == KeyKind::Profile => {
            return Err(at.err(
                raw,
                "gait.profile takes a list, e.g. [\"cycloid\", \"sinusoid\"]",
            ))
        }
        toml::Value::Table(t) => parse_range(&at, t, raw, sampled)?,
        other => match parse_single(kind, other) {
            Some(v) => AxisValues::List(vec![v]),
            None => {
                return Err(at.err(
                    other,
                    "expected a list [..] or a range { start, stop, steps [, scale] }",
                ))
            }
        },
    };
    Ok(Axis {
        key: key.to_string(),
        values,
    })
}

/// The values of an axis list: at least one, each of the key's kind.
fn parse_list(
    at: &AxisAt,
    kind: KeyKind,
    items: &[toml::Value],
    raw: &toml::Value,
) -> Result<Vec<Value>, ConfigError> {
    if items.is_empty() {
        return Err(at.err(raw, "an axis list needs at least one value"));
    }
    let values = items
        .iter()
        .map(|item| {
            parse_single(kind, item).ok_or_else(|| {
                at.err(
                    item,
                    if kind == KeyKind::Profile {
                        "expected \"cycloid\" or \"sinusoid\""
                    } else {
                        "expected a finite number"
                    },
                )
            })
        })
        .collect::<Result<Vec<Value>, ConfigError>>()?;
    // one value twice would be one point run twice (as colliding range values)
    for (j, v) in values.iter().enumerate() {
        if let Some(i) = values[..j].iter().position(|u| same_value(u, v)) {
            return Err(at.err(
                raw,
                format!(
                    "values {i} and {j} of the list are both {}: each value once",
                    &items[j]
                ),
            ));
        }
    }
    Ok(values)
}

/// Whether two axis values are one point (0.0 and -0.0 included).
fn same_value(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Num(x), Value::Num(y)) => x == y,
        (Value::Profile(p), Value::Profile(q)) => p == q,
        _ => false,
    }
}

/// A range `{ start, stop, steps [, scale] }` of a numeric axis.
fn parse_range(
    at: &AxisAt,
    t: &toml::Table,
    raw: &toml::Value,
    sampled: bool,
) -> Result<AxisValues, ConfigError> {
    for k in t.keys() {
        if !["start", "stop", "steps", "scale"].contains(&k.as_str()) {
            return Err(at.field_err(
                k,
                &t[k],
                "unknown range key (expected start, stop, steps, scale)",
            ));
        }
    }
    let start = range_number(at, t, "start")?;
    let stop = range_number(at, t, "stop")?;
    let steps = range_steps(at, t, sampled)?;
    let scale = match t.get("scale") {
        None => Scale::Linear,
        Some(toml::Value::String(s)) if s == "linear" || s == "lin" => Scale::Linear,
        Some(toml::Value::String(s)) if s == "log" => Scale::Log,
        Some(v) => return Err(at.field_err("scale", v, "expected \"linear\" or \"log\"")),
    };
    if scale == Scale::Log && (start <= 0.0 || stop <= 0.0) {
        return Err(at.err(raw, "a log-scaled axis needs start > 0 and stop > 0"));
    }
    // two ids at one value would be one point run twice
    if let Some((i, v)) = first_collision(start, stop, steps, scale).filter(|_| !sampled) {
        return Err(at.err(
            raw,
            format!(
                "values {i} and {} of the grid are both {v} (grid values are rounded to 12 significant digits): use fewer steps or a wider range",
                i + 1
            ),
        ));
    }
    Ok(AxisValues::Range {
        start,
        stop,
        steps,
        scale,
    })
}

/// The range's `start` or `stop`: a finite number.
fn range_number(at: &AxisAt, t: &toml::Table, field: &str) -> Result<f64, ConfigError> {
    match t.get(field) {
        None => Err(at.field_err(field, "(missing)", "a range needs start, stop and steps")),
        Some(v) => toml_num(v)
            .filter(|x| x.is_finite())
            .ok_or_else(|| at.field_err(field, v, "expected a finite number")),
    }
}

/// The range's `steps`: an integer in [1, MAX_INSTANCES]; a sampled axis
/// without steps is drawn from its range, and two grid values (its ends)
/// describe it to the plots.
fn range_steps(at: &AxisAt, t: &toml::Table, sampled: bool) -> Result<usize, ConfigError> {
    match t.get("steps") {
        None if sampled => Ok(2),
        // a sampled range has no steps: refused, as a grid refuses samples
        Some(v) if sampled => Err(at.field_err(
            "steps",
            v,
            "the random and lhs modes sample a range over [start, stop] and take no steps: remove it (or use mode = \"grid\")",
        )),
        None => Err(at.field_err(
            "steps",
            "(missing)",
            "a range needs start, stop and steps (steps may be left out in random and lhs modes)",
        )),
        Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_INSTANCES as u64 => {
            Ok(*n as usize)
        }
        Some(v) => Err(at.field_err(
            "steps",
            v,
            format!("steps must be an integer in [1, {MAX_INSTANCES}]"),
        )),
    }
}

fn parse_single(kind: KeyKind, v: &toml::Value) -> Option<Value> {
    match (kind, v) {
        (KeyKind::Profile, toml::Value::String(s)) => Profile::parse(s).map(Value::Profile),
        (KeyKind::Number, x) => toml_num(x).filter(|v| v.is_finite()).map(Value::Num),
        _ => None,
    }
}
