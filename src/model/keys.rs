//! The one table of configuration keys (docs/MODEL.md §12): for each key
//! its name, kind, default, rule, unit, symbol and help, and where it lives.
//!
//! Everything else is derived from it: the defaults of `Params`,
//! `SimSettings` and `StepSettings`, the TOML and `--set` parser
//! (`Config::set`/`get`), the per-key validation, the plots' axis labels,
//! the `--help` key list and the README's key table (a test keeps that in
//! step). Adding a key: one row here, the field in `params.rs` (or
//! `SimSettings`/`StepSettings`), and the model code that uses it.

use super::params::{Params, SimSettings, StepSettings, Value};

/// What a key holds and where it lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyKind {
    /// A per-instance number (may be a sweep axis).
    Number,
    /// The per-instance swing profile (`gait.profile`).
    Profile,
    /// A *global* number (`sim.*`): one value per batch, never swept.
    Global,
}

/// The rule a key's (finite) value must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rule {
    /// > 0
    Positive,
    /// ≥ 0
    NonNegative,
    /// in (0, 1)
    OpenUnit,
    /// any finite value
    Any,
    /// > 0 and ≤ 0.01 (the integration step)
    StepSize,
    /// > 0 and ≤ 0.01 (the top of the step ladder)
    MaxStep,
    /// > 0 and < 1 (a relative error)
    Fraction,
}

impl Rule {
    /// The complaint about `v`, or `None` when it satisfies the rule.
    // `!(v > 0.0)` on purpose: NaN fails every rule
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn check(self, v: f64) -> Option<&'static str> {
        if !v.is_finite() {
            return Some("must be finite");
        }
        match self {
            Rule::Positive | Rule::StepSize | Rule::MaxStep | Rule::Fraction if !(v > 0.0) => {
                Some("must be > 0")
            }
            Rule::NonNegative if !(v >= 0.0) => Some("must be >= 0"),
            Rule::OpenUnit if !(v > 0.0 && v < 1.0) => Some("must be in (0, 1)"),
            Rule::StepSize if v > 0.01 => {
                Some("must be <= 0.01 (the contact springs need far smaller steps)")
            }
            Rule::MaxStep if v > 0.01 => Some("must be <= 0.01"),
            Rule::Fraction if v >= 1.0 => Some("must be < 1 (a relative error)"),
            _ => None,
        }
    }

    /// The rule as the docs write it.
    pub fn describe(self) -> &'static str {
        match self {
            Rule::Positive => "> 0",
            Rule::NonNegative => "≥ 0",
            Rule::OpenUnit => "in (0, 1)",
            Rule::Any => "any",
            Rule::StepSize | Rule::MaxStep => "> 0, ≤ 0.01",
            Rule::Fraction => "in (0, 1)",
        }
    }
}

/// Where a key's value is stored.
#[derive(Clone, Copy)]
pub(crate) enum Slot {
    Param(fn(&mut Params) -> &mut f64),
    Sim(fn(&mut SimSettings) -> &mut f64),
    Step(fn(&mut StepSettings) -> &mut f64),
    Profile,
}

/// One configuration key.
#[derive(Clone, Copy)]
pub struct Key {
    /// `section.name`, as in the TOML file.
    pub name: &'static str,
    /// Where the key lives: a per-instance number, the profile, or a *global* number.
    pub kind: KeyKind,
    /// The paper's value (NaN for `gait.profile`, whose default is the cycloid).
    pub default: f64,
    /// The rule its value must satisfy, checked before anything runs.
    pub rule: Rule,
    /// SI unit ("" for none).
    pub unit: &'static str,
    /// The paper's symbol, for plot labels ("" for none).
    pub(crate) symbol: &'static str,
    /// The one-line meaning shown by `--help` and the README's key table.
    pub help: &'static str,
    pub(crate) slot: Slot,
}

impl Key {
    /// The key's rule as the docs, the README's table and Python's
    /// `hexsweep.keys()` write it (`> 0`, `in (0, 1)`, the profile's names).
    pub fn rule_text(&self) -> &'static str {
        match self.kind {
            KeyKind::Profile => "\"cycloid\" or \"sinusoid\"",
            _ => self.rule.describe(),
        }
    }
}

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Key").field("name", &self.name).finish()
    }
}

type ParamRef = fn(&mut Params) -> &mut f64;
type SimRef = fn(&mut SimSettings) -> &mut f64;
type StepRef = fn(&mut StepSettings) -> &mut f64;

