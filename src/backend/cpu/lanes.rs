//! Fixed-width lanes: `V<F>` holds one E per instance of a block, `M` one
//! all-ones/all-zeros mask word per instance. Every operation is a straight
//! loop over the lanes, `#[inline(always)]`, with no branches and no libm
//! calls, so that LLVM turns it into one (or a few) vector instructions.
//!
//! The const parameter `F` names the instruction set the code is inlined
//! into: 0 portable (no FMA: `f64::mul_add` would be a libm call there),
//! 1 AVX2+FMA (`mul_add` fuses), 2 AVX-512 (the common operations are
//! written with `core::arch` intrinsics on `__m512d`, since LLVM's SLP
//! vectoriser otherwise splits long chains of lane loops into 256-bit
//! halves). Code with F ≥ 1 must only run inside functions compiled with
//! those target features (`cpu::chunk_avx2`, `cpu::chunk_avx512`).

// Lane loops index several arrays in step: clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes per block.
pub const W: usize = 8;

/// The lane element.
pub type E = f64;
/// A mask word.
pub(crate) type U = u64;
const ABS: U = 0x7fff_ffff_ffff_ffff;
const SIGN: U = 0x8000_0000_0000_0000;

/// One E per lane, in storage (no FMA choice attached).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Lanes(pub [E; W]);

impl Lanes {
    pub(crate) const ZERO: Lanes = Lanes([0.0; W]);
}

/// The kernel's forms, the `const F: u8` parameter of the lane code: which
/// instructions one source compiles to.
/// Plain f64 arithmetic, any CPU (no fused multiply-add).
pub(crate) const PORTABLE: u8 = 0;
/// AVX2 with FMA (x86_64): fused multiply-adds.
pub(crate) const AVX2: u8 = 1;
/// AVX-512 (x86_64, avx512f/bw/dq/vl): 8 lanes in one register.
pub(crate) const AVX512: u8 = 2;

/// One E per lane, in computation, in form `F` (`PORTABLE`, `AVX2`, `AVX512`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct V<const F: u8>(pub [E; W]);

/// One mask word per lane: all ones (true) or zero (false).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(64))]
pub(crate) struct M(pub [U; W]);

#[cfg(target_arch = "x86_64")]
mod x86 {
    pub use core::arch::x86_64::*;
    const _: () = assert!(crate::backend::cpu::lanes::W == 8);
    #[inline(always)]
    pub(crate) fn pd(a: [f64; 8]) -> __m512d {
        // SAFETY: same size, any bits are valid
        unsafe { std::mem::transmute::<[f64; 8], __m512d>(a) }
    }
    #[inline(always)]
    pub fn arr(a: __m512d) -> [f64; 8] {
        // SAFETY: as above
        unsafe { std::mem::transmute::<__m512d, [f64; 8]>(a) }
    }
    #[inline(always)]
    pub(crate) fn mask(k: __mmask8) -> [u64; 8] {
        // SAFETY: only reached from code compiled with avx512f/dq (F = 2)
        unsafe { std::mem::transmute::<__m512i, [u64; 8]>(_mm512_movm_epi64(k)) }
    }
    #[inline(always)]
    pub(crate) fn kmask(m: [u64; 8]) -> __mmask8 {
        // SAFETY: as above
        unsafe { _mm512_movepi64_mask(std::mem::transmute::<[u64; 8], __m512i>(m)) }
    }
}

/// With F = AVX512 on x86_64, evaluates the AVX-512 form instead.
macro_rules! avx512 {
    ($e:expr) => {
        #[cfg(target_arch = "x86_64")]
        if F == $crate::backend::cpu::lanes::AVX512 {
            #[allow(unused_unsafe)]
            // SAFETY: F = AVX512 code runs only inside `chunk_avx512`, compiled
            // with (and chosen only on CPUs with) avx512f/bw/dq/vl.
            return unsafe {
                use x86::*;
                $e
            };
        }
    };
}

macro_rules! lanewise {
    ($a:expr, $l:ident => $e:expr) => {{
        let mut r = [0.0 as E; W];
        for $l in 0..W {
            r[$l] = $e;
        }
        V(r)
    }};
}

macro_rules! maskwise {
    ($l:ident => $e:expr) => {{
        let mut r = [0 as U; W];
        for $l in 0..W {
            r[$l] = if $e { !0 } else { 0 };
        }
        M(r)
    }};
}

