//! The manifest of an output folder (`manifest.json`): the resolved config
//! as JSON, timestamps.

use crate::model::config::Config;
use crate::model::params::Value;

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
