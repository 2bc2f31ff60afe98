//! The plot plan of a job: what each axis looks like to the plots, and what
//! to draw (line figures, heat maps, a scatter), with `--map`/`--fix`
//! checked against the axes (did-you-mean keys, nearest grid values).

use crate::error::{Arg, ConfigError};
use crate::model::config::parse_cli_value;
use crate::model::params::Value;
use crate::sweep::def::SweepDef;
use crate::sweep::expand::PLOT_ROWS;

/// A value as a hashable key, equal where `==` is (0.0 and -0.0 are one).
pub(crate) fn value_key(v: &Value) -> (u8, u64) {
    match v {
        Value::Num(x) => (0u8, if *x == 0.0 { 0 } else { x.to_bits() }),
        Value::Profile(p) => (1u8, *p as u64),
    }
}

/// The distinct values of `values`, in first-seen order, in linear time.
pub(crate) fn distinct_values<'a>(values: impl IntoIterator<Item = &'a Value>) -> Vec<Value> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for v in values {
        if seen.insert(value_key(v)) {
            out.push(v.clone());
        }
    }
    out
}

/// What one axis of a job looks like to the plots.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisInfo {
    /// The swept config key, such as `control.kf_low`.
    pub key: String,
    /// Distinct values in order (grid values, or first-seen order).
    pub values: Vec<Value>,
    /// Whether the axis is a log-spaced range (the plots use a log scale).
    pub log: bool,
    /// Whether the values are numbers (false for `gait.profile`).
    pub numeric: bool,
}

/// How the results are drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum PlotPlan {
    /// One line figure per index against axis `x`, one curve per value of
    /// `series` (if any); the other axes fixed.
    Lines {
        /// The axis along the figures' x (a position in the job's axes).
        x: usize,
        /// The axis whose values are the curves, if any.
        series: Option<usize>,
        /// The other axes, each at the value it is fixed at (`--fix`, or its first).
        fixed: Vec<(usize, Value)>,
        /// Points are scattered samples (markers, sorted by x).
        scattered: bool,
    },
    /// One heat map per index over axes `x` and `y`; the others fixed.
    Heat {
        /// The axis along the maps' x (a position in the job's axes).
        x: usize,
        /// The axis along the maps' y.
        y: usize,
        /// The other axes, each at the value it is fixed at (`--fix`, or its first).
        fixed: Vec<(usize, Value)>,
    },
    /// Scattered samples (random, lhs, points) over axes `x` and `y`,
    /// coloured by each index.
    Samples {
        /// The axis along the scatter's x (a position in the job's axes).
        x: usize,
        /// The axis along the scatter's y.
        y: usize,
    },
    /// Nothing to draw (with the reason).
    None(String),
}

