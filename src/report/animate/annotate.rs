//! The labels of the model schematic (Fig. 1): hips, links, joint angles,
//! springs, drawn over a panel by `draw`.

use plotters::coord::Shift;
use plotters::prelude::*;

use nalgebra::Vector2;

use super::geometry::Pose;
use super::style::{arrow_px, err, zigzag_px, Style, GROUND, INK, SPRING};
use crate::model::params::Params;
use crate::report::plot::FAMILY;

fn leader<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    a: (i32, i32),
    b: (i32, i32),
) -> Result<(), String> {
    area.draw(&PathElement::new(vec![a, b], GROUND.stroke_width(1)))
        .map_err(err)
}

fn spring(a: (i32, i32), b: (i32, i32)) -> Vec<(i32, i32)> {
    zigzag_px(a, b, 4, 4.0)
}

fn label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    at: (i32, i32),
    size: u32,
) -> Result<(), String> {
    let style = (FAMILY, size).into_font().color(&INK);
    area.draw(&Text::new(s.to_string(), at, style)).map_err(err)
}

/// Maps a point of the near (false) or the far (true) side to pixels.
type Px<'a> = &'a dyn Fn(Vector2<f64>, bool) -> (i32, i32);

/// The labels and the ground springs of Fig. 1 (called by `draw_panel`
/// when `style.labels`); `px` maps a point of the near (false) or the far
/// (true) side to pixels.
pub(crate) fn annotate<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Params,
    pose: &Pose,
    px: &dyn Fn(Vector2<f64>, bool) -> (i32, i32),
    style: &Style,
) -> Result<(), String> {
    let size = style.font;
    for (i, l) in pose.legs.iter().enumerate() {
        let far = i >= 3;
        let (x, y) = px(l.hip, far);
        let dy = if far { -22 } else { 8 };
        label(area, &format!("hip {i}"), (x + 6, y + dy), size)?;
        // ground springs under the feet on the ground (stance)
        if !l.swing {
            ground_springs(area, px(l.foot, far), |q| px(l.foot - q, far))?;
        }
    }
    label_leg0(area, p, pose, px, size)?;
    label_body_springs(area, p, pose, px, size)?;
    // a stance foot of the near side carries the ground-spring label
    if let Some(l) = pose.legs[..3].iter().find(|l| !l.swing) {
        let (x, y) = px(l.foot, false);
        label(
            area,
            &format!(
                "ground springs K_gx = {:.0e}, K_gy = {:.0e} N/m",
                p.ground_kx, p.ground_ky
            ),
            (x - 150, y + 26),
            size,
        )?;
    }
    label_frame(area, pose, px, size)
}

/// The two ground springs of a stance foot at `foot` (pixels), down and
/// back to their anchors (`off` maps a point that far back from the foot
/// to pixels), each ending on a short bar.
fn ground_springs<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    foot: (i32, i32),
    off: impl Fn(Vector2<f64>) -> (i32, i32),
) -> Result<(), String> {
    let below = off(Vector2::new(0.0, 0.12));
    let behind = off(Vector2::new(0.16, 0.0));
    for (a, b) in [(foot, below), (foot, behind)] {
        area.draw(&PathElement::new(spring(a, b), SPRING.stroke_width(1)))
            .map_err(err)?;
        area.draw(&PathElement::new(
            vec![
                (
                    b.0 - 5 * (b.1 - a.1).signum(),
                    b.1 - 5 * (b.0 - a.0).signum(),
                ),
                (
                    b.0 + 5 * (b.1 - a.1).signum(),
                    b.1 + 5 * (b.0 - a.0).signum(),
                ),
            ],
            GROUND.stroke_width(2),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The links and joints of leg 0 (left front).
fn label_leg0<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Params,
    pose: &Pose,
    px: Px,
    size: u32,
) -> Result<(), String> {
    let l0 = &pose.legs[0];
    let mid = |a: Vector2<f64>, b: Vector2<f64>| px((a + b) / 2.0, false);
    let (x, y) = mid(l0.hip, l0.knee);
    label(
        area,
        &format!("thigh L1 = {} m, θ1", p.l1),
        (x + 8, y - 6),
        size,
    )?;
    let (x, y) = mid(l0.knee, l0.foot);
    label(
        area,
        &format!("shank L2 = {} m, θ2", p.l2),
        (x + 8, y),
        size,
    )?;
    let (x, y) = px(l0.knee, false);
    label(area, "knee", (x - 40, y - 4), size)
}

/// The springs of the body and the cross springs, labelled above the robot
/// with leader lines.
fn label_body_springs<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Params,
    pose: &Pose,
    px: Px,
    size: u32,
) -> Result<(), String> {
    let mid = |a: Vector2<f64>, b: Vector2<f64>| px((a + b) / 2.0, false);
    let above = px(pose.legs[3].hip, true).1 - 60;
    let target = mid(pose.legs[0].hip, pose.legs[1].hip);
    let at = (target.0 - 60, above);
    leader(area, at, target)?;
    label(
        area,
        &format!(
            "body springs K_bx = {:.0e}, K_by = {:.0e} N/m",
            p.body_kx, p.body_ky
        ),
        (at.0 - 120, at.1 - 18),
        size,
    )?;
    let (a, b) = (px(pose.legs[2].hip, false), px(pose.legs[5].hip, true));
    let target = ((a.0 + b.0) / 2, (a.1 + b.1) / 2);
    let at = (target.0 + 40, above);
    leader(area, at, target)?;
    label(
        area,
        "cross springs (left-right)",
        (at.0 - 20, at.1 - 18),
        size,
    )
}

/// The frame: x forward, y up, ground y = 0.
fn label_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pose: &Pose,
    px: Px,
    size: u32,
) -> Result<(), String> {
    let o = px(Vector2::new(pose.centre_x() - 1.45, 0.3), false);
    arrow_px(area, o, (o.0 + 50, o.1), INK)?;
    arrow_px(area, o, (o.0, o.1 - 50), INK)?;
    label(area, "x", (o.0 + 54, o.1 - 8), size)?;
    label(area, "y", (o.0 - 4, o.1 - 68), size)?;
    let g = px(Vector2::new(pose.centre_x() - 1.5, 0.0), false);
    label(area, "ground y = 0", (g.0, g.1 + 10), size)?;
    Ok(())
}
