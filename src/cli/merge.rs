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
    if let Some(list) = manifest.get_mut("files").and_then(|f| f.as_array_mut()) {
        list.extend(files.iter().map(|f| serde_json::Value::from(f.as_str())));
    }
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| hexsweep::Error::io(dir.join("manifest.json"), e))?
        + "\n";
    hexsweep::store::chunked::write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
    eprintln!("merged {} shards: {} instances", m.shards, m.instances);
    println!(
        "{}: results.csv, manifest.json, {}",
        dir.display(),
        files.join(", ")
    );
    Ok(())
}
