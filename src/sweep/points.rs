//! The points of a sweep, computed one id at a time so that a sweep of
//! millions of instances never holds them all: the grid (row-major, first
//! axis slowest) by mixed-radix decoding of the id, the random samples by
//! jumping the reproducible generator to the id's draws, the Latin
//! hypercube from one compact permutation per axis (4 bytes per instance
//! per axis, the only part that grows with the sweep), and a points CSV
//! from its columns.

use std::ops::Range;

use crate::model::params::Value;

use super::def::{Axis, AxisValues, Mode, Scale, SweepDef};

/// The points of a sweep: `point(id)` for any id below `len()`, in O(axes).
#[derive(Clone, Debug, PartialEq)]
pub struct PointSet {
    n: usize,
    kind: Kind,
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    /// Cartesian product of each axis's values, first axis slowest.
    Grid(Vec<Vec<Value>>),
    /// `axes.len()` draws per point from SplitMix64 seeded `seed`.
    Random { axes: Vec<Axis>, seed: u64 },
    /// Per axis: the stratum of each point (a Fisher-Yates permutation) and
    /// where the axis's jitter draws start in the generator's stream.
    Lhs {
        axes: Vec<Axis>,
        seed: u64,
        strata: Vec<Vec<u32>>,
    },
    /// The columns of a points CSV, one value per row.
    Columns(Vec<Vec<Value>>),
}

impl SweepDef {
    /// The points of the sweep, computed on demand.
    pub(crate) fn point_set(&self) -> PointSet {
        match self.mode {
            Mode::Grid => PointSet::grid(self.axes.iter().map(|a| a.grid_values()).collect()),
            Mode::Random { samples, seed } => PointSet {
                n: samples,
                kind: Kind::Random {
                    axes: self.axes.clone(),
                    seed,
                },
            },
            Mode::Lhs { samples, seed } => lhs(&self.axes, samples, seed),
        }
    }

    /// What `point_set().held_bytes()` will be, before anything is made.
    pub(crate) fn held_bytes(&self) -> u64 {
        match self.mode {
            Mode::Grid => grid_held(self.axes.iter().map(|a| a.len())),
            Mode::Lhs { samples, .. } => lhs_held(samples, self.axes.len()),
            Mode::Random { .. } => 0,
        }
    }

    /// Every point of the sweep, in order (small sweeps and tests).
    #[cfg(test)]
    pub fn points(&self) -> Vec<Vec<Value>> {
        self.point_set().all()
    }
}

impl PointSet {
    /// The Cartesian product of `values` (one list per axis).
    pub fn grid(values: Vec<Vec<Value>>) -> PointSet {
        let n = if values.is_empty() {
            0
        } else {
            values.iter().map(|v| v.len()).product()
        };
        PointSet {
            n,
            kind: Kind::Grid(values),
        }
    }

    /// Points given column by column (all columns of one length).
    pub fn columns(columns: Vec<Vec<Value>>) -> PointSet {
        let n = columns.first().map_or(0, |c| c.len());
        debug_assert!(columns.iter().all(|c| c.len() == n));
        PointSet {
            n,
            kind: Kind::Columns(columns),
        }
    }

    /// The number of points (sweep instances).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The number of axes (values per point).
    pub fn axes(&self) -> usize {
        match &self.kind {
            Kind::Grid(v) | Kind::Columns(v) => v.len(),
            Kind::Random { axes, .. } | Kind::Lhs { axes, .. } => axes.len(),
        }
    }

    /// The value of axis `a` at point `id`.
    pub fn value(&self, id: usize, a: usize) -> Value {
        assert!(id < self.n, "point {id} of {}", self.n);
        match &self.kind {
            Kind::Grid(values) => {
                let stride: usize = values[a + 1..].iter().map(|v| v.len()).product();
                values[a][(id / stride) % values[a].len()].clone()
            }
            Kind::Random { axes, seed } => {
                let draw = (id as u64) * axes.len() as u64 + a as u64;
                value_at(&axes[a], SplitMix64::at(*seed, draw).next_f64())
            }
            Kind::Lhs { axes, seed, strata } => {
                let n = self.n as u64;
                // axis a's draws: n - 1 for its shuffle, then n jitters
                let draw = (a as u64) * (2 * n - 1) + (n - 1) + id as u64;
                let u = SplitMix64::at(*seed, draw).next_f64();
                value_at(&axes[a], (strata[a][id] as f64 + u) / self.n as f64)
            }
            Kind::Columns(c) => c[a][id].clone(),
        }
    }

    /// Point `id`: one value per axis.
    pub fn point(&self, id: usize) -> Vec<Value> {
        (0..self.axes()).map(|a| self.value(id, a)).collect()
    }

    /// The points `ids`, in order.
    pub fn range(&self, ids: Range<usize>) -> impl Iterator<Item = Vec<Value>> + '_ {
        ids.map(move |id| self.point(id))
    }

    /// Every point, in order.
    pub fn all(&self) -> Vec<Vec<Value>> {
        self.range(0..self.n).collect()
    }

    /// Bytes held that grow with the number of points: a grid's axis
    /// values (with the plots' copies and tables, about 100 bytes per value:
    /// nothing for many short axes, all of it for one long axis), the Latin
    /// hypercube's permutations, a points CSV's columns.
    pub(crate) fn held_bytes(&self) -> u64 {
        let n = self.n as u64;
        match &self.kind {
            Kind::Grid(v) => grid_held(v.iter().map(|a| a.len())),
            Kind::Random { .. } => 0,
            Kind::Lhs { strata, .. } => lhs_held(self.n, strata.len()),
            Kind::Columns(c) => (std::mem::size_of::<Value>() as u64) * n * c.len() as u64,
        }
    }
}

