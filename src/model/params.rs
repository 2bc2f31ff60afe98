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
    Cycloid,
    Sinusoid,
}

impl Profile {
    pub fn parse(s: &str) -> Option<Profile> {
        match s {
            "cycloid" => Some(Profile::Cycloid),
            "sinusoid" => Some(Profile::Sinusoid),
            _ => None,
        }
    }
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
    l1, l2, m1, m2, body_mass, stroke_pitch,
    // body compliance
    body_kx, body_ky, body_bx, body_by,
    // ground
    ground_kx, ground_ky, ground_bx, ground_by,
    // gait
    duty_factor, step_length, velocity, body_height, foot_clearance, foot_offset,
    // control
    kp, kd, kf_high, kf_low, foot_threshold, tau_max,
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
    pub dt: f64,
    pub warmup_cycles: f64,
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
    Num(f64),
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

/// Warm-up and evaluation windows of one instance (docs/MODEL.md §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Windows {
    pub(crate) warmup: u64,
    pub eval: u64,
}

impl Windows {
    pub fn new(p: &Params, sim: &SimSettings) -> Self {
        let t = p.cycle_time();
        Windows {
            warmup: sim.warmup_steps(t),
            eval: sim.eval_steps(t),
        }
    }
    pub fn total(&self) -> u64 {
        self.warmup + self.eval
    }
    pub fn in_eval(&self, k: u64) -> bool {
        k >= self.warmup && k < self.warmup + self.eval
    }
}