impl<const F: u8> V<F> {
    #[inline(always)]
    pub(crate) fn splat(x: E) -> Self {
        V([x; W])
    }
    #[inline(always)]
    pub fn load(x: &Lanes) -> Self {
        V(x.0)
    }
    #[inline(always)]
    pub fn store(self, x: &mut Lanes) {
        x.0 = self.0;
    }
    /// self·b + c, fused from `AVX2` on.
    #[inline(always)]
    pub(crate) fn mul_add(self, b: Self, c: Self) -> Self {
        avx512!(V(arr(_mm512_fmadd_pd(pd(self.0), pd(b.0), pd(c.0)))));
        if F >= AVX2 {
            lanewise!(self, l => self.0[l].mul_add(b.0[l], c.0[l]))
        } else {
            lanewise!(self, l => self.0[l] * b.0[l] + c.0[l])
        }
    }
    /// c − self·b, fused when `F`.
    #[inline(always)]
    pub(crate) fn neg_mul_add(self, b: Self, c: Self) -> Self {
        (-self).mul_add(b, c)
    }
    #[inline(always)]
    pub(crate) fn sqrt(self) -> Self {
        avx512!(V(arr(_mm512_sqrt_pd(pd(self.0)))));
        lanewise!(self, l => self.0[l].sqrt())
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        avx512!(V(arr(_mm512_abs_pd(pd(self.0)))));
        lanewise!(self, l => E::from_bits(self.0[l].to_bits() & ABS))
    }
    /// Lane-wise maximum (the second operand when either is NaN).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        // maxpd returns the second operand when either is NaN
        avx512!(V(arr(_mm512_max_pd(pd(self.0), pd(o.0)))));
        lanewise!(self, l => if self.0[l] > o.0[l] { self.0[l] } else { o.0[l] })
    }
    /// Lane-wise minimum (the second operand when either is NaN).
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        avx512!(V(arr(_mm512_min_pd(pd(self.0), pd(o.0)))));
        lanewise!(self, l => if self.0[l] < o.0[l] { self.0[l] } else { o.0[l] })
    }
    #[inline(always)]
    pub(crate) fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }
    /// Round to the nearest integer (ties to even), for |x| < 2^51, without
    /// SSE4.1: (x + 1.5·2^52) − 1.5·2^52.
    #[inline(always)]
    #[allow(dead_code)] // the trigonometry inlines it to reuse the sum's bits
    pub fn round(self) -> Self {
        const MAGIC: E = 6_755_399_441_055_744.0;
        lanewise!(self, l => (self.0[l] + MAGIC) - MAGIC)
    }
    /// Floor, for |x| < 2^51.
    #[inline(always)]
    #[allow(dead_code)] // kept with its test, for kernels that need it
    pub fn floor(self) -> Self {
        let r = self.round();
        lanewise!(self, l => if r.0[l] > self.0[l] { r.0[l] - 1.0 } else { r.0[l] })
    }
    #[inline(always)]
    pub(crate) fn lt(self, o: Self) -> M {
        avx512!(M(mask(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(
            pd(self.0),
            pd(o.0)
        ))));
        maskwise!(l => self.0[l] < o.0[l])
    }
    #[inline(always)]
    pub(crate) fn le(self, o: Self) -> M {
        avx512!(M(mask(_mm512_cmp_pd_mask::<_CMP_LE_OQ>(
            pd(self.0),
            pd(o.0)
        ))));
        maskwise!(l => self.0[l] <= o.0[l])
    }
    #[inline(always)]
    pub(crate) fn gt(self, o: Self) -> M {
        avx512!(M(mask(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(
            pd(self.0),
            pd(o.0)
        ))));
        maskwise!(l => self.0[l] > o.0[l])
    }
    #[inline(always)]
    pub(crate) fn ge(self, o: Self) -> M {
        avx512!(M(mask(_mm512_cmp_pd_mask::<_CMP_GE_OQ>(
            pd(self.0),
            pd(o.0)
        ))));
        maskwise!(l => self.0[l] >= o.0[l])
    }
    #[inline(always)]
    pub fn eq(self, o: Self) -> M {
        avx512!(M(mask(_mm512_cmp_pd_mask::<_CMP_EQ_OQ>(
            pd(self.0),
            pd(o.0)
        ))));
        maskwise!(l => self.0[l] == o.0[l])
    }
    /// Whether each lane is finite (neither infinite nor NaN).
    #[inline(always)]
    pub fn is_finite(self) -> M {
        maskwise!(l => self.0[l].is_finite())
    }
    /// The sign bit of `s` applied to |self|'s bits xor'd: self·sign(s) for
    /// s ≠ ±0 (flips the sign of self when s is negative).
    #[inline(always)]
    pub(crate) fn xor_sign(self, s: Self) -> Self {
        lanewise!(self, l => E::from_bits(self.0[l].to_bits() ^ (s.0[l].to_bits() & SIGN)))
    }
}

