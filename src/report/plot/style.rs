//! The font, the colours (palette, viridis, the colour scale and bar) and
//! the titles every figure shares.

use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ticks::{log_axis, log_tick, tick};

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static INIT: Once = Once::new();

/// The font family every figure uses.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the shipped font (idempotent).
pub(crate) fn init_font() {
    INIT.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font(FAMILY, style, FONT)
                .unwrap_or_else(|_| panic!("the shipped DejaVuSans.ttf is not a valid font"));
        }
    });
}

/// The colour of diverged instances (light grey).
pub(crate) const DIVERGED: RGBColor = RGBColor(190, 190, 190);
/// The colour of fallen instances (dark grey), distinct from `DIVERGED`.
pub const FALLEN: RGBColor = RGBColor(95, 95, 95);

/// The mark of rows whose accuracy is not within `sim.rtol` (an open
/// ring on a line or a scatter, a crossed cell on a heat map).
pub(crate) const FLAGGED: RGBColor = RGBColor(200, 0, 0);

/// The legend and title words of those rows.
pub(crate) fn flagged_note(n: usize) -> String {
    format!("red ×/ring: not within rtol ({n})")
}

/// "diverged (3), fallen (12)" for the non-zero counts, with the colours'
/// names when `colours` (for titles, where no legend box is drawn).
pub(crate) fn stopped_note(diverged: usize, fallen: usize, colours: bool) -> String {
    let mut parts = Vec::new();
    if fallen > 0 {
        parts.push(if colours {
            format!("dark grey: fallen ({fallen})")
        } else {
            format!("fallen ({fallen})")
        });
    }
    if diverged > 0 {
        parts.push(if colours {
            format!("light grey: diverged ({diverged})")
        } else {
            format!("diverged ({diverged})")
        });
    }
    parts.join(", ")
}

/// Line colours (colour-blind-safe Okabe–Ito, then a few more).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// Viridis at fraction `f` in [0, 1].
pub(crate) fn viridis(f: f64) -> RGBColor {
    const C: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = f * (C.len() - 1) as f64;
    let i = (x.floor() as usize).min(C.len() - 2);
    let t = x - i as f64;
    let (a, b) = (C[i], C[i + 1]);
    let m = |p: f64, q: f64| (p + (q - p) * t).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

pub(super) fn title_area<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    subtitle: Option<&str>,
) -> Result<DrawingArea<DB, Shift>, String> {
    let (w, _) = root.dim_in_pixel();
    // wrap long titles on two lines
    let size = if title.chars().count() > 70 { 20 } else { 24 };
    let lines = wrap(title, (w as usize * 2) / (size as usize + 1));
    let mut y = 8;
    for l in &lines {
        root.draw(&Text::new(
            l.clone(),
            (w as i32 / 2, y),
            (FAMILY, size)
                .into_font()
                .color(&BLACK)
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                )),
        ))
        .map_err(|e| e.to_string())?;
        y += size + 6;
    }
    if let Some(s) = subtitle {
        // wrapped to the frame (about 0.55 em per character)
        for l in wrap(s, (w as usize * 2) / 17) {
            root.draw(&Text::new(
                l,
                (w as i32 / 2, y),
                (FAMILY, 16).into_font().color(&RGBColor(70, 70, 70)).pos(
                    plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Top,
                    ),
                ),
            ))
            .map_err(|e| e.to_string())?;
            y += 20;
        }
        y += 2;
    }
    Ok(root.split_vertically(y + 4).1)
}

pub(super) fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ') {
        if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > width.max(20) {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// How values map to colours: the decision of every heat map and colour
/// scatter, made by [`ColourScale::choose`] and named on the colour bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum ColourScale {
    /// `lo..hi` is the whole range of the values.
    Linear { lo: f64, hi: f64 },
    /// `lo..hi` are the 2nd and 98th percentiles: a few outliers would
    /// squeeze every other value into one colour. Values beyond take the
    /// end colours (the colour bar gets triangles at its ends).
    Clipped { lo: f64, hi: f64 },
    /// log10 over the whole range (all values positive, their central
    /// 96 % spanning more than a decade).
    Log { lo: f64, hi: f64 },
}

/// The percentiles a clipped scale spans.
pub(crate) const CLIP_PERCENTILES: (f64, f64) = (0.02, 0.98);

impl ColourScale {
    /// The scale for `values` (non-finite ones are ignored): log when all
    /// are positive and the 2nd–98th percentiles span more than a decade
    /// (so that two outliers do not make a log scale of a linear field);
    /// else clipped to those percentiles when the values beyond them would
    /// stretch the range by more than a quarter; else linear.
    pub(crate) fn choose(values: &[f64]) -> ColourScale {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return ColourScale::Linear { lo: 0.0, hi: 1.0 };
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let (lo, hi) = (v[0], v[v.len() - 1]);
        if hi <= lo {
            return ColourScale::Linear {
                lo: lo - 0.5,
                hi: hi + 0.5,
            };
        }
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
        let (qlo, qhi) = (q(CLIP_PERCENTILES.0), q(CLIP_PERCENTILES.1));
        if lo > 0.0 && qhi / qlo > 10.0 {
            return ColourScale::Log { lo, hi };
        }
        if qhi > qlo && (hi - lo) / (qhi - qlo) > 1.25 {
            ColourScale::Clipped { lo: qlo, hi: qhi }
        } else {
            ColourScale::Linear { lo, hi }
        }
    }

