//! Drawing a [`Pose`] with plotters, in pixels, on any backend (the GIF's
//! bitmap frames, the filmstrip's PNG and SVG, Fig. 1). Nothing here
//! computes the robot: positions come from `geometry::robot_geometry`.
//!
//! Colours: left legs 0–2 blue (thigh dark, shank light), right legs 3–5
//! orange (the far side, drawn first, behind the left ones); joints black;
//! ground force green, to scale; feet in contact marked red; desired hips,
//! feet and foot paths ghosted in the side's pale tint.

use nalgebra::Vector2;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::annotate::annotate;
use super::geometry::{LegPose, Pose};
use super::style::*;
use crate::model::forces::BODY_EDGES;
use crate::model::params::Params;
use crate::report::plot::FAMILY;

/// The legend's lines.
pub(crate) fn legend_lines(style: &Style) -> Vec<String> {
    let far = if style.far_offset.norm() > 0.0 {
        format!(
            ", drawn behind, shifted by ({}, {}) m",
            style.far_offset.x, style.far_offset.y
        )
    } else {
        ", drawn behind".to_string()
    };
    vec![
        format!("blue: left legs 0-2 (thigh dark, shank light); orange: right legs 3-5{far}; black dots: joints and feet"),
        format!(
            "green arrow: ground force on the foot, 0.1 m per 100 N (clipped at {FORCE_CLIP} m); red dot: foot in contact; grey zigzags: body springs"
        ),
        "pale: desired hips and feet (rings), desired foot paths over one cycle, desired hip height (dashed)".to_string(),
    ]
}

/// The legend strip's height (px).
pub(crate) fn legend_height(style: &Style) -> u32 {
    (legend_lines(style).len() as i32 * LEGEND_LINE + 6) as u32
}

fn text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    (x, y): (i32, i32),
    size: u32,
    colour: RGBColor,
) -> Result<(), String> {
    let style = (FAMILY, size).into_font().color(&colour);
    area.draw(&Text::new(s.to_string(), (x, y), style))
        .map_err(err)
}

/// Draws the legend strip.
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    style: &Style,
) -> Result<(), String> {
    for (k, l) in legend_lines(style).iter().enumerate() {
        text(area, l, (6, 3 + k as i32 * LEGEND_LINE), 10, INK)?;
    }
    Ok(())
}

/// World (m) to pixels of a panel's scene.
struct View {
    cx: f64,
    half_w: f64,
    w: i32,
    ground: i32,
    s: f64,
    far: Vector2<f64>,
}

impl View {
    fn px(&self, p: Vector2<f64>, far: bool) -> (i32, i32) {
        let p = if far { p + self.far } else { p };
        (
            (self.w as f64 / 2.0 + (p.x - self.cx) * self.s).round() as i32,
            (self.ground as f64 - p.y * self.s).round() as i32,
        )
    }
}

fn dashed<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    y: i32,
    x0: i32,
    x1: i32,
    colour: RGBColor,
) -> Result<(), String> {
    let mut x = x0;
    while x < x1 {
        area.draw(&PathElement::new(
            vec![(x, y), ((x + 7).min(x1), y)],
            colour.stroke_width(1),
        ))
        .map_err(err)?;
        x += 13;
    }
    Ok(())
}

