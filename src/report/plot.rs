//! PNG figures with plotters: line plots (one or more stacked panels), heat
//! maps with a colour bar, and scatter plots (the Pareto front).
//!
//! Text is drawn with DejaVu Sans, shipped in `assets/` and registered at
//! run time through plotters' `ab_glyph` feature, so no system font is
//! needed. Diverged instances are never drawn as values: heat-map cells are
//! grey and line plots get grey bands, both named in the legend or title.
//! Each PNG is written to a temporary name and renamed into place.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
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

/// A plotting error (drawing or writing the PNG).
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

fn perr(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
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

/// One curve: points (x, y); `None` is a gap (a diverged instance).
#[derive(Clone, Debug)]
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, Option<f64>)>,
    /// Draw markers at the points as well as the line.
    pub markers: bool,
}

/// One panel of a line figure.
#[derive(Clone, Debug)]
pub struct Panel {
    pub y_label: String,
    pub curves: Vec<Curve>,
    /// x positions of diverged instances (light grey bands).
    pub diverged_x: Vec<f64>,
    /// x positions of fallen instances (dark grey bands).
    pub fallen_x: Vec<f64>,
    pub y_log: bool,
    /// Force y to include 0.
    pub y_from_zero: bool,
}

/// A line figure: panels stacked vertically, sharing the x axis.
#[derive(Clone, Debug)]
pub struct LineFigure {
    pub title: String,
    pub x_label: String,
    pub x_log: bool,
    pub panels: Vec<Panel>,
    /// A note under the title (e.g. the fixed values of other axes).
    pub subtitle: Option<String>,
}

/// A heat map over a grid: `z[iy * xs.len() + ix]`.
#[derive(Clone, Debug)]
pub struct Heatmap {
    pub title: String,
    pub subtitle: Option<String>,
    pub x_label: String,
    pub y_label: String,
    pub z_label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub x_log: bool,
    pub y_log: bool,
    pub z: Vec<Option<f64>>,
    /// Per cell: a fallen instance (drawn dark grey; other empty cells of
    /// stopped instances light grey). Empty: none fallen.
    pub fallen: Vec<bool>,
}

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

macro_rules! with_coords {
    ($xlog:expr, $ylog:expr, $xr:expr, $yr:expr, |$x:ident, $y:ident| $body:block) => {
        match ($xlog, $ylog) {
            (false, false) => {
                let $x = $xr;
                let $y = $yr;
                $body
            }
            (true, false) => {
                let $x = log_axis($xr);
                let $y = $yr;
                $body
            }
            (false, true) => {
                let $x = $xr;
                let $y = log_axis($yr);
                $body
            }
            (true, true) => {
                let $x = log_axis($xr);
                let $y = log_axis($yr);
                $body
            }
        }
    };
}

/// A log axis over `r` with its ticks at 1-2-5 of every decade.
fn log_axis(
    r: std::ops::Range<f64>,
) -> plotters::coord::combinators::WithKeyPoints<plotters::coord::combinators::LogCoord<f64>> {
    use plotters::coord::combinators::BindKeyPoints;
    let ticks = log_ticks_125(r.start, r.end);
    r.log_scale().with_key_points(ticks)
}

