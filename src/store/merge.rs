//! `hexsweep merge DIR`: the shards of a sweep (`DIR/shard-K-of-N/`) into one
//! `results.csv` (id order), `manifest.json` and the plots, after checking
//! that every shard is present, complete and made from the same config.

use std::path::{Path, PathBuf};

use crate::error::{Arg, Error, IntegrityError, Text};
use crate::store::columnar::{Format, PARQUET};
use crate::store::manifest::{Manifest, ShardRecord};
use crate::store::mark::MERGE_MARK;
use crate::store::merge_record::merged_manifest;
use crate::store::outdir::write_streamed;
use crate::store::results::{read_header, scan_results, HashingWriter};
use crate::store::shard::Shard;

/// A refusal naming the folder (a missing, duplicated, foreign or corrupt
/// shard, a folder in use): an integrity error, exit 3.
fn fail(dir: &Path, message: impl Into<Text>) -> Error {
    Error::Integrity(IntegrityError::new(dir.display(), message))
}

/// An I/O failure naming the folder.
fn fail_io(dir: &Path, message: impl Into<String>) -> Error {
    Error::output(dir, message.into())
}

/// A canonical decimal: digits only, no sign, no leading zero.
fn canonical_number(s: &str) -> Option<usize> {
    let ok =
        !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) && (s == "0" || !s.starts_with('0'));
    ok.then(|| s.parse().ok()).flatten()
}

/// Parses a `shard-K-of-N` directory name, strictly: exactly the name
/// `Shard::dir_name` writes (`shard-01-of-3` and `shard-+1-of-3` are not).
pub(crate) fn parse_shard_dir(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("shard-")?;
    let (k, n) = rest.split_once("-of-")?;
    let (k, n) = (canonical_number(k)?, canonical_number(n)?);
    (n > 0 && k < n).then_some(Shard { index: k, count: n })
}

/// Refuses a merge into a folder holding something other than a previous
/// merge (the results of an unsharded run, or files of another tool).
fn check_target(dir: &Path) -> Result<(), Error> {
    let m = crate::store::outdir::own_manifest(dir).map_err(|e| fail(dir, e.message))?;
    match m.as_ref().map(|m| m.command.as_str()) {
        Some("merge") => Ok(()),
        Some(other) => Err(fail(
            dir,
            format!("holds the results of an unsharded `{other}` run; merge refuses to replace them (merge the shards in a folder of their own)"),
        )),
        // a merge that stopped between its results.csv and its manifest:
        // its mark must account for the results.csv beside it
        None if dir.join(MERGE_MARK).is_file() && !dir.join(crate::store::chunked::PROGRESS).exists() => {
            if !dir.join("results.csv").exists() || crate::store::mark::merge_mark_accounts(dir) {
                Ok(())
            } else {
                Err(fail(
                    dir,
                    format!("holds a results.csv that its merge mark ({MERGE_MARK}) does not account for (another size or checksum than the merge wrote): merge refuses to replace it (move it away, or remove it yourself)"),
                ))
            }
        }
        None if crate::store::outdir::results_file_in(dir).is_some() || dir.join(crate::store::chunked::PROGRESS).exists() => Err(fail(
            dir,
            "holds a results file (or a run in progress) that no merge wrote; merge refuses to replace it",
        )),
        None => Ok(()),
    }
}

/// The merged results.parquet, written (atomically) from the merged
/// results.csv, which the merge mark accounts for until the manifest is
/// written (a kill between is a merge to run again). Returns its checksum.
fn merged_parquet(dir: &Path) -> Result<String, Error> {
    let published =
        crate::store::chunked::write_columnar(&dir.join("results.csv"), &dir.join(PARQUET))?;
    crate::store::fault::fault("merge-parquet");
    Ok(published.sha256)
}

/// What a merge wrote.
#[derive(Clone, Debug)]
pub struct Merged {
    /// How many shard folders were merged.
    pub shards: usize,
    /// The instances of the merged results.csv (every shard's rows together).
    pub instances: usize,
    /// The merged manifest, as written to `dir/manifest.json`.
    pub manifest: Manifest,
}

