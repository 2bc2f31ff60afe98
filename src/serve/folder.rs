//! The sweep folder `serve` reads: verified once, before it serves, then
//! held in memory (results.csv's text and the manifest), never written.

use crate::error::Error;
use std::path::{Path, PathBuf};

/// A finished sweep folder, read and verified.
#[derive(Debug)]
pub struct Folder {
    /// The folder.
    pub dir: PathBuf,
    /// manifest.json, parsed.
    pub manifest: serde_json::Value,
    /// results.csv's header.
    pub columns: Vec<String>,
    /// results.csv's rows, as written (row i is instance i).
    pub rows: Vec<csv::StringRecord>,
    /// Whether each column reads as numbers (`numeric`).
    pub numeric: Vec<bool>,
}

impl Folder {
    /// Reads `dir`: a folder no run holds, whose results.csv is the one
    /// its manifest's checksum names.
    pub fn load(dir: &Path) -> Result<Folder, Error> {
        crate::store::lock::check_free(dir)?;
        let m = crate::store::manifest::Manifest::read(dir)?;
        crate::store::manifest::verify_results(dir, &m)?;
        let path = dir.join("manifest.json");
        let text = crate::store::manifest::read_limited(&path).map_err(|e| Error::io(&path, e))?;
        let manifest =
            serde_json::from_str(&text).map_err(|e| Error::input(&path, e.to_string()))?;
        let path = dir.join("results.csv");
        let mut r =
            csv::Reader::from_path(&path).map_err(|e| Error::input(&path, e.to_string()))?;
        let columns: Vec<String> = r
            .headers()
            .map_err(|e| Error::input(&path, e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let rows = r
            .records()
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| Error::input(&path, e.to_string()))?;
        let numeric = (0..columns.len()).map(|c| numeric(&rows, c)).collect();
        Ok(Folder {
            dir: dir.to_path_buf(),
            manifest,
            columns,
            rows,
            numeric,
        })
    }
}

/// Whether every value of column `c` reads as a number (NaN and the empty
/// field included: they are sent as null).
fn numeric(rows: &[csv::StringRecord], c: usize) -> bool {
    rows.iter().all(|r| {
        r.get(c)
            .is_some_and(|v| v.is_empty() || v.parse::<f64>().is_ok())
    })
}

/// A field as JSON: a number where `numeric` (null where not finite or
/// empty), else the text.
pub(super) fn json_value(text: &str, numeric: bool) -> serde_json::Value {
    match numeric {
        true => text
            .parse::<f64>()
            .ok()
            .and_then(serde_json::Number::from_f64)
            .map_or(serde_json::Value::Null, serde_json::Value::Number),
        false => serde_json::Value::String(text.to_string()),
    }
}