impl Key {
    #[allow(clippy::too_many_arguments)]
    const fn new(
        name: &'static str,
        kind: KeyKind,
        slot: Slot,
        default: f64,
        rule: Rule,
        unit: &'static str,
        symbol: &'static str,
        help: &'static str,
    ) -> Key {
        Key {
            name,
            kind,
            default,
            rule,
            unit,
            symbol,
            help,
            slot,
        }
    }
    const fn param(
        n: &'static str,
        f: ParamRef,
        d: f64,
        r: Rule,
        u: &'static str,
        s: &'static str,
        h: &'static str,
    ) -> Key {
        Key::new(n, KeyKind::Number, Slot::Param(f), d, r, u, s, h)
    }
    const fn sim(
        n: &'static str,
        f: SimRef,
        d: f64,
        r: Rule,
        u: &'static str,
        s: &'static str,
        h: &'static str,
    ) -> Key {
        Key::new(n, KeyKind::Global, Slot::Sim(f), d, r, u, s, h)
    }
    const fn step(
        n: &'static str,
        f: StepRef,
        d: f64,
        r: Rule,
        u: &'static str,
        s: &'static str,
        h: &'static str,
    ) -> Key {
        Key::new(n, KeyKind::Global, Slot::Step(f), d, r, u, s, h)
    }
    const fn profile(n: &'static str, h: &'static str) -> Key {
        Key::new(
            n,
            KeyKind::Profile,
            Slot::Profile,
            f64::NAN,
            Rule::Any,
            "",
            "",
            h,
        )
    }

    pub(super) fn set_default_param(&self, p: &mut Params) {
        if let Slot::Param(f) = self.slot {
            *f(p) = self.default;
        }
    }
    pub(super) fn set_default_sim(&self, s: &mut SimSettings) {
        if let Slot::Sim(f) = self.slot {
            *f(s) = self.default;
        }
    }
    pub(super) fn set_default_step(&self, s: &mut StepSettings) {
        if let Slot::Step(f) = self.slot {
            *f(s) = self.default;
        }
    }

    /// The default as the docs write it (`"cycloid"` for the profile).
    pub(crate) fn default_text(&self) -> String {
        match self.kind {
            KeyKind::Profile => "\"cycloid\"".into(),
            _ => format!("{}", self.default),
        }
    }

    /// A plot label: the paper's symbol (if any), the key and its unit,
    /// e.g. `Kp (control.kp, N·m/rad)`.
    pub fn label(&self) -> String {
        match (self.symbol.is_empty(), self.unit.is_empty()) {
            (true, true) => self.name.to_string(),
            (true, false) => format!("{} ({})", self.name, self.unit),
            (false, true) => format!("{} ({})", self.symbol, self.name),
            (false, false) => format!("{} ({}, {})", self.symbol, self.name, self.unit),
        }
    }
}

impl Default for Params {
    /// The paper's parameters: each key's default from the key table.
    fn default() -> Self {
        let mut p = Params::blank();
        for key in KEYS {
            key.set_default_param(&mut p);
        }
        p
    }
}

impl Default for SimSettings {
    /// Each key's default from the key table.
    fn default() -> Self {
        let mut s = SimSettings {
            dt: 0.0,
            warmup_cycles: 0.0,
            eval_cycles: 0.0,
        };
        for key in KEYS {
            key.set_default_sim(&mut s);
        }
        s
    }
}

impl Default for StepSettings {
    /// Each key's default from the key table; the step is fixed.
    fn default() -> Self {
        let mut s = StepSettings {
            auto_dt: false,
            rtol: 0.0,
            dt_max: 0.0,
            dt_min: 0.0,
        };
        for key in KEYS {
            key.set_default_step(&mut s);
        }
        s
    }
}

