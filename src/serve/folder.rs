//! The sweep folder `serve` reads, never writes: a finished one (its
//! results.csv hashed as it is read and compared with the manifest's
//! checksum, as `plot` verifies it), or one a sweep is writing or was
//! interrupted in, read only through what its progress record proves (the
//! partial file's first `bytes` bytes, whose SHA-256 the record holds;
//! rows past them may be half-written and are never read). `Tail` reads on
//! as chunks land; once the sweep has finished, the folder is read again
//! as a finished one.

use super::table::Table;
use crate::error::Error;
use crate::store::chunked::{read_progress, ProgressRecord, PARTIAL, RESULTS};
use sha2::{Digest, Sha256};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// A sweep folder, read and verified.
#[derive(Clone, Debug)]
pub struct Folder {
    /// The folder.
    pub dir: PathBuf,
    /// manifest.json, parsed; for a sweep in progress, what its record
    /// says of it (`running`, `sweep`, `swept_keys`, `config`, `backend`,
    /// `total_instances`, `instances`).
    pub manifest: serde_json::Value,
    /// results.csv (or the durable rows), by column.
    pub table: Table,
    /// Some while the folder's sweep is in progress (or was interrupted).
    pub progress: Option<Progress>,
    /// Where the rows' robots come from.
    pub source: Source,
}

/// Where a served row's config comes from.
#[derive(Clone, Debug)]
pub enum Source {
    /// The folder as `animate DIR --id N` reads it (a merge's, whose shards
    /// may have run at other steps).
    Dir,
    /// The run's config (of its manifest, its progress record's plan, or a
    /// run in memory), with the row's swept keys and step: no file read.
    Config {
        /// The run's config (its base values).
        config: Box<crate::model::config::Config>,
        /// The swept keys: each row's values override the config's.
        keys: Vec<String>,
    },
}

impl Source {
    /// From a manifest's (or plan's) `config` and `swept_keys`, or `Dir`
    /// when they do not describe a config.
    fn of(manifest: &serde_json::Value, file: &Path) -> Source {
        let keys: Option<Vec<String>> = manifest
            .get("swept_keys")
            .and_then(|k| serde_json::from_value(k.clone()).ok());
        let config = manifest
            .get("config")
            .filter(|c| c.is_object())
            .and_then(|c| {
                crate::store::manifest::config_from_json(c, &file.display().to_string()).ok()
            });
        match (config, keys) {
            (Some(config), Some(keys)) => Source::Config {
                config: Box::new(config),
                keys,
            },
            _ => Source::Dir,
        }
    }
}

/// Results of a run in memory (the Python bindings' DataFrame), served as
/// a folder is: their robots traced from `config` with each row's swept
/// keys and step.
#[derive(Clone, Debug)]
pub struct Memory {
    /// The rows as results.csv would hold them (the header first: `id`,
    /// the swept keys, the indices, `status`, …).
    pub csv: String,
    /// The run's config: its base values.
    pub config: crate::model::config::Config,
    /// The swept keys (columns of `csv`).
    pub keys: Vec<String>,
    /// The engine that computed them.
    pub backend: String,
}

/// A sweep in progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Its instances.
    pub total: usize,
    /// Whether a process holds the folder (else it was interrupted).
    pub running: bool,
}

/// A reader that hashes what it reads.
struct Hashing<'a, R>(R, &'a mut Sha256);

impl<R: Read> Read for Hashing<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.0.read(buf)?;
        self.1.update(&buf[..n]);
        Ok(n)
    }
}

fn hex(d: impl AsRef<[u8]>) -> String {
    d.as_ref().iter().map(|b| format!("{b:02x}")).collect()
}

impl Folder {
    /// Reads `dir`: a finished folder no run holds, or (`Tail`) the durable
    /// rows of one in progress.
    pub fn load(dir: &Path) -> Result<(Folder, Option<Tail>), Error> {
        if let Some(rec) = read_progress(dir)?.filter(|r| !r.complete) {
            let mut tail = Tail::default();
            let running = crate::store::lock::holder(dir).is_some();
            let f = tail.read(dir, &rec, None, running)?;
            return Ok((f, Some(tail)));
        }
        Folder::finished(dir).map(|f| (f, None))
    }

