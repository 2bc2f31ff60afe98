//! A points CSV (`--points F.csv`): a header of per-instance config keys,
//! then one row per instance.

use crate::error::ConfigError;
use crate::model::config::parse_cli_value;
use crate::model::keys::{key_kind, unknown_key_message, KeyKind};
use crate::model::params::Value;

/// Points read from a CSV whose header names config keys, held column by
/// column (one value per row).
#[derive(Clone, Debug, PartialEq)]
pub struct PointsCsv {
    /// The header's config keys, one per column, in order.
    pub keys: Vec<String>,
    /// The values of each column (in the order of `keys`), one per row.
    pub columns: Vec<Vec<Value>>,
}

impl PointsCsv {
    /// The number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |c| c.len())
    }
    /// Whether the file has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A record that cannot be read: the file's own error (a folder, a read
/// failure) as such, else the CSV's at `at`.
fn unreadable(file: &str, at: &str, e: csv::Error) -> ConfigError {
    match e.kind() {
        csv::ErrorKind::Io(io) => ConfigError::Io {
            file: file.to_string(),
            message: io.to_string().into(),
        },
        _ => ConfigError::key(file, at, "", format!("unreadable CSV: {e}")),
    }
}

/// Parses a points CSV: a header of per-instance config keys, then one row
/// per instance. `file` names it in errors.
#[cfg(test)]
pub(crate) fn parse_points_csv(text: &str, file: &str) -> Result<PointsCsv, ConfigError> {
    read_points_csv(text.as_bytes(), file)
}

/// As `parse_points_csv`, reading `input` record by record (a large file
/// is never held whole: only its values, column by column).
pub(crate) fn read_points_csv(
    input: impl std::io::Read,
    file: &str,
) -> Result<PointsCsv, ConfigError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(input);
    let mut records = rdr.records();
    let header = match records.next() {
        None => {
            return Err(ConfigError::key(
                file,
                "(header)",
                "",
                "empty points file: expected a header of config keys",
            ))
        }
        Some(Err(e)) => {
            return Err(unreadable(file, "(header)", e));
        }
        Some(Ok(h)) => h,
    };
    let keys = header_keys(&header, file)?;
    let mut columns: Vec<Vec<Value>> = vec![Vec::new(); keys.len()];
    for (r, rec) in records.enumerate() {
        // the line in the file (comment and blank lines counted), not the record
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(r + 2, |p| p.line() as usize);
            unreadable(file, &format!("line {line}"), e)
        })?;
        let line = rec.position().map_or(r + 2, |p| p.line() as usize);
        push_row(&rec, line, &keys, &mut columns, file)?;
    }
    if columns[0].is_empty() {
        return Err(ConfigError::key(
            file,
            "(rows)",
            "",
            "the points file has a header but no rows",
        ));
    }
    Ok(PointsCsv { keys, columns })
}

/// The keys of the header: per-instance config keys, each once, at least
/// one.
fn header_keys(header: &csv::StringRecord, file: &str) -> Result<Vec<String>, ConfigError> {
    let mut keys = Vec::new();
    for (col, k) in header.iter().enumerate() {
        let column = format!("header column {}", col + 1);
        match key_kind(k) {
            None => return Err(ConfigError::key(file, column, k, unknown_key_message(k))),
            Some(KeyKind::Global) => {
                return Err(ConfigError::key(
                    file,
                    column,
                    k,
                    "a global key (sim.*) cannot vary per instance",
                ))
            }
            Some(_) => {}
        }
        if keys.iter().any(|x: &String| x == k) {
            return Err(ConfigError::key(file, column, k, "duplicate key"));
        }
        keys.push(k.to_string());
    }
    if keys.is_empty() || (keys.len() == 1 && keys[0].is_empty()) {
        return Err(ConfigError::key(
            file,
            "(header)",
            "",
            "expected a header of config keys",
        ));
    }
    Ok(keys)
}

/// The values of the row at `line` onto the columns: one field per key,
/// each a value of its key (a number finite).
fn push_row(
    rec: &csv::StringRecord,
    line: usize,
    keys: &[String],
    columns: &mut [Vec<Value>],
    file: &str,
) -> Result<(), ConfigError> {
    if rec.len() != keys.len() {
        return Err(ConfigError::key(
            file,
            format!("line {line}"),
            rec.iter().collect::<Vec<_>>().join(","),
            format!(
                "{} fields, expected {} ({})",
                rec.len(),
                keys.len(),
                if rec.len() < keys.len() {
                    "missing fields"
                } else {
                    "extra fields"
                }
            ),
        ));
    }
    for ((k, field), column) in keys.iter().zip(rec.iter()).zip(columns.iter_mut()) {
        let v = parse_cli_value(k, field)
            .and_then(|v| match v {
                Value::Num(x) if !x.is_finite() => Err("must be finite".to_string()),
                v => Ok(v),
            })
            .map_err(|m| ConfigError::key(file, format!("{k} (line {line})"), field, m))?;
        column.push(v);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::Profile;

    #[test]
    fn points_csv_parses_rows_in_order() {
        let p = parse_points_csv(
            "control.kp, gait.profile\n1000,cycloid\n2000, sinusoid\n",
            "p.csv",
        )
        .unwrap();
        assert_eq!(p.keys, vec!["control.kp", "gait.profile"]);
        assert_eq!(p.len(), 2);
        assert_eq!(
            p.columns,
            vec![
                vec![Value::Num(1000.0), Value::Num(2000.0)],
                vec![
                    Value::Profile(Profile::Cycloid),
                    Value::Profile(Profile::Sinusoid)
                ]
            ]
        );
    }

    fn bad_csv(text: &str, needles: &[&str]) {
        let e = parse_points_csv(text, "p.csv").unwrap_err().to_string();
        assert!(e.contains("p.csv"), "{e}");
        for n in needles {
            assert!(e.contains(n), "{e} lacks {n}");
        }
    }

    #[test]
    fn bad_points_csv_are_config_errors() {
        bad_csv(
            "control.kpp\n1\n",
            &["control.kpp", "did you mean `control.kp`"],
        );
        bad_csv("sim.dt\n1e-4\n", &["sim.dt", "global"]);
        // a column that resembles a key names it, as Python's DataFrames do
        bad_csv(
            "control.kp,Kd\n1,2\n",
            &[
                "Kd",
                "did you mean `control.kd`? the key without its section",
            ],
        );
        bad_csv(
            "control_kf_low\n0.3\n",
            &["did you mean `control.kf_low`? an underscore for its dot"],
        );
        bad_csv(
            "control.kp\nabc\n",
            &["control.kp (line 2)", "abc", "number"],
        );
        bad_csv("control.kp,control.kd\n1\n", &["line 2", "missing"]);
        bad_csv("control.kp\n1,2\n", &["line 2", "extra"]);
        bad_csv("control.kp\n", &["no rows"]);
        bad_csv("", &["empty"]);
        bad_csv(
            "gait.profile\nsquare\n",
            &["gait.profile (line 2)", "square"],
        );
        bad_csv("control.kp,control.kp\n1,2\n", &["duplicate"]);
        bad_csv("control.kp\ninf\n", &["finite"]);
    }
}
