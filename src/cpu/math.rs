//! Branch-free f32 elementary functions on lanes: polynomial sin/cos (Cody–
//! Waite reduction to [−π/4, π/4], Cephes minimax polynomials), atan2 (one
//! division, three-interval reduction) and acos. Accuracy (tested below
//! against f64 std on the f32 inputs): sin/cos within 2.5e-7 absolute for
//! |x| ≤ 1e3, sin/cos of a quarter-turn multiple within 2e-7, atan2 within
//! 4e-7 absolute, acos within 4e-7 absolute.

use super::lanes::{M, V};

const FRAC_PI_2: f32 = std::f32::consts::FRAC_PI_2;
const FRAC_PI_4: f32 = std::f32::consts::FRAC_PI_4;
const PI: f32 = std::f32::consts::PI;
// π/2 split into three parts; q·PIO2_1 is exact for |q| < 2^16.
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_512_969_970_703e-4;
const PIO2_3: f32 = 7.549_789_954_891_882e-8;

/// sin and cos of r + q·π/2, for |r| ≤ π/4 and integer-valued q.
#[inline(always)]
fn sincos_reduced<const F: bool>(r: V<F>, q: V<F>) -> (V<F>, V<F>) {
    let z = r * r;
    // Cephes sinf / cosf polynomials on [−π/4, π/4]
    let ps = V::splat(-1.951_529_6e-4)
        .mul_add(z, V::splat(8.332_160_9e-3))
        .mul_add(z, V::splat(-1.666_665_5e-1));
    let sr = (r * z).mul_add(ps, r);
    let pc = V::splat(2.443_315_7e-5)
        .mul_add(z, V::splat(-1.388_731_6e-3))
        .mul_add(z, V::splat(4.166_664_6e-2));
    let cr = (z * z).mul_add(pc, z.neg_mul_add(V::splat(0.5), V::splat(1.0)));
    // quadrant j = q mod 4
    let j = q - (q * 0.25).floor() * 4.0;
    let one = V::splat(1.0);
    let two = V::splat(2.0);
    let three = V::splat(3.0);
    let odd = j.eq(one) | j.eq(three);
    let s_neg = j.ge(two);
    let c_neg = j.eq(one) | j.eq(two);
    let s = odd.select(cr, sr);
    let c = odd.select(sr, cr);
    (s_neg.select(-s, s), c_neg.select(-c, c))
}

/// (sin x, cos x), for |x| < 1e5 (larger arguments give finite nonsense).
#[inline(always)]
pub fn sincos<const F: bool>(x: V<F>) -> (V<F>, V<F>) {
    let q = (x * std::f32::consts::FRAC_2_PI).round();
    let r = q.neg_mul_add(V::splat(PIO2_1), x);
    let r = q.neg_mul_add(V::splat(PIO2_2), r);
    let r = q.neg_mul_add(V::splat(PIO2_3), r);
    sincos_reduced(r, q)
}

/// (sin(π/2·v), cos(π/2·v)), reduced exactly in v (for |v| < 2^22):
/// sin(2πu), cos(2πu) is `sincos_quarter(4u)`.
#[inline(always)]
pub fn sincos_quarter<const F: bool>(v: V<F>) -> (V<F>, V<F>) {
    let q = v.round();
    let r = (v - q) * FRAC_PI_2;
    sincos_reduced(r, q)
}

/// atan2(y, x) in (−π, π] (atan2(0, 0) = 0).
#[inline(always)]
pub fn atan2<const F: bool>(y: V<F>, x: V<F>) -> V<F> {
    let ax = x.abs();
    let ay = y.abs();
    // tan(3π/8) and tan(π/8)
    let hi = ay.gt(ax * 2.414_213_5);
    let mid = ay.gt(ax * 0.414_213_57);
    let num = hi.select(-ax, mid.select(ay - ax, ay));
    let den = hi.select(ay, mid.select(ay + ax, ax));
    let den = den.eq(V::splat(0.0)).select(V::splat(1.0), den);
    let off = hi.select(
        V::splat(FRAC_PI_2),
        mid.select(V::splat(FRAC_PI_4), V::splat(0.0)),
    );
    let t = num / den;
    let z = t * t;
    // Cephes atanf polynomial on [−tan(π/8), tan(π/8)]
    let p = V::splat(8.053_744_5e-2)
        .mul_add(z, V::splat(-1.387_768_6e-1))
        .mul_add(z, V::splat(1.997_771_1e-1))
        .mul_add(z, V::splat(-3.333_294_9e-1));
    let r = off + (z * t).mul_add(p, t);
    let r = x.lt(V::splat(0.0)).select(V::splat(PI) - r, r);
    r.xor_sign(y)
}

