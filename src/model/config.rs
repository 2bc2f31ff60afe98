//! Configuration: the keys of docs/MODEL.md §12, TOML parsing, `--set`
//! overrides and validation.
//!
//! Every key is optional and defaults to the paper. A config error names the
//! file, the key and the value (`ConfigError`), and is raised before anything
//! is simulated.

use std::fmt;
use std::path::Path;

use serde::Serialize;

use crate::error::ConfigError;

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

/// The per-instance parameters of one hexapod (every key of docs/MODEL.md
/// §12 that is not *global*). SI units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Params {
    // robot
    pub l1: f64,
    pub l2: f64,
    pub m1: f64,
    pub m2: f64,
    pub body_mass: f64,
    pub stroke_pitch: f64,
    // body compliance
    pub body_kx: f64,
    pub body_ky: f64,
    pub body_bx: f64,
    pub body_by: f64,
    // ground
    pub ground_kx: f64,
    pub ground_ky: f64,
    pub ground_bx: f64,
    pub ground_by: f64,
    // gait
    pub duty_factor: f64,
    pub step_length: f64,
    pub velocity: f64,
    pub body_height: f64,
    pub foot_clearance: f64,
    pub foot_offset: f64,
    pub profile: Profile,
    // control
    pub kp: f64,
    pub kd: f64,
    pub kf_high: f64,
    pub kf_low: f64,
    pub foot_threshold: f64,
    pub tau_max: f64,
}

impl Default for Params {
    /// The paper's parameters, "no scheduling" case (Kf = 0.9 everywhere).
    fn default() -> Self {
        Params {
            l1: 0.5,
            l2: 0.5,
            m1: 1.0,
            m2: 1.0,
            body_mass: 88.0,
            stroke_pitch: 1.0,
            body_kx: 1e5,
            body_ky: 1e4,
            body_bx: 1e3,
            body_by: 1e2,
            ground_kx: 1e5,
            ground_ky: 1e6,
            ground_bx: 1e3,
            ground_by: 1e4,
            duty_factor: 0.5,
            step_length: 1.0,
            velocity: 1.0,
            body_height: 0.9,
            foot_clearance: 0.1,
            foot_offset: 0.0,
            profile: Profile::Cycloid,
            kp: 2000.0,
            kd: 50.0,
            kf_high: 0.9,
            kf_low: 0.9,
            foot_threshold: 0.01,
            tau_max: 400.0,
        }
    }
}

impl Params {
    /// Cycle time T = L_S / V_F.
    pub fn cycle_time(&self) -> f64 {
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

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 1e-5,
            warmup_cycles: 1.0,
            eval_cycles: 1.0,
        }
    }
}

/// The step-size check and `sim.dt = "auto"` (docs/MODEL.md, "Step size
/// and trust"): global, never swept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepSettings {
    /// `sim.dt = "auto"`: the step is chosen by the ladder before a run.
    pub auto_dt: bool,
    /// `sim.rtol`: the relative index error the check accepts.
    pub rtol: f64,
    /// `sim.dt_max`: the ladder's first (largest) step.
    pub dt_max: f64,
    /// `sim.dt_min`: the ladder's last (smallest) step.
    pub dt_min: f64,
}

impl Default for StepSettings {
    fn default() -> Self {
        StepSettings {
            auto_dt: false,
            rtol: 0.01,
            dt_max: 1e-4,
            dt_min: 1e-6,
        }
    }
}

impl SimSettings {
    /// N_w = round(warmup_cycles·T/Δt) (docs/MODEL.md §8).
    pub fn warmup_steps(&self, cycle_time: f64) -> u64 {
        (self.warmup_cycles * cycle_time / self.dt).round() as u64
    }
    /// N_e = round(eval_cycles·T/Δt).
    pub fn eval_steps(&self, cycle_time: f64) -> u64 {
        (self.eval_cycles * cycle_time / self.dt).round() as u64
    }
}

