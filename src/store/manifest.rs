//! The manifest of an output folder (`manifest.json`), typed: written by a
//! sweep (`run`), read back by `--resume` (its fingerprint), by `merge`
//! (each shard's, and the merged one) and by `plot`/`animate` on a finished
//! folder (`load_finished`). Also the resolved config as JSON, timestamps.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, Error, IntegrityError};
use crate::model::config::Config;
use crate::model::params::Value;
use crate::store::columnar::{Format, PARQUET};
use crate::sweep::job::{Job, JobOptions};

/// The shard a manifest's run was: index, count and ids `[start, end)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardRecord {
    /// The shard's 0-based index, below `count` (`--shard INDEX/COUNT`).
    pub index: usize,
    /// How many shards the sweep was split into.
    pub count: usize,
    /// The sweep ids `[start, end)` this shard ran.
    pub ids: [usize; 2],
}

/// Which engine computed which ids `[start, end)` of the whole sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentRecord {
    /// The sweep ids `[start, end)` of the segment.
    pub ids: [usize; 2],
    /// The engine that computed them (`Backend::describe`), such as after a fallback.
    pub backend: String,
}

/// `manifest.json`: what ran, how, on what, how long, with which checks,
/// and which files it wrote. A folder's results are complete once it exists.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The version of hexsweep that wrote the manifest (`CARGO_PKG_VERSION`).
    pub hexsweep_version: String,
    /// `sweep` or `merge`.
    pub command: String,
    #[serde(default)]
    pub(crate) config_file: String,
    /// Every key with its base value (`resolved_config_json`).
    #[serde(default)]
    pub config: serde_json::Value,
    /// The `[sweep]` table as JSON.
    #[serde(default)]
    pub sweep: serde_json::Value,
    #[serde(default)]
    pub(crate) grid_order: String,
    #[serde(default)]
    pub(crate) swept_keys: Vec<String>,
    /// The engine (of a merge: the first shard's; see `backends`).
    #[serde(default)]
    pub backend: String,
    /// The fingerprint of the job (`sweep::job::fingerprint`).
    #[serde(default)]
    pub(crate) config_hash: String,
    #[serde(default)]
    pub(crate) total_instances: usize,
    /// The shard this folder ran (None for a whole sweep or a merge).
    #[serde(default)]
    pub shard: Option<ShardRecord>,
    /// When the computing started, RFC 3339 UTC (`2026-12-13T06:00:00.123Z`).
    pub start: String,
    /// When the computing ended, RFC 3339 UTC.
    pub end: String,
    /// The instances in this folder's `results.csv` (a shard's ids; all of them after a merge).
    pub instances: usize,
    /// The step (None after a merge of shards that ran at different steps:
    /// see `dt_per_shard`).
    pub dt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) dt_per_shard: Option<Vec<Option<f64>>>,
    /// How many instances ended `diverged` (a non-finite state).
    pub diverged: usize,
    /// How many instances ended `fallen` (a hip or knee below the ground).
    pub fallen: usize,
    /// The step check (`StepCheck::to_json`, with its `wall_s`), or null.
    #[serde(default)]
    pub step_check: serde_json::Value,
    /// The `sim.dt = "auto"` refinement's tally (`sweep::tally::Tally`,
    /// summed over the shards after a merge), or null.
    #[serde(default)]
    pub dt_auto: serde_json::Value,
    /// The f32 spot checks, or null (a list per shard after a merge).
    #[serde(default)]
    pub verify: serde_json::Value,
    /// The run's warnings (from the checks), one line each.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The instance-steps of all the rows (every level run, for `sim.dt = "auto"`).
    pub instance_steps: u64,
    /// The computing's wall time in s (summed over the shards after a merge; the checks have their
    /// own).
    pub wall_s: f64,
    /// The instance-steps computed by the process(es) that finished the run
    /// (less than `instance_steps` after a resume).
    pub instance_steps_run: u64,
    /// Throughput: `instance_steps_run` over `wall_s`, instance-steps per s.
    pub instance_steps_per_s: f64,
    /// Which engine computed which sweep ids (more than one after a fallback or a merge).
    #[serde(default)]
    pub segments: Vec<SegmentRecord>,
    /// The files the run wrote into the folder (`results.csv`, `manifest.json`, the plots).
    pub files: Vec<String>,
    /// Notes on the outputs, such as why there are no plots or why they were thinned.
    #[serde(default)]
    pub notes: Vec<String>,
    /// A merge: the shard folders merged, and each shard's engine.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
    /// A merge: each shard's engine (`backend`), in the order of `merged_from`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub backends: Vec<String>,
    /// The process's peak resident memory, bytes (where the system says).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_memory_bytes: Option<u64>,
    /// Instances per durable chunk (the most held in memory at once).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chunk: Option<usize>,
    /// The SHA-256 of `results.csv` as the run (or merge) finished it;
    /// `merge`, `plot`, `animate DIR` and `--resume` verify it (only a
    /// manifest of a version before it was recorded may have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub results_sha256: Option<String>,
    /// Plots that were not drawn (a plot failed; the results are complete).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_plots: Vec<String>,
}

