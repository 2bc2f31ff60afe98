//! The one comparison of three steps (docs/MODEL.md §11): an index's
//! values a, b, c at Δ, Δ/2, Δ/4, their differences d₁ = |a − b| and
//! d₂ = |b − c|, whether the differences shrink as first-order
//! integration says they must (d₂ ≤ `SHRINK`·d₁), and whether both are
//! below a noise floor (rounding, not step error). The sampled step check
//! of a fixed `sim.dt` (`sweep::step_check`) and the per-row ladder of
//! `sim.dt = "auto"` (`sweep::refine`) both judge an index by this one
//! comparison. They estimate different things from it: the check the error
//! of the run's own step Δ (`Trend::coarse_error`, 2·d₁/|b|), the ladder
//! the error of the finest step it reports Δ/4 (`Trend::fine_error`,
//! d₂/|c|).

/// The differences do not shrink when d₂ > SHRINK·d₁ (first order gives ½;
/// at 0.8 the first-order estimate would still be within a factor 2.5).
pub(crate) const SHRINK: f64 = 0.8;

/// Relative differences below this on f32 backends are rounding, not
/// step-size error.
pub(crate) const F32_NOISE: f64 = 2e-3;

/// The noise floor for a backend: differences of both pairs below it are
/// taken as converged (rtol/10, and at least the f32 rounding in f32).
pub fn noise_floor(rtol: f64, f32: bool) -> f64 {
    if f32 {
        (rtol / 10.0).max(F32_NOISE)
    } else {
        rtol / 10.0
    }
}

/// One index at three consecutive halvings of the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Trend {
    /// |a − b|: the coarse pair's difference.
    d1: f64,
    /// |b − c|: the fine pair's difference.
    d2: f64,
    /// The middle value b (at Δ/2).
    b: f64,
    /// The finest value c (at Δ/4): the scale of the relative differences.
    c: f64,
    /// |a − c|: the coarsest value's distance from the finest.
    d13: f64,
}

impl Trend {
    /// The trend of values `a`, `b`, `c` at Δ, Δ/2, Δ/4.
    pub(crate) fn of(a: f64, b: f64, c: f64) -> Trend {
        Trend {
            d1: (a - b).abs(),
            d2: (b - c).abs(),
            b,
            c,
            d13: (a - c).abs(),
        }
    }

    /// d₁ and d₂ relative to |c|.
    pub(crate) fn relative(&self) -> (f64, f64) {
        let scale = self.c.abs().max(f64::MIN_POSITIVE);
        (self.d1 / scale, self.d2 / scale)
    }

    /// Both relative differences are finite numbers (no value diverged).
    pub(crate) fn finite(&self) -> bool {
        let (r1, r2) = self.relative();
        r1.is_finite() && r2.is_finite()
    }

    /// Both relative differences are at most `floor`: the values agree to
    /// rounding.
    pub(crate) fn tiny(&self, floor: f64) -> bool {
        let (r1, r2) = self.relative();
        r1.max(r2) <= floor
    }

    /// The differences shrink as first order says (d₂ ≤ `SHRINK`·d₁), or
    /// are tiny: the comparison can be trusted.
    pub(crate) fn shrinks(&self, floor: f64) -> bool {
        self.tiny(floor) || self.d2 <= SHRINK * self.d1
    }

    /// The first-order estimate of the relative error of the coarsest
    /// value a: 2·|a − b|/|b|.
    pub(crate) fn coarse_error(&self) -> f64 {
        2.0 * self.d1 / self.b.abs().max(f64::MIN_POSITIVE)
    }

    /// The estimate of the relative error of the finest value c: |b − c|/|c|.
    pub(crate) fn fine_error(&self) -> f64 {
        self.relative().1
    }

    /// The spread of the three values about the finest, relative to |c|:
    /// max(|a − c|, |b − c|)/|c|. c·(1 ± spread) holds all three (the
    /// error bar of an index whose differences do not shrink).
    pub(crate) fn spread(&self) -> f64 {
        self.d13.max(self.d2) / self.c.abs().max(f64::MIN_POSITIVE)
    }