/// A value of a config key.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Profile(Profile),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Num(v) => write!(f, "{v}"),
            Value::Profile(p) => write!(f, "{p}"),
        }
    }
}

/// What a key holds and where it lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyKind {
    /// A per-instance number (may be a sweep axis).
    Number,
    /// The per-instance swing profile (`gait.profile`).
    Profile,
    /// A *global* number (`sim.*`).
    Global,
}

/// Every config key of docs/MODEL.md §12, in the order of its table.
pub const KEYS: &[(&str, KeyKind)] = &[
    ("robot.l1", KeyKind::Number),
    ("robot.l2", KeyKind::Number),
    ("robot.m1", KeyKind::Number),
    ("robot.m2", KeyKind::Number),
    ("robot.body_mass", KeyKind::Number),
    ("robot.stroke_pitch", KeyKind::Number),
    ("body.kx", KeyKind::Number),
    ("body.ky", KeyKind::Number),
    ("body.bx", KeyKind::Number),
    ("body.by", KeyKind::Number),
    ("ground.kx", KeyKind::Number),
    ("ground.ky", KeyKind::Number),
    ("ground.bx", KeyKind::Number),
    ("ground.by", KeyKind::Number),
    ("gait.duty_factor", KeyKind::Number),
    ("gait.step_length", KeyKind::Number),
    ("gait.velocity", KeyKind::Number),
    ("gait.body_height", KeyKind::Number),
    ("gait.foot_clearance", KeyKind::Number),
    ("gait.foot_offset", KeyKind::Number),
    ("gait.profile", KeyKind::Profile),
    ("control.kp", KeyKind::Number),
    ("control.kd", KeyKind::Number),
    ("control.kf_high", KeyKind::Number),
    ("control.kf_low", KeyKind::Number),
    ("control.foot_threshold", KeyKind::Number),
    ("control.tau_max", KeyKind::Number),
    ("sim.dt", KeyKind::Global),
    ("sim.warmup_cycles", KeyKind::Global),
    ("sim.eval_cycles", KeyKind::Global),
    ("sim.rtol", KeyKind::Global),
    ("sim.dt_max", KeyKind::Global),
    ("sim.dt_min", KeyKind::Global),
];

/// The kind of `key`, or `None` when it is not a config key.
pub fn key_kind(key: &str) -> Option<KeyKind> {
    KEYS.iter().find(|(k, _)| *k == key).map(|(_, kind)| *kind)
}

/// The closest known key to an unknown one, for "did you mean" hints.
pub fn suggest_key(key: &str) -> Option<&'static str> {
    KEYS.iter()
        .map(|(k, _)| (*k, strsim::jaro_winkler(key, k)))
        .filter(|(_, s)| *s > 0.8)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

impl Params {
    /// A mutable reference to the number behind a per-instance numeric key.
    pub fn number_mut(&mut self, key: &str) -> Option<&mut f64> {
        Some(match key {
            "robot.l1" => &mut self.l1,
            "robot.l2" => &mut self.l2,
            "robot.m1" => &mut self.m1,
            "robot.m2" => &mut self.m2,
            "robot.body_mass" => &mut self.body_mass,
            "robot.stroke_pitch" => &mut self.stroke_pitch,
            "body.kx" => &mut self.body_kx,
            "body.ky" => &mut self.body_ky,
            "body.bx" => &mut self.body_bx,
            "body.by" => &mut self.body_by,
            "ground.kx" => &mut self.ground_kx,
            "ground.ky" => &mut self.ground_ky,
            "ground.bx" => &mut self.ground_bx,
            "ground.by" => &mut self.ground_by,
            "gait.duty_factor" => &mut self.duty_factor,
            "gait.step_length" => &mut self.step_length,
            "gait.velocity" => &mut self.velocity,
            "gait.body_height" => &mut self.body_height,
            "gait.foot_clearance" => &mut self.foot_clearance,
            "gait.foot_offset" => &mut self.foot_offset,
            "control.kp" => &mut self.kp,
            "control.kd" => &mut self.kd,
            "control.kf_high" => &mut self.kf_high,
            "control.kf_low" => &mut self.kf_low,
            "control.foot_threshold" => &mut self.foot_threshold,
            "control.tau_max" => &mut self.tau_max,
            _ => return None,
        })
    }

