//! Heat maps over a grid, with a colour bar.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::{render, Draw};
use super::style::{
    colour_bar, flagged_note, stopped_note, title_area, ColourScale, DIVERGED, FALLEN, FAMILY,
    FLAGGED,
};
use super::ticks::{log_axis, log_tick, tick};
use crate::error::PlotError;

/// A heat map over a grid: `z[iy * xs.len() + ix]`.
#[derive(Clone, Debug)]
pub(crate) struct Heatmap {
    pub title: String,
    pub(crate) subtitle: Option<String>,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) z_label: String,
    pub(crate) xs: Vec<f64>,
    pub(crate) ys: Vec<f64>,
    pub(crate) x_log: bool,
    pub(crate) y_log: bool,
    pub z: Vec<Option<f64>>,
    /// Per cell: a fallen instance (drawn dark grey; other empty cells of
    /// stopped instances light grey). Empty: none fallen.
    pub fallen: Vec<bool>,
    /// Per cell: not within `sim.rtol` (crossed in red). Empty: none.
    pub flagged: Vec<bool>,
}

pub(super) fn cell_edges(v: &[f64], log: bool) -> Vec<f64> {
    let f = |x: f64| if log { x.ln() } else { x };
    let g = |x: f64| if log { x.exp() } else { x };
    let n = v.len();
    if n == 1 {
        let c = f(v[0]);
        let h = if log {
            0.1
        } else if v[0] == 0.0 {
            0.5
        } else {
            v[0].abs() * 0.1
        };
        return vec![g(c - h), g(c + h)];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(g(f(v[0]) - (f(v[1]) - f(v[0])) / 2.0));
    for i in 0..n - 1 {
        e.push(g((f(v[i]) + f(v[i + 1])) / 2.0));
    }
    e.push(g(f(v[n - 1]) + (f(v[n - 1]) - f(v[n - 2])) / 2.0));
    e
}

/// Draws a heat map with a colour bar; diverged cells light grey, fallen
/// ones dark grey.
pub(crate) fn heatmap(path: &Path, hm: &Heatmap) -> Result<(), PlotError> {
    render(path, (1100, 900), hm)
}

impl Draw for Heatmap {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let hm = self;
        let is_fallen = |k: usize| hm.fallen.get(k).copied().unwrap_or(false);
        let n_fallen = (0..hm.z.len()).filter(|&k| is_fallen(k)).count();
        let n_div = (0..hm.z.len())
            .filter(|&k| hm.z[k].is_none() && !is_fallen(k))
            .count();
        let is_flagged = |k: usize| hm.flagged.get(k).copied().unwrap_or(false);
        let n_flagged = (0..hm.z.len()).filter(|&k| is_flagged(k)).count();
        let mut title = hm.title.clone();
        if n_div + n_fallen + n_flagged > 0 {
            let mut parts = vec![stopped_note(n_div, n_fallen, true)];
            if n_flagged > 0 {
                parts.push(flagged_note(n_flagged));
            }
            parts.retain(|p| !p.is_empty());
            title.push_str(&format!(" — {} of {}", parts.join(", "), hm.z.len()));
        }
        let body = title_area(&root, &title, hm.subtitle.as_deref())?;
        let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 - 190);
        let ok: Vec<f64> =
            hm.z.iter()
                .filter_map(|v| *v)
                .filter(|v| v.is_finite())
                .collect();
        let scale = ColourScale::choose(&ok);
        let xe = cell_edges(&hm.xs, hm.x_log);
        let ye = cell_edges(&hm.ys, hm.y_log);
        let (x0, x1) = (xe[0], *xe.last().unwrap());
        let (y0, y1) = (ye[0], *ye.last().unwrap());
        let nx = hm.xs.len();
        with_coords!(hm.x_log, hm.y_log, x0..x1, y0..y1, |xr, yr| {
            let mut chart = ChartBuilder::on(&main)
                .margin(15)
                .x_label_area_size(60)
                .y_label_area_size(95)
                .build_cartesian_2d(xr, yr)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(hm.x_label.as_str())
                .y_desc(hm.y_label.as_str())
                .axis_desc_style((FAMILY, 20))
                .label_style((FAMILY, 16))
                .x_label_formatter(&|v| if hm.x_log { log_tick(*v) } else { tick(*v) })
                .y_label_formatter(&|v| if hm.y_log { log_tick(*v) } else { tick(*v) })
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(hm.z.iter().enumerate().map(|(k, v)| {
                    let (ix, iy) = (k % nx, k / nx);
                    let colour = match v {
                        Some(v) if v.is_finite() => scale.colour(*v),
                        _ if is_fallen(k) => FALLEN,
                        _ => DIVERGED,
                    };
                    Rectangle::new(
                        [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                        colour.filled(),
                    )
                }))
                .map_err(|e| e.to_string())?;
            // a cross over each cell not within rtol (thin on dense grids,
            // so that the colour stays readable)
            let w = if nx.max(hm.ys.len()) > 40 { 1 } else { 2 };
            let crossed = (0..hm.z.len()).filter(|&k| is_flagged(k));
            chart
                .draw_series(crossed.flat_map(|k| {
                    let (ix, iy) = (k % nx, k / nx);
                    let (l, r, b, t) = (xe[ix], xe[ix + 1], ye[iy], ye[iy + 1]);
                    [
                        PathElement::new(vec![(l, b), (r, t)], FLAGGED.stroke_width(w)),
                        PathElement::new(vec![(l, t), (r, b)], FLAGGED.stroke_width(w)),
                    ]
                }))
                .map_err(|e| e.to_string())?;
        });
        let label = scale.bar_label(&hm.z_label, &ok);
        colour_bar(&bar, &scale, &label)
    }
}