/// Checks and merges the shards of `dir`, writing `dir/results.csv` (or
/// `results.parquet`, `format`; None: the first shard's format) and
/// `dir/manifest.json` (plots are drawn by the caller from those). The
/// shards may be of either format: every row reads as the same record.
///
/// It makes the checks `--resume` makes: one hexsweep version (this one),
/// one engine unless `allow_mixed`, and each shard's results.csv as its
/// manifest's checksum says. A merge stopped at any point (a kill, a full
/// disk) leaves either nothing new or a state that `merge` runs again: the
/// merge mark (`MERGE_MARK`) accounts for a results.csv without manifest.
pub fn merge(dir: &Path, allow_mixed: bool, format: Option<Format>) -> Result<Merged, Error> {
    check_target(dir)?;
    crate::store::outdir::remove_stale_temporaries(dir);
    let found = find_shards(dir)?;
    let count = check_split(dir, &found)?;
    // every manifest first: a foreign or misplaced shard is refused before
    // any row is read
    let (manifests, total) = read_manifests(dir, &found, count, allow_mixed)?;
    let format = format.unwrap_or(manifests[0].results_format());
    // an earlier merge's results file of the other format, listed by its
    // own manifest: removed once this merge's manifest replaces that
    let stale = crate::store::outdir::own_manifest(dir)
        .ok()
        .flatten()
        .map(|m| m.results_file())
        .filter(|f| *f != format.file());
    let mut checksum = write_merged_results(dir, &found, &manifests, total)?;
    if format == Format::Parquet {
        checksum = merged_parquet(dir)?;
    }
    let mut manifest = merged_manifest(&manifests, &found, total);
    manifest.files[0] = format.file().into();
    manifest.results_sha256 = Some(checksum);
    crate::store::fault::fault("merge-manifest");
    if let Err(e) = manifest.write(dir) {
        if matches!(e, Error::Integrity(_)) {
            // the folder's lock is no longer ours: nothing here is touched
            return Err(e);
        }
        // nothing that looks complete, nothing that blocks a new merge
        let _ = std::fs::remove_file(dir.join(PARQUET));
        let _ = std::fs::remove_file(dir.join("results.csv"));
        let _ = std::fs::remove_file(dir.join(MERGE_MARK));
        return Err(fail_io(dir, format!("merge failed, nothing kept: {e}")));
    }
    if format == Format::Parquet {
        // the merged CSV it was written from, which the mark accounted for
        let _ = std::fs::remove_file(dir.join("results.csv"));
    }
    if let Some(f) = stale {
        let _ = std::fs::remove_file(dir.join(f));
    }
    let _ = std::fs::remove_file(dir.join(MERGE_MARK));
    Ok(Merged {
        shards: count,
        instances: total,
        manifest,
    })
}

/// The `shard-K-of-N` folders of `dir`, sorted by split and index; refuses
/// a name hexsweep does not write, a link, a file and a second name of a
/// folder already found.
fn find_shards(dir: &Path) -> Result<Vec<(Shard, PathBuf)>, Error> {
    let entries = std::fs::read_dir(dir).map_err(|e| fail_io(dir, e.to_string()))?;
    let mut found: Vec<(Shard, PathBuf)> = Vec::new();
    let mut seen: Vec<PathBuf> = Vec::new();
    for e in entries {
        let e = e.map_err(|e| fail_io(dir, e.to_string()))?;
        let name = e.file_name().to_string_lossy().to_string();
        if !name.starts_with("shard-") {
            continue;
        }
        let shard = shard_folder(dir, &name, &e)?;
        let canon = e
            .path()
            .canonicalize()
            .map_err(|e| fail_io(dir, e.to_string()))?;
        if seen.contains(&canon) {
            return Err(fail(
                dir,
                format!("{name} is a second name of another shard folder"),
            ));
        }
        seen.push(canon);
        found.push((shard, e.path()));
    }
    if found.is_empty() {
        return Err(fail(dir, "holds no shard-K-of-N directories"));
    }
    found.sort_by_key(|(s, _)| (s.count, s.index));
    Ok(found)
}