    /// The value of a per-instance key.
    pub fn get(&self, key: &str) -> Option<Value> {
        if key == "gait.profile" {
            return Some(Value::Profile(self.profile));
        }
        let mut copy = self.clone();
        copy.number_mut(key).map(|v| Value::Num(*v))
    }
}

/// A whole configuration: the per-instance parameters, the global settings,
/// and the raw `[sweep]` table (interpreted by the sweep module).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Config {
    pub params: Params,
    pub sim: SimSettings,
    pub step: StepSettings,
    pub sweep: Option<toml::Table>,
}

impl Config {
    /// Sets one key, checking its type but not its physics (see `validate`).
    pub fn set(&mut self, key: &str, value: Value) -> Result<(), String> {
        match (key_kind(key), value) {
            (None, _) => Err(unknown_key_message(key)),
            (Some(KeyKind::Profile), Value::Profile(p)) => {
                self.params.profile = p;
                Ok(())
            }
            (Some(KeyKind::Profile), Value::Num(_)) => {
                Err("expected \"cycloid\" or \"sinusoid\"".to_string())
            }
            (Some(_), Value::Profile(_)) => Err("expected a number".to_string()),
            (Some(KeyKind::Global), Value::Num(v)) => {
                match key {
                    "sim.dt" => {
                        self.sim.dt = v;
                        self.step.auto_dt = false;
                    }
                    "sim.warmup_cycles" => self.sim.warmup_cycles = v,
                    "sim.eval_cycles" => self.sim.eval_cycles = v,
                    "sim.rtol" => self.step.rtol = v,
                    "sim.dt_max" => self.step.dt_max = v,
                    "sim.dt_min" => self.step.dt_min = v,
                    _ => unreachable!("global key table out of sync"),
                }
                Ok(())
            }
            (Some(KeyKind::Number), Value::Num(v)) => {
                *self
                    .params
                    .number_mut(key)
                    .expect("numeric key table out of sync") = v;
                Ok(())
            }
        }
    }

    /// The value of any key.
    pub fn get(&self, key: &str) -> Option<Value> {
        match key {
            "sim.dt" => Some(Value::Num(self.sim.dt)),
            "sim.warmup_cycles" => Some(Value::Num(self.sim.warmup_cycles)),
            "sim.eval_cycles" => Some(Value::Num(self.sim.eval_cycles)),
            "sim.rtol" => Some(Value::Num(self.step.rtol)),
            "sim.dt_max" => Some(Value::Num(self.step.dt_max)),
            "sim.dt_min" => Some(Value::Num(self.step.dt_min)),
            _ => self.params.get(key),
        }
    }

