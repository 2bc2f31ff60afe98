//! Scatter figures: a front over all points (the Pareto front), and
//! samples coloured by a value.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::{render, Draw};
use super::style::{
    colour_bar, stopped_note, title_area, ColourScale, DIVERGED, FALLEN, FAMILY, PALETTE,
};
use super::ticks::{extent, log_axis, log_tick, padded, tick};
use crate::error::PlotError;

/// A scatter figure: `all` points (light), `front` (a line with markers).
/// With `categories`, their points are drawn instead of `all`, each
/// category with its own marker shape and colour (its front points filled
/// and larger) and named in the legend; `front` stays the line.
#[derive(Clone, Debug)]
pub(crate) struct Scatter {
    pub title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub all: Vec<(f64, f64)>,
    pub front: Vec<(f64, f64)>,
    pub(crate) all_label: String,
    pub(crate) front_label: String,
    pub(crate) categories: Vec<Category>,
    /// Log axes (all values positive).
    pub(crate) x_log: bool,
    pub(crate) y_log: bool,
    /// Front points not within `sim.rtol` (ringed in red, counted in the
    /// legend).
    pub flagged: Vec<(f64, f64)>,
}

/// The points of one category of a [`Scatter`] (e.g. `gait.profile =
/// cycloid`): `front` those on the front, `rest` the others.
#[derive(Clone, Debug)]
pub(crate) struct Category {
    pub label: String,
    pub rest: Vec<(f64, f64)>,
    pub front: Vec<(f64, f64)>,
}

/// The marker shapes of the categories, in order (then again).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
    Diamond,
}

/// The marker of category `i`.
pub fn marker(i: usize) -> Marker {
    const M: [Marker; 5] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Cross,
        Marker::Diamond,
    ];
    M[i % M.len()]
}

/// Draws `pts` as `m` markers of radius about `r` (filled or hollow as
/// `style` says); named in the legend when `label` is given.
fn markers<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    m: Marker,
    pts: &[(f64, f64)],
    r: i32,
    style: ShapeStyle,
    label: Option<String>,
) -> Result<(), String> {
    let poly = |v: &[(f64, f64)]| -> Vec<(i32, i32)> {
        v.iter()
            .map(|&(x, y)| ((x * r as f64).round() as i32, (y * r as f64).round() as i32))
            .collect()
    };
    let tri = poly(&[(0.0, -1.35), (1.2, 0.75), (-1.2, 0.75), (0.0, -1.35)]);
    let dia = poly(&[
        (0.0, -1.3),
        (1.3, 0.0),
        (0.0, 1.3),
        (-1.3, 0.0),
        (0.0, -1.3),
    ]);
    macro_rules! series {
        ($p:ident => $body:expr) => {{
            let anno = chart
                .draw_series(pts.iter().map(|&$p| $body))
                .map_err(|e| e.to_string())?;
            if let Some(l) = label {
                anno.label(l).legend(move |(x, y)| {
                    let $p = (x + 10, y);
                    $body
                });
            }
        }};
    }
    let hollow = style.stroke_width(2);
    match (m, style.filled) {
        (Marker::Circle, _) => series!(p => Circle::new(p, r, style)),
        (Marker::Triangle, true) => {
            series!(p => EmptyElement::at(p) + Polygon::new(tri.clone(), style))
        }
        (Marker::Triangle, false) => {
            series!(p => EmptyElement::at(p) + PathElement::new(tri.clone(), hollow))
        }
        (Marker::Square, _) => {
            series!(p => EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], style))
        }
        (Marker::Cross, _) => series!(p => Cross::new(p, r, style.stroke_width(3))),
        (Marker::Diamond, true) => {
            series!(p => EmptyElement::at(p) + Polygon::new(dia.clone(), style))
        }
        (Marker::Diamond, false) => {
            series!(p => EmptyElement::at(p) + PathElement::new(dia.clone(), hollow))
        }
    }
    Ok(())
}