impl M {
    pub(crate) const FALSE: M = M([0; W]);
    /// Per lane: `a` where the mask is set, else `b`.
    #[inline(always)]
    pub fn select<const F: u8>(self, a: V<F>, b: V<F>) -> V<F> {
        avx512!(V(arr(_mm512_mask_blend_pd(
            kmask(self.0),
            pd(b.0),
            pd(a.0)
        ))));
        lanewise!(a, l => E::from_bits((a.0[l].to_bits() & self.0[l]) | (b.0[l].to_bits() & !self.0[l])))
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        let mut r = 0 as U;
        for l in 0..W {
            r |= self.0[l];
        }
        r != 0
    }
    #[inline(always)]
    pub fn get(self, l: usize) -> bool {
        self.0[l] != 0
    }
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> bool) -> M {
        maskwise!(l => f(l))
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        let mut r = [0 as U; W];
        for l in 0..W {
            r[l] = !self.0[l];
        }
        M(r)
    }
}

impl BitAnd for M {
    type Output = M;
    #[inline(always)]
    fn bitand(self, o: M) -> M {
        let mut r = [0 as U; W];
        for l in 0..W {
            r[l] = self.0[l] & o.0[l];
        }
        M(r)
    }
}

impl BitOr for M {
    type Output = M;
    #[inline(always)]
    fn bitor(self, o: M) -> M {
        let mut r = [0 as U; W];
        for l in 0..W {
            r[l] = self.0[l] | o.0[l];
        }
        M(r)
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt, $intr:ident) => {
        impl<const F: u8> $tr for V<F> {
            type Output = V<F>;
            #[inline(always)]
            fn $f(self, o: V<F>) -> V<F> {
                avx512!(V(arr($intr(pd(self.0), pd(o.0)))));
                lanewise!(self, l => self.0[l] $op o.0[l])
            }
        }
        impl<const F: u8> $tr<E> for V<F> {
            type Output = V<F>;
            #[inline(always)]
            fn $f(self, o: E) -> V<F> {
                avx512!(V(arr($intr(pd(self.0), _mm512_set1_pd(o)))));
                lanewise!(self, l => self.0[l] $op o)
            }
        }
    };
}

binop!(Add, add, +, _mm512_add_pd);
binop!(Sub, sub, -, _mm512_sub_pd);
binop!(Mul, mul, *, _mm512_mul_pd);
binop!(Div, div, /, _mm512_div_pd);

impl<const F: u8> Neg for V<F> {
    type Output = V<F>;
    #[inline(always)]
    fn neg(self) -> V<F> {
        lanewise!(self, l => -self.0[l])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type P = V<0>;

    #[test]
    fn round_and_floor_match_std() {
        let xs: Vec<E> = (-4000..4000).map(|i| i as E * 0.37 + 0.01).collect();
        for c in xs.chunks(W) {
            if c.len() < W {
                continue;
            }
            let v = V::<PORTABLE>(c.try_into().unwrap());
            let (r, f) = (v.round(), v.floor());
            for l in 0..W {
                assert_eq!(f.0[l], c[l].floor(), "floor {}", c[l]);
                assert!((r.0[l] - c[l]).abs() <= 0.5, "round {}", c[l]);
            }
        }
    }

    #[test]
    fn select_and_masks() {
        let a = P::splat(1.0);
        let b = P::splat(2.0);
        let m = M::from_fn(|l| l % 3 == 0);
        let s = m.select(a, b);
        for l in 0..W {
            assert_eq!(s.0[l], if l % 3 == 0 { 1.0 } else { 2.0 });
        }
        let nan = P::splat(E::NAN);
        assert!(!nan.is_finite().any());
        assert!(!P::splat(E::INFINITY).is_finite().any());
        assert!(a.is_finite().get(0));
        assert_eq!(P::splat(-3.0).abs().0[5], 3.0);
        assert_eq!(P::splat(3.0).xor_sign(P::splat(-1.0)).0[0], -3.0);
    }
}
