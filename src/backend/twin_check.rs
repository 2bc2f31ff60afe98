//! The worst error of one engine function against its model twin over a
//! test, with where it was: the twin tests of the cpu lanes and of WGSL
//! share it.

/// The worst error of one function over a test (relative to
/// max(scale, |want|)), checked against its tolerance by `finish`.
pub(crate) struct Worst {
    label: String,
    tol: f64,
    worst: f64,
    at: String,
}

impl Worst {
    /// `label` names the function in the failure (e.g. `F32: WGSL cascade`).
    pub(crate) fn new(label: impl Into<String>, tol: f64) -> Self {
        Worst {
            label: label.into(),
            tol,
            worst: 0.0,
            at: String::new(),
        }
    }

    /// One output: its error relative to max(1, |want|).
    pub(crate) fn add(&mut self, got: f64, want: f64, at: impl FnOnce() -> String) {
        self.add_scaled(got, want, 1.0, at);
    }

    /// One output: its error relative to max(scale, |want|).
    pub(crate) fn add_scaled(
        &mut self,
        got: f64,
        want: f64,
        scale: f64,
        at: impl FnOnce() -> String,
    ) {
        let e = (got - want).abs() / want.abs().max(scale);
        assert!(
            !e.is_nan(),
            "{}: NaN ({got} vs {want}) at {}",
            self.label,
            at()
        );
        if e > self.worst {
            self.worst = e;
            self.at = at();
        }
    }

    /// Fails, naming the function, if the worst error is over the tolerance.
    pub(crate) fn finish(self) {
        println!(
            "{}: worst error {:.2e} at {}",
            self.label, self.worst, self.at
        );
        assert!(
            self.worst <= self.tol,
            "{} does not match the reference: error {:e} > {:e} at {}",
            self.label,
            self.worst,
            self.tol,
            self.at
        );
    }
}
