//! The eight performance indices of docs/MODEL.md §9: their names, symbols
//! and units, and the running sums every backend reduces its accumulators
//! to (`IndexSums::finish` normalises them in f64, identically everywhere).

use serde::Serialize;

use super::params::{Params, SimSettings};
use super::N_LEGS;
use crate::error::ConfigError;

/// The eight indices of docs/MODEL.md §9.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Indices {
    /// E_av: absolute mechanical work of the joints per metre commanded, J/m (= N).
    #[serde(rename = "E_av")]
    pub e_av: f64,
    /// T_L: (1/L)·√(Σ τ_m²·Δt), the applied joint torques' load, N·s^½.
    #[serde(rename = "T_L")]
    pub t_l: f64,
    #[serde(rename = "F_L")]
    pub(crate) f_l: f64,
    /// tau_p: the peak demanded torque max |τ_C|, N·m (before saturation, so it can exceed τ_max).
    pub tau_p: f64,
    /// eps_xH: the sum over the six legs of each hip's RMS x error, m.
    #[serde(rename = "eps_xH")]
    pub eps_xh: f64,
    /// eps_yH: the sum over the six legs of each hip's RMS y error, m.
    #[serde(rename = "eps_yH")]
    pub eps_yh: f64,
    /// eps_xF: the sum over the six legs of each foot's RMS x error, m.
    #[serde(rename = "eps_xF")]
    pub eps_xf: f64,
    /// eps_yF: the sum over the six legs of each foot's RMS y error, m.
    #[serde(rename = "eps_yF")]
    pub eps_yf: f64,
}

/// The number of indices: the length of every table of them
/// (`INDEX_NAMES`, `INDEX_UNITS`, `Indices::to_array`) and the positions an
/// `IndexSet` holds.
pub const N_INDICES: usize = 8;

/// The indices' names, in the order of `Indices::to_array`.
pub const INDEX_NAMES: [&str; N_INDICES] = [
    "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF",
];

/// The position of tau_p in `INDEX_NAMES` (the index with its own f32
/// tolerance, `sweep::verify`).
pub const TAU_P: usize = 3;

/// `a == b`, at compile time.
const fn same_name(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}
const _: () = assert!(same_name(INDEX_NAMES[TAU_P], "tau_p"));

/// The integer an `IndexSet` keeps its bits in.
type IndexBits = u32;
const _: () = assert!(
    N_INDICES <= IndexBits::BITS as usize,
    "IndexSet's bits hold N_INDICES"
);

/// A set of indices: bit k for position k of `INDEX_NAMES`, in an integer
/// wide enough for all N_INDICES (a compile-time assertion).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IndexSet(IndexBits);

impl IndexSet {
    /// No index.
    pub const EMPTY: IndexSet = IndexSet(0);

    /// Adds index `k` (< N_INDICES; panics otherwise).
    pub fn insert(&mut self, k: usize) {
        assert!(k < N_INDICES, "index position {k} of {N_INDICES}");
        self.0 |= 1 << k;
    }
    /// Whether index `k` is in the set (false for k ≥ N_INDICES).
    pub fn contains(&self, k: usize) -> bool {
        k < N_INDICES && self.0 & (1 << k) != 0
    }
    /// Whether the set holds no index.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
    /// The positions in the set, in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        (0..N_INDICES).filter(|&k| self.contains(k))
    }
}

impl Indices {
    /// The indices in the order of `INDEX_NAMES` (E_av, T_L, F_L, tau_p, eps_xH … eps_yF).
    pub fn to_array(&self) -> [f64; N_INDICES] {
        [
            self.e_av,
            self.t_l,
            self.f_l,
            self.tau_p,
            self.eps_xh,
            self.eps_yh,
            self.eps_xf,
            self.eps_yf,
        ]
    }
    /// The indices from an array in the order of `INDEX_NAMES` (the inverse of `to_array`).
    pub fn from_array(a: [f64; N_INDICES]) -> Self {
        Indices {
            e_av: a[0],
            t_l: a[1],
            f_l: a[2],
            tau_p: a[3],
            eps_xh: a[4],
            eps_yh: a[5],
            eps_xf: a[6],
            eps_yf: a[7],
        }
    }
    /// The index called `name` (one of `INDEX_NAMES`).
    pub fn get(&self, name: &str) -> Option<f64> {
        INDEX_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.to_array()[i])
    }
}