    /// Reads a TOML config file, applies `--set KEY=VALUE` overrides, and
    /// validates the result.
    pub fn load(path: &Path, sets: &[String]) -> Result<Config, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let mut cfg = Config::from_toml_str(&text, &file)?;
        let file_alone = cfg.validate(&file);
        for s in sets {
            cfg.apply_set(s)?;
        }
        cfg.resolve_auto_dt();
        match cfg.validate(&file) {
            Ok(()) => Ok(cfg),
            // the file was valid alone: the --set made it wrong
            Err(ConfigError::Key {
                key,
                value,
                message,
                ..
            }) if file_alone.is_ok() => Err(ConfigError::Key {
                file: "--set".into(),
                key,
                value,
                message: format!("{message} (over {file})"),
            }),
            Err(e) => Err(e),
        }
    }

    /// `sim.dt = "auto"`: the ladder is to choose the step. Until it has,
    /// `sim.dt` holds `sim.dt_max`, so that the validation sees a real step.
    pub fn set_dt_auto(&mut self) {
        self.step.auto_dt = true;
        self.resolve_auto_dt();
    }

    /// Keeps `sim.dt` at `sim.dt_max` while the step is `"auto"`.
    pub fn resolve_auto_dt(&mut self) {
        if self.step.auto_dt {
            self.sim.dt = self.step.dt_max;
        }
    }

    /// Parses TOML text (no physical validation). `file` names the source in
    /// errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Config, ConfigError> {
        let table: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ConfigError::Syntax {
                    file: file.to_string(),
                    message: toml_message(text, &e),
                    line: e.span().map(|s| line_of(text, s.start)),
                })?;
        let mut cfg = Config::default();
        for (section, body) in table {
            if section == "sweep" {
                match body {
                    toml::Value::Table(t) => cfg.sweep = Some(t),
                    other => {
                        return Err(ConfigError::Key {
                            file: file.to_string(),
                            key: "sweep".into(),
                            value: other.to_string(),
                            message: "expected a table".into(),
                        })
                    }
                }
                continue;
            }
            let toml::Value::Table(entries) = body else {
                let msg = if KEYS
                    .iter()
                    .any(|(k, _)| k.starts_with(&format!("{section}.")))
                {
                    "expected a table (section)".to_string()
                } else {
                    unknown_key_message(&section)
                };
                return Err(ConfigError::Key {
                    file: file.to_string(),
                    key: section.clone(),
                    value: body.to_string(),
                    message: msg,
                });
            };
            for (name, raw) in entries {
                let key = format!("{section}.{name}");
                if key == "sim.dt" && raw.as_str() == Some("auto") {
                    cfg.set_dt_auto();
                    continue;
                }
                let value = toml_to_value(&key, &raw).map_err(|message| ConfigError::Key {
                    file: file.to_string(),
                    key: key.clone(),
                    value: raw.to_string(),
                    message,
                })?;
                cfg.set(&key, value).map_err(|message| ConfigError::Key {
                    file: file.to_string(),
                    key: key.clone(),
                    value: raw.to_string(),
                    message,
                })?;
            }
        }
        cfg.resolve_auto_dt();
        Ok(cfg)
    }

    /// Applies a `KEY=VALUE` override from the command line.
    pub fn apply_set(&mut self, assignment: &str) -> Result<(), ConfigError> {
        let (key, raw) = parse_assignment(assignment)?;
        if key == "sim.dt" && raw.trim_matches('"') == "auto" {
            self.set_dt_auto();
            return Ok(());
        }
        let value = parse_cli_value(&key, &raw).map_err(|message| ConfigError::Key {
            file: "--set".into(),
            key: key.clone(),
            value: raw.clone(),
            message,
        })?;
        self.set(&key, value).map_err(|message| ConfigError::Key {
            file: "--set".into(),
            key,
            value: raw,
            message,
        })
    }

    /// Physical validation of the global settings and the base parameters.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        validate_sim(&self.sim, file)?;
        validate_step(&self.step, file)?;
        validate_params(&self.params, &self.sim, file, None)
    }
}

/// Splits `KEY=VALUE`.
pub fn parse_assignment(assignment: &str) -> Result<(String, String), ConfigError> {
    match assignment.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(ConfigError::Key {
            file: "--set".into(),
            key: assignment.to_string(),
            value: String::new(),
            message: "expected KEY=VALUE".into(),
        }),
    }
}

/// Parses a command-line (or CSV) value for `key`.
pub fn parse_cli_value(key: &str, raw: &str) -> Result<Value, String> {
    match key_kind(key) {
        None => Err(unknown_key_message(key)),
        Some(KeyKind::Profile) => Profile::parse(raw.trim_matches('"'))
            .map(Value::Profile)
            .ok_or_else(|| "expected \"cycloid\" or \"sinusoid\"".to_string()),
        Some(_) => raw
            .parse::<f64>()
            .map(Value::Num)
            .map_err(|_| "expected a number".to_string()),
    }
}

