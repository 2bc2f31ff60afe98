//! `hexsweep plot`: the plots of a finished sweep, re-drawn without simulating.

use super::Result;
use std::path::PathBuf;

pub fn cmd_plot(
    dir: PathBuf,
    map: Option<String>,
    fix: Vec<String>,
    out: Option<PathBuf>,
    force: bool,
) -> Result<()> {
    let target = out.clone().unwrap_or_else(|| dir.clone());
    if out.is_some() && !force {
        // plots of another drawing are not replaced without --force
        if let Some(f) = std::fs::read_dir(&target).ok().and_then(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .find(|n| {
                    hexsweep::store::outdir::is_own_output(n)
                        && (n.ends_with(".png") || n.ends_with(".svg"))
                })
        }) {
            return Err(hexsweep::Error::Input {
                path: target.join(f).display().to_string(),
                message: "exists: plot --out does not replace plots without --force".into(),
            });
        }
    }
    let files = hexsweep::report::sweep_plots::replot_into(&dir, &target, map, fix)?;
    println!("{}: {}", target.display(), files.join(", "));
    Ok(())
}
