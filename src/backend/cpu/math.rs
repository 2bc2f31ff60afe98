//! Branch-free f64 elementary functions on lanes: polynomial sin/cos (three-
//! part Cody–Waite reduction to [−π/4, π/4], Cephes double minimax
//! polynomials), atan2 (three-interval reduction, Cephes rational
//! approximation) and acos (through atan2). No libm calls and no branches,
//! so the lane loops vectorise. Accuracy (tested below against std, on the
//! same inputs): sin/cos within 3e-16 absolute for |x| ≤ 4 and 1e-15 for
//! |x| ≤ 1e3, sin/cos of quarter turns within 1e-15 of std on v·π/2,
//! atan2 and acos within 4.5e-16 absolute (2e-15 within 1e-8 of ±1).

// The Cephes coefficients are quoted with the digits they were published with.
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

use super::lanes::{V, W};

const FRAC_PI_2: f64 = std::f64::consts::FRAC_PI_2;
const FRAC_PI_4: f64 = std::f64::consts::FRAC_PI_4;
const PI: f64 = std::f64::consts::PI;
// π/2 in three parts (Cephes DP1..3, doubled); q·PIO2_1 is exact for
// |q| < 2^27.
const PIO2_1: f64 = 1.570_796_251_296_997_070_31;
const PIO2_2: f64 = 7.549_789_415_861_596_353_36e-8;
const PIO2_3: f64 = 5.390_302_858_158_119_052_90e-15;

#[inline(always)]
fn poly<const F: u8>(z: V<F>, c: &[f64]) -> V<F> {
    let mut p = V::splat(c[0]);
    for &k in &c[1..] {
        p = p.mul_add(z, V::splat(k));
    }
    p
}

/// 1.5·2^52: for |y| < 2^50, y + MAGIC rounds y to an integer q held in the
/// low bits of the sum's mantissa (two's complement modulo 4).
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// sin and cos of r + q·π/2, for |r| ≤ π/4, where `t` = q + MAGIC: the
/// quadrant q mod 4 is read from the bits of t (swap sin and cos for odd
/// q, negate sin for q mod 4 ∈ {2, 3}, cos for q mod 4 ∈ {1, 2}).
#[inline(always)]
fn sincos_reduced<const F: u8>(r: V<F>, t: V<F>) -> (V<F>, V<F>) {
    const SIN: [f64; 6] = [
        1.589_623_015_765_465_680_60e-10,
        -2.505_074_776_285_780_728_66e-8,
        2.755_731_362_138_572_452_13e-6,
        -1.984_126_982_958_953_859_96e-4,
        8.333_333_333_322_118_588_78e-3,
        -1.666_666_666_666_663_072_95e-1,
    ];
    const COS: [f64; 6] = [
        -1.135_853_652_138_768_173_00e-11,
        2.087_570_084_197_473_167_78e-9,
        -2.755_731_417_929_673_881_12e-7,
        2.480_158_728_885_170_453_48e-5,
        -1.388_888_888_887_305_641_16e-3,
        4.166_666_666_666_659_292_18e-2,
    ];
    let z = r * r;
    let sr = (r * z).mul_add(poly(z, &SIN), r);
    let cr = (z * z).mul_add(poly(z, &COS), z.neg_mul_add(V::splat(0.5), V::splat(1.0)));
    let mut s = [0.0; W];
    let mut c = [0.0; W];
    for l in 0..W {
        let q = t.0[l].to_bits();
        let odd = (q & 1).wrapping_neg();
        let (sb, cb) = (sr.0[l].to_bits(), cr.0[l].to_bits());
        let s_bits = (sb & !odd) | (cb & odd);
        let c_bits = (cb & !odd) | (sb & odd);
        s[l] = f64::from_bits(s_bits ^ ((q & 2) << 62));
        c[l] = f64::from_bits(c_bits ^ ((q.wrapping_add(1) & 2) << 62));
    }
    (V(s), V(c))
}

/// (sin x, cos x), for |x| < 1e8 (larger arguments give finite nonsense).
#[inline(always)]
pub(crate) fn sincos<const F: u8>(x: V<F>) -> (V<F>, V<F>) {
    let t = (x * std::f64::consts::FRAC_2_PI) + MAGIC;
    let q = t - MAGIC;
    let r = q.neg_mul_add(V::splat(PIO2_1), x);
    let r = q.neg_mul_add(V::splat(PIO2_2), r);
    let r = q.neg_mul_add(V::splat(PIO2_3), r);
    sincos_reduced(r, t)
}

/// (sin(π/2·v), cos(π/2·v)), reduced exactly in v (for |v| < 2^50):
/// sin(2πu), cos(2πu) is `sincos_quarter(4u)`.
#[inline(always)]
pub(crate) fn sincos_quarter<const F: u8>(v: V<F>) -> (V<F>, V<F>) {
    let t = v + MAGIC;
    let r = (v - (t - MAGIC)) * FRAC_PI_2;
    sincos_reduced(r, t)
}

