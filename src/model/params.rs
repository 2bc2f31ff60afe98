//! The parameters of one instance (`Params`), the global settings
//! (`SimSettings`, `StepSettings`), a key's value (`Value`) and the
//! warm-up and evaluation windows (`Windows`, docs/MODEL.md §8).
//!
//! Defaults come from the key table: `Default` is implemented in
//! `super::keys`, from its rows.

use std::fmt;

use serde::Serialize;

/// Swing profile of the foot during transfer (docs/MODEL.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// The cycloid (the default): y_Fd = (F_C/2)·(1 − cos 2πu).
    Cycloid,
    /// The sinusoid: y_Fd = 2F_C·u' − (F_C/2π)·sin(4πu'), symmetric about mid-swing.
    Sinusoid,
}

impl Profile {
    /// The profile named `s` in a config (`"cycloid"` or `"sinusoid"`), or None.
    pub fn parse(s: &str) -> Option<Profile> {
        match s {
            "cycloid" => Some(Profile::Cycloid),
            "sinusoid" => Some(Profile::Sinusoid),
            _ => None,
        }
    }
    /// The profile's name as a config writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Profile::Cycloid => "cycloid",
            Profile::Sinusoid => "sinusoid",
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Declares `Params` (one `f64` field per numeric key, plus the profile)
/// and `Params::blank`, so that a field is named once here; its default,
/// rule, unit and help live in the key table (`super::keys::KEYS`).
macro_rules! params {
    ($($(#[$doc:meta])* $field:ident),* $(,)?) => {
        /// The per-instance parameters of one hexapod (every key of
        /// docs/MODEL.md §12 that is not *global*). SI units. The default is
        /// the paper's ("no scheduling", Kf = 0.9 everywhere), from the key
        /// table.
        #[derive(Clone, Debug, PartialEq, Serialize)]
        pub struct Params {
            $($(#[$doc])* pub $field: f64,)*
            /// `gait.profile`.
            pub profile: Profile,
        }

        impl Params {
            /// Every number 0 and the cycloid: the key table fills in the rest
            /// (`Params::default`, in `keys.rs`).
            pub(super) fn blank() -> Self {
                Params {
                    $($field: 0.0,)*
                    profile: Profile::Cycloid,
                }
            }
        }
    };
}

params! {
    // robot
    /// `robot.l1`: thigh length L1, m.
    l1,
    /// `robot.l2`: shank length L2, m.
    l2,
    /// `robot.m1`: thigh mass M1 (a uniform rod), kg.
    m1,
    /// `robot.m2`: shank mass M2 (a uniform rod), kg.
    m2,
    /// `robot.body_mass`: body mass M_b, kg, split into six equal hip segments.
    body_mass,
    /// `robot.stroke_pitch`: hip spacing S_P along a side, m (X_i = (1 − row(i))·S_P).
    stroke_pitch,
    // body compliance
    /// `body.kx`: body stiffness K_bx between hip segments along x, N/m.
    body_kx,
    /// `body.ky`: body stiffness K_by between hip segments along y, N/m.
    body_ky,
    /// `body.bx`: body damping B_bx along x, N·s/m.
    body_bx,
    /// `body.by`: body damping B_by along y, N·s/m.
    body_by,
    // ground
    /// `ground.kx`: ground stiffness K_gx against the foot's slide from its anchor, N/m.
    ground_kx,
    /// `ground.ky`: ground stiffness K_gy against the foot's depth below y = 0, N/m.
    ground_ky,
    /// `ground.bx`: ground damping B_gx along x, N·s/m.
    ground_bx,
    /// `ground.by`: ground damping B_gy along y, N·s/m.
    ground_by,
    // gait
    /// `gait.duty_factor`: duty factor β, the fraction of a cycle a foot is in support.
    duty_factor,
    /// `gait.step_length`: stride L_S, m.
    step_length,
    /// `gait.velocity`: forward speed V_F, m/s (cycle time T = L_S/V_F).
    velocity,
    /// `gait.body_height`: desired hip height H_B, m.
    body_height,
    /// `gait.foot_clearance`: peak swing height F_C of the foot, m.
    foot_clearance,
    /// `gait.foot_offset`: the foot at mid-stance relative to its hip, O, m.
    foot_offset,
    // control
    /// `control.kp`: PD position gain Kp (both joints), N·m/rad.
    kp,
    /// `control.kd`: PD rate gain Kd (both joints), N·m·s/rad.
    kd,
    /// `control.kf_high`: force-loop gain Kf of G_c2 while the foot is above y_F0.
    kf_high,
    /// `control.kf_low`: force-loop gain Kf of G_c2 while the foot is at or below y_F0.
    kf_low,
    /// `control.foot_threshold`: the foot height y_F0 that switches Kf, m.
    foot_threshold,
    /// `control.tau_max`: actuator saturation τ_max, N·m (|τ_m| ≤ τ_max).
    tau_max,
}

impl Params {
    /// Cycle time T = L_S / V_F.
    pub(crate) fn cycle_time(&self) -> f64 {
        self.step_length / self.velocity
    }
}

/// The *global* settings, shared by every instance of a batch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimSettings {
    /// `sim.dt`: the integration step Δt, s (with `"auto"`, the step of the current level).
    pub dt: f64,
    /// `sim.warmup_cycles`: the warm-up length in gait cycles T, not evaluated.
    pub warmup_cycles: f64,
    /// `sim.eval_cycles`: the evaluation length in gait cycles T, over which the indices are
    /// summed.
    pub eval_cycles: f64,
}

/// The step-size check and `sim.dt = "auto"` (docs/MODEL.md, "Step size
/// and trust"): global, never swept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepSettings {
    /// `sim.dt = "auto"`: each instance refined on its own evidence.
    pub auto_dt: bool,
    /// `sim.rtol`: the relative index error the check accepts.
    pub rtol: f64,
    /// `sim.dt_max`: the first (largest) step of the refinement.
    pub dt_max: f64,
    /// `sim.dt_min`: no step below it is run (the last halving not below).
    pub dt_min: f64,
}

impl StepSettings {
    /// The finest level of the `"auto"` ladder dt_max/2^k: the last halving
    /// of dt_max not below dt_min (0 when dt_min ≥ dt_max; at most 60).
    pub fn last_level(&self) -> u32 {
        let mut k = 0;
        while k < 60 && self.dt_max / f64::powi(2.0, k as i32 + 1) >= self.dt_min * (1.0 - 1e-9) {
            k += 1;
        }
        k
    }

    /// The finest step of the ladder, s.
    pub fn finest_dt(&self) -> f64 {
        self.dt_max / f64::powi(2.0, self.last_level() as i32)
    }

    /// The most work a refined run can take, relative to its work at
    /// dt_max: every level run, dt_max down to the finest,
    /// 1 + 2 + … + 2^last (each level halves the step).
    pub fn work_factor(&self) -> f64 {
        f64::powi(2.0, self.last_level() as i32 + 1) - 1.0
    }
}

impl SimSettings {
    /// N_w = round(warmup_cycles·T/Δt) (docs/MODEL.md §8).
    pub(crate) fn warmup_steps(&self, cycle_time: f64) -> u64 {
        (self.warmup_cycles * cycle_time / self.dt).round() as u64
    }
    /// N_e = round(eval_cycles·T/Δt).
    pub(crate) fn eval_steps(&self, cycle_time: f64) -> u64 {
        (self.eval_cycles * cycle_time / self.dt).round() as u64
    }
}

/// A value of a config key.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A number (every key but `gait.profile`).
    Num(f64),
    /// The swing profile (`gait.profile`).
    Profile(Profile),
}

impl Value {
    /// The number (NaN for a profile).
    pub fn as_f64(&self) -> f64 {
        match self {
            Value::Num(x) => *x,
            Value::Profile(_) => f64::NAN,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Num(v) => write!(f, "{v}"),
            Value::Profile(p) => write!(f, "{p}"),
        }
    }
}

/// The share of a cycle at each end of the evaluation window that the
/// engines watch for a torque peak whose counting depends on where the
/// window cuts it (docs/MODEL.md §11, "a peak at the window's edge").
pub const EDGE_SHARE: f64 = 0.01;

/// Where a step lies for the peak of docs/MODEL.md §11: outside the watched
/// zones, in the evaluation window's interior, or within `Windows::edge`
/// steps of either end of it (the warm-up's last steps included).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeakZone {
    /// A warm-up step before the edge zone.
    Outside,
    /// An evaluation step at least `edge` steps from either end.
    Inner,
    /// A step within `edge` steps of the evaluation window's start (on
    /// either side) or of its end.
    Edge,
}

/// Whether step `k` lies within `edge` steps of the evaluation window's
/// start (`warmup`, on either side) or of its end (`total`): the edge zone
/// of `Windows::peak_zone`, for the engines that keep the windows by lane.
pub(crate) fn at_edge(k: u64, warmup: u64, total: u64, edge: u64) -> bool {
    k + edge >= total || (k + edge >= warmup && k < warmup + edge)
}

/// Warm-up and evaluation windows of one instance (docs/MODEL.md §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Windows {
    pub(crate) warmup: u64,
    /// N_e: the evaluation steps, after the warm-up.
    pub eval: u64,
    /// The steps watched at each end of the evaluation window:
    /// round(EDGE_SHARE·T/Δt), at least 1, at most N_e/2 (docs/MODEL.md §11).
    pub(crate) edge: u64,
}

impl Windows {
    /// The windows of instance `p` at the step `sim.dt`: N_w and N_e rounded from the cycles.
    pub fn new(p: &Params, sim: &SimSettings) -> Self {
        let t = p.cycle_time();
        let eval = sim.eval_steps(t);
        let edge = ((EDGE_SHARE * t / sim.dt).round() as u64).clamp(1, (eval / 2).max(1));
        Windows {
            warmup: sim.warmup_steps(t),
            eval,
            edge,
        }
    }
    /// The zone of step `k` for the edge peak (docs/MODEL.md §11).
    pub fn peak_zone(&self, k: u64) -> PeakZone {
        if at_edge(k, self.warmup, self.total(), self.edge) {
            PeakZone::Edge
        } else if self.in_eval(k) {
            PeakZone::Inner
        } else {
            PeakZone::Outside
        }
    }
    /// N_w + N_e: every step the instance runs.
    pub fn total(&self) -> u64 {
        self.warmup + self.eval
    }
    /// Whether step `k` is in the evaluation window, N_w ≤ k < N_w + N_e.
    pub fn in_eval(&self, k: u64) -> bool {
        k >= self.warmup && k < self.warmup + self.eval
    }
}