/// The index (of `INDEX_NAMES`) called `name`, or a ConfigError.
pub(crate) fn index_position(
    name: &str,
    what: impl Into<crate::error::Text>,
) -> Result<usize, ConfigError> {
    INDEX_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
        ConfigError::key(
            what,
            name,
            name,
            format!("unknown index (expected one of {})", INDEX_NAMES.join(", ")),
        )
    })
}

/// Each index's symbol and unit (docs/MODEL.md §9), in the order of
/// `INDEX_NAMES`.
pub const INDEX_UNITS: [(&str, &str); N_INDICES] = [
    ("E_av", "J/m"),
    ("T_L", "N·m·s^½/m"),
    ("F_L", "N·s^½/m"),
    ("τ_p", "N·m"),
    ("ε_xH", "m"),
    ("ε_yH", "m"),
    ("ε_xF", "m"),
    ("ε_yF", "m"),
];

/// The symbol of an index, e.g. `ε_xH` (the name itself when unknown).
pub(crate) fn index_symbol(name: &str) -> String {
    INDEX_NAMES
        .iter()
        .position(|n| *n == name)
        .map_or_else(|| name.to_string(), |i| INDEX_UNITS[i].0.to_string())
}

/// A label for an index: its symbol and unit, e.g. `ε_xH (m)`.
pub(crate) fn index_label(name: &str) -> String {
    match INDEX_NAMES.iter().position(|n| *n == name) {
        Some(i) => format!("{} ({})", INDEX_UNITS[i].0, INDEX_UNITS[i].1),
        None => name.to_string(),
    }
}

/// The accumulator slots every backend sums into, in one place: Σ|τ_m·θ̇|·Δt,
/// Σ τ_m²·Δt, Σ |F_RH|²·Δt, then the squared errors of leg i, coordinate c in
/// [x_H, y_H, x_F, y_F], at `ACC_ERR + 4·i + c`. The CPU kernel indexes its
/// partial sums by them, the GPU layout sizes its `Acc` by `N_ACC`, and the
/// WGSL receives them as constants (`gpu::kernel::source`).
pub(crate) const ACC_ENERGY: usize = 0;
pub(crate) const ACC_TORQUE: usize = 1;
pub(crate) const ACC_HIP_FORCE: usize = 2;
pub(crate) const ACC_ERR: usize = 3;
/// The number of accumulator slots.
pub(crate) const N_ACC: usize = ACC_ERR + 4 * N_LEGS;

/// The running sums of docs/MODEL.md §9, before normalisation. Every
/// backend reduces its accumulators to this, and `finish` turns it into the
/// indices in f64, so that normalisation is identical everywhere.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IndexSums {
    /// Σ |τ_m·θ̇|·Δt
    pub energy: f64,
    /// Σ τ_m²·Δt
    pub(crate) torque_sq: f64,
    /// Σ (F_RHx² + F_RHy²)·Δt
    pub(crate) hip_force_sq: f64,
    /// max |τ_C|
    pub(crate) tau_peak: f64,
    /// Σ_k of squared errors per leg: [x_H, y_H, x_F, y_F]
    pub(crate) err_sq: [[f64; 4]; N_LEGS],
}

/// The two peaks of |τ_C| that tell whether tau_p hangs on where the
/// evaluation window cuts a spike (docs/MODEL.md §11, "a peak at the
/// window's edge"): over the evaluation window's interior and over its edge
/// zones (`Windows::peak_zone`: the last steps of the warm-up, the first
/// and the last of the evaluation). Every engine records them beside tau_p.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgePeaks {
    /// max |τ_C| over the interior steps, N·m.
    pub inner: f64,
    /// max |τ_C| over the edge steps, N·m.
    pub edge: f64,
}

impl EdgePeaks {
    /// Takes the peak |τ_C| `tau` of a step (or part) in `zone`.
    pub fn add(&mut self, zone: crate::model::params::PeakZone, tau: f64) {
        use crate::model::params::PeakZone;
        match zone {
            PeakZone::Inner => self.inner = self.inner.max(tau),
            PeakZone::Edge => self.edge = self.edge.max(tau),
            PeakZone::Outside => {}
        }
    }

    /// The range a run's tau_p may take when its largest spike lies at the
    /// window's edge and exceeds every interior peak by more than `rtol`:
    /// from the interior peak (the spike left out) to the larger of the
    /// spike and `tau_p` (it counted). None when the interior decides tau_p
    /// within rtol, or a peak is not finite.
    pub fn edge_range(&self, tau_p: f64, rtol: f64) -> Option<(f64, f64)> {
        let finite = self.inner.is_finite() && self.edge.is_finite() && tau_p.is_finite();
        (finite && self.edge > self.inner * (1.0 + rtol))
            .then(|| (self.inner, self.edge.max(tau_p)))
    }
}