/// Scattered samples over two axes, coloured by a value (None: grey).
#[derive(Clone, Debug)]
pub(crate) struct ColourScatter {
    pub title: String,
    pub(crate) subtitle: Option<String>,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) z_label: String,
    pub(crate) x_log: bool,
    pub(crate) y_log: bool,
    pub points: Vec<(f64, f64, Option<f64>)>,
    /// Per point: fallen (dark grey; other points without a value light
    /// grey). Empty: none fallen.
    pub fallen: Vec<bool>,
    /// Per point: not within `sim.rtol` (ringed in red). Empty: none.
    pub flagged: Vec<bool>,
}

/// Draws samples coloured by value with a colour bar; diverged ones grey.
pub(crate) fn colour_scatter(path: &Path, cs: &ColourScatter) -> Result<(), PlotError> {
    render(path, (1100, 900), cs)
}

impl Draw for ColourScatter {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let cs = self;
        let is_fallen = |k: usize| cs.fallen.get(k).copied().unwrap_or(false);
        let n_fallen = (0..cs.points.len()).filter(|&k| is_fallen(k)).count();
        let n_div = (0..cs.points.len())
            .filter(|&k| cs.points[k].2.is_none() && !is_fallen(k))
            .count();
        let is_flagged = |k: usize| cs.flagged.get(k).copied().unwrap_or(false);
        let n_flagged = (0..cs.points.len()).filter(|&k| is_flagged(k)).count();
        let mut title = cs.title.clone();
        if n_div + n_fallen + n_flagged > 0 {
            let mut parts = vec![stopped_note(n_div, n_fallen, true)];
            if n_flagged > 0 {
                parts.push(super::style::flagged_note(n_flagged));
            }
            parts.retain(|p| !p.is_empty());
            title.push_str(&format!(" — {} of {}", parts.join(", "), cs.points.len()));
        }
        let body = title_area(&root, &title, cs.subtitle.as_deref())?;
        let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 - 190);
        let ok: Vec<f64> = cs
            .points
            .iter()
            .filter_map(|p| p.2)
            .filter(|v| v.is_finite())
            .collect();
        let scale = ColourScale::choose(&ok);
        let (x0, x1) = extent(cs.points.iter().map(|p| p.0), cs.x_log);
        let (y0, y1) = extent(cs.points.iter().map(|p| p.1), cs.y_log);
        let (x0, x1) = padded(x0, x1, cs.x_log);
        let (y0, y1) = padded(y0, y1, cs.y_log);
        with_coords!(cs.x_log, cs.y_log, x0..x1, y0..y1, |xr, yr| {
            let mut chart = ChartBuilder::on(&main)
                .margin(15)
                .x_label_area_size(60)
                .y_label_area_size(95)
                .build_cartesian_2d(xr, yr)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(cs.x_label.as_str())
                .y_desc(cs.y_label.as_str())
                .axis_desc_style((FAMILY, 20))
                .label_style((FAMILY, 16))
                .x_label_formatter(&|v| if cs.x_log { log_tick(*v) } else { tick(*v) })
                .y_label_formatter(&|v| if cs.y_log { log_tick(*v) } else { tick(*v) })
                .light_line_style(RGBColor(238, 238, 238))
                .max_light_lines(4)
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(cs.points.iter().enumerate().map(|(k, &(x, y, z))| {
                    let colour = match z {
                        Some(v) if v.is_finite() => scale.colour(v),
                        _ if is_fallen(k) => FALLEN,
                        _ => DIVERGED,
                    };
                    Circle::new((x, y), 5, colour.filled())
                }))
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(
                    cs.points
                        .iter()
                        .enumerate()
                        .filter(|(k, _)| is_flagged(*k))
                        .map(|(_, &(x, y, _))| {
                            Circle::new((x, y), 8, super::style::FLAGGED.stroke_width(2))
                        }),
                )
                .map_err(|e| e.to_string())?;
        });
        let label = scale.bar_label(&cs.z_label, &ok);
        colour_bar(&bar, &scale, &label)
    }
}

/// Draws a scatter of all points with a front (e.g. the Pareto front).
pub(crate) fn scatter(path: &Path, sc: &Scatter) -> Result<(), PlotError> {
    render(path, (1000, 800), sc)
}