/// acos(x) for x in [−1, 1] (NaN outside).
#[inline(always)]
pub fn acos<const F: bool>(x: V<F>) -> V<F> {
    let a = x.abs();
    let big: M = a.gt(V::splat(0.5));
    let z = big.select((V::splat(1.0) - a) * 0.5, x * x);
    let s = big.select(z.sqrt(), x);
    // Cephes asinf polynomial: asin(s) ≈ s + s·z·P(z), z = s², |s| ≤ ½
    let p = V::splat(4.216_32e-2)
        .mul_add(z, V::splat(2.418_131_1e-2))
        .mul_add(z, V::splat(4.547_002_6e-2))
        .mul_add(z, V::splat(7.495_300_3e-2))
        .mul_add(z, V::splat(1.666_675_2e-1));
    let asin = (s * z).mul_add(p, s);
    let twice = asin * 2.0;
    big.select(
        x.lt(V::splat(0.0)).select(V::splat(PI) - twice, twice),
        V::splat(FRAC_PI_2) - asin,
    )
}

#[cfg(test)]
mod tests {
    use super::super::lanes::W;
    use super::*;

    type P = V<false>;

    fn lanes_of(xs: &[f32]) -> impl Iterator<Item = (P, &[f32])> {
        xs.chunks_exact(W).map(|c| (P(c.try_into().unwrap()), c))
    }

    fn grid(lo: f64, hi: f64, n: usize) -> Vec<f32> {
        (0..n * W)
            .map(|i| (lo + (hi - lo) * i as f64 / (n * W - 1) as f64) as f32)
            .collect()
    }

    #[test]
    fn sincos_matches_std_within_2_5e_7() {
        let mut worst = 0.0f64;
        for range in [(-3.5, 3.5), (-1e3, 1e3)] {
            let xs = grid(range.0, range.1, 20_000);
            for (v, c) in lanes_of(&xs) {
                let (s, co) = sincos(v);
                for l in 0..W {
                    let x = c[l] as f64;
                    worst = worst.max((s.0[l] as f64 - x.sin()).abs());
                    worst = worst.max((co.0[l] as f64 - x.cos()).abs());
                }
            }
        }
        println!("sincos worst abs error {worst:.3e}");
        assert!(worst < 2.5e-7, "{worst:e}");
    }

    #[test]
    fn sincos_quarter_matches_std_within_2e_7() {
        let xs = grid(0.0, 4.0, 20_000);
        let mut worst = 0.0f64;
        for (v, c) in lanes_of(&xs) {
            let (s, co) = sincos_quarter(v);
            for l in 0..W {
                let x = c[l] as f64 * std::f64::consts::FRAC_PI_2;
                worst = worst.max((s.0[l] as f64 - x.sin()).abs());
                worst = worst.max((co.0[l] as f64 - x.cos()).abs());
            }
        }
        println!("sincos_quarter worst abs error {worst:.3e}");
        assert!(worst < 2e-7, "{worst:e}");
    }

    #[test]
    fn atan2_matches_std_within_4e_7() {
        let mut worst = 0.0f64;
        let n = 400;
        let mut ys = Vec::new();
        let mut xs = Vec::new();
        for i in 0..n * W {
            let ang = -3.2 + 6.4 * i as f64 / (n * W) as f64;
            for rad in [1e-3, 0.7, 3.0] {
                ys.push((rad * ang.sin()) as f32);
                xs.push((rad * ang.cos()) as f32);
            }
        }
        // axes and zero
        for (y, x) in [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0), (0.0, 0.0)] {
            ys.push(y);
            xs.push(x);
        }
        while ys.len() % W != 0 {
            ys.push(1.0);
            xs.push(1.0);
        }
        for (yc, xc) in ys.chunks_exact(W).zip(xs.chunks_exact(W)) {
            let r = atan2(P(yc.try_into().unwrap()), P(xc.try_into().unwrap()));
            for l in 0..W {
                let want = (yc[l] as f64).atan2(xc[l] as f64);
                let e = (r.0[l] as f64 - want).abs();
                // atan2(0, −1) is ±π: both are right
                let e = e.min((e - 2.0 * std::f64::consts::PI).abs());
                worst = worst.max(e);
            }
        }
        println!("atan2 worst abs error {worst:.3e}");
        assert!(worst < 4e-7, "{worst:e}");
    }

    #[test]
    fn acos_matches_std_within_4e_7() {
        let mut xs = grid(-1.0, 1.0, 20_000);
        xs[0] = -1.0;
        let last = xs.len() - 1;
        xs[last] = 1.0;
        let mut worst = 0.0f64;
        for (v, c) in lanes_of(&xs) {
            let r = acos(v);
            for l in 0..W {
                worst = worst.max((r.0[l] as f64 - (c[l] as f64).acos()).abs());
            }
        }
        println!("acos worst abs error {worst:.3e}");
        assert!(worst < 4e-7, "{worst:e}");
    }
}