    /// The ends of the colour bar's values.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            ColourScale::Linear { lo, hi }
            | ColourScale::Clipped { lo, hi }
            | ColourScale::Log { lo, hi } => (lo, hi),
        }
    }

    /// Where `v` falls on the colour bar, in [0, 1] (clamped).
    pub fn fraction(&self, v: f64) -> f64 {
        let f = match *self {
            ColourScale::Linear { lo, hi } | ColourScale::Clipped { lo, hi } => {
                (v - lo) / (hi - lo)
            }
            ColourScale::Log { lo, hi } => {
                if v > 0.0 {
                    (v / lo).log10() / (hi / lo).log10()
                } else {
                    0.0
                }
            }
        };
        if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The colour of `v`.
    pub(crate) fn colour(&self, v: f64) -> RGBColor {
        viridis(self.fraction(v))
    }

    /// What the colour bar's label gets appended: the scale, when not
    /// linear.
    pub(crate) fn label_suffix(&self) -> String {
        match self {
            ColourScale::Linear { .. } => String::new(),
            ColourScale::Clipped { .. } => format!(
                " — clipped to {}–{} %",
                (CLIP_PERCENTILES.0 * 100.0).round(),
                (CLIP_PERCENTILES.1 * 100.0).round()
            ),
            ColourScale::Log { .. } => " — log scale".into(),
        }
    }

    /// The colour bar's label: `label`, the scale and, when clipped, how
    /// many values lie beyond each end.
    pub(crate) fn bar_label(&self, label: &str, values: &[f64]) -> String {
        let mut s = format!("{label}{}", self.label_suffix());
        if let ColourScale::Clipped { lo, hi } = *self {
            let above = values.iter().filter(|v| **v > hi).count();
            let below = values.iter().filter(|v| **v < lo).count();
            let mut parts = Vec::new();
            if above > 0 {
                parts.push(format!("{above} ≥ {}", tick(sig3(hi))));
            }
            if below > 0 {
                parts.push(format!("{below} ≤ {}", tick(sig3(lo))));
            }
            if !parts.is_empty() {
                s.push_str(&format!(" ({})", parts.join(", ")));
            }
        }
        s
    }
}

/// `v` rounded to 3 significant digits (for labels).
fn sig3(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let m = 10f64.powi(2 - v.abs().log10().floor() as i32);
    (v * m).round() / m
}

/// The colour bar of `scale`: a log axis with 1-2-5 ticks for a log
/// scale, triangles in the end colours at both ends for a clipped one.
pub(super) fn colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    scale: &ColourScale,
    label: &str,
) -> Result<(), String> {
    let (z0, z1) = scale.range();
    let log = matches!(scale, ColourScale::Log { .. });
    // a clipped bar's triangles take 6 % of its height at either end
    let ext = match scale {
        ColourScale::Clipped { .. } => (z1 - z0) * 0.06,
        _ => 0.0,
    };
    let in_range = move |v: f64| v >= z0 - (z1 - z0) * 1e-9 && v <= z1 + (z1 - z0) * 1e-9;
    let steps = 200;
    // the value at fraction f of the bar
    let at = |f: f64| {
        if log {
            z0 * (z1 / z0).powf(f)
        } else {
            z0 + (z1 - z0) * f
        }
    };
    with_coords!(false, log, 0.0..1.0, (z0 - ext)..(z1 + ext), |xr, yr| {
        let mut cb = ChartBuilder::on(bar)
            .margin_top(15)
            .margin_bottom(75)
            .margin_right(10)
            .y_label_area_size(90)
            .build_cartesian_2d(xr, yr)
            .map_err(|e| e.to_string())?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(label)
            .axis_desc_style((FAMILY, 18))
            .label_style((FAMILY, 15))
            .y_label_formatter(&|v| {
                if log {
                    log_tick(*v)
                } else if in_range(*v) {
                    tick(*v)
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|e| e.to_string())?;
        cb.draw_series((0..steps).map(|i| {
            let a = at(i as f64 / steps as f64);
            let b = at((i + 1) as f64 / steps as f64);
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
        if ext > 0.0 {
            cb.draw_series([
                Polygon::new(
                    vec![(0.0, z1), (1.0, z1), (0.5, z1 + ext)],
                    viridis(1.0).filled(),
                ),
                Polygon::new(
                    vec![(0.0, z0), (1.0, z0), (0.5, z0 - ext)],
                    viridis(0.0).filled(),
                ),
            ])
            .map_err(|e| e.to_string())?;
        }
    });
    Ok(())
}