/// atan2(y, x) in (−π, π] (atan2(0, 0) = 0).
#[inline(always)]
pub(crate) fn atan2<const F: u8>(y: V<F>, x: V<F>) -> V<F> {
    const P: [f64; 5] = [
        -8.750_608_600_031_904_122_785e-1,
        -1.615_753_718_733_365_076_637e1,
        -7.500_855_792_314_704_667_340e1,
        -1.228_866_684_490_136_173_410e2,
        -6.485_021_904_942_025_371_773e1,
    ];
    const Q: [f64; 6] = [
        1.0,
        2.485_846_490_142_306_297_962e1,
        1.650_270_098_316_988_542_046e2,
        4.328_810_604_912_902_668_951e2,
        4.853_903_996_359_136_964_868e2,
        1.945_506_571_482_613_964_425e2,
    ];
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    let ax = x.abs();
    let ay = y.abs();
    // t = ay/ax reduced: > tan(3π/8): π/2 + atan(−ax/ay);
    // > 0.66: π/4 + atan((ay − ax)/(ay + ax))
    let hi = ay.gt(ax * 2.414_213_562_373_095_048_80);
    let mid = ay.gt(ax * 0.66);
    let num = hi.select(-ax, mid.select(ay - ax, ay));
    let den = hi.select(ay, mid.select(ay + ax, ax));
    let den = den.eq(V::splat(0.0)).select(V::splat(1.0), den);
    let off = hi.select(
        V::splat(FRAC_PI_2 + MOREBITS),
        mid.select(V::splat(FRAC_PI_4 + 0.5 * MOREBITS), V::splat(0.0)),
    );
    let t = num / den;
    let z = t * t;
    let pq = z * poly(z, &P) / poly(z, &Q);
    let r = off + t.mul_add(pq, t);
    let r = x.lt(V::splat(0.0)).select(V::splat(PI) - r, r);
    r.xor_sign(y)
}

/// acos(x) = atan2(√((1 − x)(1 + x)), x), for x in [−1, 1]. (The kernel
/// writes this formula out, since it needs √(1 − c²) itself.)
#[allow(dead_code)]
#[inline(always)]
pub(crate) fn acos<const F: u8>(x: V<F>) -> V<F> {
    let one = V::splat(1.0);
    atan2(((one - x) * (one + x)).sqrt(), x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu::lanes::PORTABLE;

    type P = V<0>;

    fn chunks(xs: &[f64]) -> impl Iterator<Item = (P, &[f64])> {
        xs.chunks_exact(W).map(|c| (V(c.try_into().unwrap()), c))
    }

    fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n * W)
            .map(|i| lo + (hi - lo) * i as f64 / (n * W - 1) as f64)
            .collect()
    }

    fn worst_sincos(xs: &[f64]) -> f64 {
        let mut worst = 0.0f64;
        for (v, c) in chunks(xs) {
            let (s, co) = sincos(v);
            for l in 0..W {
                worst = worst.max((s.0[l] - c[l].sin()).abs());
                worst = worst.max((co.0[l] - c[l].cos()).abs());
            }
        }
        worst
    }

    #[test]
    fn sincos_matches_std() {
        let near = worst_sincos(&grid(-4.0, 4.0, 40_000));
        let far = worst_sincos(&grid(-1e3, 1e3, 40_000));
        println!("sincos worst abs error: {near:.3e} (|x| <= 4), {far:.3e} (|x| <= 1e3)");
        assert!(near < 3e-16, "{near:e}");
        assert!(far < 1e-15, "{far:e}");
    }

    #[test]
    fn sincos_quarter_matches_std() {
        let xs = grid(0.0, 4.0, 40_000);
        let mut worst = 0.0f64;
        for (v, c) in chunks(&xs) {
            let (s, co) = sincos_quarter(v);
            for l in 0..W {
                let x = c[l] * std::f64::consts::FRAC_PI_2;
                worst = worst.max((s.0[l] - x.sin()).abs());
                worst = worst.max((co.0[l] - x.cos()).abs());
            }
        }
        // (the f64 product v·π/2 given to std is itself rounded, by up to
        // half an ulp of 2π)
        println!("sincos_quarter worst abs error {worst:.3e}");
        assert!(worst < 1e-15, "{worst:e}");
    }

    #[test]
    fn atan2_matches_std() {
        let mut ys = Vec::new();
        let mut xs = Vec::new();
        let n = 4000 * W;
        for i in 0..n {
            let ang = -3.2 + 6.4 * i as f64 / n as f64;
            for rad in [1e-3, 0.7, 3.0] {
                ys.push(rad * ang.sin());
                xs.push(rad * ang.cos());
            }
        }
        for (y, x) in [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 0.0)] {
            ys.push(y);
            xs.push(x);
        }
        while ys.len() % W != 0 {
            ys.push(1.0);
            xs.push(1.0);
        }
        let mut worst = 0.0f64;
        for (yc, xc) in ys.chunks_exact(W).zip(xs.chunks_exact(W)) {
            let r = atan2(
                V::<PORTABLE>(yc.try_into().unwrap()),
                V::<PORTABLE>(xc.try_into().unwrap()),
            );
            for l in 0..W {
                let want = yc[l].atan2(xc[l]);
                let e = (r.0[l] - want).abs();
                // atan2(±0, −1) is ±π: both are right
                let e = e.min((e - 2.0 * PI).abs());
                worst = worst.max(e);
            }
        }
        println!("atan2 worst abs error {worst:.3e}");
        assert!(worst < 4.5e-16, "{worst:e}");
    }

    #[test]
    fn acos_matches_std() {
        let mut xs = grid(-1.0, 1.0, 40_000);
        xs[0] = -1.0;
        let last = xs.len() - 1;
        xs[last] = 1.0;
        let mut worst = 0.0f64;
        let mut worst_edge = 0.0f64;
        for (v, c) in chunks(&xs) {
            let r = acos(v);
            for l in 0..W {
                let e = (r.0[l] - c[l].acos()).abs();
                if 1.0 - c[l].abs() < 1e-8 {
                    worst_edge = worst_edge.max(e);
                } else {
                    worst = worst.max(e);
                }
            }
        }
        println!("acos worst abs error {worst:.3e} ({worst_edge:.3e} near ±1)");
        assert!(worst < 4.5e-16, "{worst:e}");
        assert!(worst_edge < 2e-15, "{worst_edge:e}");
    }
}
