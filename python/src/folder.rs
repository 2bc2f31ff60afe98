//! `finished`: a finished sweep folder, verified by the library
//! (`hexsweep::open_finished`) before Python reads its rows (`load`,
//! `iter_chunks`).

use std::path::Path;

use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::NativeConfig;
use crate::errors::run_err;

/// The finished folder `dir`, as the library verifies it for `plot`,
/// `animate DIR` and `serve`: its config (with its `[sweep]`), swept keys,
/// instances, chunk size (None where the manifest records none) and the
/// checksum of results.csv (None for a folder of a version before it).
/// No folder, or no manifest.json and no run there, is FileNotFoundError;
/// a run in progress or interrupted, a foreign or changed file,
/// IntegrityError.
#[pyfunction]
pub(crate) fn finished<'py>(py: Python<'py>, dir: &str) -> PyResult<Bound<'py, PyDict>> {
    let path = Path::new(dir);
    if !path.is_dir() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{dir}: no such folder (a sweep's output folder: sweep(config, out=DIR))"
        )));
    }
    let (job, m) = match py.detach(|| hexsweep::open_finished(path)) {
        Ok(v) => v,
        // not a folder in progress, not a merge stopped: no sweep wrote here
        Err(hexsweep::Error::Input { path: p, message })
            if p.ends_with("manifest.json") && !path.join("manifest.json").exists() =>
        {
            let e = hexsweep::Error::Input { path: p, message };
            return Err(PyFileNotFoundError::new_err(format!(
                "{} (a finished sweep folder holds it: the run writes it last)",
                e.render(&crate::errors::PyWords)
            )));
        }
        Err(e) => return Err(run_err(e)),
    };
    let d = PyDict::new(py);
    let config = NativeConfig {
        cfg: job.cfg.clone(),
        file: Some(job.file.clone()),
    };
    d.set_item("config", config)?;
    d.set_item("keys", job.keys().to_vec())?;
    d.set_item("instances", job.expanded.len())?;
    d.set_item("chunk", m.chunk)?;
    d.set_item("sha256", m.results_sha256.clone())?;
    d.set_item("command", m.command.clone())?;
    d.set_item("results", m.results_file())?;
    Ok(d)
}

/// A folder's results file (`results.csv` or `results.parquet`) read by
/// the library's one reader of rows (`hexsweep::RowReader`): its header,
/// then blocks of rows as CSV text, for `load` without pyarrow (the same
/// text, cell for cell, as a results.csv of the sweep holds).
#[pyclass(module = "hexsweep")]
pub(crate) struct ResultsReader {
    path: std::path::PathBuf,
    rows: hexsweep::RowReader,
}

#[pymethods]
impl ResultsReader {
    #[new]
    fn new(py: Python<'_>, path: &str) -> PyResult<Self> {
        let p = Path::new(path).to_path_buf();
        let rows = py
            .detach(|| hexsweep::RowReader::open(&p))
            .map_err(run_err)?;
        Ok(ResultsReader { path: p, rows })
    }

    /// The column names.
    #[getter]
    fn header(&self) -> Vec<String> {
        self.rows.headers().iter().map(str::to_string).collect()
    }

    /// The next `n` rows as CSV text (no header), None after the last.
    fn csv<'py>(
        &mut self,
        py: Python<'py>,
        n: usize,
    ) -> PyResult<Option<Bound<'py, pyo3::types::PyBytes>>> {
        let (rows, path) = (&mut self.rows, &self.path);
        let block = py
            .detach(|| rows.csv_block(n.max(1), path))
            .map_err(run_err)?;
        Ok(block.map(|b| pyo3::types::PyBytes::new(py, &b)))
    }
}
