//! The font, the colours (palette, viridis, the colour bar's range) and
//! the titles every figure shares.

use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ticks::tick;

static FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
static INIT: Once = Once::new();

/// The font family every figure uses.
pub const FAMILY: &str = "sans-serif";

/// Registers the shipped font (idempotent).
pub fn init_font() {
    INIT.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font(FAMILY, style, FONT)
                .unwrap_or_else(|_| panic!("the shipped DejaVuSans.ttf is not a valid font"));
        }
    });
}

/// The colour of diverged instances (light grey).
pub const DIVERGED: RGBColor = RGBColor(190, 190, 190);
/// The colour of fallen instances (dark grey), distinct from `DIVERGED`.
pub const FALLEN: RGBColor = RGBColor(95, 95, 95);

/// "diverged (3), fallen (12)" for the non-zero counts, with the colours'
/// names when `colours` (for titles, where no legend box is drawn).
pub fn stopped_note(diverged: usize, fallen: usize, colours: bool) -> String {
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
pub const PALETTE: [RGBColor; 8] = [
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
pub fn viridis(f: f64) -> RGBColor {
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

/// Colour scaling: linear, or log10 when the values span more than two
/// decades (and are all positive).
pub(super) fn colour_scale(values: &[f64]) -> (f64, f64, bool) {
    let (lo, hi, _) = colour_range(values);
    if !lo.is_finite() {
        return (0.0, 1.0, false);
    }
    if lo > 0.0 && hi / lo > 100.0 {
        (lo.log10(), hi.log10(), true)
    } else if hi > lo {
        (lo, hi, false)
    } else {
        (lo - 0.5, hi + 0.5, false)
    }
}

/// The value range the colours span: the whole range, or the 0.5–99.5 %
/// quantiles when a few outliers (e.g. torque peaks of nearly collapsed
/// robots) would otherwise squeeze every other cell into one colour.
/// Returns (lo, hi, clipped); values beyond take the end colours.
pub fn colour_range(values: &[f64]) -> (f64, f64, bool) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN, false);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let (lo, hi) = (v[0], v[v.len() - 1]);
    if v.len() < 50 {
        return (lo, hi, false);
    }
    let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
    let (qlo, qhi) = (q(0.005), q(0.995));
    let span = |a: f64, b: f64| {
        if a > 0.0 {
            (b / a).ln()
        } else {
            b - a
        }
    };
    let full = span(lo, hi);
    let inner = span(qlo, qhi);
    if qhi > qlo && inner > 0.0 && full / inner > 2.0 {
        (qlo, qhi, true)
    } else {
        (lo, hi, false)
    }
}

pub(super) fn colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, Shift>,
    z0: f64,
    z1: f64,
    zlog: bool,
    label: &str,
) -> Result<(), String> {
    let mut cb = ChartBuilder::on(bar)
        .margin_top(15)
        .margin_bottom(75)
        .margin_right(10)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, z0..z1)
        .map_err(|e| e.to_string())?;
    let z_desc = if zlog {
        format!("log10 {label}")
    } else {
        label.to_string()
    };
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(z_desc)
        .axis_desc_style((FAMILY, 18))
        .label_style((FAMILY, 15))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(|e| e.to_string())?;
    let steps = 200;
    cb.draw_series((0..steps).map(|i| {
        let a = z0 + (z1 - z0) * i as f64 / steps as f64;
        let b = z0 + (z1 - z0) * (i + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((i as f64 + 0.5) / steps as f64).filled(),
        )
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}