/// Every configuration key, in the order of docs/MODEL.md §12.
#[rustfmt::skip]
pub const KEYS: &[Key] = &[
    Key::param("robot.l1", |p| &mut p.l1, 0.5, Rule::Positive, "m", "L1", "thigh length"),
    Key::param("robot.l2", |p| &mut p.l2, 0.5, Rule::Positive, "m", "L2", "shank length"),
    Key::param("robot.m1", |p| &mut p.m1, 1.0, Rule::Positive, "kg", "M1", "thigh mass (uniform rod)"),
    Key::param("robot.m2", |p| &mut p.m2, 1.0, Rule::Positive, "kg", "M2", "shank mass (uniform rod)"),
    Key::param("robot.body_mass", |p| &mut p.body_mass, 88.0, Rule::Positive, "kg", "M_b", "body mass, split into six equal hip segments"),
    Key::param("robot.stroke_pitch", |p| &mut p.stroke_pitch, 1.0, Rule::NonNegative, "m", "S_P", "hip spacing along a side"),
    Key::param("body.kx", |p| &mut p.body_kx, 1e5, Rule::NonNegative, "N/m", "K_bx", "stiffness between body segments, x"),
    Key::param("body.ky", |p| &mut p.body_ky, 1e4, Rule::NonNegative, "N/m", "K_by", "stiffness between body segments, y"),
    Key::param("body.bx", |p| &mut p.body_bx, 1e3, Rule::NonNegative, "N·s/m", "B_bx", "damping between body segments, x"),
    Key::param("body.by", |p| &mut p.body_by, 1e2, Rule::NonNegative, "N·s/m", "B_by", "damping between body segments, y"),
    Key::param("ground.kx", |p| &mut p.ground_kx, 1e5, Rule::NonNegative, "N/m", "K_gx", "foot-ground stiffness, x"),
    Key::param("ground.ky", |p| &mut p.ground_ky, 1e6, Rule::NonNegative, "N/m", "K_gy", "foot-ground stiffness, y"),
    Key::param("ground.bx", |p| &mut p.ground_bx, 1e3, Rule::NonNegative, "N·s/m", "B_gx", "foot-ground damping, x"),
    Key::param("ground.by", |p| &mut p.ground_by, 1e4, Rule::NonNegative, "N·s/m", "B_gy", "foot-ground damping, y"),
    Key::param("gait.duty_factor", |p| &mut p.duty_factor, 0.5, Rule::OpenUnit, "", "β", "fraction of the cycle a foot is on the ground"),
    Key::param("gait.step_length", |p| &mut p.step_length, 1.0, Rule::Positive, "m", "L_S", "distance the body advances per cycle (stride)"),
    Key::param("gait.velocity", |p| &mut p.velocity, 1.0, Rule::Positive, "m/s", "V_F", "forward speed; cycle time T = L_S/V_F"),
    Key::param("gait.body_height", |p| &mut p.body_height, 0.9, Rule::Positive, "m", "H_B", "desired hip height"),
    Key::param("gait.foot_clearance", |p| &mut p.foot_clearance, 0.1, Rule::NonNegative, "m", "F_C", "peak foot height during transfer"),
    Key::param("gait.foot_offset", |p| &mut p.foot_offset, 0.0, Rule::Any, "m", "O", "foot at mid-stance relative to its hip"),
    Key::profile("gait.profile", "swing height profile: \"cycloid\" or \"sinusoid\""),
    Key::param("control.kp", |p| &mut p.kp, 2000.0, Rule::NonNegative, "N·m/rad", "Kp", "joint PD gain (G_c1), both joints"),
    Key::param("control.kd", |p| &mut p.kd, 50.0, Rule::NonNegative, "N·m·s/rad", "Kd", "joint PD damping gain (G_c1), both joints"),
    Key::param("control.kf_high", |p| &mut p.kf_high, 0.9, Rule::NonNegative, "", "Kf_high", "force-loop gain G_c2 above the foot threshold"),
    Key::param("control.kf_low", |p| &mut p.kf_low, 0.9, Rule::NonNegative, "", "Kf_low", "force-loop gain G_c2 at or below the threshold"),
    Key::param("control.foot_threshold", |p| &mut p.foot_threshold, 0.01, Rule::Any, "m", "y_F0", "foot height that switches the gain"),
    Key::param("control.tau_max", |p| &mut p.tau_max, 400.0, Rule::Positive, "N·m", "τ_max", "actuator saturation"),
    Key::sim("sim.dt", |s| &mut s.dt, 1e-5, Rule::StepSize, "s", "Δt", "integration step, or \"auto\" (each instance refined on its own evidence)"),
    Key::sim("sim.warmup_cycles", |s| &mut s.warmup_cycles, 1.0, Rule::NonNegative, "cycles", "", "cycles simulated before the indices accumulate"),
    Key::sim("sim.eval_cycles", |s| &mut s.eval_cycles, 1.0, Rule::Positive, "cycles", "", "cycles over which the indices accumulate"),
    Key::step("sim.rtol", |s| &mut s.rtol, 0.01, Rule::Fraction, "", "", "relative index error a row of \"auto\" (or the step check of a fixed dt) accepts"),
    Key::step("sim.dt_max", |s| &mut s.dt_max, 1e-4, Rule::MaxStep, "s", "", "the first step of \"auto\" (halved to below each instance's stability limit)"),
    Key::step("sim.dt_min", |s| &mut s.dt_min, 1e-6, Rule::Positive, "s", "", "the finest step \"auto\" refines to (the last halving of dt_max not below it)"),
];

/// The key named `name`.
pub fn key(name: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.name == name)
}

/// The kind of `key`, or `None` when it is not a config key.
pub fn key_kind(key_name: &str) -> Option<KeyKind> {
    key(key_name).map(|k| k.kind)
}

/// The closest known key to an unknown one, for "did you mean" hints.
pub(crate) fn suggest_key(name: &str) -> Option<&'static str> {
    KEYS.iter()
        .map(|k| (k.name, strsim::jaro_winkler(name, k.name)))
        .filter(|(_, s)| *s > 0.8)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// A test of a key against an unknown name (`resembled_key`).