fn toml_to_value(key: &str, raw: &toml::Value) -> Result<Value, String> {
    match (key_kind(key), raw) {
        (None, _) => Err(unknown_key_message(key)),
        (Some(KeyKind::Profile), toml::Value::String(s)) => Profile::parse(s)
            .map(Value::Profile)
            .ok_or_else(|| "expected \"cycloid\" or \"sinusoid\"".to_string()),
        (Some(KeyKind::Profile), _) => Err("expected \"cycloid\" or \"sinusoid\"".to_string()),
        (Some(_), toml::Value::Float(v)) => Ok(Value::Num(*v)),
        (Some(_), toml::Value::Integer(v)) => Ok(Value::Num(*v as f64)),
        (Some(_), _) => Err("expected a number".to_string()),
    }
}

/// "unknown key" with a "did you mean" hint where one is close.
pub fn unknown_key_message(key: &str) -> String {
    match suggest_key(key) {
        Some(s) => format!("unknown key (did you mean `{s}`?)"),
        None => "unknown key".to_string(),
    }
}

/// A TOML error's message; a duplicate key is named (with its table).
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().to_string();
    let Some(span) = e.span().filter(|_| msg.starts_with("duplicate key")) else {
        return msg;
    };
    let Some(key) = text
        .get(span.clone())
        .map(str::trim)
        .filter(|k| !k.is_empty())
    else {
        return msg;
    };
    let before = &text[..span.start.min(text.len())];
    let table = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let full = match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    };
    format!(
        "duplicate key `{}` (given twice)",
        crate::error::one_line(&full)
    )
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

fn key_error(
    file: &str,
    key: &str,
    value: impl fmt::Display,
    message: impl Into<String>,
) -> ConfigError {
    ConfigError::Key {
        file: file.to_string(),
        key: key.to_string(),
        value: value.to_string(),
        message: message.into(),
    }
}

/// Validates the global settings.
pub fn validate_sim(sim: &SimSettings, file: &str) -> Result<(), ConfigError> {
    let checks: [(&str, f64, bool, &str); 3] = [
        ("sim.dt", sim.dt, sim.dt > 0.0, "must be > 0"),
        (
            "sim.warmup_cycles",
            sim.warmup_cycles,
            sim.warmup_cycles >= 0.0,
            "must be >= 0",
        ),
        (
            "sim.eval_cycles",
            sim.eval_cycles,
            sim.eval_cycles > 0.0,
            "must be > 0",
        ),
    ];
    for (key, v, ok, msg) in checks {
        if !v.is_finite() {
            return Err(key_error(file, key, v, "must be finite"));
        }
        if !ok {
            return Err(key_error(file, key, v, msg));
        }
    }
    if sim.dt > 0.01 {
        return Err(key_error(
            file,
            "sim.dt",
            sim.dt,
            "must be <= 0.01 (the contact springs need far smaller steps)",
        ));
    }
    Ok(())
}

/// Validates the step-check settings.
pub fn validate_step(step: &StepSettings, file: &str) -> Result<(), ConfigError> {
    for (key, v) in [
        ("sim.rtol", step.rtol),
        ("sim.dt_max", step.dt_max),
        ("sim.dt_min", step.dt_min),
    ] {
        if !v.is_finite() {
            return Err(key_error(file, key, v, "must be finite"));
        }
        if !(v > 0.0) {
            return Err(key_error(file, key, v, "must be > 0"));
        }
    }
    if step.rtol >= 1.0 {
        return Err(key_error(
            file,
            "sim.rtol",
            step.rtol,
            "must be < 1 (a relative error)",
        ));
    }
    if step.dt_max > 0.01 {
        return Err(key_error(
            file,
            "sim.dt_max",
            step.dt_max,
            "must be <= 0.01",
        ));
    }
    if step.dt_min > step.dt_max {
        return Err(key_error(
            file,
            "sim.dt_min",
            step.dt_min,
            format!("must be <= sim.dt_max = {}", step.dt_max),
        ));
    }
    Ok(())
}