impl Manifest {
    /// The commands whose manifests this tool writes.
    pub(crate) const COMMANDS: [&'static str; 2] = ["sweep", "merge"];

    /// The folder's results file, as `files` lists it: `results.parquet`
    /// (`sweep --output-format parquet`), else `results.csv`.
    pub fn results_file(&self) -> &'static str {
        self.results_format().file()
    }

    /// The format of the folder's results file (`results_file`).
    pub fn results_format(&self) -> Format {
        if self.files.iter().any(|f| f == PARQUET) {
            Format::Parquet
        } else {
            Format::Csv
        }
    }

    /// Parses a manifest's text.
    pub fn parse(text: &str) -> Result<Manifest, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }

    /// Reads `dir/manifest.json` (bad input naming the file if it is not a
    /// manifest of this tool).
    pub fn read(dir: &Path) -> Result<Manifest, Error> {
        let path = dir.join("manifest.json");
        let text = read_limited(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound
                && dir.join(crate::store::chunked::PROGRESS).exists()
            {
                Error::input(
                    dir,
                    crate::error::text!(
                        "holds an interrupted run (no manifest.json yet): continue it with ",
                        crate::error::Arg::Resume
                    ),
                )
            } else if e.kind() == std::io::ErrorKind::NotFound
                && crate::store::mark::merge_mark_accounts(dir)
            {
                Error::input(dir, crate::store::mark::merge_again(dir))
            } else {
                Error::input(&path, e.to_string())
            }
        })?;
        Manifest::parse(&text)
            .map_err(|e| Error::input(&path, format!("not a hexsweep manifest: {e}")))
    }

    /// Writes it atomically into `dir/manifest.json` (pretty, newline-ended),
    /// never larger than hexsweep reads (`MAX_MANIFEST_BYTES`: see
    /// `bounded_text`). With the folder's lock taken by this process, the
    /// lock must still be the file it took (`lock::check_held`): a run whose
    /// lock was removed publishes nothing.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let path = dir.join("manifest.json");
        let text = self.bounded_text().map_err(|e| Error::output(&path, e))?;
        crate::store::lock::check_held(dir)?;
        crate::store::atomic::write_atomic(&path, text.as_bytes())
    }

    /// The manifest's text, within `MAX_MANIFEST_BYTES`: as it is when it
    /// fits (always, for a sweep: its step check's per-sample detail is
    /// bounded); else (a merge of very many shards) the per-sample detail
    /// of the shards' step checks, their spot checks and the warnings
    /// beyond the first are left out (then, if need be, the shards' step
    /// checks), with a note saying so (each shard's manifest keeps its own).
    pub(crate) fn bounded_text(&self) -> Result<String, String> {
        let text = |m: &Manifest| -> Result<String, String> {
            let mut t = serde_json::to_string_pretty(m).map_err(|e| e.to_string())?;
            t.push('\n');
            Ok(t)
        };
        let full = text(self)?;
        if full.len() as u64 <= MAX_MANIFEST_BYTES {
            return Ok(full);
        }
        let mut m = self.clone();
        let summary = crate::store::step_record::summary_json;
        m.step_check = summary(&m.step_check);
        if let Some(per) = m
            .step_check
            .get_mut("per_shard")
            .and_then(|p| p.as_array_mut())
        {
            for c in per.iter_mut() {
                *c = summary(c);
            }
        }
        if m.verify.as_array().is_some_and(|v| v.len() > 1) {
            m.verify = serde_json::Value::Null;
        }
        const WARNINGS: usize = 100;
        if m.warnings.len() > WARNINGS {
            let more = m.warnings.len() - WARNINGS;
            m.warnings.truncate(WARNINGS);
            m.warnings.push(format!("… and {more} more warnings"));
        }
        m.notes.push(format!(
            "manifest.json is bounded to {} MiB: the per-sample detail of the shards' step checks, their spot checks and the warnings beyond the first {WARNINGS} are left out (each shard's manifest.json has its own)",
            MAX_MANIFEST_BYTES >> 20
        ));
        let mut bounded = text(&m)?;
        if bounded.len() as u64 > MAX_MANIFEST_BYTES {
            if let Some(o) = m.step_check.as_object_mut() {
                o.remove("per_shard");
            }
            bounded = text(&m)?;
        }
        if bounded.len() as u64 > MAX_MANIFEST_BYTES {
            return Err(format!(
                "the manifest would be {} bytes, more than the {} MiB hexsweep reads",
                bounded.len(),
                MAX_MANIFEST_BYTES >> 20
            ));
        }
        Ok(bounded)
    }

    /// The step check's verdict, for the plots' subtitles.
    pub fn verdict(&self) -> Option<&str> {
        self.step_check.get("verdict").and_then(|v| v.as_str())
    }
}

