//! `hexsweep merge`: the shards of a sweep into one result.

use super::shared::Result;
use std::path::PathBuf;

pub fn cmd_merge(dir: PathBuf, allow_mixed: bool, format: Option<hexsweep::Format>) -> Result<()> {
    let _lock = if dir.is_dir() {
        Some(hexsweep::store::lock::lock_dir(&dir)?)
    } else {
        None
    };
    let m = hexsweep::store::merge::merge(&dir, allow_mixed, format)?;
    let mut manifest = m.manifest;
    match hexsweep::report::sweep_plots::replot_complete(&dir, &super::shared::stop_flag()) {
        Ok((files, failed)) => {
            manifest.files.extend(files);
            // the results are complete: a plot that fails is a warning
            if let Some((e, missing)) = failed {
                eprintln!(
                    "{}",
                    hexsweep::report::outputs::plot_failed(&e, &missing, &mut manifest.notes)
                );
                manifest.missing_plots = missing;
            }
        }
        Err(e) => {
            // what is not a plot's failure: nothing that looks complete is left
            for f in ["manifest.json", "results.csv", "results.parquet"] {
                let _ = std::fs::remove_file(dir.join(f));
            }
            return Err(e.context(format!("{}: merge failed; nothing kept", dir.display())));
        }
    }
    manifest.write(&dir)?;
    eprintln!("merged {} shards: {} instances", m.shards, m.instances);
    let results = manifest.results_file();
    let plots: Vec<&String> = manifest
        .files
        .iter()
        .filter(|f| *f != results && *f != "manifest.json")
        .collect();
    println!(
        "{}: {results}, manifest.json{}",
        dir.display(),
        plots.iter().map(|f| format!(", {f}")).collect::<String>()
    );
    Ok(())
}