/// Validates one instance's parameters: finiteness, physics, and that the
/// desired trajectory stays within the leg's reach over the whole cycle.
/// `instance` names the instance in a batch, if any.
pub fn validate_params(
    p: &Params,
    sim: &SimSettings,
    file: &str,
    instance: Option<usize>,
) -> Result<(), ConfigError> {
    let at = |key: &str| match instance {
        Some(i) => format!("{key} (instance {i})"),
        None => key.to_string(),
    };
    enum Rule {
        Positive,
        NonNegative,
        Any,
        OpenUnit,
    }
    use Rule::*;
    let rules: [(&str, f64, Rule); 26] = [
        ("robot.l1", p.l1, Positive),
        ("robot.l2", p.l2, Positive),
        ("robot.m1", p.m1, Positive),
        ("robot.m2", p.m2, Positive),
        ("robot.body_mass", p.body_mass, Positive),
        ("robot.stroke_pitch", p.stroke_pitch, NonNegative),
        ("body.kx", p.body_kx, NonNegative),
        ("body.ky", p.body_ky, NonNegative),
        ("body.bx", p.body_bx, NonNegative),
        ("body.by", p.body_by, NonNegative),
        ("ground.kx", p.ground_kx, NonNegative),
        ("ground.ky", p.ground_ky, NonNegative),
        ("ground.bx", p.ground_bx, NonNegative),
        ("ground.by", p.ground_by, NonNegative),
        ("gait.duty_factor", p.duty_factor, OpenUnit),
        ("gait.step_length", p.step_length, Positive),
        ("gait.velocity", p.velocity, Positive),
        ("gait.body_height", p.body_height, Positive),
        ("gait.foot_clearance", p.foot_clearance, NonNegative),
        ("gait.foot_offset", p.foot_offset, Any),
        ("control.kp", p.kp, NonNegative),
        ("control.kd", p.kd, NonNegative),
        ("control.kf_high", p.kf_high, NonNegative),
        ("control.kf_low", p.kf_low, NonNegative),
        ("control.foot_threshold", p.foot_threshold, Any),
        ("control.tau_max", p.tau_max, Positive),
    ];
    for (key, v, rule) in rules {
        if !v.is_finite() {
            return Err(key_error(file, &at(key), v, "must be finite"));
        }
        let bad = match rule {
            Positive => (!(v > 0.0)).then_some("must be > 0"),
            NonNegative => (!(v >= 0.0)).then_some("must be >= 0"),
            OpenUnit => (!(v > 0.0 && v < 1.0)).then_some("must be in (0, 1)"),
            Any => None,
        };
        if let Some(msg) = bad {
            return Err(key_error(file, &at(key), v, msg));
        }
    }
    let t = p.cycle_time();
    if sim.eval_steps(t) == 0 {
        return Err(key_error(
            file,
            &at("sim.eval_cycles"),
            sim.eval_cycles,
            format!("gives no evaluation step (T = {t} s, dt = {} s)", sim.dt),
        ));
    }
    check_step_count(p, sim, file, &at)?;
    crate::model::gait::check_reach(p).map_err(|reach| {
        key_error(
            file,
            &at("gait"),
            format!(
                "step_length={}, body_height={}, foot_clearance={}, foot_offset={}, duty_factor={}, l1={}, l2={}",
                p.step_length, p.body_height, p.foot_clearance, p.foot_offset, p.duty_factor, p.l1, p.l2
            ),
            format!("desired foot trajectory out of the leg's reach: {reach}"),
        )
    })
}

/// The most steps one instance may take: one instance runs on one core, and
/// 1e13 steps are months of it.
pub const MAX_INSTANCE_STEPS: f64 = 1e13;