/// The most bytes a manifest of this tool holds (a merge of many shards
/// included; `Manifest::write` never writes more): a larger file is not
/// one, and is not read whole.
pub(crate) const MAX_MANIFEST_BYTES: u64 = 16 << 20;

/// Reads a manifest's text, at most `MAX_MANIFEST_BYTES` of it (a larger
/// file is an `InvalidData` error saying so).
/// `read_limited` of a record hexsweep may have left in a folder:
/// `Ok(None)` when there is none, an integrity refusal when it cannot be
/// read.
pub(crate) fn read_record_text(path: &Path) -> Result<Option<String>, IntegrityError> {
    match read_limited(path) {
        Ok(t) => Ok(Some(t)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IntegrityError::new(
            path.display(),
            format!("unreadable: {e}"),
        )),
    }
}

pub(crate) fn read_limited(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let f = std::fs::File::open(path)?;
    let mut text = String::new();
    f.take(MAX_MANIFEST_BYTES + 1).read_to_string(&mut text)?;
    if text.len() as u64 > MAX_MANIFEST_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {} MiB, more than any manifest hexsweep writes: not read",
                MAX_MANIFEST_BYTES >> 20
            ),
        ));
    }
    Ok(text)
}

/// Verifies `dir/results.csv` against the checksum its manifest records:
/// an integrity refusal (exit 3) naming the file when it was changed after
/// the run finished.
///
/// Only a manifest of a version before the checksum was recorded
/// (`FIRST_VERSION_WITH_CHECKSUM`) may lack it: one of this version (or a
/// later one, or one that does not say) without it, or with it null, is
/// refused, since its results.csv cannot be proved.
pub(crate) fn verify_results(dir: &Path, m: &Manifest) -> Result<(), Error> {
    let path = dir.join(m.results_file());
    let Some(want) = &m.results_sha256 else {
        if predates_checksum(&m.hexsweep_version) {
            return Ok(());
        }
        return Err(IntegrityError::new(
            dir.join("manifest.json").display(),
            format!(
                "records no results_sha256, which every manifest of hexsweep {} and later holds: removed or emptied after the run finished, so {} cannot be proved; it is not used (run the sweep again)",
                FIRST_VERSION_WITH_CHECKSUM,
                path.display()
            ),
        )
        .into());
    };
    let got = crate::store::results::sha256_file(&path)?;
    if &got != want {
        return Err(IntegrityError::new(
            path.display(),
            format!(
                "does not match the checksum its manifest.json records (sha256 {want}, the file has {got}): changed after the run finished; it is not used (restore it, or run the sweep again)"
            ),
        )
        .into());
    }
    Ok(())
}