/// Draws one panel: caption on top, the scene below, following the body.
pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    style: &Style,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let p = panel.params;
    let pose = panel.pose;
    let line = LINE * style.font as i32 / 12;
    for (k, l) in panel.caption.iter().enumerate() {
        text(area, l, (6, 3 + k as i32 * line), style.font, INK)?;
    }
    let top = 6 + panel.caption.len() as i32 * line;
    // the scene: y from −0.3 m to H_B + 0.3 m (more for Fig. 1's offset)
    let (lo, hi) = (-0.3, p.body_height + 0.3 + style.far_offset.y.max(0.0));
    let s = (h - top) as f64 / (hi - lo);
    let view = View {
        cx: pose.centre_x() + style.far_offset.x / 2.0,
        half_w: w as f64 / 2.0 / s,
        w,
        ground: top + (hi * s).round() as i32,
        s,
        far: style.far_offset,
    };
    let far_shown = style.far_offset.norm() > 0.0;
    draw_ground(area, &view, far_shown)?;
    // right side (far) first, then left (near) on top
    for side in [1usize, 0] {
        draw_side(area, &view, p, pose, side, side == 1 && far_shown)?;
    }
    // cross springs (visible when the far side is drawn offset)
    if far_shown {
        for &(a, b) in BODY_EDGES.iter().filter(|(a, b)| a / 3 != b / 3) {
            let (pa, pb) = (
                view.px(pose.legs[a].hip, false),
                view.px(pose.legs[b].hip, true),
            );
            area.draw(&PathElement::new(
                zigzag_px(pa, pb, 4, 3.0),
                SPRING.stroke_width(1),
            ))
            .map_err(err)?;
        }
    }
    if style.labels {
        annotate(area, p, pose, &|q, far| view.px(q, far && far_shown), style)?;
    }
    if let Some(st) = &panel.status {
        let size = (style.font as i32 * 3 / 2) as u32;
        let x = (w - (st.chars().count() as i32 * size as i32 * 55 / 100)) / 2;
        text(area, st, (x.max(4), top + 4), size, STATUS)?;
    }
    Ok(())
}

