//! `hexsweep merge`: the shards of a sweep into one result.

use super::Result;
use std::path::PathBuf;

use hexsweep::model::indices::INDEX_NAMES;

pub fn cmd_merge(dir: PathBuf) -> Result<()> {
    let _lock = if dir.is_dir() {
        Some(hexsweep::store::lock::lock_dir(&dir)?)
    } else {
        None
    };
    let m = hexsweep::store::merge::merge(&dir)?;
    let files = match hexsweep::report::sweep_plots::replot(&dir, None, Vec::new()) {
        Ok(f) => f,
        Err(e) => {
            // a failed merge leaves nothing that looks complete
            for f in ["manifest.json", "results.csv"] {
                let _ = std::fs::remove_file(dir.join(f));
            }
            for n in INDEX_NAMES {
                let _ = std::fs::remove_file(dir.join(format!("{n}.png")));
                let _ = std::fs::remove_file(dir.join(format!("{n}.svg")));
            }
            return Err(e.context(format!("{}: merge failed; nothing written", dir.display())));
        }
    };
    let mut manifest = m.manifest;
    manifest.files.extend(files.iter().cloned());
    manifest.write(&dir)?;
    eprintln!("merged {} shards: {} instances", m.shards, m.instances);
    println!(
        "{}: results.csv, manifest.json, {}",
        dir.display(),
        files.join(", ")
    );
    Ok(())
}