/// The first hexsweep version whose manifests record `results_sha256`
/// (the pre-release builds before it were of the same number, and none was
/// published: every manifest of this number holds it).
pub(crate) const FIRST_VERSION_WITH_CHECKSUM: &str = "0.1.0";

/// Whether a manifest of `version` may lack the results checksum: a plain
/// `MAJOR.MINOR.PATCH` below `FIRST_VERSION_WITH_CHECKSUM` (anything else,
/// an unreadable version included, must have it).
pub(crate) fn predates_checksum(version: &str) -> bool {
    let parse = |v: &str| -> Option<Vec<u64>> {
        let v: Vec<u64> = v
            .split('.')
            .map(|p| p.parse().ok())
            .collect::<Option<_>>()?;
        (v.len() == 3).then_some(v)
    };
    match (parse(version), parse(FIRST_VERSION_WITH_CHECKSUM)) {
        (Some(v), Some(first)) => v < first,
        _ => false,
    }
}

/// RFC 3339 UTC (`2026-12-13T06:00:00.123Z`) of a system time.
pub(crate) fn rfc3339(t: std::time::SystemTime) -> String {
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
/// and `fix` for the plots) and the manifest; its `results.csv` is read
/// row by row by the caller (`report::collect`), which checks its ids.
///
/// The folder is self-contained: results.csv is verified against the
/// manifest's checksum, the points of a `--points` sweep are taken from
/// its key columns (never from the points file, which may have moved or
/// changed), and the job rebuilt must have the recorded fingerprint.
pub(crate) fn load_finished(
    dir: &Path,
    map: Option<String>,
    fix: Vec<String>,
) -> Result<(Job, Manifest), Error> {
    let mfile = dir.join("manifest.json").display().to_string();
    let m = Manifest::read(dir)?;
    verify_results(dir, &m)?;
    let mut cfg = config_of(&m, &mfile)?;
    let sweep = m.sweep.clone();
    let mut opts = JobOptions {
        map,
        fix,
        ..JobOptions::default()
    };
    if let Some(p) = sweep.get("points").and_then(|p| p.as_str()) {
        opts.points = Some(PathBuf::from(p));
        opts.points_table = Some(points_of_results(dir, &m.swept_keys, m.results_file())?);
    } else {
        let table: toml::Table = serde_json::from_value(sweep.clone())
            .map_err(|e| ConfigError::key(&mfile, "sweep", &sweep, e.to_string()))?;
        cfg.sweep = Some(table);
    }
    let job = Job::new(cfg, &mfile, &opts)?;
    let fp = crate::sweep::job::fingerprint(&job);
    if !m.config_hash.is_empty() && fp != m.config_hash {
        return Err(IntegrityError::new(
            dir.join(m.results_file()).display(),
            format!(
                "its points and the manifest's config give fingerprint {fp}, the manifest records {}: the folder was changed after the run finished",
                m.config_hash
            ),
        )
        .into());
    }
    Ok((job, m))
}

/// The config a manifest records.
fn config_of(m: &Manifest, mfile: &str) -> Result<Config, Error> {
    config_from_json(&m.config, mfile)
}

/// The config a resolved config's JSON (`resolved_config_json`: every key
/// with its value) describes; `mfile` names it in errors.
pub(crate) fn config_from_json(config: &serde_json::Value, mfile: &str) -> Result<Config, Error> {
    let mut cfg = Config::default();
    if let Some(obj) = config.as_object() {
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
            let value = value.ok_or_else(|| ConfigError::key(mfile, k, v, "unexpected value"))?;
            cfg.set(k, value)
                .map_err(|msg| ConfigError::key(mfile, k, v, msg))?;
        }
    }
    Ok(cfg)
}