    /// The further halvings of the step after Δ/4 that would likely bring
    /// both differences of the last three steps within `rtol`, from the
    /// observed rate d₂/d₁ (taken as at least first order's ½ and at most
    /// `SHRINK`): the next triple's differences are d₂ and d₂·r, the one
    /// after n halvings d₂·r^(n−1) and d₂·r^n. None where the differences
    /// do not shrink (no rate to extrapolate).
    pub(crate) fn halvings_to(&self, rtol: f64) -> Option<u32> {
        if self.d2 > SHRINK * self.d1 || !self.finite() {
            return None;
        }
        let e = self.fine_error();
        if e <= rtol {
            return Some(1);
        }
        let r = (self.d2 / self.d1).clamp(0.5, SHRINK);
        // (rounding of the values must not add a halving)
        let n = ((rtol / e).ln() / r.ln() - 1e-9).ceil();
        Some(1 + n.min(64.0) as u32)
    }

    /// Both relative differences within `rtol` and shrinking (or tiny):
    /// the finest value is accepted.
    pub(crate) fn accepted(&self, rtol: f64, floor: f64) -> bool {
        let (r1, r2) = self.relative();
        self.tiny(floor) || (self.shrinks(floor) && r1 <= rtol && r2 <= rtol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_values_shrink_and_estimate_both_ends() {
        // I(Δ) = 1 + 0.04·Δ/Δ₀: differences halve with the step
        let t = Trend::of(1.04, 1.02, 1.01);
        assert!(t.finite() && t.shrinks(1e-4) && !t.tiny(1e-4));
        assert!((t.coarse_error() - 2.0 * 0.02 / 1.02).abs() < 1e-12);
        assert!((t.fine_error() - 0.01 / 1.01).abs() < 1e-12);
        assert!(t.accepted(0.05, 1e-4) && !t.accepted(0.01, 1e-4));
    }

    #[test]
    fn growing_differences_do_not_shrink_unless_tiny() {
        let t = Trend::of(1.0, 1.01, 1.03);
        assert!(!t.shrinks(1e-3) && !t.accepted(0.5, 1e-3));
        // the same shape below the floor is rounding
        let r = Trend::of(1.0, 1.0 + 1e-6, 1.0 + 3e-6);
        assert!(r.tiny(1e-4) && r.shrinks(1e-4) && r.accepted(1e-3, 1e-4));
    }

    #[test]
    fn the_spread_holds_all_three_values_about_the_finest() {
        let t = Trend::of(1.05, 0.97, 1.0);
        assert!((t.spread() - 0.05).abs() < 1e-12);
        for v in [1.05, 0.97, 1.0] {
            assert!((v - 1.0f64).abs() <= t.spread() * 1.0 + 1e-12);
        }
        let t = Trend::of(1.0, 1.08, 1.02);
        assert!((t.spread() - 0.06 / 1.02).abs() < 1e-12);
    }

    #[test]
    fn halvings_to_rtol_follow_the_observed_rate() {
        // 8 %, 4 %: halving, 4 % → 2 % → 1 %: the triple (2 %, 1 %) after 3
        let t = Trend::of(1.12, 1.04, 1.0);
        assert_eq!(t.halvings_to(0.01), Some(3));
        // already within rtol at the fine pair: one more halving
        assert_eq!(Trend::of(1.03, 1.008, 1.0).halvings_to(0.01), Some(1));
        // a slow rate (0.8) needs more: 4 % · 0.8^(n−1) ≤ 1 % at n = 8
        assert_eq!(Trend::of(1.09, 1.04, 1.0).halvings_to(0.01), Some(8));
        // a faster rate than first order is taken as first order
        assert_eq!(Trend::of(1.4, 1.04, 1.0).halvings_to(0.01), Some(3));
        // growing differences give no rate
        assert_eq!(Trend::of(1.0, 1.01, 1.04).halvings_to(0.01), None);
    }

    #[test]
    fn a_non_finite_value_is_not_finite() {
        assert!(!Trend::of(f64::NAN, 1.0, 1.0).finite());
        assert!(!Trend::of(1.0, f64::INFINITY, 1.0).finite());
        // b = 0 with c ≠ 0: the relative differences are finite, the
        // coarse estimate (relative to b) is not
        let t = Trend::of(5.0, 0.0, 1.0);
        assert!(t.finite() && !t.coarse_error().is_finite());
        assert!(Trend::of(0.0, 0.0, 0.0).finite());
    }
}