impl Draw for Scatter {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let sc = self;
        let body = title_area(&root, &sc.title, None)?;
        let (x0, x1) = extent(sc.all.iter().chain(&sc.front).map(|p| p.0), sc.x_log);
        let (y0, y1) = extent(sc.all.iter().chain(&sc.front).map(|p| p.1), sc.y_log);
        let (x0, x1) = padded(x0, x1, sc.x_log);
        let (y0, y1) = padded(y0, y1, sc.y_log);
        with_coords!(sc.x_log, sc.y_log, x0..x1, y0..y1, |xr, yr| {
            let mut chart = ChartBuilder::on(&body)
                .margin_left(15)
                .margin_right(30)
                .margin_top(10)
                .margin_bottom(10)
                .x_label_area_size(60)
                .y_label_area_size(95)
                .build_cartesian_2d(xr, yr)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(sc.x_label.as_str())
                .y_desc(sc.y_label.as_str())
                .axis_desc_style((FAMILY, 20))
                .label_style((FAMILY, 16))
                .x_label_formatter(&|v| if sc.x_log { log_tick(*v) } else { tick(*v) })
                .y_label_formatter(&|v| if sc.y_log { log_tick(*v) } else { tick(*v) })
                .light_line_style(RGBColor(238, 238, 238))
                .max_light_lines(4)
                .draw()
                .map_err(|e| e.to_string())?;
            draw_rest(&mut chart, sc)?;
            draw_front(&mut chart, sc)?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(120, 120, 120))
                .label_font((FAMILY, 16))
                .draw()
                .map_err(|e| e.to_string())?;
        });
        Ok(())
    }
}

/// The points off the front: light discs, or per category hollow light
/// markers (one legend entry per category comes with its front).
fn draw_rest<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    sc: &Scatter,
) -> Result<(), String> {
    if sc.categories.is_empty() {
        let light = PALETTE[0].mix(0.45);
        chart
            .draw_series(sc.all.iter().map(|&p| Circle::new(p, 3, light.filled())))
            .map_err(|e| e.to_string())?
            .label(sc.all_label.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, light.filled()));
    } else {
        // the others hollow and light first, so that the front's filled
        // markers lie on top; one legend entry per category
        for (i, c) in sc.categories.iter().enumerate() {
            let colour = category_colour(i);
            markers(
                chart,
                marker(i),
                &c.rest,
                4,
                colour.mix(0.7).stroke_width(2),
                None,
            )?;
        }
    }
    Ok(())
}

/// The front: a line through it, red rings on its points not within rtol,
/// and its points filled (per category, each named in the legend).
fn draw_front<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    sc: &Scatter,
) -> Result<(), String> {
    let red = if sc.categories.is_empty() {
        PALETTE[1]
    } else {
        RGBColor(60, 60, 60)
    };
    chart
        .draw_series(LineSeries::new(
            sc.front.iter().copied(),
            red.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label(sc.front_label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(3)));
    if !sc.flagged.is_empty() {
        let ring = super::style::FLAGGED.stroke_width(2);
        chart
            .draw_series(sc.flagged.iter().map(move |&p| Circle::new(p, 9, ring)))
            .map_err(|e| e.to_string())?
            .label(format!("not within rtol ({})", sc.flagged.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, ring));
    }
    if sc.categories.is_empty() {
        chart
            .draw_series(sc.front.iter().map(|&p| Circle::new(p, 4, red.filled())))
            .map_err(|e| e.to_string())?;
    } else {
        for (i, c) in sc.categories.iter().enumerate() {
            let colour = category_colour(i);
            markers(
                chart,
                marker(i),
                &c.front,
                7,
                colour.filled(),
                Some(c.label.clone()),
            )?;
        }
    }
    Ok(())
}

/// The colour of category `i` (the palette without its yellow, which is
/// hard to see on white).
pub(crate) fn category_colour(i: usize) -> RGBColor {
    PALETTE[i % 7]
}
