//! GIF writing with the `gif` crate: one fixed global palette (the drawing's
//! own colours, a grey ramp for the anti-aliased text, a 6×6×6 cube for the
//! rest), each frame after the first stored as the rectangle that changed,
//! unchanged pixels transparent over the previous frame. Frame delays are in
//! hundredths of a second, rounded cumulatively so that N frames last N/fps.

use std::path::Path;

use super::style::PALETTE_COLOURS;

/// The transparent index (not a colour of the palette).
const TRANSPARENT: u8 = 255;

/// The global palette: 255 colours and the transparent slot.
pub(crate) struct Palette {
    rgb: Vec<[u8; 3]>,
    /// Nearest palette index for each 5-bit-per-channel colour.
    lut: Vec<u8>,
}

impl Palette {
    /// The drawing's colours, 24 greys and the 6×6×6 cube.
    pub fn new() -> Self {
        let mut rgb: Vec<[u8; 3]> = PALETTE_COLOURS.to_vec();
        for g in 0..24u32 {
            let v = (g * 255 / 23) as u8;
            rgb.push([v, v, v]);
        }
        for r in 0..6u32 {
            for g in 0..6u32 {
                for b in 0..6u32 {
                    rgb.push([(r * 51) as u8, (g * 51) as u8, (b * 51) as u8]);
                }
            }
        }
        rgb.truncate(255);
        let lut = (0..32768u32)
            .map(|k| {
                let c = [
                    ((k >> 10) & 31) * 255 / 31,
                    ((k >> 5) & 31) * 255 / 31,
                    (k & 31) * 255 / 31,
                ];
                nearest(&rgb, c) as u8
            })
            .collect();
        let mut p = Palette { rgb, lut };
        // the drawing's exact colours map to themselves
        for (i, c) in PALETTE_COLOURS.iter().enumerate() {
            let k = p.key(c[0], c[1], c[2]);
            p.lut[k] = i as u8;
        }
        p
    }

    fn key(&self, r: u8, g: u8, b: u8) -> usize {
        ((r as usize >> 3) << 10) | ((g as usize >> 3) << 5) | (b as usize >> 3)
    }

    /// The palette as r, g, b bytes (256 entries, the last one unused).
    pub fn bytes(&self) -> Vec<u8> {
        let mut v: Vec<u8> = self.rgb.iter().flatten().copied().collect();
        v.resize(256 * 3, 0);
        v
    }

    /// Indices of an RGB buffer.
    pub fn index(&self, rgb: &[u8]) -> Vec<u8> {
        rgb.chunks_exact(3)
            .map(|c| self.lut[self.key(c[0], c[1], c[2])])
            .collect()
    }
}

impl Default for Palette {
    fn default() -> Self {
        Self::new()
    }
}

fn nearest(rgb: &[[u8; 3]], c: [u32; 3]) -> usize {
    let d = |p: &[u8; 3]| -> i64 {
        (0..3)
            .map(|k| {
                let e = p[k] as i64 - c[k] as i64;
                e * e
            })
            .sum()
    };
    (0..rgb.len()).min_by_key(|&i| d(&rgb[i])).unwrap_or(0)
}

/// The delay of frame j (hundredths of a second) at `fps`, cumulative
/// rounding: the first j frames last round(100·j/fps).
pub(crate) fn frame_delay(j: usize, fps: u32) -> u16 {
    let at = |n: usize| ((100 * n) as f64 / fps as f64).round() as i64;
    (at(j + 1) - at(j)).clamp(1, u16::MAX as i64) as u16
}

/// Builds the GIF in memory, frame by frame.
pub(crate) struct GifBuilder {
    palette: Palette,
    enc: gif::Encoder<Vec<u8>>,
    width: u16,
    height: u16,
    prev: Option<Vec<u8>>,
    frames: usize,
    fps: u32,
}

fn gerr(e: impl std::fmt::Display) -> String {
    format!("GIF encoding: {e}")
}

impl GifBuilder {
    pub fn new(width: u32, height: u32, fps: u32) -> Result<Self, String> {
        let palette = Palette::new();
        let (width, height) = (width as u16, height as u16);
        let mut enc =
            gif::Encoder::new(Vec::new(), width, height, &palette.bytes()).map_err(gerr)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(gerr)?;
        Ok(GifBuilder {
            palette,
            enc,
            width,
            height,
            prev: None,
            frames: 0,
            fps,
        })
    }

    /// Adds one frame given as RGB bytes (width × height × 3).
    pub(crate) fn push_rgb(&mut self, rgb: &[u8]) -> Result<(), String> {
        let idx = self.palette.index(rgb);
        let (w, h) = (self.width as usize, self.height as usize);
        let delay = frame_delay(self.frames, self.fps);
        let mut frame = gif::Frame {
            delay,
            dispose: gif::DisposalMethod::Keep,
            ..gif::Frame::default()
        };
        match &self.prev {
            None => {
                frame.width = self.width;
                frame.height = self.height;
                frame.buffer = std::borrow::Cow::Borrowed(&idx);
                self.enc.write_frame(&frame).map_err(gerr)?;
            }
            Some(prev) => {
                // the rectangle that changed (at least one pixel)
                let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
                for y in 0..h {
                    for x in 0..w {
                        if idx[y * w + x] != prev[y * w + x] {
                            x0 = x0.min(x);
                            x1 = x1.max(x);
                            y0 = y0.min(y);
                            y1 = y1.max(y);
                        }
                    }
                }
                if x0 > x1 {
                    (x0, y0, x1, y1) = (0, 0, 0, 0);
                }
                let mut buf = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let (a, b) = (idx[y * w + x], prev[y * w + x]);
                        buf.push(if a == b { TRANSPARENT } else { a });
                    }
                }
                frame.left = x0 as u16;
                frame.top = y0 as u16;
                frame.width = (x1 - x0 + 1) as u16;
                frame.height = (y1 - y0 + 1) as u16;
                frame.transparent = Some(TRANSPARENT);
                frame.buffer = std::borrow::Cow::Owned(buf);
                self.enc.write_frame(&frame).map_err(gerr)?;
            }
        }
        self.prev = Some(idx);
        self.frames += 1;
        Ok(())
    }

    /// The finished GIF's bytes.
    pub fn finish(self) -> Result<Vec<u8>, String> {
        self.enc.into_inner().map_err(gerr)
    }
}

/// Writes `bytes` to `path` through a temporary name (never a half file).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), crate::error::Error> {
    crate::store::atomic::write_atomic(path, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_add_up_to_the_frame_rate() {
        for fps in [1, 7, 10, 25, 30, 50] {
            let total: u32 = (0..fps as usize * 3)
                .map(|j| frame_delay(j, fps) as u32)
                .sum();
            assert_eq!(total, 300, "fps {fps}");
        }
        assert_eq!(frame_delay(0, 25), 4);
    }

    #[test]
    fn the_drawing_colours_are_exact_in_the_palette() {
        let p = Palette::new();
        for (i, c) in PALETTE_COLOURS.iter().enumerate() {
            assert_eq!(p.index(c)[0] as usize, i);
        }
        assert!(p.bytes().len() == 768);
    }
}
