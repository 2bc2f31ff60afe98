//! PNG figures with plotters: line plots (one or more stacked panels), heat
//! maps with a colour bar, and scatter plots (the Pareto front).
//!
//! Text is drawn with DejaVu Sans, shipped in `assets/` and registered at
//! run time through plotters' `ab_glyph` feature, so no system font is
//! needed. Diverged instances are never drawn as values: heat-map cells are
//! grey and line plots get grey bands, both named in the legend or title.
//! Each PNG is written to a temporary name and renamed into place.
//!
//! One module per kind of figure (`line`, `heatmap`, `scatter`), with the
//! output formats and writing in `format`, the axes' ticks in `ticks`, the
//! font, colours and titles in `style` (the axis labels are the model's:
//! `model::indices::index_label`, `model::keys::key_label`); everything
//! public is re-exported here.

macro_rules! with_coords {
    ($xlog:expr, $ylog:expr, $xr:expr, $yr:expr, |$x:ident, $y:ident| $body:block) => {
        // an absurd range is refused before plotters sees it (its tick
        // search never ends on a range near f64::MAX)
        $crate::report::plot::ticks::drawable(&$xr, "x")?;
        $crate::report::plot::ticks::drawable(&$yr, "y")?;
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

mod format;
mod heatmap;
mod line;
mod scatter;
mod style;
pub(crate) mod ticks;

pub(crate) use format::encode_png;
pub(crate) use format::formats;
pub use format::{parse_formats, set_formats, written, Formats};
pub(crate) use heatmap::{heatmap, Heatmap};
pub(crate) use line::{line_figure, Curve, LineFigure, Panel};
pub use scatter::marker;
pub(crate) use scatter::{colour_scatter, scatter, Category, ColourScatter, Scatter};
pub use style::FALLEN;
pub(crate) use style::{init_font, stopped_note, FAMILY};
pub(crate) use ticks::wants_log;

#[cfg(test)]
pub(crate) mod tests;