/// The shard an entry named `shard-…` is: refused unless its name is one
/// hexsweep writes and it is a folder (not a link, not a file).
fn shard_folder(dir: &Path, name: &str, e: &std::fs::DirEntry) -> Result<Shard, Error> {
    let Some(shard) = parse_shard_dir(name) else {
        return Err(fail(
            dir,
            format!("{} is not a shard folder name that hexsweep writes (shard-K-of-N, K and N plain decimals, K < N): rename or remove it", crate::error::one_line(name)),
        ));
    };
    let ft = e.file_type().map_err(|e| fail_io(dir, e.to_string()))?;
    if ft.is_symlink() {
        return Err(fail(
            dir,
            format!("{name} is a symbolic link; merge reads only shard folders, not links to them"),
        ));
    }
    if !ft.is_dir() {
        return Err(fail(dir, format!("{name} is not a folder")));
    }
    Ok(shard)
}

/// The number of shards of the split: refuses shards of different splits
/// and a missing shard.
fn check_split(dir: &Path, found: &[(Shard, PathBuf)]) -> Result<usize, Error> {
    let count = found[0].0.count;
    if let Some((other, _)) = found.iter().find(|(s, _)| s.count != count) {
        return Err(fail(
            dir,
            format!(
                "holds shards of different splits: {} and {} (a foreign shard)",
                found[0].0.dir_name(),
                other.dir_name()
            ),
        ));
    }
    for k in 0..count {
        if !found.iter().any(|(s, _)| s.index == k) {
            return Err(fail(
                dir,
                format!("missing shard {}", Shard { index: k, count }.dir_name()),
            ));
        }
    }
    Ok(count)
}

/// Every shard's manifest, checked (its place in the split, the same config
/// as shard 0, a results.csv, the checks of `check_shard`), and the number
/// of instances of the sweep.
fn read_manifests(
    dir: &Path,
    found: &[(Shard, PathBuf)],
    count: usize,
    allow_mixed: bool,
) -> Result<(Vec<Manifest>, usize), Error> {
    let mut first_hash: Option<(String, usize)> = None;
    let mut manifests: Vec<Manifest> = Vec::new();
    for (shard, path) in found {
        let name = shard.dir_name();
        let m = read_shard_manifest(dir, &name, shard, path, count)?;
        let hash = m.config_hash.clone();
        let total = m.total_instances;
        match &first_hash {
            None => first_hash = Some((hash.clone(), total)),
            Some((h, t)) if *h != hash || *t != total => {
                return Err(fail(
                    dir,
                    format!(
                        "{name} is foreign: made from another config or sweep (config hash {hash}, {total} instances; shard-0-of-{count} has {h}, {t})"
                    ),
                ))
            }
            _ => {}
        }
        if !path.join(m.results_file()).is_file() {
            return Err(fail(
                dir,
                crate::error::text!(
                    format!(
                        "{name} is incomplete (no {}): run it again with ",
                        m.results_file()
                    ),
                    Arg::Resume
                ),
            ));
        }
        // the shards are compared with the first that computed rows (an empty
        // shard ran on no engine)
        let first = manifests.iter().find(|f| !f.segments.is_empty());
        check_shard(dir, &name, path, &m, first, allow_mixed)?;
        manifests.push(m);
    }
    let (_, total) = first_hash.expect("at least one shard");
    Ok((manifests, total))
}