    /// A finished folder: results.csv hashed as it is parsed.
    pub fn finished(dir: &Path) -> Result<Folder, Error> {
        crate::store::lock::check_free(dir)?;
        let m = crate::store::manifest::Manifest::read(dir)?;
        let path = dir.join("manifest.json");
        let text = crate::store::manifest::read_limited(&path).map_err(|e| Error::io(&path, e))?;
        let manifest =
            serde_json::from_str(&text).map_err(|e| Error::input(&path, e.to_string()))?;
        let path = dir.join(m.results_file());
        if m.results_format() == crate::store::columnar::Format::Parquet {
            // verified first, then read by columns (not a byte stream)
            crate::store::manifest::verify_results(dir, &m)?;
            let table = Table::read_rows(&path)?;
            return Ok(Folder::of_finished(dir, manifest, table, &m, &path));
        }
        let file = std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?;
        let mut h = Sha256::new();
        let reader = std::io::BufReader::with_capacity(1 << 20, file);
        let table = Table::read(Hashing(reader, &mut h)).map_err(|e| Error::input(&path, e))?;
        match &m.results_sha256 {
            Some(want) if *want != hex(h.finalize()) => {
                // said as `plot` says it
                crate::store::manifest::verify_results(dir, &m)?;
                return Err(Error::input(&path, "changed while it was read"));
            }
            Some(_) => {}
            None => crate::store::manifest::verify_results(dir, &m)?,
        }
        Ok(Folder::of_finished(dir, manifest, table, &m, &path))
    }

    fn of_finished(
        dir: &Path,
        manifest: serde_json::Value,
        table: Table,
        m: &crate::store::manifest::Manifest,
        path: &Path,
    ) -> Folder {
        // a sweep's rows are its config with their own keys and step; a
        // merge's shards may have run at other steps: read as `animate` does
        let source = match m.command.as_str() {
            "sweep" => Source::of(&manifest, path),
            _ => Source::Dir,
        };
        Folder {
            dir: dir.to_path_buf(),
            manifest,
            table,
            progress: None,
            source,
        }
    }

    /// Rows of a run in memory, named `label`; a grid when every
    /// combination of the swept keys' values is there once.
    pub fn memory(label: &Path, m: &Memory) -> Result<Folder, Error> {
        let table = Table::read(m.csv.as_bytes()).map_err(|e| Error::input(label, e))?;
        for k in &m.keys {
            if table.col(k).is_none() {
                return Err(Error::input(
                    label,
                    format!("no column {k:?} among the rows"),
                ));
            }
        }
        let mut combos: usize = 1;
        for k in &m.keys {
            let col = table.col(k).expect("checked");
            let mut seen: Vec<String> = (0..table.len).map(|i| col.text(i)).collect();
            seen.sort();
            seen.dedup();
            combos = combos.saturating_mul(seen.len());
        }
        let mode = if !m.keys.is_empty() && combos == table.len {
            "grid"
        } else {
            "points"
        };
        let manifest = serde_json::json!({
            "in_memory": true,
            "sweep": {"mode": mode},
            "swept_keys": m.keys,
            "config": crate::model::config::resolved_config_json(&m.config),
            "backend": m.backend,
            "instances": table.len,
        });
        Ok(Folder {
            dir: label.to_path_buf(),
            manifest,
            table,
            progress: None,
            source: Source::Config {
                config: Box::new(m.config.clone()),
                keys: m.keys.clone(),
            },
        })
    }

    /// The config of row `id`'s robot at the row's own step: the run's
    /// config with the row's swept keys and `dt` (the values `simulate
    /// --set` takes for that point), or the folder as `animate DIR --id N`
    /// reads it.
    pub fn row_config(&self, id: usize) -> Result<crate::model::config::Config, String> {
        let Source::Config { config, keys } = &self.source else {
            return crate::report::animate::request::row_config(&self.dir, id, &[])
                .map(|(cfg, _)| cfg)
                .map_err(|e| e.to_string());
        };
        let mut cfg = (**config).clone();
        let t = &self.table;
        for k in keys {
            let text = t.col(k).expect("checked").text(id);
            cfg.apply_set(&format!("{k}={text}"))
                .map_err(|e| e.to_string())?;
        }
        if let Some(dt) = t.col("dt").and_then(|c| c.numbers()).map(|v| v[id]) {
            if dt.is_finite() {
                cfg.set("sim.dt", crate::model::params::Value::Num(dt))?;
            }
        }
        cfg.resolve_auto_dt();
        Ok(cfg)
    }