/// The 1-2-5 values of every decade within [lo, hi] (lo > 0): the tick
/// positions of a log axis.
pub fn log_ticks_125(lo: f64, hi: f64) -> Vec<f64> {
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

fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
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

fn extent(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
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
pub fn wants_log(values: impl Iterator<Item = f64>, ratio: f64) -> bool {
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
pub fn log_tick(v: f64) -> String {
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
pub fn tick(v: f64) -> String {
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

fn encode_png(path: &Path, buf: &[u8], w: u32, h: u32) -> Result<(), PlotError> {
    let tmp = path.with_extension("png.tmp");
    let write = || -> Result<(), Box<dyn std::error::Error>> {
        let f = std::fs::File::create(&tmp)?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header()?;
        wr.write_image_data(buf)?;
        wr.finish()?;
        Ok(())
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(perr(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| perr(path, e))
}

/// A figure that draws itself on any plotters backend (PNG and SVG alike).
trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The formats every plot is written in (default: PNG and SVG).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Formats {
    pub png: bool,
    pub svg: bool,
}

impl Default for Formats {
    fn default() -> Self {
        Formats {
            png: true,
            svg: true,
        }
    }
}

static FORMATS: std::sync::Mutex<Formats> = std::sync::Mutex::new(Formats {
    png: true,
    svg: true,
});

/// Sets the formats the plots of this process are written in (`--format`).
pub fn set_formats(f: Formats) {
    *FORMATS.lock().unwrap_or_else(|e| e.into_inner()) = f;
}

/// The formats plots are written in now.
pub fn formats() -> Formats {
    *FORMATS.lock().unwrap_or_else(|e| e.into_inner())
}

/// The names written for a figure drawn as `png_name` (`E_av.png`): the
/// PNG and/or the SVG beside it, as `formats()` asks.
pub fn written(png_name: &str) -> Vec<String> {
    let f = formats();
    let mut v = Vec::new();
    if f.png {
        v.push(png_name.to_string());
    }
    if f.svg {
        v.push(
            Path::new(png_name)
                .with_extension("svg")
                .display()
                .to_string(),
        );
    }
    v
}

/// Parses `--format png,svg`.
pub fn parse_formats(s: &str) -> Result<Formats, String> {
    let mut f = Formats {
        png: false,
        svg: false,
    };
    for part in s.split(',').map(str::trim) {
        match part {
            "png" => f.png = true,
            "svg" => f.svg = true,
            other => {
                return Err(format!(
                    "unknown format `{other}` (expected png, svg or png,svg)"
                ))
            }
        }
    }
    Ok(f)
}

/// Writes `fig` to `path` (a `.png` name) as PNG and, beside it, as SVG
/// (text as text), as `formats()` asks.
fn render(path: &Path, (w, h): (u32, u32), fig: &impl Draw) -> Result<(), PlotError> {
    init_font();
    let f = formats();
    if f.png {
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(path, e))?;
            fig.draw(root.clone()).map_err(|e| perr(path, e))?;
            root.present().map_err(|e| perr(path, e))?;
        }
        encode_png(path, &buf, w, h)?;
    }
    if f.svg {
        let svg_path = path.with_extension("svg");
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(&svg_path, e))?;
            fig.draw(root.clone()).map_err(|e| perr(&svg_path, e))?;
            root.present().map_err(|e| perr(&svg_path, e))?;
        }
        crate::store::chunked::write_atomic(&svg_path, text.as_bytes())
            .map_err(|e| perr(&svg_path, e))?;
    }
    Ok(())
}

fn title_area<DB: DrawingBackend>(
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

fn wrap(s: &str, width: usize) -> Vec<String> {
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

/// Half-widths of bands around diverged x positions, from the spacing of
/// all x positions of the figure.
fn bands(all_x: &[f64], diverged: &[f64], log: bool) -> Vec<(f64, f64)> {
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
pub fn line_figure(path: &Path, fig: &LineFigure) -> Result<(), PlotError> {
    let n = fig.panels.len().max(1) as u32;
    let size = (1000, 120 + 420 * n);
    render(path, size, fig)
}

impl Draw for LineFigure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let fig = self;
        let body = title_area(&root, &fig.title, fig.subtitle.as_deref())?;
        let areas = body.split_evenly((fig.panels.len().max(1), 1));
        let all_x: Vec<f64> = fig
            .panels
            .iter()
            .flat_map(|p| {
                p.curves
                    .iter()
                    .flat_map(|c| c.points.iter().map(|q| q.0))
                    .chain(p.diverged_x.iter().copied())
                    .chain(p.fallen_x.iter().copied())
            })
            .collect();
        let (x0, x1) = extent(all_x.iter().copied(), fig.x_log);
        let (x0, x1) = if x0.is_finite() && x1 > x0 {
            if fig.x_log {
                padded(x0, x1, true)
            } else {
                let d = (x1 - x0) * 0.02;
                (x0 - d, x1 + d)
            }
        } else {
            padded(x0, x1, fig.x_log)
        };
        for (k, (panel, area)) in fig.panels.iter().zip(areas.iter()).enumerate() {
            let ys = panel
                .curves
                .iter()
                .flat_map(|c| c.points.iter().filter_map(|q| q.1));
            let (mut y0, y1) = extent(ys, panel.y_log);
            if panel.y_from_zero && !panel.y_log {
                y0 = y0.min(0.0);
            }
            let (y0, y1) = padded(y0, y1, panel.y_log);
            let (y0, y1) = if panel.y_from_zero
                && !panel.y_log
                && y0 < 0.0
                && extent(
                    panel
                        .curves
                        .iter()
                        .flat_map(|c| c.points.iter().filter_map(|q| q.1)),
                    false,
                )
                .0 >= 0.0
            {
                (0.0, y1)
            } else {
                (y0, y1)
            };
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
                for (xs, colour, what) in [
                    (&panel.fallen_x, FALLEN, "fallen"),
                    (&panel.diverged_x, DIVERGED, "diverged"),
                ] {
                    let div = bands(&all_x, xs, fig.x_log);
                    if !div.is_empty() {
                        chart
                            .draw_series(div.iter().map(|&(l, r)| {
                                Rectangle::new([(l, y0), (r, y1)], colour.mix(0.6).filled())
                            }))
                            .map_err(|e| e.to_string())?
                            .label(format!("{what} ({})", xs.len()))
                            .legend(move |(x, y)| {
                                Rectangle::new([(x, y - 6), (x + 20, y + 6)], colour.filled())
                            });
                    }
                }
                for (i, c) in panel.curves.iter().enumerate() {
                    let colour = PALETTE[i % PALETTE.len()];
                    // split into runs without gaps
                    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                    for &(x, y) in &c.points {
                        match y {
                            Some(y) if y.is_finite() && (!panel.y_log || y > 0.0) => {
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
                                .draw_series(
                                    run.iter().map(|&p| Circle::new(p, 3, colour.filled())),
                                )
                                .map_err(|e| e.to_string())?;
                        }
                    }
                }
                let named = panel.curves.iter().any(|c| !c.name.is_empty())
                    || !panel.diverged_x.is_empty()
                    || !panel.fallen_x.is_empty();
                if named {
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

fn cell_edges(v: &[f64], log: bool) -> Vec<f64> {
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

/// Colour scaling: linear, or log10 when the values span more than two
/// decades (and are all positive).
fn colour_scale(values: &[f64]) -> (f64, f64, bool) {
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

/// Draws a heat map with a colour bar; diverged cells light grey, fallen
/// ones dark grey.
pub fn heatmap(path: &Path, hm: &Heatmap) -> Result<(), PlotError> {
    render(path, (1100, 900), hm)
}

impl Draw for Heatmap {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let hm = self;
        let is_fallen = |k: usize| hm.fallen.get(k).copied().unwrap_or(false);
        let n_fallen = (0..hm.z.len()).filter(|&k| is_fallen(k)).count();
        let n_div = hm.z.iter().filter(|v| v.is_none()).count() - n_fallen;
        let mut title = hm.title.clone();
        if n_div + n_fallen > 0 {
            title.push_str(&format!(
                " — {} of {}",
                stopped_note(n_div, n_fallen, true),
                hm.z.len()
            ));
        }
        let body = title_area(&root, &title, hm.subtitle.as_deref())?;
        let (main, bar) = body.split_horizontally(body.dim_in_pixel().0 - 190);
        let ok: Vec<f64> =
            hm.z.iter()
                .filter_map(|v| *v)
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
                        Some(v) if v.is_finite() => viridis(frac(*v)),
                        _ if is_fallen(k) => FALLEN,
                        _ => DIVERGED,
                    };
                    Rectangle::new(
                        [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                        colour.filled(),
                    )
                }))
                .map_err(|e| e.to_string())?;
        });
        let label = if colour_range(&ok).2 {
            format!("{} (0.5–99.5 % range)", hm.z_label)
        } else {
            hm.z_label.clone()
        };
        colour_bar(&bar, z0, z1, zlog, &label)
    }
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

fn colour_bar<DB: DrawingBackend>(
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

/// The unit of an index, for axis labels.
pub fn index_unit(name: &str) -> &'static str {
    match name {
        "E_av" => "J/m",
        "T_L" => "N·m·s^½/m",
        "F_L" => "N·s^½/m",
        "tau_p" => "N·m",
        _ => "m",
    }
}

/// A label for an index: its symbol and unit, e.g. `ε_xH (m)`.
pub fn index_label(name: &str) -> String {
    let sym = match name {
        "E_av" => "E_av",
        "T_L" => "T_L",
        "F_L" => "F_L",
        "tau_p" => "τ_p",
        "eps_xH" => "ε_xH",
        "eps_yH" => "ε_yH",
        "eps_xF" => "ε_xF",
        "eps_yF" => "ε_yF",
        other => other,
    };
    format!("{sym} ({})", index_unit(name))
}

/// A label for a config key, with the paper's symbol where it has one.
pub fn key_label(key: &str) -> String {
    let (sym, unit) = match key {
        "control.kf_low" => ("Kf_low", ""),
        "control.kf_high" => ("Kf_high", ""),
        "control.foot_threshold" => ("y_F0", "m"),
        "control.kp" => ("Kp", "N·m/rad"),
        "control.kd" => ("Kd", "N·m·s/rad"),
        "control.tau_max" => ("τ_max", "N·m"),
        "gait.velocity" => ("V_F", "m/s"),
        "gait.step_length" => ("L_S", "m"),
        "gait.duty_factor" => ("β", ""),
        "gait.body_height" => ("H_B", "m"),
        "gait.foot_clearance" => ("F_C", "m"),
        "gait.foot_offset" => ("O", "m"),
        "robot.l1" => ("L1", "m"),
        "robot.l2" => ("L2", "m"),
        "robot.m1" => ("M1", "kg"),
        "robot.m2" => ("M2", "kg"),
        "robot.body_mass" => ("M_b", "kg"),
        "robot.stroke_pitch" => ("S_P", "m"),
        k if k.ends_with(".kx") || k.ends_with(".ky") => ("", "N/m"),
        k if k.ends_with(".bx") || k.ends_with(".by") => ("", "N·s/m"),
        _ => ("", ""),
    };
    match (sym.is_empty(), unit.is_empty()) {
        (true, true) => key.to_string(),
        (true, false) => format!("{key} ({unit})"),
        (false, true) => format!("{sym} ({key})"),
        (false, false) => format!("{sym} ({key}, {unit})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_png(path: &Path) -> bool {
        let b = std::fs::read(path).unwrap();
        b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n")
    }

    #[test]
    fn figures_render_to_valid_pngs_without_system_fonts() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("line.png");
        let fig = LineFigure {
            title: "A line figure".into(),
            x_label: "Kf_low".into(),
            x_log: false,
            subtitle: Some("note".into()),
            panels: vec![Panel {
                y_label: "ε_xH (m)".into(),
                curves: vec![Curve {
                    name: "cycloid".into(),
                    points: vec![(0.0, None), (0.5, Some(1.0)), (1.0, Some(2.0))],
                    markers: true,
                }],
                diverged_x: vec![0.0],
                fallen_x: vec![],
                y_log: false,
                y_from_zero: true,
            }],
        };
        line_figure(&p, &fig).unwrap();
        assert!(is_png(&p));
        let p = dir.path().join("heat.png");
        heatmap(
            &p,
            &Heatmap {
                title: "A heat map".into(),
                subtitle: None,
                x_label: "x".into(),
                y_label: "y".into(),
                z_label: "z".into(),
                xs: vec![1.0, 10.0, 100.0],
                ys: vec![0.0, 1.0],
                x_log: true,
                y_log: false,
                z: vec![None, Some(1.0), Some(2.0), Some(3.0), Some(4.0), None],
                fallen: vec![false, false, false, false, false, true],
            },
        )
        .unwrap();
        assert!(is_png(&p));
        assert!(!dir.path().join("heat.png.tmp").exists());
    }

    #[test]
    fn colour_range_clips_rare_outliers_only() {
        let mut v: Vec<f64> = (0..1000).map(|i| 300.0 + i as f64).collect();
        assert_eq!(colour_range(&v), (300.0, 1299.0, false));
        v[3] = 1e6;
        let (lo, hi, clipped) = colour_range(&v);
        assert!(clipped && hi < 1300.0 && lo >= 300.0, "{lo} {hi}");
    }

    #[test]
    fn ticks_are_compact() {
        assert_eq!(tick(-2.2e-16), "0");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(2000.0), "2000");
        assert_eq!(tick(1e-5), "1e-5");
        assert_eq!(log_tick(3000.0), "3000");
        assert_eq!(log_tick(7000.0), "");
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
    }

    #[test]
    fn log_ticks_are_1_2_5_in_every_decade() {
        for decades in 1..=6 {
            let (lo, hi) = (3.0, 3.0 * 10f64.powi(decades));
            let t = log_ticks_125(lo, hi);
            assert!(t.len() >= 3 * decades as usize - 1, "{decades}: {t:?}");
            for x in &t {
                assert!(*x >= lo && *x <= hi);
                let label = log_tick(*x);
                let m = x / 10f64.powf(x.log10().floor());
                assert!([1.0, 2.0, 5.0].iter().any(|c| (m - c).abs() < 1e-9), "{x}");
                assert!(!label.is_empty(), "{x} unlabelled");
            }
            // every decade has its 1, 2 and 5 (inside the range)
            for d in 1..decades {
                for m in [1.0, 2.0, 5.0] {
                    let x = m * 10f64.powi(d);
                    assert!(t.iter().any(|v| (v / x - 1.0).abs() < 1e-12), "{x} missing");
                }
            }
        }
        // tau_p from 200 to 1000 N·m: 200, 500, 1000 (a label below 1000)
        assert_eq!(log_ticks_125(190.0, 1010.0), vec![200.0, 500.0, 1000.0]);
    }

    #[test]
    fn diverged_bands_cover_their_cells() {
        let b = bands(&[0.0, 0.1, 0.2], &[0.0], false);
        assert!((b[0].0 + 0.05).abs() < 1e-12 && (b[0].1 - 0.05).abs() < 1e-12);
    }
}