/// A shard's manifest, refused unless it records this shard's place in a
/// split of `count`.
fn read_shard_manifest(
    dir: &Path,
    name: &str,
    shard: &Shard,
    path: &Path,
    count: usize,
) -> Result<Manifest, Error> {
    let mtext = crate::store::manifest::read_limited(&path.join("manifest.json")).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            fail(
                dir,
                crate::error::text!(
                    format!("{name} is incomplete (no manifest.json): run it again with "),
                    Arg::Resume
                ),
            )
        } else {
            fail(dir, format!("{name}/manifest.json: {e}"))
        }
    })?;
    let m = Manifest::parse(&mtext).map_err(|e| fail(dir, format!("{name}/manifest.json: {e}")))?;
    let want_ids = shard.range(m.total_instances);
    let want = ShardRecord {
        index: shard.index,
        count,
        ids: [want_ids.start, want_ids.end],
    };
    if m.shard != Some(want) {
        let recorded = serde_json::to_string(&m.shard).unwrap_or_default();
        return Err(fail(
            dir,
            format!(
                "{name} is foreign or duplicated: its manifest records shard {recorded}, expected index {}, count {count}, ids [{}, {}]",
                shard.index, want_ids.start, want_ids.end
            ),
        ));
    }
    Ok(m)
}

/// The rows, shard by shard, streamed into the merged results.csv; it is
/// renamed into place only once every shard has been read and checked.
/// Returns its checksum.
fn write_merged_results(
    dir: &Path,
    found: &[(Shard, PathBuf)],
    manifests: &[Manifest],
    total: usize,
) -> Result<String, Error> {
    let mut checksum = String::new();
    let mut header: Option<csv::StringRecord> = None;
    // the results.csv an earlier merge left (check_target accounted for it):
    // a kill before the rename leaves it beside a mark that still accounts for it
    let prior = dir.join("results.csv");
    let prior = if prior.is_file() {
        Some(crate::store::mark::FileId::of(&prior)?)
    } else {
        None
    };
    let written = write_streamed(&dir.join("results.csv"), |out| {
        let mut w = csv::Writer::from_writer(HashingWriter::new(out));
        for ((shard, path), m) in found.iter().zip(manifests) {
            let rpath = path.join(m.results_file());
            copy_shard_rows(dir, &mut w, shard, &rpath, total, &mut header)?;
        }
        w.flush().map_err(|e| fail_io(dir, e.to_string()))?;
        checksum = w.get_ref().checksum();
        let own = crate::store::mark::FileId {
            bytes: w.get_ref().bytes(),
            sha256: checksum.clone(),
        };
        // every row is read and checked: from here a results.csv without
        // manifest is this merge's, to run again (an earlier merge's
        // manifest no longer describes what is renamed into place); the
        // mark says which results.csv it accounts for
        crate::store::mark::write_merge_mark(dir, std::iter::once(own).chain(prior).collect())?;
        let _ = std::fs::remove_file(dir.join("manifest.json"));
        Ok(())
    });
    if let Err(e) = written {
        if !dir.join("results.csv").exists() {
            let _ = std::fs::remove_file(dir.join(MERGE_MARK));
        }
        return Err(e);
    }
    Ok(checksum)
}

/// One shard's rows into the merged file `w`: its header the same as the
/// first shard's (written once), its ids exactly its range, in order.
fn copy_shard_rows<W: std::io::Write>(
    dir: &Path,
    w: &mut csv::Writer<W>,
    shard: &Shard,
    rpath: &Path,
    total: usize,
    header: &mut Option<csv::StringRecord>,
) -> Result<(), Error> {
    let io = |e: csv::Error| fail_io(dir, e.to_string());
    let name = shard.dir_name();
    let want = shard.range(total);
    let h = read_header(rpath).map_err(|e| fail(dir, e.to_string()))?;
    match &header {
        None => {
            w.write_record(&h).map_err(io)?;
            *header = Some(h);
        }
        Some(first) if *first != h => {
            return Err(fail(
                dir,
                format!("{name} is foreign: its results file has other columns"),
            ))
        }
        _ => {}
    }
    let mut next = want.start;
    let mut misplaced: Option<usize> = None;
    scan_results(rpath, &mut |id, _, rec| {
        if id != next || id >= want.end {
            misplaced.get_or_insert(id);
        } else if misplaced.is_none() {
            w.write_record(rec).map_err(io)?;
        }
        next += 1;
        Ok(())
    })
    .map_err(|e| fail(dir, e.to_string()))?;
    let rows = next - want.start;
    if misplaced.is_some() || rows != want.len() {
        let wrong = match misplaced {
            Some(id) => format!("the first out of place: id {id}"),
            None if rows < want.len() => {
                format!("ids from {} are missing", want.start + rows)
            }
            None => format!("{} rows too many", rows - want.len()),
        };
        return Err(fail(
            dir,
            format!(
                "{name} holds {rows} rows ({wrong}), expected ids {}..{} in order: a duplicated or misplaced shard",
                want.start, want.end
            ),
        ));
    }
    Ok(())
}