/// Refuses a step count that no machine can run (or that overflows the
/// step counters), computed in floating point.
fn check_step_count(
    p: &Params,
    sim: &SimSettings,
    file: &str,
    at: &dyn Fn(&str) -> String,
) -> Result<(), ConfigError> {
    let t = p.cycle_time();
    let warm = sim.warmup_cycles * t / sim.dt;
    let eval = sim.eval_cycles * t / sim.dt;
    let steps = warm + eval;
    if steps.is_finite() && steps <= MAX_INSTANCE_STEPS {
        return Ok(());
    }
    let (key, v) = if warm > eval {
        ("sim.warmup_cycles", sim.warmup_cycles)
    } else {
        ("sim.eval_cycles", sim.eval_cycles)
    };
    Err(key_error(
        file,
        &at(key),
        v,
        format!(
            "gives {steps:.3e} steps per instance (T = {t} s, dt = {} s): more than {MAX_INSTANCE_STEPS:.0e}, which no machine can run",
            sim.dt
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_duplicate_toml_key_is_named() {
        let e = Config::from_toml_str("[control]\nkp = 1\nkp = 2\n", "d.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.toml:3") && e.contains("`control.kp`"), "{e}");
    }

    #[test]
    fn a_set_that_breaks_a_valid_file_blames_set() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(&p, "[control]\nkp = 100\n").unwrap();
        let e = Config::load(&p, &["control.kp=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("--set: control.kp = -1"), "{e}");
    }

    #[test]
    fn step_counts_no_machine_can_run_are_refused() {
        let mut cfg = Config::default();
        cfg.sim.eval_cycles = 922337203685477.6;
        let e = cfg.validate("x.toml").unwrap_err().to_string();
        assert!(
            e.contains("sim.eval_cycles") && e.contains("no machine"),
            "{e}"
        );
        let mut cfg = Config::default();
        cfg.sim.dt = 1e-300;
        let e = cfg.validate("x.toml").unwrap_err().to_string();
        assert!(e.contains("steps per instance"), "{e}");
    }

    #[test]
    fn every_key_round_trips_through_set_and_get() {
        let mut cfg = Config::default();
        for (i, (key, kind)) in KEYS.iter().enumerate() {
            let v = match kind {
                KeyKind::Profile => Value::Profile(Profile::Sinusoid),
                _ => Value::Num(1.0 + i as f64),
            };
            cfg.set(key, v.clone()).unwrap();
            assert_eq!(cfg.get(key), Some(v), "{key}");
        }
    }

    #[test]
    fn unknown_key_suggests_the_closest() {
        assert_eq!(suggest_key("control.kf_lwo"), Some("control.kf_low"));
        assert!(unknown_key_message("zzz").ends_with("unknown key"));
    }

    #[test]
    fn toml_sections_parse_with_integers_as_numbers() {
        let cfg = Config::from_toml_str(
            "[control]\nkp = 3000\nkf_low = 0.4\n[gait]\nprofile = \"sinusoid\"\n[sim]\ndt = 1e-4\n",
            "t.toml",
        )
        .unwrap();
        assert_eq!(cfg.params.kp, 3000.0);
        assert_eq!(cfg.params.kf_low, 0.4);
        assert_eq!(cfg.params.profile, Profile::Sinusoid);
        assert_eq!(cfg.sim.dt, 1e-4);
    }

    #[test]
    fn bad_values_name_file_key_and_value() {
        let e = Config::from_toml_str("[robot]\nm1 = \"heavy\"\n", "x.toml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("x.toml") && s.contains("robot.m1") && s.contains("heavy"),
            "{s}"
        );
        let cfg = Config::from_toml_str("[robot]\nm1 = -1.0\n", "x.toml").unwrap();
        let s = cfg.validate("x.toml").unwrap_err().to_string();
        assert!(s.contains("robot.m1") && s.contains("-1"), "{s}");
    }

    #[test]
    fn default_paper_config_is_valid() {
        Config::default().validate("default").unwrap();
    }

    #[test]
    fn window_lengths_follow_model_section_7() {
        let sim = SimSettings {
            dt: 1e-4,
            warmup_cycles: 0.5,
            eval_cycles: 1.0,
        };
        assert_eq!(sim.warmup_steps(1.0), 5000);
        assert_eq!(sim.eval_steps(1.25), 12500);
    }
}
