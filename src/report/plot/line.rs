//! Line figures: one or more stacked panels sharing the x axis.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::format::{render, Draw};
use super::style::{title_area, DIVERGED, FALLEN, FAMILY, FLAGGED, PALETTE};
use super::ticks::{extent, log_axis, log_tick, padded, tick};
use crate::error::PlotError;

/// One curve: points (x, y); `None` is a gap (a diverged instance).
#[derive(Clone, Debug)]
pub(crate) struct Curve {
    pub name: String,
    pub points: Vec<(f64, Option<f64>)>,
    /// Draw markers at the points as well as the line.
    pub markers: bool,
}

/// One panel of a line figure.
#[derive(Clone, Debug)]
pub(crate) struct Panel {
    pub(crate) y_label: String,
    pub(crate) curves: Vec<Curve>,
    /// x positions of diverged instances (light grey bands).
    pub(crate) diverged_x: Vec<f64>,
    /// x positions of fallen instances (dark grey bands).
    pub fallen_x: Vec<f64>,
    /// Points not within `sim.rtol` (red open rings; on the bottom edge
    /// where the row has no value).
    pub flagged: Vec<(f64, Option<f64>)>,
    pub(crate) y_log: bool,
    /// Force y to include 0.
    pub(crate) y_from_zero: bool,
}

/// A line figure: panels stacked vertically, sharing the x axis.
#[derive(Clone, Debug)]
pub(crate) struct LineFigure {
    pub title: String,
    pub(crate) x_label: String,
    pub(crate) x_log: bool,
    pub(crate) panels: Vec<Panel>,
    /// A note under the title (e.g. the fixed values of other axes).
    pub(crate) subtitle: Option<String>,
}

/// Half-widths of bands around diverged x positions, from the spacing of
/// all x positions of the figure.
pub(super) fn bands(all_x: &[f64], diverged: &[f64], log: bool) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = all_x.iter().copied().filter(|v| v.is_finite()).collect();
    xs.sort_by(|a, b| a.total_cmp(b));
    xs.dedup();
    let f = |v: f64| if log { v.ln() } else { v };
    let g = |v: f64| if log { v.exp() } else { v };
    diverged
        .iter()
        .map(|&d| {
            let i = xs.iter().position(|&x| x == d);
            let (lo, hi) = match i {
                Some(i) => {
                    let left = if i > 0 { f(xs[i - 1]) } else { f(d) };
                    let right = if i + 1 < xs.len() { f(xs[i + 1]) } else { f(d) };
                    let hw = ((f(d) - left).max(right - f(d)) / 2.0).max(1e-12);
                    let l = if i > 0 {
                        (f(d) + left) / 2.0
                    } else {
                        f(d) - hw
                    };
                    let r = if i + 1 < xs.len() {
                        (f(d) + right) / 2.0
                    } else {
                        f(d) + hw
                    };
                    (l, r)
                }
                None => (f(d), f(d)),
            };
            (g(lo), g(hi))
        })
        .collect()
}

/// Draws a line figure.
pub(crate) fn line_figure(path: &Path, fig: &LineFigure) -> Result<(), PlotError> {
    let n = fig.panels.len().max(1) as u32;
    let size = (1000, 120 + 420 * n);
    render(path, size, fig)
}

impl LineFigure {
    /// Every x of the figure: the curves' points and the stopped rows.
    fn all_x(&self) -> Vec<f64> {
        self.panels
            .iter()
            .flat_map(|p| {
                p.curves
                    .iter()
                    .flat_map(|c| c.points.iter().map(|q| q.0))
                    .chain(p.diverged_x.iter().copied())
                    .chain(p.fallen_x.iter().copied())
            })
            .collect()
    }

    /// The x range the panels share: the values' extent, padded.
    fn x_range(&self, all_x: &[f64]) -> (f64, f64) {
        let (x0, x1) = extent(all_x.iter().copied(), self.x_log);
        if x0.is_finite() && x1 > x0 {
            if self.x_log {
                padded(x0, x1, true)
            } else {
                let d = (x1 - x0) * 0.02;
                (x0 - d, x1 + d)
            }
        } else {
            padded(x0, x1, self.x_log)
        }
    }
}

impl Panel {
    fn ys(&self) -> impl Iterator<Item = f64> + '_ {
        self.curves
            .iter()
            .flat_map(|c| c.points.iter().filter_map(|q| q.1))
    }

    /// The panel's y range: the values' extent, padded (from 0 with
    /// `y_from_zero`, not below it when no value is negative).
    fn y_range(&self) -> (f64, f64) {
        let (mut y0, y1) = extent(self.ys(), self.y_log);
        if self.y_from_zero && !self.y_log {
            y0 = y0.min(0.0);
        }
        let (y0, y1) = padded(y0, y1, self.y_log);
        if self.y_from_zero && !self.y_log && y0 < 0.0 && extent(self.ys(), false).0 >= 0.0 {
            (0.0, y1)
        } else {
            (y0, y1)
        }
    }

    /// Whether the panel has a legend (a named curve, a band, a ring).
    fn named(&self) -> bool {
        self.curves.iter().any(|c| !c.name.is_empty())
            || !self.diverged_x.is_empty()
            || !self.fallen_x.is_empty()
            || !self.flagged.is_empty()
    }
}

