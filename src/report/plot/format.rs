//! The output formats (PNG and/or SVG) and the writing of a figure in them.

use crate::error::PlotError;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::init_font;

pub(super) fn perr(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes an RGB buffer as a PNG, through a temporary name (a fresh one,
/// created exclusively: `store::atomic`; only a regular file is replaced),
/// for the plots and the animation's stills and Fig. 1.
pub(crate) fn encode_png(path: &Path, buf: &[u8], w: u32, h: u32) -> Result<(), PlotError> {
    crate::store::atomic::write_with(path, |out, tmp| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let fail = |e: png::EncodingError| crate::error::Error::output(tmp, e);
        let mut wr = enc.write_header().map_err(fail)?;
        wr.write_image_data(buf).map_err(fail)?;
        wr.finish().map_err(fail)
    })
    .map_err(|e| perr(path, plain(e, path)))
}

/// An error's message without its path when it names `path` (the plot
/// error names it once).
fn plain(e: crate::error::Error, path: &Path) -> String {
    let s = e.to_string();
    let p = format!("{}: ", path.display());
    s.strip_prefix(&p).map(str::to_string).unwrap_or(s)
}

/// A figure that draws itself on any plotters backend (PNG and SVG alike).
pub(super) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The formats every plot is written in (default: PNG and SVG).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Formats {
    /// Write each plot as a PNG.
    pub png: bool,
    /// Write each plot as an SVG.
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
pub(crate) fn formats() -> Formats {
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
pub(super) fn render(path: &Path, (w, h): (u32, u32), fig: &impl Draw) -> Result<(), PlotError> {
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
        crate::store::atomic::write_atomic(&svg_path, text.as_bytes())
            .map_err(|e| perr(&svg_path, plain(e, &svg_path)))?;
    }
    Ok(())
}