/// The ground (the far side's too, when it is drawn offset), hatched every
/// 0.25 m so that the walk shows against it.
fn draw_ground<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    far_shown: bool,
) -> Result<(), String> {
    for far in if far_shown {
        vec![true, false]
    } else {
        vec![false]
    } {
        let colour = if far { RIGHT_GHOST } else { GROUND };
        let y0 = view.px(Vector2::zeros(), far).1;
        area.draw(&PathElement::new(
            vec![(0, y0), (view.w, y0)],
            colour.stroke_width(2),
        ))
        .map_err(err)?;
        let first = ((view.cx - view.half_w) / 0.25).floor() as i64 - 1;
        let last = ((view.cx + view.half_w) / 0.25).ceil() as i64 + 1;
        for k in first..=last {
            let (x, y) = view.px(Vector2::new(k as f64 * 0.25, 0.0), far);
            area.draw(&PathElement::new(
                vec![(x, y), (x - 6, y + 7)],
                colour.stroke_width(1),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// One side of the robot (0: left, legs 0–2; 1: right, legs 3–5), `far`
/// when drawn offset: its ghosted targets, its body springs and its legs.
fn draw_side<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    p: &Params,
    pose: &Pose,
    side: usize,
    far: bool,
) -> Result<(), String> {
    let (thigh, shank, ghost) = if side == 0 {
        (LEFT_THIGH, LEFT_SHANK, LEFT_GHOST)
    } else {
        (RIGHT_THIGH, RIGHT_SHANK, RIGHT_GHOST)
    };
    let legs = 3 * side..3 * side + 3;
    // desired hip height
    let yh = view.px(Vector2::new(0.0, p.body_height), far).1;
    dashed(area, yh, 0, view.w, ghost)?;
    for i in legs.clone() {
        let l = &pose.legs[i];
        let path: Vec<(i32, i32)> = l.foot_path.iter().map(|q| view.px(*q, far)).collect();
        area.draw(&PathElement::new(path, ghost.stroke_width(1)))
            .map_err(err)?;
        for q in [l.foot_d, l.hip_d] {
            area.draw(&Circle::new(view.px(q, far), 5, ghost.stroke_width(2)))
                .map_err(err)?;
        }
    }
    for &(a, b) in BODY_EDGES
        .iter()
        .filter(|(a, b)| a / 3 == side && b / 3 == side)
    {
        let (pa, pb) = (
            view.px(pose.legs[a].hip, far),
            view.px(pose.legs[b].hip, far),
        );
        area.draw(&PathElement::new(
            zigzag_px(pa, pb, 5, 4.0),
            SPRING.stroke_width(1),
        ))
        .map_err(err)?;
    }
    for i in legs {
        draw_leg(area, view, &pose.legs[i], far, (thigh, shank))?;
    }
    Ok(())
}

/// A leg: thigh and shank, hip, knee and foot, the contact mark and the
/// ground force to scale.
fn draw_leg<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    l: &LegPose,
    far: bool,
    (thigh, shank): (RGBColor, RGBColor),
) -> Result<(), String> {
    let (hp, kp, fp) = (
        view.px(l.hip, far),
        view.px(l.knee, far),
        view.px(l.foot, far),
    );
    area.draw(&PathElement::new(vec![hp, kp], thigh.stroke_width(4)))
        .map_err(err)?;
    area.draw(&PathElement::new(vec![kp, fp], shank.stroke_width(3)))
        .map_err(err)?;
    area.draw(&Rectangle::new(
        [(hp.0 - 4, hp.1 - 4), (hp.0 + 4, hp.1 + 4)],
        thigh.filled(),
    ))
    .map_err(err)?;
    area.draw(&Circle::new(kp, 3, INK.filled())).map_err(err)?;
    area.draw(&Circle::new(fp, 3, INK.filled())).map_err(err)?;
    if l.in_contact {
        area.draw(&Circle::new((fp.0, fp.1 + 5), 3, CONTACT.filled()))
            .map_err(err)?;
    }
    let len = l.f_ground.norm() * FORCE_SCALE;
    if len * view.s >= 2.0 {
        let tip = l.foot + l.f_ground / l.f_ground.norm() * len.min(FORCE_CLIP);
        arrow_px(area, fp, view.px(tip, far), FORCE)?;
    }
    Ok(())
}

/// Draws panels on a grid of `cols` columns, each `pw` × `ph`, and the
/// legend strip below.
pub(crate) fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    cols: usize,
    (pw, ph): (u32, u32),
    style: &Style,
) -> Result<(), String> {
    root.fill(&PAPER).map_err(err)?;
    for (k, panel) in panels.iter().enumerate() {
        let (c, r) = ((k % cols) as u32, (k / cols) as u32);
        let area = root.clone().shrink((c * pw, r * ph), (pw, ph));
        draw_panel(&area, panel, style)?;
        if c > 0 {
            area.draw(&PathElement::new(
                vec![(0, 0), (0, ph as i32)],
                GROUND.stroke_width(1),
            ))
            .map_err(err)?;
        }
        if r > 0 {
            area.draw(&PathElement::new(
                vec![(0, 0), (pw as i32, 0)],
                GROUND.stroke_width(1),
            ))
            .map_err(err)?;
        }
    }
    let rows = panels.len().div_ceil(cols) as u32;
    let (w, _) = root.dim_in_pixel();
    let legend = root
        .clone()
        .shrink((0, rows * ph), (w, legend_height(style)));
    draw_legend(&legend, style)
}

/// Renders panels into an RGB buffer (for the GIF).
pub(crate) fn render_rgb(
    panels: &[Panel],
    cols: usize,
    size: (u32, u32),
    style: &Style,
) -> Result<(Vec<u8>, u32, u32), String> {
    crate::report::plot::init_font();
    let (w, h) = grid_size(panels.len(), cols, size, style);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_grid(&root, panels, cols, size, style)?;
        root.present().map_err(err)?;
    }
    Ok((buf, w, h))
}

/// The pixel size of a grid of `n` panels.
pub(crate) fn grid_size(n: usize, cols: usize, (pw, ph): (u32, u32), style: &Style) -> (u32, u32) {
    let cols = cols.min(n).max(1);
    let rows = n.div_ceil(cols) as u32;
    (cols as u32 * pw, rows * ph + legend_height(style))
}

/// Renders panels as an SVG document (text as text).
pub(crate) fn render_svg(
    panels: &[Panel],
    cols: usize,
    size: (u32, u32),
    style: &Style,
) -> Result<String, String> {
    crate::report::plot::init_font();
    let (w, h) = grid_size(panels.len(), cols, size, style);
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        draw_grid(&root, panels, cols, size, style)?;
        root.present().map_err(err)?;
    }
    Ok(text)
}

/// Writes an RGB buffer as a PNG, through a temporary name (the plots'
/// encoder).
pub(crate) fn write_png(path: &std::path::Path, buf: &[u8], w: u32, h: u32) -> Result<(), String> {
    crate::report::plot::encode_png(path, buf, w, h)
        .map_err(|e| format!("{}: {}", e.path, e.message))
}