type KeyRule<'a> = dyn Fn(&Key) -> bool + 'a;

/// The key an unknown name resembles, and how: the key by another case,
/// with an underscore for its dot, without its section, as the paper's
/// symbol, or a near miss (`suggest_key`). One rule for every place that
/// takes names: a config, a `--points` CSV, Python's dicts and DataFrames
/// (where a column that resembles no key passes through as a label).
pub fn resembled_key(name: &str) -> Option<(&'static str, String)> {
    if key(name).is_some() || name.is_empty() {
        return None;
    }
    let lower = name.trim().to_lowercase();
    let dotted = lower.replacen('_', ".", 1);
    let tail = |k: &Key| k.name.split_once('.').map_or(k.name, |(_, t)| t);
    let rules: [(&str, &KeyRule); 4] = [
        ("the same key in another case", &|k| k.name == lower),
        ("an underscore for its dot", &|k| k.name == dotted),
        ("the key without its section", &|k| tail(k) == lower),
        ("the paper's symbol", &|k| {
            !k.symbol.is_empty() && k.symbol.to_lowercase() == lower
        }),
    ];
    for (why, rule) in rules {
        let mut found = KEYS.iter().filter(|k| rule(k)).map(|k| k.name);
        if let Some(first) = found.next() {
            // a tail two sections share (`kx`: body.kx, ground.kx) names both
            let also: Vec<String> = found.map(|k| format!("`{k}`")).collect();
            let why = match also.is_empty() {
                true => why.to_string(),
                false => format!("{why}; or {}", also.join(", ")),
            };
            return Some((first, why));
        }
    }
    if name.contains('.') {
        return suggest_key(name).map(|k| (k, "a near miss".to_string()));
    }
    // without a section, only a near miss of a key's own name (one edit,
    // names of four letters or more): a label such as "group" passes
    KEYS.iter()
        .find(|k| tail(k).len() >= 4 && strsim::osa_distance(&lower, tail(k)) <= 1)
        .map(|k| {
            (
                k.name,
                "a near miss of the key without its section".to_string(),
            )
        })
}

/// "unknown key" with a "did you mean" hint where one is close (the key
/// the name resembles, else the closest by spelling).
pub fn unknown_key_message(name: &str) -> String {
    match resembled_key(name) {
        Some((s, why)) if why == "a near miss" => format!("unknown key (did you mean `{s}`?)"),
        Some((s, why)) => format!("unknown key (did you mean `{s}`? {why})"),
        None => match suggest_key(name) {
            Some(s) => format!("unknown key (did you mean `{s}`?)"),
            None => "unknown key".to_string(),
        },
    }
}

/// A plot label for a key (the key itself when it is unknown).
pub(crate) fn key_label(name: &str) -> String {
    key(name).map_or_else(|| name.to_string(), Key::label)
}

impl Params {
    /// A mutable reference to the number behind a per-instance numeric key.
    pub(crate) fn number_mut(&mut self, name: &str) -> Option<&mut f64> {
        match key(name)?.slot {
            Slot::Param(f) => Some(f(self)),
            _ => None,
        }
    }

    /// The value of a per-instance key.
    pub fn get(&self, name: &str) -> Option<Value> {
        match key(name)?.slot {
            Slot::Profile => Some(Value::Profile(self.profile)),
            Slot::Param(f) => Some(Value::Num(*f(&mut self.clone()))),
            _ => None,
        }
    }
}

/// The key table as Markdown (the README's "Configs" table).
pub fn markdown_table() -> String {
    let mut s = String::from("| key | default | unit | meaning | rule |\n|---|---|---|---|---|\n");
    for k in KEYS {
        let unit = if k.unit.is_empty() { "–" } else { k.unit };
        let rule = k.rule_text();
        let global = if k.kind == KeyKind::Global {
            " (global)"
        } else {
            ""
        };
        let sym = if k.symbol.is_empty() {
            String::new()
        } else {
            format!(" {}", k.symbol)
        };
        s.push_str(&format!(
            "| `{}` | {} | {} | {}{}{} | {} |\n",
            k.name,
            k.default_text(),
            unit,
            k.help,
            sym,
            global,
            rule
        ));
    }
    s
}

/// The key list for a front end's help: one line per key (the command
/// line's `--help` says how to give one first).
pub fn help_text() -> String {
    let mut s = String::new();
    for k in KEYS {
        let unit = if k.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", k.unit)
        };
        s.push_str(&format!(
            "  {:<24} {}{}: {}\n",
            k.name,
            k.default_text(),
            unit,
            k.help
        ));
    }
    s
}
