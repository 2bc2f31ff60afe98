//! The animation's colours, sizes and styles, and the pixel primitives
//! (zigzag springs, arrows) shared by the frames (`draw`), the caption
//! labels of Fig. 1 (`annotate`) and the GIF's palette (`gif`).

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::geometry::Pose;
use crate::model::params::Params;

pub(crate) const INK: RGBColor = RGBColor(0, 0, 0);
pub(crate) const PAPER: RGBColor = RGBColor(255, 255, 255);
pub(crate) const LEFT_THIGH: RGBColor = RGBColor(24, 72, 160);
pub(crate) const LEFT_SHANK: RGBColor = RGBColor(96, 160, 232);
pub(crate) const LEFT_GHOST: RGBColor = RGBColor(176, 200, 232);
pub(crate) const RIGHT_THIGH: RGBColor = RGBColor(200, 88, 0);
pub(crate) const RIGHT_SHANK: RGBColor = RGBColor(248, 168, 72);
pub(crate) const RIGHT_GHOST: RGBColor = RGBColor(240, 208, 168);
pub(crate) const FORCE: RGBColor = RGBColor(0, 144, 56);
pub(crate) const CONTACT: RGBColor = RGBColor(216, 24, 24);
pub(crate) const GROUND: RGBColor = RGBColor(88, 88, 88);
pub(crate) const SPRING: RGBColor = RGBColor(120, 120, 120);
pub(crate) const STATUS: RGBColor = RGBColor(192, 0, 0);

/// The colours the GIF palette holds exactly.
pub(crate) const PALETTE_COLOURS: [[u8; 3]; 13] = [
    [255, 255, 255],
    [0, 0, 0],
    [24, 72, 160],
    [96, 160, 232],
    [176, 200, 232],
    [200, 88, 0],
    [248, 168, 72],
    [240, 208, 168],
    [0, 144, 56],
    [216, 24, 24],
    [88, 88, 88],
    [120, 120, 120],
    [192, 0, 0],
];

/// Ground-force arrows: metres of arrow per newton (0.1 m per 100 N).
pub(crate) const FORCE_SCALE: f64 = 0.1 / 100.0;
/// The longest arrow drawn (m); longer ones are clipped.
pub(crate) const FORCE_CLIP: f64 = 0.6;
/// Caption line height (px).
pub(crate) const LINE: i32 = 14;
/// Legend line height (px).
pub(crate) const LEGEND_LINE: i32 = 12;

/// How a panel is drawn.
#[derive(Clone, Debug)]
pub(crate) struct Style {
    /// Where the right side (legs 3–5) is drawn relative to its true place
    /// (m): zero in the animation, an oblique offset in Fig. 1 so that the
    /// cross springs and both sides show.
    pub(crate) far_offset: Vector2<f64>,
    /// Fig. 1's labels (hips, links, springs).
    pub(crate) labels: bool,
    /// Caption font size (px).
    pub(crate) font: u32,
}

impl Default for Style {
    fn default() -> Self {
        Style {
            far_offset: Vector2::zeros(),
            labels: false,
            font: 12,
        }
    }
}

/// One panel's content.
pub(crate) struct Panel<'a> {
    pub params: &'a Params,
    pub(crate) pose: &'a Pose,
    pub caption: Vec<String>,
    /// Written large over the scene ("FALLEN at t = 1.23 s").
    pub status: Option<String>,
}

/// A drawing backend's error as the message of a drawing call's `Result` (`.map_err(err)`).
pub fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

pub(crate) fn zigzag_px(a: (i32, i32), b: (i32, i32), teeth: usize, amp: f64) -> Vec<(i32, i32)> {
    let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    let len = (dx * dx + dy * dy).sqrt().max(1e-9);
    let (nx, ny) = (-dy / len * amp, dx / len * amp);
    let at = |f: f64, side: f64| {
        (
            (a.0 as f64 + dx * f + side * nx).round() as i32,
            (a.1 as f64 + dy * f + side * ny).round() as i32,
        )
    };
    // straight ends, 2·teeth alternating corners between 15 % and 85 %
    let mut v = vec![a, at(0.15, 0.0)];
    let n = 2 * teeth;
    for k in 0..n {
        let f = 0.15 + 0.7 * (k as f64 + 0.5) / n as f64;
        v.push(at(f, if k % 2 == 0 { 1.0 } else { -1.0 }));
    }
    v.push(at(0.85, 0.0));
    v.push(b);
    v
}

/// An arrow from `a` to `b` (pixels).
pub(crate) fn arrow_px<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    a: (i32, i32),
    b: (i32, i32),
    colour: RGBColor,
) -> Result<(), String> {
    area.draw(&PathElement::new(vec![a, b], colour.stroke_width(2)))
        .map_err(err)?;
    let (dx, dy) = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 2.0 {
        return Ok(());
    }
    let (ux, uy) = (dx / len, dy / len);
    let head = 7.0f64.min(len);
    let base = (b.0 as f64 - ux * head, b.1 as f64 - uy * head);
    let p = |s: f64| {
        (
            (base.0 - uy * s).round() as i32,
            (base.1 + ux * s).round() as i32,
        )
    };
    area.draw(&Polygon::new(vec![b, p(3.5), p(-3.5)], colour.filled()))
        .map_err(err)
}