/// A grid's axis values, with the plots' copies and tables: about 100
/// bytes per value.
fn grid_held(lens: impl Iterator<Item = usize>) -> u64 {
    100 * lens.map(|l| l as u64).sum::<u64>()
}

/// A Latin hypercube's strata: 4 bytes per axis per point.
fn lhs_held(n: usize, axes: usize) -> u64 {
    4 * n as u64 * axes as u64
}

/// The Latin hypercube: per axis a Fisher-Yates shuffle of the strata (the
/// generator's first n - 1 draws for that axis), then one jitter per point.
fn lhs(axes: &[Axis], n: usize, seed: u64) -> PointSet {
    let mut rng = SplitMix64::new(seed);
    let strata = axes
        .iter()
        .map(|_| {
            let mut perm: Vec<u32> = (0..n as u32).collect();
            for i in (1..n).rev() {
                let j = rng.below(i + 1);
                perm.swap(i, j);
            }
            // skip the axis's n jitter draws (taken by id in `value`)
            rng.0 = rng.0.wrapping_add((n as u64).wrapping_mul(GAMMA));
            perm
        })
        .collect();
    PointSet {
        n,
        kind: Kind::Lhs {
            axes: axes.to_vec(),
            seed,
            strata,
        },
    }
}

const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64: a small, well-mixed, reproducible generator (the sweep needs
/// reproducibility, not cryptographic quality). Its state after `k` draws
/// is `seed + k·γ`, so any draw is reached in constant time.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The generator seeded `seed` after `draws` draws.
    pub fn at(seed: u64, draws: u64) -> Self {
        SplitMix64(seed.wrapping_add(draws.wrapping_mul(GAMMA)))
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GAMMA);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub(crate) fn next_f64(&mut self) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The points as they were computed before they were computed by id:
    /// the whole set at once, from one sequential generator.
    fn eager(def: &SweepDef) -> Vec<Vec<Value>> {
        match def.mode {
            Mode::Grid => {
                let values: Vec<Vec<Value>> = def.axes.iter().map(|a| a.grid_values()).collect();
                let n: usize = values.iter().map(|v| v.len()).product();
                let mut out = Vec::new();
                let mut idx = vec![0usize; values.len()];
                for _ in 0..n {
                    out.push(
                        idx.iter()
                            .zip(&values)
                            .map(|(&i, v)| v[i].clone())
                            .collect(),
                    );
                    for a in (0..values.len()).rev() {
                        idx[a] += 1;
                        if idx[a] < values[a].len() {
                            break;
                        }
                        idx[a] = 0;
                    }
                }
                out
            }
            Mode::Random { samples, seed } => {
                let mut rng = SplitMix64::new(seed);
                (0..samples)
                    .map(|_| {
                        def.axes
                            .iter()
                            .map(|a| value_at(a, rng.next_f64()))
                            .collect()
                    })
                    .collect()
            }
            Mode::Lhs { samples: n, seed } => {
                let mut rng = SplitMix64::new(seed);
                let columns: Vec<Vec<Value>> = def
                    .axes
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
        }
    }

    fn def(text: &str) -> SweepDef {
        let t: toml::Table = toml::from_str(text).unwrap();
        SweepDef::from_table(t["sweep"].as_table().unwrap(), "t.toml").unwrap()
    }

    const AXES: &str = "[sweep.axes]\n\"control.kp\" = { start = 500, stop = 8000, steps = 7, scale = \"log\" }\n\"gait.profile\" = [\"cycloid\", \"sinusoid\"]\n\"control.kf_low\" = { start = 0.1, stop = 0.9, steps = 5 }\n";

    /// The axes of a sampled mode: its ranges take no steps.
    fn axes_of(mode: &str) -> String {
        match mode.is_empty() {
            true => AXES.to_string(),
            false => AXES.replace(", steps = 7", "").replace(", steps = 5", ""),
        }
    }

    #[test]
    fn points_by_id_are_the_points_of_one_sequential_pass() {
        for mode in [
            "",
            "mode = \"random\"\nsamples = 333\nseed = 11\n",
            "mode = \"lhs\"\nsamples = 257\nseed = 5\n",
            "mode = \"lhs\"\nsamples = 1\nseed = 2\n",
        ] {
            let d = def(&format!("[sweep]\n{mode}{}", axes_of(mode)));
            let want = eager(&d);
            let set = d.point_set();
            assert_eq!(set.len(), want.len(), "{mode}");
            assert_eq!(set.all(), want, "{mode}");
            // any id, in any order
            for id in [want.len() - 1, 0, want.len() / 2] {
                assert_eq!(set.point(id), want[id], "{mode} id {id}");
            }
        }
    }

    #[test]
    fn only_axis_values_the_hypercube_and_a_csv_hold_memory_per_point() {
        let d = def(&format!("[sweep]\n{AXES}"));
        let grid = d.point_set();
        assert_eq!(grid.held_bytes(), 100 * (7 + 2 + 5));
        assert_eq!(d.held_bytes(), grid.held_bytes());
        let lhs = def(&format!(
            "[sweep]\nmode = \"lhs\"\nsamples = 1000\n{}",
            axes_of("lhs")
        ))
        .point_set();
        assert_eq!(lhs.held_bytes(), 4 * 1000 * 3);
        let rows = PointSet::columns(vec![vec![Value::Num(1.0), Value::Num(2.0)]]);
        assert_eq!(rows.point(1), vec![Value::Num(2.0)]);
        assert_eq!(rows.held_bytes(), 2 * std::mem::size_of::<Value>() as u64);
    }
}