/// What one leg contributes to the index sums at one step (docs/MODEL.md §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegSample {
    /// τ_m of the two joints
    pub applied: [f64; 2],
    /// τ_C of the two joints
    pub demanded: [f64; 2],
    /// θ̇ of the two joints
    pub(crate) theta_dot: [f64; 2],
    /// F_RH on the leg's hip
    pub(crate) f_body: [f64; 2],
    /// desired − actual: [x_H, y_H, x_F, y_F]
    pub errors: [f64; 4],
}

/// The leg step "accumulate": adds leg i's quantities of one evaluated step
/// to the sums (the reference's; the engines' `accumulate` are its twins).
pub fn accumulate(sums: &mut IndexSums, i: usize, s: &LegSample, dt: f64) {
    for j in 0..2 {
        let tm = s.applied[j];
        sums.energy += (tm * s.theta_dot[j]).abs() * dt;
        sums.torque_sq += tm * tm * dt;
        sums.tau_peak = sums.tau_peak.max(s.demanded[j].abs());
    }
    let [fx, fy] = s.f_body;
    sums.hip_force_sq += nalgebra::Vector2::new(fx, fy).norm_squared() * dt;
    for c in 0..4 {
        sums.err_sq[i][c] += s.errors[c] * s.errors[c];
    }
}

