use std::path::Path;

use plotters::prelude::*;

use super::line::bands;
use super::style::{viridis, ColourScale};
use super::ticks::{log_tick, log_ticks_125, tick};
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
            flagged: vec![],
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
            flagged: vec![],
        },
    )
    .unwrap();
    assert!(is_png(&p));
    assert!(!dir.path().join("heat.png.tmp").exists());
}

/// All `<text>` of an SVG, joined by newlines.
pub(crate) fn svg_text(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{e}"));
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            n.descendants()
                .filter(|t| t.is_text())
                .filter_map(|t| t.text())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn colour_scale_over_three_decades_is_log() {
    let v: Vec<f64> = (0..=300).map(|i| 10f64.powf(i as f64 / 100.0)).collect();
    let s = ColourScale::choose(&v);
    assert_eq!(
        s,
        ColourScale::Log {
            lo: 1.0,
            hi: 1000.0
        }
    );
    assert_eq!(s.label_suffix(), " — log scale");
    assert!((s.fraction(10f64.powf(1.5)) - 0.5).abs() < 1e-12);
    assert_eq!(s.fraction(0.0), 0.0);
    assert_eq!(s.fraction(1e9), 1.0);
}

#[test]
fn colour_scale_clips_two_outliers_among_300_to_600() {
    let mut v: Vec<f64> = (0..200).map(|i| 300.0 + 300.0 * i as f64 / 199.0).collect();
    v.extend([5000.0, 5000.0]);
    let s = ColourScale::choose(&v);
    let ColourScale::Clipped { lo, hi } = s else {
        panic!("{s:?}");
    };
    assert!(
        (300.0..320.0).contains(&lo) && (580.0..=600.0).contains(&hi),
        "{lo} {hi}"
    );
    assert_eq!(s.label_suffix(), " — clipped to 2–98 %");
    assert_eq!(s.fraction(5000.0), 1.0);
    assert_eq!(s.fraction(100.0), 0.0);
    assert!((s.fraction((lo + hi) / 2.0) - 0.5).abs() < 1e-12);
    let label = s.bar_label("E_av (J/m)", &v);
    assert!(
        label.starts_with("E_av (J/m) — clipped to 2–98 % ("),
        "{label}"
    );
    assert!(
        label.contains(&format!("4 ≥ {}", tick(hi.round()))),
        "{label}"
    );
}

#[test]
fn colour_scale_of_uniform_values_is_their_range() {
    let v: Vec<f64> = (0..=400).map(|i| 1.0 + i as f64 / 100.0).collect();
    let s = ColourScale::choose(&v);
    assert_eq!(s, ColourScale::Linear { lo: 1.0, hi: 5.0 });
    assert_eq!(s.label_suffix(), "");
    assert_eq!(s.bar_label("z", &v), "z");
    // a few values, and one value, and none
    assert_eq!(
        ColourScale::choose(&[1.0, 5.0, 3.0]),
        ColourScale::Linear { lo: 1.0, hi: 5.0 }
    );
    assert_eq!(
        ColourScale::choose(&[2.0, f64::NAN]),
        ColourScale::Linear { lo: 1.5, hi: 2.5 }
    );
    assert_eq!(
        ColourScale::choose(&[]),
        ColourScale::Linear { lo: 0.0, hi: 1.0 }
    );
    // negative values are never log
    let v: Vec<f64> = (0..=300).map(|i| -(10f64.powf(i as f64 / 100.0))).collect();
    assert!(!matches!(ColourScale::choose(&v), ColourScale::Log { .. }));
}

#[test]
fn heat_map_with_an_outlier_says_it_is_clipped() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("E_av.png");
    let (nx, ny) = (16, 16);
    let mut z: Vec<Option<f64>> = (0..nx * ny)
        .map(|k| Some(300.0 + 300.0 * (k % nx) as f64 / (nx - 1) as f64 + (k / nx) as f64))
        .collect();
    z[0] = Some(5000.0);
    z[1] = None;
    let mut fallen = vec![false; nx * ny];
    fallen[2] = true;
    z[2] = None;
    let hm = Heatmap {
        title: "E_av over Kf_low × Kf_high".into(),
        subtitle: None,
        x_label: "Kf_low".into(),
        y_label: "Kf_high".into(),
        z_label: "E_av (J/m)".into(),
        xs: (0..nx).map(|i| i as f64 / (nx - 1) as f64).collect(),
        ys: (0..ny).map(|i| i as f64 / (ny - 1) as f64).collect(),
        x_log: false,
        y_log: false,
        z,
        fallen,
        flagged: vec![],
    };
    heatmap(&p, &hm).unwrap();
    assert!(is_png(&p));
    let text = svg_text(&p.with_extension("svg"));
    // the 5000 J/m cell is among those drawn in the top colour
    assert!(text.contains("E_av (J/m) — clipped to 2–98 % ("), "{text}");
    assert!(text.contains(" ≥ 6") && text.contains(" ≤ 3"), "{text}");
    assert!(
        text.contains("fallen (1)") && text.contains("diverged (1)"),
        "{text}"
    );
    // a log-scale colour scatter: its bar has 1-2-5 ticks
    let p = dir.path().join("tau_p.png");
    let cs = ColourScatter {
        title: "tau_p".into(),
        subtitle: None,
        x_label: "x".into(),
        y_label: "y".into(),
        z_label: "τ_p (N·m)".into(),
        x_log: false,
        y_log: false,
        points: (0..100)
            .map(|i| {
                (
                    i as f64,
                    (i * 7 % 13) as f64,
                    Some(10f64.powf(i as f64 / 33.0)),
                )
            })
            .collect(),
        fallen: vec![],
        flagged: vec![],
    };
    colour_scatter(&p, &cs).unwrap();
    let text = svg_text(&p.with_extension("svg"));
    assert!(text.contains("τ_p (N·m) — log scale"), "{text}");
    for t in ["2", "5", "10", "20", "50", "100", "200", "500"] {
        assert!(
            text.lines().any(|l| l.trim() == t),
            "tick {t} missing: {text}"
        );
    }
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