/// The points of a finished `--points` sweep, from its results.csv's key
/// columns (`id`, then the swept keys), read row by row.
fn points_of_results(
    dir: &Path,
    keys: &[String],
    results_file: &str,
) -> Result<crate::sweep::points_csv::PointsCsv, Error> {
    let path = dir.join(results_file);
    let mut rd = crate::store::results::RowReader::open(&path)?;
    let header = rd.headers().clone();
    let named: Vec<&str> = header.iter().skip(1).take(keys.len()).collect();
    if header.get(0) != Some("id") || named != keys.iter().map(String::as_str).collect::<Vec<_>>() {
        return Err(Error::input(
            &path,
            format!(
                "header = {}: expected id, then the swept keys {} (as manifest.json records)",
                crate::error::one_line(&header.iter().collect::<Vec<_>>().join(",")),
                keys.join(",")
            ),
        ));
    }
    let mut columns: Vec<Vec<Value>> = vec![Vec::new(); keys.len()];
    let mut rec = csv::StringRecord::new();
    let mut row = 0usize;
    while rd
        .read_record(&mut rec)
        .map_err(|e| Error::input(&path, format!("row {}: {e}", row + 1)))?
    {
        row += 1;
        for (a, (k, column)) in keys.iter().zip(columns.iter_mut()).enumerate() {
            let field = rec.get(a + 1).unwrap_or("");
            let v = crate::model::config::parse_cli_value(k, field).map_err(|msg| {
                Error::input(
                    &path,
                    format!("row {row}: {k} = {}: {msg}", crate::error::one_line(field)),
                )
            })?;
            column.push(v);
        }
    }
    Ok(crate::sweep::points_csv::PointsCsv {
        keys: keys.to_vec(),
        columns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_versions_before_the_checksum_may_lack_it() {
        assert!(predates_checksum("0.0.9"));
        for v in [
            env!("CARGO_PKG_VERSION"),
            "0.1.0",
            "0.2.0",
            "1.0",
            "",
            "x.y.z",
            "0.1.0-rc1",
        ] {
            assert!(!predates_checksum(v), "{v}");
        }
    }

    fn minimal() -> Manifest {
        Manifest::parse(
            &serde_json::json!({
                "hexsweep_version": env!("CARGO_PKG_VERSION"), "command": "merge",
                "start": "", "end": "", "instances": 1, "dt": 1e-4, "diverged": 0,
                "fallen": 0, "instance_steps": 1, "wall_s": 1.0, "instance_steps_run": 1,
                "instance_steps_per_s": 1.0, "files": ["results.csv"]
            })
            .to_string(),
        )
        .unwrap()
    }

    #[test]
    fn what_the_writer_produces_the_reader_accepts() {
        let dir = tempfile::tempdir().unwrap();
        let m = minimal();
        m.write(dir.path()).unwrap();
        assert_eq!(Manifest::read(dir.path()).unwrap(), m);
        // a merge of very many shards, each with its checks and warnings
        let mut big = minimal();
        let shard = serde_json::json!({ "converged": true, "ids": vec![7; 20_000] });
        big.step_check = serde_json::json!({ "verdict": "v", "per_shard": vec![shard; 200] });
        big.verify = vec![serde_json::json!({ "ids": vec![1; 10_000] }); 100].into();
        big.warnings = vec!["w".repeat(1000); 20_000];
        assert!(serde_json::to_string(&big).unwrap().len() as u64 > MAX_MANIFEST_BYTES);
        big.write(dir.path()).unwrap();
        let len = std::fs::metadata(dir.path().join("manifest.json"))
            .unwrap()
            .len();
        assert!(len <= MAX_MANIFEST_BYTES, "{len}");
        let back = Manifest::read(dir.path()).unwrap();
        assert_eq!(back.verdict(), Some("v"));
        assert_eq!(back.warnings.len(), 101);
        assert!(
            back.notes.iter().any(|n| n.contains("bounded")),
            "{:?}",
            back.notes
        );
    }

    #[test]
    fn rfc3339_formats_utc() {
        let t = std::time::UNIX_EPOCH + std::time::Duration::from_millis(1_797_148_800_123);
        assert_eq!(rfc3339(t), "2026-12-13T08:00:00.123Z");
        assert_eq!(rfc3339(std::time::UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
    }
}
