//! The mark of a merge in progress (`.hexsweep-merge`, `MERGE_MARK`): a
//! results.csv beside it and no manifest is a merge to run again, but only
//! the results.csv it records (by size and SHA-256).

use std::path::Path;

use crate::error::Error;

/// The mark of a merge in progress (`store::merge`): a results.csv beside
/// it that the mark accounts for, and no manifest, is a merge to run
/// again, not a foreign file.
pub(crate) const MERGE_MARK: &str = ".hexsweep-merge";

/// A file as a merge mark records it: its size and SHA-256.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub(crate) struct FileId {
    /// Its size, bytes.
    pub bytes: u64,
    /// Its SHA-256, hex.
    pub sha256: String,
}

impl FileId {
    /// The size and checksum of the file at `path`.
    pub fn of(path: &Path) -> Result<FileId, Error> {
        let bytes = std::fs::metadata(path)
            .map_err(|e| Error::io(path, e))?
            .len();
        let sha256 = crate::store::results::sha256_file(path)?;
        Ok(FileId { bytes, sha256 })
    }
}

/// The merge mark's content: the process that wrote it and the results.csv
/// files it accounts for (the merge's own, and the earlier merge's that it
/// is about to replace, if any).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct MergeMark {
    /// The merging process.
    pub pid: u32,
    /// The results.csv files the mark accounts for.
    pub results: Vec<FileId>,
}

/// Writes the merge mark of `dir`, accounting for `results`.
pub(crate) fn write_merge_mark(dir: &Path, results: Vec<FileId>) -> Result<(), Error> {
    let mark = MergeMark {
        pid: std::process::id(),
        results,
    };
    let text = serde_json::to_string(&mark).map_err(|e| Error::output(dir.join(MERGE_MARK), e))?;
    crate::store::atomic::write_atomic(&dir.join(MERGE_MARK), text.as_bytes())
}

/// Whether the merge mark of `dir` accounts for the results.csv beside it
/// (one of the files it records, by size and checksum): a merge that
/// stopped before its manifest, to run again. An empty, foreign or
/// unreadable mark accounts for nothing.
pub(crate) fn merge_mark_accounts(dir: &Path) -> bool {
    let path = dir.join(MERGE_MARK);
    let Ok(f) = std::fs::File::open(&path) else {
        return false;
    };
    let mut text = String::new();
    use std::io::Read;
    if f.take(1 << 16).read_to_string(&mut text).is_err() {
        return false;
    }
    let Ok(mark) = serde_json::from_str::<MergeMark>(&text) else {
        return false;
    };
    let results = dir.join("results.csv");
    let Ok(meta) = std::fs::metadata(&results) else {
        return false;
    };
    if !mark.results.iter().any(|r| r.bytes == meta.len()) {
        return false;
    }
    FileId::of(&results).is_ok_and(|id| mark.results.contains(&id))
}

/// The advice for a folder holding a merge stopped before its manifest.
pub(crate) fn merge_again(dir: &Path) -> String {
    format!(
        "holds a merge of shards that stopped before writing its manifest.json: run `hexsweep merge {}` again to finish it",
        dir.display()
    )
}