    /// Whether the folder's sweep has finished since it was read (its
    /// record removed, its manifest written, its lock released).
    pub fn has_finished(&self) -> bool {
        self.progress.is_some()
            && !self.dir.join(crate::store::chunked::PROGRESS).exists()
            && self.dir.join("manifest.json").exists()
            && crate::store::lock::holder(&self.dir).is_none()
    }
}

/// How far a folder in progress has been read: the bytes of its partial
/// file read and proven so far, and their hash.
#[derive(Clone, Default)]
pub struct Tail {
    at: u64,
    hasher: Sha256,
}

impl Tail {
    /// The folder with the rows its record proves now, or None when there
    /// are no new ones (`now`: the folder as last read).
    pub fn advance(&mut self, now: &Folder) -> Result<Option<Folder>, Error> {
        let dir = &now.dir;
        let Some(rec) = read_progress(dir)? else {
            return Ok(None);
        };
        let running = crate::store::lock::holder(dir).is_some();
        let same = Some(running) == now.progress.map(|p| p.running);
        if rec.bytes == self.at && same {
            return Ok(None);
        }
        if rec.bytes < self.at {
            // a resume cut the file back: read it again from the start
            *self = Tail::default();
            return self.read(dir, &rec, None, running).map(Some);
        }
        self.read(dir, &rec, Some(now), running).map(Some)
    }

    /// Reads the bytes the record proves beyond `at` onto `now`'s rows (or
    /// the whole prefix onto none), checking their hash against it;
    /// `running`: whether a process holds the folder.
    fn read(
        &mut self,
        dir: &Path,
        rec: &ProgressRecord,
        now: Option<&Folder>,
        running: bool,
    ) -> Result<Folder, Error> {
        // the record names the partial file, or (renamed, complete) results.csv
        let path = [PARTIAL, RESULTS]
            .iter()
            .map(|n| dir.join(n))
            .find(|p| p.exists())
            .unwrap_or_else(|| dir.join(PARTIAL));
        let mut f = std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?;
        f.seek(SeekFrom::Start(self.at))
            .map_err(|e| Error::io(&path, e))?;
        let mut bytes = vec![0; (rec.bytes - self.at) as usize];
        f.read_exact(&mut bytes).map_err(|e| Error::io(&path, e))?;
        let mut h = self.hasher.clone();
        h.update(&bytes);
        if hex(h.clone().finalize()) != rec.sha256 {
            return Err(Error::input(
                &path,
                "its first bytes do not match the progress record's hash: read again at the next chunk",
            ));
        }
        let mut table = match now {
            Some(f) => f.table.clone(),
            None => Table::default(),
        };
        let text: &[u8] = &bytes;
        let parsed = match now {
            Some(_) => table.extend(text),
            None => Table::read(text).map(|t| table = t),
        };
        parsed.map_err(|e| Error::input(&path, e))?;
        self.at = rec.bytes;
        self.hasher = h;
        let manifest = manifest_of(rec, &table, running);
        Ok(Folder {
            dir: dir.to_path_buf(),
            source: Source::of(&manifest, &path),
            manifest,
            table,
            progress: Some(Progress {
                total: rec.total,
                running,
            }),
        })
    }
}

/// What a progress record says of its sweep, in the manifest's words (the
/// swept keys from the header when the record has no plan: those between
/// `id` and `status`).
fn manifest_of(rec: &ProgressRecord, table: &Table, running: bool) -> serde_json::Value {
    let plan = &rec.plan;
    let keys = plan.get("swept_keys").cloned().unwrap_or_else(|| {
        let names = &table.names;
        let end = names.iter().position(|n| n == "status").unwrap_or(0);
        serde_json::json!(names.get(1..end).unwrap_or_default())
    });
    serde_json::json!({
        "running": running,
        "sweep": plan.get("sweep").cloned().unwrap_or_default(),
        "swept_keys": keys,
        "config": plan.get("config").cloned().unwrap_or_default(),
        "backend": rec.engine,
        "total_instances": rec.total,
        "instances": table.len,
    })
}
