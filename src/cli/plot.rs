//! `hexsweep plot`: the plots of a finished sweep, re-drawn without simulating.

use super::shared::Result;
use std::path::PathBuf;

pub fn cmd_plot(
    dir: PathBuf,
    map: Option<String>,
    fix: Vec<String>,
    out: Option<PathBuf>,
    force: bool,
) -> Result<()> {
    let target = out.clone().unwrap_or_else(|| dir.clone());
    if out.is_some() && target.exists() && !target.is_dir() {
        return Err(hexsweep::Error::input(
            &target,
            "exists and is not a folder: plot --out takes a folder to draw into",
        ));
    }
    // the folder read is not being written (a run in progress holds its lock)
    let same = target
        .canonicalize()
        .ok()
        .is_some_and(|t| dir.canonicalize().ok() == Some(t));
    if !same {
        hexsweep::store::lock::check_free(&dir)?;
    }
    let created = !target.exists();
    if created {
        std::fs::create_dir_all(&target).map_err(|e| hexsweep::Error::io(&target, e))?;
    }
    // the folder drawn into is this process's alone while it draws
    let lock = match hexsweep::store::lock::lock_dir(&target) {
        Ok(l) => l,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(&target);
            }
            return Err(e.into());
        }
    };
    if out.is_some() && !same {
        if let Err(e) = refuse_run_folder(&target) {
            drop(lock);
            return Err(e.into());
        }
    }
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
    let files = match hexsweep::report::sweep_plots::replot_into(
        &dir,
        &target,
        map,
        fix,
        &super::shared::stop_flag(),
    ) {
        Ok(f) => f,
        Err(e) => {
            drop(lock);
            if created {
                let _ = std::fs::remove_dir(&target); // only if empty
            }
            return Err(e);
        }
    };
    drop(lock);
    println!("{}: {}", target.display(), files.join(", "));
    Ok(())
}

/// `plot A --out B`: B must not be another run's folder (a sweep's or a
/// merge's, finished or interrupted), whose manifest claims its own
/// figures; refused (exit 3) with `--force` or not.
fn refuse_run_folder(
    target: &std::path::Path,
) -> std::result::Result<(), hexsweep::IntegrityError> {
    let record = [
        "manifest.json",
        "results.csv",
        "results.parquet",
        "progress.json",
    ]
    .into_iter()
    .find(|f| std::fs::symlink_metadata(target.join(f)).is_ok());
    match record {
        Some(f) => Err(hexsweep::IntegrityError::new(
            target.display(),
            format!(
                "holds another run's results ({f}): plot --out does not draw into a run's folder, --force or not, as its figures are that run's (choose an empty folder, or plot that folder itself)"
            ),
        )),
        None => Ok(()),
    }
}
