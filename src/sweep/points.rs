//! The points of a sweep: the grid (row-major, first axis slowest), and
//! the random and Latin-hypercube samples with their reproducible RNG.

use crate::model::params::Value;

use super::def::{Axis, AxisValues, Mode, Scale, SweepDef};

impl SweepDef {
    /// The points of the sweep: one value per axis, in sweep order.
    pub fn points(&self) -> Vec<Vec<Value>> {
        match self.mode {
            Mode::Grid => grid_points(&self.axes),
            Mode::Random { samples, seed } => random_points(&self.axes, samples, seed),
            Mode::Lhs { samples, seed } => lhs_points(&self.axes, samples, seed),
        }
    }
}

/// Cartesian product, first axis slowest.
fn grid_points(axes: &[Axis]) -> Vec<Vec<Value>> {
    let values: Vec<Vec<Value>> = axes.iter().map(|a| a.grid_values()).collect();
    let n: usize = values.iter().map(|v| v.len()).product();
    let mut out = Vec::with_capacity(n);
    let mut idx = vec![0usize; axes.len()];
    for _ in 0..n {
        out.push(
            idx.iter()
                .zip(&values)
                .map(|(&i, v)| v[i].clone())
                .collect(),
        );
        for a in (0..axes.len()).rev() {
            idx[a] += 1;
            if idx[a] < values[a].len() {
                break;
            }
            idx[a] = 0;
        }
    }
    out
}

/// SplitMix64: a small, well-mixed, reproducible generator (the sweep needs
/// reproducibility, not cryptographic quality).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n.saturating_sub(1))
    }
}

/// The axis value at fraction `u` in [0, 1) of its range (or of its list).
fn value_at(axis: &Axis, u: f64) -> Value {
    match &axis.values {
        AxisValues::List(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        AxisValues::Range {
            start, stop, scale, ..
        } => Value::Num(match scale {
            Scale::Linear => start + (stop - start) * u,
            Scale::Log => (start.ln() + (stop.ln() - start.ln()) * u).exp(),
        }),
    }
}

fn random_points(axes: &[Axis], samples: usize, seed: u64) -> Vec<Vec<Value>> {
    let mut rng = SplitMix64::new(seed);
    (0..samples)
        .map(|_| axes.iter().map(|a| value_at(a, rng.next_f64())).collect())
        .collect()
}

fn lhs_points(axes: &[Axis], samples: usize, seed: u64) -> Vec<Vec<Value>> {
    let mut rng = SplitMix64::new(seed);
    let n = samples;
    let columns: Vec<Vec<Value>> = axes
        .iter()
        .map(|a| {
            let mut perm: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                perm.swap(i, j);
            }
            perm.iter()
                .map(|&s| value_at(a, (s as f64 + rng.next_f64()) / n as f64))
                .collect()
        })
        .collect();
    (0..n)
        .map(|i| columns.iter().map(|c| c[i].clone()).collect())
        .collect()
}
