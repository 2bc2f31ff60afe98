//! Unit tests of `kernel`.

use super::*;
use crate::backend::cpu::lanes::PORTABLE;
use crate::backend::cpu::leg::solve_leg;
use crate::model::dynamics::{mass_matrix, LegInertia};
use nalgebra::Vector4;

#[test]
fn schur_solve_matches_nalgebra_lu() {
    let mut ps = Vec::new();
    for l in 0..W {
        ps.push(Params {
            l1: 0.4 + 0.03 * l as f64,
            l2: 0.6 - 0.02 * l as f64,
            m1: 0.8 + 0.1 * l as f64,
            m2: 1.3 - 0.05 * l as f64,
            body_mass: 60.0 + 5.0 * l as f64,
            ..Params::default()
        });
    }
    let refs: Vec<&Params> = ps.iter().collect();
    let bp = BlockParams::new(&refs, 1e-4);
    let mut worst = 0.0f64;
    for trial in 0..200 {
        let mut qs = Vec::new();
        let mut rs = Vec::new();
        let (mut h, mut sc, mut r) = ([[0.0; W]; 4], [[0.0; W]; 3], [[0.0; W]; 4]);
        for (l, p) in ps.iter().enumerate() {
            let f = (trial * W + l) as f64;
            let q = Vector4::new(
                0.1,
                0.9,
                (f * 0.37).sin() * 1.5,
                -(f * 0.11).cos().abs() * 2.5,
            );
            let rhs = Vector4::new(
                (f * 0.7).sin() * 300.0,
                400.0 + (f * 0.3).cos() * 50.0,
                (f * 1.3).sin() * 200.0,
                (f * 0.9).cos() * 150.0,
            );
            let (s1, c1) = q[2].sin_cos();
            let (s12, c12) = (q[2] + q[3]).sin_cos();
            let c2 = q[3].cos();
            let ka = bp.ka.0[l];
            let kb = bp.kb.0[l];
            let hv = [ka * c1 + kb * c12, kb * c12, ka * s1 + kb * s12, kb * s12];
            let sv = [
                bp.s11c.0[l] + bp.s11k.0[l] * c2,
                bp.s12c.0[l] + bp.s12k.0[l] * c2,
                bp.s22.0[l],
            ];
            for c in 0..4 {
                h[c][l] = hv[c];
                r[c][l] = rhs[c];
            }
            for c in 0..3 {
                sc[c][l] = sv[c];
            }
            qs.push((LegInertia::new(p), q));
            rs.push(rhs);
        }
        let v = |a: [f64; W]| V::<PORTABLE>(a);
        let got = solve_leg(
            V::<PORTABLE>::load(&bp.inv_m),
            [v(h[0]), v(h[1]), v(h[2]), v(h[3])],
            [v(sc[0]), v(sc[1]), v(sc[2])],
            [v(r[0]), v(r[1]), v(r[2]), v(r[3])],
        );
        for l in 0..W {
            let (inertia, q) = &qs[l];
            let want = mass_matrix(inertia, q).lu().solve(&rs[l]).unwrap();
            for c in 0..4 {
                let e = (got[c].0[l] - want[c]).abs() / want.amax();
                worst = worst.max(e);
            }
        }
    }
    println!("schur solve worst error relative to max |q̈|: {worst:.3e}");
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn cycle_phase_is_accurate_for_large_k() {
    // Δt/T = 1e-5 exactly in decimal: the phase of step k is
    // (k mod 1e5)/1e5, computed exactly in integers
    let d = [1e-5; W];
    let mut worst_small = 0.0f64;
    let mut worst_large = 0.0f64;
    for k in (0..10_000_000_000u64)
        .step_by(9_999_991)
        .chain([99_999, 100_000, 100_001])
    {
        let got = cycle_phase::<PORTABLE>(k, &d).0[0];
        let want = (k % 100_000) as f64 / 1e5;
        let e = (got - want).abs().min(1.0 - (got - want).abs());
        assert!((0.0..1.0).contains(&got), "phase {got} at k = {k}");
        if k < 10_000_000 {
            worst_small = worst_small.max(e);
        } else {
            worst_large = worst_large.max(e);
        }
    }
    println!(
        "cycle phase worst abs error {worst_small:.3e} (k < 1e7), {worst_large:.3e} (k < 1e10)"
    );
    assert!(worst_small < 1e-12, "{worst_small:e}");
    assert!(worst_large < 1e-9, "{worst_large:e}");
}
