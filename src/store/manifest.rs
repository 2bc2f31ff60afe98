//! The manifest of an output folder (`manifest.json`): the resolved config
//! as JSON, timestamps.

use std::path::{Path, PathBuf};

use crate::backend::batch::InstanceResult;
use crate::error::{ConfigError, Error};
use crate::model::config::Config;
use crate::model::params::Value;
use crate::sweep::job::{Job, JobOptions};

/// A value as JSON (numbers as numbers, a profile as its name).
pub fn value_json(v: &Value) -> serde_json::Value {
    match v {
        Value::Num(x) => serde_json::Value::from(*x),
        Value::Profile(p) => serde_json::Value::from(p.as_str()),
    }
}

/// Every key of the config with its (base) value, in the order of docs/MODEL.md
/// §12.
pub fn resolved_config_json(cfg: &Config) -> serde_json::Value {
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

/// RFC 3339 UTC (`2026-12-13T06:00:00.123Z`) of a system time.
pub fn rfc3339(t: std::time::SystemTime) -> String {
    let d = t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs() as i64;
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // civil_from_days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = if month <= 2 { y + 1 } else { y };
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// A finished sweep of `dir`: its job (from `manifest.json`, with `map`
/// and `fix` for the plots), its results (`results.csv`) and the manifest.
pub fn load_finished(
    dir: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<(Job, Vec<InstanceResult>, serde_json::Value), Error> {
    let mpath = dir.join("manifest.json");
    let mfile = mpath.display().to_string();
    let text = std::fs::read_to_string(&mpath).map_err(|e| Error::Input {
        path: mfile.clone(),
        message: e.to_string(),
    })?;
    let m: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::input(&mpath, format!("invalid JSON: {e}")))?;
    let mut cfg = Config::default();
    if let Some(obj) = m.get("config").and_then(|c| c.as_object()) {
        for (k, v) in obj {
            if k == "sim.dt" && v.as_str() == Some("auto") {
                cfg.set_dt_auto();
                continue;
            }
            let value = match v {
                serde_json::Value::Number(n) => n.as_f64().map(Value::Num),
                serde_json::Value::String(s) => {
                    crate::model::params::Profile::parse(s).map(Value::Profile)
                }
                _ => None,
            };
            let value = value.ok_or_else(|| ConfigError::key(&mfile, k, v, "unexpected value"))?;
            cfg.set(k, value)
                .map_err(|msg| ConfigError::key(&mfile, k, v, msg))?;
        }
    }
    let sweep = m.get("sweep").cloned().unwrap_or_default();
    let mut opts = JobOptions {
        map,
        fix,
        ..JobOptions::default()
    };
    if let Some(p) = sweep.get("points").and_then(|p| p.as_str()) {
        opts.points = Some(PathBuf::from(p));
    } else {
        let table: toml::Table = serde_json::from_value(sweep.clone())
            .map_err(|e| ConfigError::key(&mfile, "sweep", &sweep, e.to_string()))?;
        cfg.sweep = Some(table);
    }
    let job = Job::new(cfg, &mfile, &opts)?;
    let rpath = dir.join("results.csv");
    let rfile = rpath.display().to_string();
    let text = std::fs::read_to_string(&rpath).map_err(|e| Error::Input {
        path: rfile.clone(),
        message: e.to_string(),
    })?;
    let results = crate::store::results::parse_results(&text, &rfile)?.results;
    if results.len() != job.expanded.points.len() {
        return Err(ConfigError::key(
            &rfile,
            "(rows)",
            results.len(),
            format!(
                "the manifest's sweep has {} instances",
                job.expanded.points.len()
            ),
        )
        .into());
    }
    Ok((job, results, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_formats_utc() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_797_148_800_123);
        assert_eq!(rfc3339(t), "2026-12-13T08:00:00.123Z");
        assert_eq!(rfc3339(std::time::UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
    }
}
