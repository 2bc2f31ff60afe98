//! Scatter figures: a front over all points (the Pareto front), and
//! samples coloured by a value.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::{render, Draw};
use super::style::{
    colour_bar, colour_range, colour_scale, stopped_note, title_area, viridis, DIVERGED, FALLEN,
    FAMILY, PALETTE,
};
use super::ticks::{extent, log_axis, log_tick, padded, tick};
use crate::error::PlotError;

/// A scatter figure: `all` points (light), `front` (a line with markers).
#[derive(Clone, Debug)]
pub struct Scatter {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub all: Vec<(f64, f64)>,
    pub front: Vec<(f64, f64)>,
    pub all_label: String,
    pub front_label: String,
}

/// Scattered samples over two axes, coloured by a value (None: grey).
#[derive(Clone, Debug)]
pub struct ColourScatter {
    pub title: String,
    pub subtitle: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub z_label: String,
    pub x_log: bool,
    pub y_log: bool,
    pub points: Vec<(f64, f64, Option<f64>)>,
    /// Per point: fallen (dark grey; other points without a value light
    /// grey). Empty: none fallen.
    pub fallen: Vec<bool>,
}

/// Draws samples coloured by value with a colour bar; diverged ones grey.
pub fn colour_scatter(path: &Path, cs: &ColourScatter) -> Result<(), PlotError> {
    render(path, (1100, 900), cs)
}

impl Draw for ColourScatter {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let cs = self;
        let is_fallen = |k: usize| cs.fallen.get(k).copied().unwrap_or(false);
        let n_fallen = (0..cs.points.len()).filter(|&k| is_fallen(k)).count();
        let n_div = cs.points.iter().filter(|p| p.2.is_none()).count() - n_fallen;
        let mut title = cs.title.clone();
        if n_div + n_fallen > 0 {
            title.push_str(&format!(
                " — {} of {}",
                stopped_note(n_div, n_fallen, true),
                cs.points.len()
            ));
        }
        let body = title_area(&root, &title, cs.subtitle.as_deref())?;
        let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 - 190);
        let ok: Vec<f64> = cs
            .points
            .iter()
            .filter_map(|p| p.2)
            .filter(|v| v.is_finite())
            .collect();
        let (z0, z1, zlog) = colour_scale(&ok);
        let frac = |v: f64| {
            let v = if zlog {
                v.max(f64::MIN_POSITIVE).log10()
            } else {
                v
            };
            (v - z0) / (z1 - z0)
        };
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
                        Some(v) if v.is_finite() => viridis(frac(v)),
                        _ if is_fallen(k) => FALLEN,
                        _ => DIVERGED,
                    };
                    Circle::new((x, y), 5, colour.filled())
                }))
                .map_err(|e| e.to_string())?;
        });
        let label = if colour_range(&ok).2 {
            format!("{} (0.5–99.5 % range)", cs.z_label)
        } else {
            cs.z_label.clone()
        };
        colour_bar(&bar, z0, z1, zlog, &label)
    }
}

/// Draws a scatter of all points with a front (e.g. the Pareto front).
pub fn scatter(path: &Path, sc: &Scatter) -> Result<(), PlotError> {
    render(path, (1000, 800), sc)
}

impl Draw for Scatter {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let sc = self;
        let body = title_area(&root, &sc.title, None)?;
        let (x0, x1) = extent(sc.all.iter().chain(&sc.front).map(|p| p.0), false);
        let (y0, y1) = extent(sc.all.iter().chain(&sc.front).map(|p| p.1), false);
        let (x0, x1) = padded(x0, x1, false);
        let (y0, y1) = padded(y0, y1, false);
        let mut chart = ChartBuilder::on(&body)
            .margin_left(15)
            .margin_right(30)
            .margin_top(10)
            .margin_bottom(10)
            .x_label_area_size(60)
            .y_label_area_size(95)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(sc.x_label.as_str())
            .y_desc(sc.y_label.as_str())
            .axis_desc_style((FAMILY, 20))
            .label_style((FAMILY, 16))
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .light_line_style(RGBColor(238, 238, 238))
            .max_light_lines(4)
            .draw()
            .map_err(|e| e.to_string())?;
        let light = PALETTE[0].mix(0.45);
        chart
            .draw_series(sc.all.iter().map(|&p| Circle::new(p, 3, light.filled())))
            .map_err(|e| e.to_string())?
            .label(sc.all_label.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, light.filled()));
        let red = PALETTE[1];
        chart
            .draw_series(LineSeries::new(
                sc.front.iter().copied(),
                red.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(sc.front_label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(3)));
        chart
            .draw_series(sc.front.iter().map(|&p| Circle::new(p, 4, red.filled())))
            .map_err(|e| e.to_string())?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .label_font((FAMILY, 16))
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    }
}