/// The checks `--resume` makes, for one shard: the same hexsweep version
/// as this one (and so as every other shard), the same engine as the
/// first shard unless `allow_mixed`, and its results.csv as its manifest's
/// checksum says.
fn check_shard(
    dir: &Path,
    name: &str,
    path: &Path,
    m: &Manifest,
    first: Option<&Manifest>,
    allow_mixed: bool,
) -> Result<(), Error> {
    let version = env!("CARGO_PKG_VERSION");
    if m.hexsweep_version != version {
        return Err(fail(
            dir,
            format!(
                "{name} was written by hexsweep {}, this is {version}: merging would mix versions (run the shard again with this version, or merge with hexsweep {})",
                crate::error::one_line(&m.hexsweep_version),
                crate::error::one_line(&m.hexsweep_version)
            ),
        ));
    }
    if let Some(first) = first.filter(|_| !allow_mixed) {
        let (mine, theirs) = (engines(m), engines(first));
        if (!mine.is_empty() && mine != theirs) || mine.len() > 1 {
            return Err(fail(
                dir,
                crate::error::text!(
                    format!(
                        "{name} was computed on {}, {} on {}: merging would mix engines in one results.csv (pass ",
                        mine.join(" and "),
                        first.shard.as_ref().map_or("shard 0".to_string(), |s| format!("shard {}", s.index)),
                        theirs.join(" and ")
                    ),
                    Arg::AllowMixed,
                    " to merge them; manifest.json records each shard's engine)"
                ),
            ));
        }
    } else if !allow_mixed && engines(m).len() > 1 {
        return Err(fail(
            dir,
            crate::error::text!(
                format!(
                    "{name} was computed on {}: merging would mix engines in one results.csv (pass ",
                    engines(m).join(" and ")
                ),
                Arg::AllowMixed,
                ")"
            ),
        ));
    }
    crate::store::manifest::verify_results(path, m).map_err(|e| fail(dir, format!("{name}: {e}")))
}

/// The engines that computed a shard's rows: each chunk's identity
/// (`Backend::identity`, as its segments record it); an empty shard
/// computed none.
fn engines(m: &Manifest) -> Vec<String> {
    let mut v: Vec<String> = m.segments.iter().map(|s| s.backend.clone()).collect();
    v.sort();
    v.dedup();
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_dir_names_parse() {
        assert_eq!(
            parse_shard_dir("shard-2-of-3"),
            Some(Shard { index: 2, count: 3 })
        );
        assert_eq!(parse_shard_dir("shard-3-of-3"), None);
        for odd in [
            "shard-01-of-3",
            "shard-1-of-03",
            "shard-+2-of-3",
            "shard--1-of-3",
            "shard-1-of-3x",
            "shard- 1-of-3",
        ] {
            assert_eq!(parse_shard_dir(odd), None, "{odd}");
        }
        assert_eq!(
            parse_shard_dir("shard-0-of-1"),
            Some(Shard { index: 0, count: 1 })
        );
        assert_eq!(parse_shard_dir("results.csv"), None);
        assert_eq!(Shard { index: 1, count: 4 }.dir_name(), "shard-1-of-4");
    }
}
