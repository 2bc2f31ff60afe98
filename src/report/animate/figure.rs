//! The paper's Fig. 1: the model schematic, the robot at t = 0 drawn from
//! `geometry::robot_geometry` (the animation's geometry), with the hips,
//! links, body springs and ground springs labelled.

use std::path::Path;

use nalgebra::Vector2;

use super::draw;
use super::geometry::robot_geometry;
use super::style::{Panel, Style};
use crate::backend::reference::ReferenceSim;
use crate::model::config::Config;

/// Fig. 1's panel size (px), before the legend strip.
const SIZE: (u32, u32) = (1000, 560);

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Draws `fig01-model.png` (and its SVG, as `plot::formats()` asks) into
/// `dir`; returns the files written.
pub(crate) fn draw_fig01(cfg: &Config, dir: &Path) -> Result<Vec<String>, String> {
    let p = &cfg.params;
    let mut sim = ReferenceSim::new(p, cfg.sim.dt);
    let rec = sim.step();
    let pose = robot_geometry(p, &rec);
    let style = Style {
        far_offset: Vector2::new(0.2, 0.12),
        labels: true,
        font: 14,
    };
    let panel = Panel {
        params: p,
        pose: &pose,
        caption: vec![
            "Fig. 1 The planar hexapod model at t = 0 (hexsweep's own geometry: docs/MODEL.md §2, §6)"
                .into(),
            format!(
                "six hip segments (body mass {} kg), legs of two links, {} gait (β = {}), hip height H_B = {} m, stroke pitch S_P = {} m; left front is leg 0",
                p.body_mass,
                if p.duty_factor == 0.5 { "tripod" } else { "wave" },
                p.duty_factor,
                p.body_height,
                p.stroke_pitch
            ),
        ],
        status: None,
    };
    let name = "fig01-model.png";
    let path = dir.join(name);
    let f = crate::report::plot::formats();
    let panels = [panel];
    if f.png {
        let (buf, w, h) = draw::render_rgb(&panels, 1, SIZE, &style)?;
        draw::write_png(&path, &buf, w, h)?;
    }
    if f.svg {
        let svg = draw::render_svg(&panels, 1, SIZE, &style)?;
        let svg_path = path.with_extension("svg");
        super::gif::write_file(&svg_path, svg.as_bytes()).map_err(err)?;
    }
    Ok(crate::report::plot::written(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig01_labels_the_hips_links_and_springs() {
        let dir = tempfile::tempdir().unwrap();
        let files = draw_fig01(&Config::default(), dir.path()).unwrap();
        assert_eq!(files, crate::report::plot::written("fig01-model.png"));
        for f in &files {
            assert!(dir.path().join(f).metadata().unwrap().len() > 1000, "{f}");
        }
        if let Some(svg) = files.iter().find(|f| f.ends_with(".svg")) {
            let text = std::fs::read_to_string(dir.path().join(svg)).unwrap();
            let doc = roxmltree::Document::parse(&text).unwrap();
            let words: String = doc
                .descendants()
                .filter(|n| n.is_text())
                .map(|n| n.text().unwrap_or(""))
                .collect::<Vec<_>>()
                .join("|");
            for want in [
                "hip 0",
                "hip 5",
                "thigh L1",
                "shank L2",
                "body springs",
                "ground springs",
                "cross springs",
            ] {
                assert!(words.contains(want), "{want} missing from {words}");
            }
        }
    }
}