impl Draw for LineFigure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let fig = self;
        let body = title_area(&root, &fig.title, fig.subtitle.as_deref())?;
        let areas = body.split_evenly((fig.panels.len().max(1), 1));
        let all_x = fig.all_x();
        let (x0, x1) = fig.x_range(&all_x);
        for (k, (panel, area)) in fig.panels.iter().zip(areas.iter()).enumerate() {
            let (y0, y1) = panel.y_range();
            let x_desc = if k + 1 == fig.panels.len() {
                fig.x_label.as_str()
            } else {
                ""
            };
            with_coords!(fig.x_log, panel.y_log, x0..x1, y0..y1, |xr, yr| {
                let mut chart = ChartBuilder::on(area)
                    .margin_left(15)
                    .margin_right(30)
                    .margin_top(10)
                    .margin_bottom(5)
                    .x_label_area_size(55)
                    .y_label_area_size(95)
                    .build_cartesian_2d(xr, yr)
                    .map_err(|e| e.to_string())?;
                chart
                    .configure_mesh()
                    .x_desc(x_desc)
                    .y_desc(panel.y_label.as_str())
                    .axis_desc_style((FAMILY, 20))
                    .label_style((FAMILY, 16))
                    .x_label_formatter(&|v| if fig.x_log { log_tick(*v) } else { tick(*v) })
                    .y_label_formatter(&|v| if panel.y_log { log_tick(*v) } else { tick(*v) })
                    .light_line_style(RGBColor(238, 238, 238))
                    .max_light_lines(4)
                    .draw()
                    .map_err(|e| e.to_string())?;
                draw_bands(&mut chart, panel, &all_x, fig.x_log, (y0, y1))?;
                for (i, c) in panel.curves.iter().enumerate() {
                    draw_curve(&mut chart, c, PALETTE[i % PALETTE.len()], panel.y_log)?;
                }
                draw_flagged(&mut chart, panel, y0)?;
                if panel.named() {
                    chart
                        .configure_series_labels()
                        .position(SeriesLabelPosition::UpperRight)
                        .background_style(WHITE.mix(0.85))
                        .border_style(RGBColor(120, 120, 120))
                        .label_font((FAMILY, 16))
                        .draw()
                        .map_err(|e| e.to_string())?;
                }
            });
        }
        Ok(())
    }
}

/// The grey bands of the panel's fallen and diverged rows, over the whole
/// y range `(y0, y1)`, each kind named in the legend with its count.
fn draw_bands<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    panel: &Panel,
    all_x: &[f64],
    x_log: bool,
    (y0, y1): (f64, f64),
) -> Result<(), String> {
    for (xs, colour, what) in [
        (&panel.fallen_x, FALLEN, "fallen"),
        (&panel.diverged_x, DIVERGED, "diverged"),
    ] {
        let div = bands(all_x, xs, x_log);
        if !div.is_empty() {
            chart
                .draw_series(
                    div.iter().map(|&(l, r)| {
                        Rectangle::new([(l, y0), (r, y1)], colour.mix(0.6).filled())
                    }),
                )
                .map_err(|e| e.to_string())?
                .label(format!("{what} ({})", xs.len()))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 20, y + 6)], colour.filled())
                });
        }
    }
    Ok(())
}

/// A curve in `colour`: a line through each run of points without a gap
/// (a value missing, not finite, or not positive on a log axis), with
/// markers when asked (and on a run of one point); named once in the
/// legend.
fn draw_curve<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    c: &Curve,
    colour: RGBColor,
    y_log: bool,
) -> Result<(), String> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in &c.points {
        match y {
            Some(y) if y.is_finite() && (!y_log || y > 0.0) => {
                runs.last_mut().unwrap().push((x, y))
            }
            _ => {
                if !runs.last().unwrap().is_empty() {
                    runs.push(Vec::new())
                }
            }
        }
    }
    let mut first = true;
    for run in runs.iter().filter(|r| !r.is_empty()) {
        let s = chart
            .draw_series(LineSeries::new(
                run.iter().copied(),
                colour.stroke_width(if c.points.len() > 500 { 1 } else { 2 }),
            ))
            .map_err(|e| e.to_string())?;
        if first && !c.name.is_empty() {
            s.label(c.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        }
        first = false;
        if c.markers || run.len() == 1 {
            chart
                .draw_series(run.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Red open rings on the points not within rtol (on the bottom edge `y0`
/// where a row has no value to draw), named in the legend with their count.
fn draw_flagged<'a, DB: DrawingBackend + 'a, CT: CoordTranslate<From = (f64, f64)>>(
    chart: &mut ChartContext<'a, DB, CT>,
    panel: &Panel,
    y0: f64,
) -> Result<(), String> {
    if panel.flagged.is_empty() {
        return Ok(());
    }
    let at = |y: Option<f64>| match y {
        Some(y) if y.is_finite() && (!panel.y_log || y > 0.0) => y,
        _ => y0,
    };
    chart
        .draw_series(
            panel
                .flagged
                .iter()
                .map(|&(x, y)| Circle::new((x, at(y)), 6, FLAGGED.stroke_width(2))),
        )
        .map_err(|e| e.to_string())?
        .label(format!("not within rtol ({})", panel.flagged.len()))
        .legend(|(x, y)| Circle::new((x + 10, y), 6, FLAGGED.stroke_width(2)));
    Ok(())
}