impl IndexSums {
    /// The sums from the accumulator slots (the layout above, each slot
    /// with its Δt where it has one) and the peak demanded torque: the one
    /// mapping of slots to sums, for every engine.
    pub(crate) fn from_slots(slot: &[f64; N_ACC], tau_peak: f64) -> IndexSums {
        IndexSums {
            energy: slot[ACC_ENERGY],
            torque_sq: slot[ACC_TORQUE],
            hip_force_sq: slot[ACC_HIP_FORCE],
            tau_peak,
            err_sq: std::array::from_fn(|i| std::array::from_fn(|c| slot[ACC_ERR + 4 * i + c])),
        }
    }
    /// The indices from the sums over `n_eval` steps; L = V_F·eval_cycles·T.
    pub fn finish(&self, p: &Params, sim: &SimSettings, n_eval: u64) -> Indices {
        let l = p.velocity * sim.eval_cycles * p.cycle_time();
        let n = n_eval as f64;
        let eps = |c: usize| -> f64 { self.err_sq.iter().map(|e| (e[c] / n).sqrt()).sum() };
        Indices {
            e_av: self.energy / l,
            t_l: self.torque_sq.sqrt() / l,
            f_l: self.hip_force_sq.sqrt() / l,
            tau_p: self.tau_peak,
            eps_xh: eps(0),
            eps_yh: eps(1),
            eps_xf: eps(2),
            eps_yf: eps(3),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{Params, PeakZone, SimSettings, Windows};

    #[test]
    fn the_edge_zones_are_the_steps_within_one_percent_of_a_cycle_of_either_end() {
        let p = Params::default();
        let sim = SimSettings {
            dt: 1e-3,
            warmup_cycles: 1.0,
            eval_cycles: 1.0,
        };
        let w = Windows::new(&p, &sim);
        let t = p.cycle_time();
        assert_eq!(w.edge, (0.01 * t / 1e-3).round() as u64);
        assert!(w.edge >= 2, "a cycle of {t} s has {} edge steps", w.edge);
        let (n, e, end) = (w.warmup, w.edge, w.total());
        let zone = |k| w.peak_zone(k);
        assert_eq!(zone(0), PeakZone::Outside);
        assert_eq!(zone(n - e - 1), PeakZone::Outside);
        assert_eq!(zone(n - e), PeakZone::Edge);
        assert_eq!(zone(n + e - 1), PeakZone::Edge);
        assert_eq!(zone(n + e), PeakZone::Inner);
        assert_eq!(zone(end - e - 1), PeakZone::Inner);
        assert_eq!(zone(end - e), PeakZone::Edge);
        assert_eq!(zone(end - 1), PeakZone::Edge);
        // every interior step is evaluated, every evaluated step is watched
        assert!((0..end).all(|k| zone(k) != PeakZone::Inner || w.in_eval(k)));
        assert!((0..end).all(|k| !w.in_eval(k) || zone(k) != PeakZone::Outside));
    }

    #[test]
    fn an_edge_spike_counts_only_above_every_interior_peak_by_more_than_rtol() {
        let mut pk = EdgePeaks::default();
        pk.add(PeakZone::Inner, 230.0);
        pk.add(PeakZone::Outside, 900.0);
        pk.add(PeakZone::Edge, 232.0);
        assert_eq!((pk.inner, pk.edge), (230.0, 232.0));
        assert_eq!(pk.edge_range(230.0, 0.01), None);
        pk.add(PeakZone::Edge, 254.0);
        // counted (tau_p 254) or left out (tau_p 230): the range holds both
        assert_eq!(pk.edge_range(254.0, 0.01), Some((230.0, 254.0)));
        assert_eq!(pk.edge_range(230.0, 0.01), Some((230.0, 254.0)));
        assert_eq!(pk.edge_range(254.0, 0.2), None);
        pk.edge = f64::NAN;
        assert_eq!(pk.edge_range(254.0, 0.01), None);
    }

    #[test]
    fn every_table_of_the_indices_has_n_indices_entries() {
        assert_eq!(INDEX_NAMES.len(), N_INDICES);
        assert_eq!(INDEX_UNITS.len(), N_INDICES);
        let ix = Indices::from_array(std::array::from_fn(|k| k as f64));
        assert_eq!(ix.to_array().len(), N_INDICES);
        for (k, name) in INDEX_NAMES.iter().enumerate() {
            // every position is a field, and the names and symbols agree
            assert_eq!(ix.get(name), Some(k as f64), "{name}");
            assert_eq!(
                INDEX_UNITS[k].0.replace('τ', "tau").replace('ε', "eps"),
                *name
            );
        }
        // the JSON names are the table's, in its order
        let json = serde_json::to_value(ix).unwrap();
        let obj = json.as_object().unwrap();
        assert_eq!(obj.len(), N_INDICES);
        for (k, name) in INDEX_NAMES.iter().enumerate() {
            assert_eq!(obj[*name], k as f64, "{name}");
        }
        assert_eq!(ix.tau_p, TAU_P as f64);
        assert_eq!(INDEX_NAMES[TAU_P], "tau_p");
    }

    #[test]
    fn an_index_set_holds_every_position_up_to_the_highest() {
        for k in 0..N_INDICES {
            let mut s = IndexSet::EMPTY;
            assert!(!s.contains(k) && s.is_empty());
            s.insert(k);
            assert!(s.contains(k) && !s.is_empty());
            assert_eq!(s.iter().collect::<Vec<_>>(), vec![k]);
        }
        let mut all = IndexSet::default();
        (0..N_INDICES).rev().for_each(|k| all.insert(k));
        assert_eq!(
            all.iter().collect::<Vec<_>>(),
            (0..N_INDICES).collect::<Vec<_>>()
        );
        assert!(!all.contains(N_INDICES));
        let mut odd = IndexSet::EMPTY;
        odd.insert(N_INDICES - 1);
        odd.insert(1);
        odd.insert(1);
        assert_eq!(odd.iter().collect::<Vec<_>>(), vec![1, N_INDICES - 1]);
        assert_ne!(odd, all);
    }

    #[test]
    #[should_panic(expected = "index position")]
    fn an_index_set_refuses_a_position_past_the_last() {
        let mut s = IndexSet::EMPTY;
        s.insert(N_INDICES);
    }

    #[test]
    fn the_slots_map_to_the_sums_one_to_one() {
        let slot: [f64; N_ACC] = std::array::from_fn(|n| n as f64 + 0.5);
        let s = IndexSums::from_slots(&slot, -1.0);
        assert_eq!((s.energy, s.torque_sq, s.hip_force_sq), (0.5, 1.5, 2.5));
        assert_eq!(s.tau_peak, -1.0);
        assert_eq!(s.err_sq[0], [3.5, 4.5, 5.5, 6.5]);
        assert_eq!(s.err_sq[N_LEGS - 1][3], (N_ACC - 1) as f64 + 0.5);
        // every slot lands in exactly one sum
        let mut seen: Vec<f64> = vec![s.energy, s.torque_sq, s.hip_force_sq];
        seen.extend(s.err_sq.iter().flatten());
        seen.sort_by(f64::total_cmp);
        assert_eq!(seen, slot.to_vec());
    }
}
