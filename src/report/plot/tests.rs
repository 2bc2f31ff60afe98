use std::path::Path;

use plotters::prelude::*;

use super::line::bands;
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
