//! Axis ranges and tick positions and labels (linear and log).

use plotters::prelude::*;

/// A log axis over `r` with its ticks at 1-2-5 of every decade.
pub(super) fn log_axis(
    r: std::ops::Range<f64>,
) -> plotters::coord::combinators::WithKeyPoints<plotters::coord::combinators::LogCoord<f64>> {
    use plotters::coord::combinators::BindKeyPoints;
    let ticks = log_ticks_125(r.start, r.end);
    r.log_scale().with_key_points(ticks)
}

/// The 1-2-5 values of every decade within [lo, hi] (lo > 0): the tick
/// positions of a log axis.
pub(crate) fn log_ticks_125(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mut v = Vec::new();
    for d in d0..=d1 {
        for m in [1.0, 2.0, 5.0] {
            // 10^d·m from a decimal literal, so that labels are exact
            let x: f64 = format!("{m}e{d}").parse().unwrap_or(f64::NAN);
            if x >= lo * (1.0 - 1e-12) && x <= hi * (1.0 + 1e-12) {
                v.push(x);
            }
        }
    }
    v
}

/// The largest magnitude an axis may reach: plotters' tick search
/// overflows (and never ends) on ranges near f64::MAX.
pub(crate) const AXIS_LIMIT: f64 = 1e100;

/// Whether `r` can be an axis: finite, ordered, within `AXIS_LIMIT`, and
/// wide enough for f64 to place ticks in; else why not (the figure is then
/// not drawn, and the plot-failure rule names it).
pub(crate) fn drawable(r: &std::ops::Range<f64>, axis: &str) -> Result<(), String> {
    let (lo, hi) = (r.start, r.end);
    let ok = lo.is_finite()
        && hi.is_finite()
        && lo < hi
        && lo.abs() <= AXIS_LIMIT
        && hi.abs() <= AXIS_LIMIT
        && (hi - lo) > f64::EPSILON * lo.abs().max(hi.abs()) * 16.0
        && (hi - lo) > 1e-200;
    match ok {
        true => Ok(()),
        false => Err(format!(
            "the {axis} axis would span [{lo:e}, {hi:e}]: absurd or not finite values (beyond {AXIS_LIMIT:e}, or a span f64 cannot divide into ticks), not drawn"
        )),
    }
}

pub(super) fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return if log { (0.1, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = (lo.max(f64::MIN_POSITIVE), hi.max(f64::MIN_POSITIVE));
        if hi <= lo {
            return (lo / 2.0, lo * 2.0);
        }
        let r = (hi / lo).powf(0.04);
        (lo / r, hi * r)
    } else {
        if hi <= lo {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            return (lo - d, hi + d);
        }
        let d = (hi - lo) * 0.05;
        (lo - d, hi + d)
    }
}

pub(super) fn extent(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() && (!log || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// Whether values (all positive) span more than `ratio`: a log axis then
/// shows both the collapse region and the fine structure.
pub(crate) fn wants_log(values: impl Iterator<Item = f64>, ratio: f64) -> bool {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        if v <= 0.0 {
            return false;
        }
        lo = lo.min(v);
        hi = hi.max(v);
    }
    lo.is_finite() && hi / lo > ratio
}

/// Tick label of a log axis: only 1, 2, 3 and 5 times a power of ten are
/// labelled (the others would crowd).
pub(crate) fn log_tick(v: f64) -> String {
    if v.is_nan() || v <= 0.0 {
        return String::new();
    }
    let m = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 3.0, 5.0, 10.0]
        .iter()
        .any(|c| (m - c).abs() < 1e-6 * c)
    {
        tick(v)
    } else {
        String::new()
    }
}

/// Tick label: compact, no trailing noise.
pub(crate) fn tick(v: f64) -> String {
    // rounding residue of a tick at zero (e.g. -2.2e-16)
    if v.abs() < 1e-12 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}