/// Axis descriptions of a parsed sweep.
pub(crate) fn axis_infos(def: &SweepDef) -> Vec<AxisInfo> {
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

pub(crate) fn parse_fixes(
    fix: &[String],
    axes: &[AxisInfo],
) -> Result<Vec<(usize, Value)>, ConfigError> {
    let mut out = Vec::new();
    for f in fix {
        let (k, raw) = f
            .split_once('=')
            .ok_or_else(|| ConfigError::key(Arg::Fix, f, "", "expected KEY=VALUE"))?;
        let (k, raw) = (k.trim(), raw.trim());
        let a = axes
            .iter()
            .position(|x| x.key == k)
            .ok_or_else(|| ConfigError::key(Arg::Fix, k, raw, not_an_axis(k, axes)))?;
        let v = parse_cli_value(k, raw).map_err(|m| ConfigError::key(Arg::Fix, k, raw, m))?;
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
                return ConfigError::key(Arg::Fix, k, raw, nearest_values(&axes[a], x));
            }
            ConfigError::key(
                Arg::Fix,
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
pub(crate) fn plan_plots(
    axes: &[AxisInfo],
    grid: bool,
    map: Option<&str>,
    fixes: &[(usize, Value)],
) -> Result<PlotPlan, ConfigError> {
    let chosen: Vec<usize> = match map {
        Some(m) => mapped_axes(axes, m)?,
        None => match varying_axes(axes) {
            Some(chosen) => chosen,
            None => return Ok(PlotPlan::None("no numeric axis varies".into())),
        },
    };
    Ok(if grid {
        grid_plan(axes, fixes, &chosen)
    } else {
        scattered_plan(axes, &chosen)
    })
}

/// The axes `--map KEY[,KEY]` names: one or two, each once, at least one
/// of them numeric.
fn mapped_axes(axes: &[AxisInfo], m: &str) -> Result<Vec<usize>, ConfigError> {
    let keys: Vec<&str> = m.split(',').map(str::trim).collect();
    if keys.is_empty() || keys.len() > 2 {
        return Err(ConfigError::key(
            Arg::Map,
            Arg::Map,
            m,
            "expected KEY or KEY,KEY",
        ));
    }
    let mut idx = Vec::new();
    for k in keys {
        let a = axes
            .iter()
            .position(|x| x.key == k)
            .ok_or_else(|| ConfigError::key(Arg::Map, k, m, not_an_axis(k, axes)))?;
        if idx.contains(&a) {
            return Err(ConfigError::key(Arg::Map, k, m, "named twice"));
        }
        idx.push(a);
    }
    if idx.iter().all(|&a| !axes[a].numeric) {
        return Err(ConfigError::key(
            Arg::Map,
            Arg::Map,
            m,
            "needs at least one numeric axis",
        ));
    }
    Ok(idx)
}

/// The axes drawn without `--map`: the varying numeric axis with the first
/// varying list of profiles, or the first two varying numeric axes; `None`
/// when no numeric axis varies.
fn varying_axes(axes: &[AxisInfo]) -> Option<Vec<usize>> {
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
        (0, _) => None,
        (1, _) => {
            let mut v = vec![num[0]];
            v.extend(cat.first());
            Some(v)
        }
        _ => Some(vec![num[0], num[1]]),
    }
}

/// The plan of scattered samples (random, lhs, points): two numeric axes
/// give a scatter, else lines against the numeric one; no other axis can be
/// held fixed.
fn scattered_plan(axes: &[AxisInfo], chosen: &[usize]) -> PlotPlan {
    let x = chosen
        .iter()
        .copied()
        .find(|&a| axes[a].numeric)
        .unwrap_or(chosen[0]);
    let series = chosen.iter().copied().find(|&a| a != x && !axes[a].numeric);
    if chosen.len() == 2 && series.is_none() {
        return PlotPlan::Samples {
            x: chosen[0],
            y: chosen[1],
        };
    }
    PlotPlan::Lines {
        x,
        series,
        fixed: Vec::new(),
        scattered: true,
    }
}

/// The plan of a grid: lines against one axis (a list of profiles as the
/// series), or a heat map over two numeric axes; the other axes fixed.
fn grid_plan(axes: &[AxisInfo], fixes: &[(usize, Value)], chosen: &[usize]) -> PlotPlan {
    let fixed_except = |used: &[usize]| fixed_axes(axes, fixes, used);
    match chosen {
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
    }
}

/// The axes not `used`, each at its `--fix` value, else at its first.
fn fixed_axes(axes: &[AxisInfo], fixes: &[(usize, Value)], used: &[usize]) -> Vec<(usize, Value)> {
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
}

/// Every `stride`-th value (the first and then on), for a figure of `len`
/// values that draws at most `cap` of them.
pub(crate) fn stride_for(len: usize, cap: usize) -> usize {
    len.div_ceil(cap.max(1)).max(1)
}

/// Whether instance `id` is in a thinned figure's sample of about one in
/// `stride`: a fixed pseudo-random choice by id (every `stride`-th id would
/// alias with a grid's innermost axes: a whole category could vanish).
pub(crate) fn in_sample(id: usize, stride: usize) -> bool {
    stride <= 1
        || crate::sweep::points::SplitMix64::new(id as u64)
            .next_u64()
            .is_multiple_of(stride as u64)
}

/// A heat map's strides on axes of `lx` and `ly` values: about the same
/// thinning on both, at most `PLOT_ROWS` cells.
pub(crate) fn heat_strides(lx: usize, ly: usize) -> (usize, usize) {
    let side = (PLOT_ROWS as f64).sqrt() as usize;
    if lx.saturating_mul(ly) <= PLOT_ROWS {
        (1, 1)
    } else if lx <= side {
        (1, stride_for(ly, PLOT_ROWS / lx))
    } else if ly <= side {
        (stride_for(lx, PLOT_ROWS / ly), 1)
    } else {
        (stride_for(lx, side), stride_for(ly, side))
    }
}

/// About how many rows the plots hold of a sweep of `n` points over
/// `axes`, at most (for the memory estimate): those drawn, the failures a
/// thinned line figure or scatter keeps besides, and the Pareto figure's
/// background.
pub(crate) fn held_rows(n: usize, axes: &[AxisInfo], plan: &PlotPlan, pareto: bool) -> usize {
    let drawn = drawn_rows(n, axes, plan);
    let failures = match plan {
        PlotPlan::Lines { .. } | PlotPlan::Samples { .. } => (n - drawn).min(PLOT_ROWS),
        _ => 0,
    };
    let background = if pareto { n.min(PLOT_ROWS) } else { 0 };
    drawn + failures + background
}

/// About how many rows the plots draw of a sweep of `n` points over `axes`.
pub(crate) fn drawn_rows(n: usize, axes: &[AxisInfo], plan: &PlotPlan) -> usize {
    let len = |a: usize| axes[a].values.len().max(1);
    let rows = match plan {
        PlotPlan::None(_) => 0,
        PlotPlan::Samples { .. }
        | PlotPlan::Lines {
            scattered: true, ..
        } => n,
        PlotPlan::Lines { x, series, .. } => len(*x).saturating_mul(series.map_or(1, len)),
        PlotPlan::Heat { x, y, .. } => {
            let (sx, sy) = heat_strides(len(*x), len(*y));
            len(*x).div_ceil(sx) * len(*y).div_ceil(sy)
        }
    };
    rows.min(PLOT_ROWS).min(n)
}

/// 2 -> "2nd".
pub(crate) fn ordinal(k: usize) -> String {
    let suffix = match (k % 10, k % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{k}{suffix}")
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
}
