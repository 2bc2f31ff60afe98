//! A configuration file: the per-instance parameters, the global settings
//! and the raw `[sweep]` table; TOML parsing and `--set` overrides.
//!
//! Every key is optional and defaults to the paper. A config error names the
//! file, the key and the value (`ConfigError`), and is raised before anything
//! is simulated. The keys themselves are those of the key table (`keys`).

use std::path::Path;

use crate::error::{Arg, ConfigError};

use super::keys::{key, key_kind, unknown_key_message, KeyKind, Slot, KEYS};
use super::params::{Params, Profile, SimSettings, StepSettings, Value};
use super::validate::{validate_params, validate_sim, validate_step};

/// A whole configuration: the per-instance parameters, the global settings,
/// and the raw `[sweep]` table (interpreted by the sweep module).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Config {
    /// The per-instance parameters (every key not *global*), the base values a sweep's axes
    /// override.
    pub params: Params,
    /// The *global* `sim.*` settings of every instance: the step and the cycles.
    pub sim: SimSettings,
    /// The step-size check and `sim.dt = "auto"` settings (`sim.rtol`, `sim.dt_max`, `sim.dt_min`).
    pub step: StepSettings,
    /// The raw `[sweep]` table, if the file has one (read by `sweep::def`).
    pub sweep: Option<toml::Table>,
}

impl Config {
    /// Sets one key, checking its type but not its physics (see `validate`).
    pub fn set(&mut self, name: &str, value: Value) -> Result<(), String> {
        let Some(k) = key(name) else {
            return Err(unknown_key_message(name));
        };
        match (k.slot, value) {
            (Slot::Profile, Value::Profile(p)) => self.params.profile = p,
            (Slot::Profile, Value::Num(_)) => {
                return Err("expected \"cycloid\" or \"sinusoid\"".to_string())
            }
            (_, Value::Profile(_)) => return Err("expected a number".to_string()),
            (Slot::Param(f), Value::Num(v)) => *f(&mut self.params) = v,
            (Slot::Sim(f), Value::Num(v)) => {
                *f(&mut self.sim) = v;
                if name == "sim.dt" {
                    self.step.auto_dt = false;
                }
            }
            (Slot::Step(f), Value::Num(v)) => *f(&mut self.step) = v,
        }
        Ok(())
    }

    /// The value of any key.
    pub fn get(&self, name: &str) -> Option<Value> {
        match key(name)?.slot {
            Slot::Sim(f) => Some(Value::Num(*f(&mut self.sim.clone()))),
            Slot::Step(f) => Some(Value::Num(*f(&mut self.step.clone()))),
            _ => self.params.get(name),
        }
    }

    /// Reads a TOML config file, applies `--set KEY=VALUE` overrides, and
    /// validates the result.
    pub fn load(path: &Path, sets: &[String]) -> Result<Config, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            file: file.clone(),
            message: e.to_string().into(),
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
            }) if file_alone.is_ok() => Err(ConfigError::key(
                Arg::Set,
                key,
                value,
                message.then(format!(" (over {file})")),
            )),
            Err(e) => Err(e),
        }
    }

    /// `sim.dt = "auto"`: each instance is refined (`sweep::refine`). Meanwhile
    /// `sim.dt` holds `sim.dt_max`, so that the validation sees a real step.
    pub(crate) fn set_dt_auto(&mut self) {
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
                        return Err(ConfigError::key(
                            file.to_string(),
                            "sweep",
                            other.to_string(),
                            "expected a table",
                        ))
                    }
                }
                continue;
            }
            let toml::Value::Table(entries) = body else {
                let msg = if KEYS
                    .iter()
                    .any(|k| k.name.starts_with(&format!("{section}.")))
                {
                    "expected a table (section)".to_string()
                } else {
                    unknown_key_message(&section)
                };
                return Err(ConfigError::key(
                    file.to_string(),
                    section.clone(),
                    body.to_string(),
                    msg,
                ));
            };
            for (name, raw) in entries {
                let key = format!("{section}.{name}");
                if key == "sim.dt" && raw.as_str() == Some("auto") {
                    cfg.set_dt_auto();
                    continue;
                }
                let value = toml_to_value(&key, &raw).map_err(|message| {
                    ConfigError::key(file.to_string(), key.clone(), raw.to_string(), message)
                })?;
                cfg.set(&key, value).map_err(|message| {
                    ConfigError::key(file.to_string(), key.clone(), raw.to_string(), message)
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
        let value = parse_cli_value(&key, &raw)
            .map_err(|message| ConfigError::key(Arg::Set, key.clone(), raw.clone(), message))?;
        self.set(&key, value)
            .map_err(|message| ConfigError::key(Arg::Set, key, raw, message))
    }

    /// Physical validation of the global settings and the base parameters.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        validate_sim(&self.sim, file)?;
        validate_step(&self.step, file)?;
        validate_params(&self.params, &self.sim, file, None)?;
        if self.step.auto_dt {
            // the finest step "auto" may reach bounds one robot's work
            let finest = self.step.finest_dt();
            let t = self.params.cycle_time();
            let steps = (self.sim.warmup_cycles + self.sim.eval_cycles) * t / finest;
            let max = crate::model::validate::MAX_INSTANCE_STEPS;
            if steps.is_nan() || steps > max {
                return Err(ConfigError::key(
                    file,
                    "sim.dt_min",
                    format!("{:e}", self.step.dt_min),
                    format!("the robot would take {steps:.3e} steps at the finest step {finest:e} s: more than {max:.0e}, which no machine can run (a larger sim.dt_min)"),
                ));
            }
        }
        Ok(())
    }
}

