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

/// The indices' names, in the order of `Indices::to_array`.
pub const INDEX_NAMES: [&str; 8] = [
    "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF",
];

impl Indices {
    /// The indices in the order of `INDEX_NAMES` (E_av, T_L, F_L, tau_p, eps_xH … eps_yF).
    pub fn to_array(&self) -> [f64; 8] {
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
    pub fn from_array(a: [f64; 8]) -> Self {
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
pub(crate) const INDEX_UNITS: [(&str, &str); 8] = [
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