/// A value as JSON (numbers as numbers, a profile as its name).
pub fn value_json(v: &Value) -> serde_json::Value {
    match v {
        Value::Num(x) => serde_json::Value::from(*x),
        Value::Profile(p) => serde_json::Value::from(p.as_str()),
    }
}

/// Every key of the config with its (base) value, in the order of docs/MODEL.md
/// §12.
pub(crate) fn resolved_config_json(cfg: &Config) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for k in crate::model::keys::KEYS.iter().map(|key| key.name) {
        if k == "sim.dt" && cfg.step.auto_dt {
            m.insert(k.to_string(), "auto".into());
        } else if let Some(v) = cfg.get(k) {
            m.insert(k.to_string(), value_json(&v));
        }
    }
    serde_json::Value::Object(m)
}

/// Splits `KEY=VALUE`.
pub(crate) fn parse_assignment(assignment: &str) -> Result<(String, String), ConfigError> {
    match assignment.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(ConfigError::key(
            Arg::Set,
            assignment.to_string(),
            String::new(),
            "expected KEY=VALUE",
        )),
    }
}

/// Parses a command-line (or CSV) value for `key`.
pub(crate) fn parse_cli_value(key: &str, raw: &str) -> Result<Value, String> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Text;
    use crate::model::keys::suggest_key;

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
        let e = Config::load(&p, &["control.kp=-1".into()]).unwrap_err();
        assert!(
            matches!(&e, ConfigError::Key { file, .. } if *file == Text::from(Arg::Set)),
            "{e:?}"
        );
        assert!(e.to_string().starts_with("`set`: control.kp = -1"), "{e}");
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
        for (i, k) in KEYS.iter().enumerate() {
            let key = k.name;
            let v = match k.kind {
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
    fn a_name_that_resembles_a_key_says_which_and_how() {
        use crate::model::keys::resembled_key;
        for (name, key, why) in [
            ("Control.Kd", "control.kd", "the same key in another case"),
            ("control_kd", "control.kd", "an underscore for its dot"),
            (
                "control_kf_low",
                "control.kf_low",
                "an underscore for its dot",
            ),
            ("kd", "control.kd", "the key without its section"),
            ("Kd", "control.kd", "the key without its section"),
            ("kf_low", "control.kf_low", "the key without its section"),
            ("y_F0", "control.foot_threshold", "the paper's symbol"),
            ("control.kf_lwo", "control.kf_low", "a near miss"),
            (
                "kf_lwo",
                "control.kf_low",
                "a near miss of the key without its section",
            ),
        ] {
            assert_eq!(resembled_key(name), Some((key, why.to_string())), "{name}");
        }
        // a key, and labels a study carries, resemble nothing
        let labels = [
            "label", "run_id", "seed", "trial", "group", "note", "name", "x", "y", "id",
        ];
        for name in ["control.kd"].into_iter().chain(labels) {
            assert_eq!(resembled_key(name), None, "{name}");
        }
        assert_eq!(
            unknown_key_message("kd"),
            "unknown key (did you mean `control.kd`? the key without its section)"
        );
        // a tail two sections share names both
        let (k, why) = resembled_key("kx").unwrap();
        assert_eq!(
            (k, why.as_str()),
            ("body.kx", "the key without its section; or `ground.kx`")
        );
        // an error still spells out the closest key where nothing resembles
        assert_eq!(
            unknown_key_message("controlkp"),
            "unknown key (did you mean `control.kp`?)"
        );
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
