//! `results.csv`: its columns and rows written, and read back (for plots
//! after a resumed run, and for merging shards).

use crate::backend::batch::{InstanceResult, Status};
use crate::error::Error;
use crate::model::indices::{IndexSet, Indices, INDEX_NAMES, N_INDICES};
use crate::model::params::Value;
use crate::sweep::refine::{Accuracy, Evidence, Refined};

/// The columns of a row's refinement evidence (`sim.dt = "auto"` only): the
/// step it was computed at, its accuracy verdict, the largest estimated
/// relative error and its index, the non-convergent indices.
pub(crate) const EVIDENCE_COLUMNS: [&str; 5] =
    ["dt", "accuracy", "err_est", "err_index", "nonconv"];

/// The column of a row's own work beside its `dt` (every step it ran); a
/// results.csv of an earlier version lacks it.
pub(crate) const WORK_COLUMN: &str = "instance_steps";

/// The column of the step a row needs (`Evidence::dt_needed`), first of
/// the per-index evidence; a results.csv of an earlier version lacks them.
pub(crate) const DT_NEEDED_COLUMN: &str = "dt_needed";

/// The per-index evidence columns after the row's: `dt_needed`, then each
/// index's verdict (`E_av_verdict` …) and each index's estimate
/// (`E_av_err` …).
pub(crate) fn index_evidence_columns() -> Vec<String> {
    let mut h = vec![DT_NEEDED_COLUMN.to_string()];
    h.extend(INDEX_NAMES.iter().map(|n| format!("{n}_verdict")));
    h.extend(INDEX_NAMES.iter().map(|n| format!("{n}_err")));
    h
}

/// The columns of results.csv; with `evidence` (`sim.dt = "auto"`), the
/// refinement's after them.
pub(crate) fn results_header_with(keys: &[String], evidence: bool) -> Vec<String> {
    let mut h = results_header(keys);
    if evidence {
        h.extend(EVIDENCE_COLUMNS.iter().map(|s| s.to_string()));
        h.insert(h.len() - EVIDENCE_COLUMNS.len() + 1, WORK_COLUMN.into());
        h.extend(index_evidence_columns());
    }
    h
}

/// One row of results.csv, with the refinement's columns when the row has
/// evidence.
pub(crate) fn refined_row(id: usize, point: &[Value], r: &Refined) -> Vec<String> {
    let mut row = results_row(id, point, &r.result);
    if let Some(ev) = &r.evidence {
        row.push(format!("{}", r.dt));
        row.push(r.instance_steps.map(|n| n.to_string()).unwrap_or_default());
        row.push(ev.accuracy.as_str().into());
        row.push(ev.err_est.map(|e| format!("{e}")).unwrap_or_default());
        // a status still changing is the evidence that failed
        row.push(match ev.err_index {
            Some(k) => INDEX_NAMES[k as usize].to_string(),
            None if ev.status_changed => "status".into(),
            None => String::new(),
        });
        row.push(ev.erratic_names().join(" "));
        row.push(ev.dt_needed.map(|d| format!("{d}")).unwrap_or_default());
        row.extend(ev.indices.iter().map(|e| e.verdict.as_str().to_string()));
        row.extend(
            ev.indices
                .iter()
                .map(|e| e.err.map(|v| format!("{v}")).unwrap_or_default()),
        );
    }
    row
}

/// The columns of results.csv.
pub(crate) fn results_header(keys: &[String]) -> Vec<String> {
    let mut h = vec!["id".to_string()];
    h.extend(keys.iter().cloned());
    h.extend(INDEX_NAMES.iter().map(|s| s.to_string()));
    h.push("status".into());
    h.push("stopped_at".into());
    h.push("min_clearance".into());
    h
}

/// One row of results.csv; a stopped (diverged or fallen) instance's
/// indices are empty, and so is an `ok` instance's `stopped_at`.
pub(crate) fn results_row(id: usize, point: &[Value], r: &InstanceResult) -> Vec<String> {
    let mut row = vec![id.to_string()];
    row.extend(point.iter().map(|v| v.to_string()));
    match &r.indices {
        Some(ix) => row.extend(ix.to_array().iter().map(|v| format!("{v}"))),
        None => row.extend(std::iter::repeat_n(String::new(), INDEX_NAMES.len())),
    }
    row.push(r.status.as_str().into());
    row.push(r.stopped_at.map(|t| format!("{t}")).unwrap_or_default());
    row.push(if r.min_clearance.is_finite() {
        format!("{}", r.min_clearance)
    } else {
        String::new()
    });
    row
}

/// A parsed results file.
#[derive(Clone, Debug)]
#[cfg(test)]
pub(crate) struct ResultsTable {
    pub header: csv::StringRecord,
    pub rows: Vec<csv::StringRecord>,
    pub ids: Vec<usize>,
    pub results: Vec<InstanceResult>,
}

/// A results file that is not what this tool writes (bad input, exit 2).
fn bad(file: &str, what: &str, value: &str, message: &str) -> Error {
    Error::Input {
        path: file.to_string(),
        message: format!("{what} = {value}: {message}").into(),
    }
}

/// A cell that holds a number or nothing (`what` names it in the error).
fn optional_number(file: &str, what: &str, value: &str) -> Result<Option<f64>, Error> {
    match value {
        "" => Ok(None),
        v => v
            .parse()
            .map(Some)
            .map_err(|_| bad(file, what, v, "expected a number")),
    }
}

/// A cell that holds a verdict (`what` names it in the error).
fn verdict(file: &str, what: &str, value: &str) -> Result<Accuracy, Error> {
    Accuracy::parse(value).ok_or_else(|| {
        bad(
            file,
            what,
            value,
            "expected within_rtol, needs_finer_step or erratic",
        )
    })
}

/// The columns of a results CSV that the parser reads.
struct Columns {
    id: usize,
    status: usize,
    indices: Vec<usize>,
    stopped: Option<usize>,
    clearance: Option<usize>,
    /// The evidence columns, all or none.
    evidence: Option<[usize; 5]>,
    /// The per-index evidence columns (`index_evidence_columns`), all or
    /// none: `dt_needed`, the verdicts, the estimates.
    per_index: Option<(usize, Vec<usize>, Vec<usize>)>,
    /// The row's work (`WORK_COLUMN`), where the file has it.
    work: Option<usize>,
}

impl Columns {
    fn new(header: &csv::StringRecord, file: &str) -> Result<Columns, Error> {
        let col = |name: &str| header.iter().position(|h| h == name);
        Ok(Columns {
            id: col("id").ok_or_else(|| bad(file, "header", "", "no `id` column"))?,
            status: col("status").ok_or_else(|| bad(file, "header", "", "no `status` column"))?,
            indices: INDEX_NAMES
                .iter()
                .map(|n| col(n).ok_or_else(|| bad(file, "header", n, "missing index column")))
                .collect::<Result<_, _>>()?,
            stopped: col("stopped_at"),
            clearance: col("min_clearance"),
            evidence: {
                let c: Vec<usize> = EVIDENCE_COLUMNS.iter().filter_map(|n| col(n)).collect();
                <[usize; 5]>::try_from(c).ok()
            },
            work: col(WORK_COLUMN),
            per_index: {
                let c: Vec<usize> = index_evidence_columns()
                    .iter()
                    .filter_map(|n| col(n))
                    .collect();
                (c.len() == 1 + 2 * N_INDICES)
                    .then(|| (c[0], c[1..=N_INDICES].to_vec(), c[N_INDICES + 1..].to_vec()))
            },
        })
    }

    /// Row `line` (1 for the first after the header): its id and result.
    fn parse(
        &self,
        rec: &csv::StringRecord,
        line: usize,
        file: &str,
    ) -> Result<(usize, InstanceResult), Error> {
        let at = |c: usize| rec.get(c).unwrap_or("");
        let id: usize = at(self.id)
            .parse()
            .map_err(|_| bad(file, &format!("row {line}"), at(self.id), "bad id"))?;
        let min_clearance = self
            .clearance
            .and_then(|c| at(c).parse().ok())
            .unwrap_or(f64::NAN);
        let stopped_at = self.stopped.and_then(|c| at(c).parse().ok());
        let result = match Status::parse(at(self.status)) {
            Some(Status::Ok) => {
                let mut v = [0.0; N_INDICES];
                for (k, &c) in self.indices.iter().enumerate() {
                    v[k] = at(c).parse().map_err(|_| {
                        bad(
                            file,
                            &format!("id {id} {}", INDEX_NAMES[k]),
                            at(c),
                            "expected a number",
                        )
                    })?;
                }
                InstanceResult::ok(Indices::from_array(v), min_clearance)
            }
            Some(status) => InstanceResult {
                status,
                indices: None,
                stopped_at,
                min_clearance,
                peaks: None,
            },
            None => {
                return Err(bad(
                    file,
                    &format!("id {id} status"),
                    at(self.status),
                    "expected ok, diverged or fallen",
                ))
            }
        };
        Ok((id, result))
    }

    /// The work of row `rec` (instance `id`), if the file has its column.
    fn work(&self, rec: &csv::StringRecord, id: usize, file: &str) -> Result<Option<u64>, Error> {
        let Some(c) = self.work else { return Ok(None) };
        let v = rec.get(c).unwrap_or("");
        match v {
            "" => Ok(None),
            v => v.parse().map(Some).map_err(|_| {
                bad(
                    file,
                    &format!("id {id} {WORK_COLUMN}"),
                    v,
                    "expected a whole number",
                )
            }),
        }
    }

    /// The refinement evidence of row `rec` (instance `id`), if the file has
    /// its columns: the step and the evidence.
    fn evidence(
        &self,
        rec: &csv::StringRecord,
        id: usize,
        file: &str,
    ) -> Result<Option<(f64, Evidence)>, Error> {
        let Some([dt, acc, est, idx, nc]) = self.evidence else {
            return Ok(None);
        };
        let at = |c: usize| rec.get(c).unwrap_or("");
        let dt_v: f64 = at(dt)
            .parse()
            .map_err(|_| bad(file, &format!("id {id} dt"), at(dt), "expected a number"))?;
        let accuracy = verdict(file, &format!("id {id} accuracy"), at(acc))?;
        let err_est = optional_number(file, &format!("id {id} err_est"), at(est))?;
        let index_of = |name: &str| -> Result<u8, Error> {
            INDEX_NAMES
                .iter()
                .position(|n| *n == name)
                .map(|k| k as u8)
                .ok_or_else(|| bad(file, &format!("id {id} index"), name, "unknown index"))
        };
        let (err_index, status_changed) = match at(idx) {
            "" => (None, false),
            "status" => (None, true),
            v => (Some(index_of(v)?), false),
        };
        let mut erratic = IndexSet::EMPTY;
        for name in at(nc).split_whitespace() {
            erratic.insert(index_of(name)? as usize);
        }
        let mut ev = Evidence::unknown(accuracy);
        (ev.err_est, ev.err_index, ev.status_changed) = (err_est, err_index, status_changed);
        match &self.per_index {
            Some(cols) => self.per_index(rec, id, file, cols, &mut ev)?,
            // written before per-index verdicts: the named indices are
            // erratic, the others of a flagged row not known to be within
            None => {
                for (k, e) in ev.indices.iter_mut().enumerate() {
                    e.verdict = match (erratic.contains(k), accuracy) {
                        (true, _) => Accuracy::Erratic,
                        (false, Accuracy::WithinRtol) => Accuracy::WithinRtol,
                        (false, _) => Accuracy::NeedsFinerStep,
                    };
                }
            }
        }
        Ok(Some((dt_v, ev)))
    }

    /// Row `rec`'s per-index evidence into `ev` (columns `cols`: its
    /// `dt_needed`, the verdicts, the estimates).
    fn per_index(
        &self,
        rec: &csv::StringRecord,
        id: usize,
        file: &str,
        (need, verdicts, errs): &(usize, Vec<usize>, Vec<usize>),
        ev: &mut Evidence,
    ) -> Result<(), Error> {
        let at = |c: usize| rec.get(c).unwrap_or("");
        let number =
            |c: usize, what: &str| optional_number(file, &format!("id {id} {what}"), at(c));
        ev.dt_needed = number(*need, DT_NEEDED_COLUMN)?;
        for k in 0..N_INDICES {
            let name = INDEX_NAMES[k];
            ev.indices[k].verdict =
                verdict(file, &format!("id {id} {name}_verdict"), at(verdicts[k]))?;
            ev.indices[k].err = number(errs[k], &format!("{name}_err"))?;
        }
        Ok(())
    }
}

/// Parses a results CSV: columns `id`, the swept keys, the eight indices,
/// `status`, and optionally `stopped_at` and `min_clearance`.
#[cfg(test)]
pub(crate) fn parse_results(text: &str, file: &str) -> Result<ResultsTable, Error> {
    let mut rd = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header = rd
        .headers()
        .map_err(|e| bad(file, "header", "", &e.to_string()))?
        .clone();
    let cols = Columns::new(&header, file)?;
    let (mut rows, mut ids, mut results) = (Vec::new(), Vec::new(), Vec::new());
    for (line, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| bad(file, &format!("row {}", line + 1), "", &e.to_string()))?;
        let (id, result) = cols.parse(&rec, line + 1, file)?;
        rows.push(rec);
        ids.push(id);
        results.push(result);
    }
    Ok(ResultsTable {
        header,
        rows,
        ids,
        results,
    })
}

/// The rows of a results file, `results.csv` or `results.parquet` (by
/// its extension), as the records of the CSV: the one way every reader of
/// a folder's rows (the plots, merge, animate, the points of a `--points`
/// sweep, serve, the Python package's `load` without pyarrow) reads
/// them, so that either file gives the same records (`store::columnar`).
pub struct RowReader(Rows);

enum Rows {
    Csv(
        csv::Reader<std::io::BufReader<std::fs::File>>,
        csv::StringRecord,
    ),
    Parquet(crate::store::columnar::ParquetRows),
}

impl RowReader {
    /// Opens `path` and reads its header.
    pub fn open(path: &std::path::Path) -> Result<RowReader, Error> {
        if path.extension().is_some_and(|e| e == "parquet") {
            return crate::store::columnar::ParquetRows::open(path)
                .map(|p| RowReader(Rows::Parquet(p)));
        }
        let file = path.display().to_string();
        let f = std::fs::File::open(path).map_err(|e| Error::input(path, e.to_string()))?;
        let mut rd =
            csv::ReaderBuilder::new().from_reader(std::io::BufReader::with_capacity(1 << 16, f));
        let header = rd
            .headers()
            .map_err(|e| bad(&file, "header", "", &e.to_string()))?
            .clone();
        Ok(RowReader(Rows::Csv(rd, header)))
    }

    /// The column names.
    pub fn headers(&self) -> &csv::StringRecord {
        match &self.0 {
            Rows::Csv(_, h) => h,
            Rows::Parquet(p) => p.headers(),
        }
    }

    /// The next row into `rec`; false after the last (an error: what is
    /// wrong, for the caller to say of the file and the row).
    pub fn read_record(&mut self, rec: &mut csv::StringRecord) -> Result<bool, String> {
        match &mut self.0 {
            Rows::Csv(rd, _) => rd.read_record(rec).map_err(|e| e.to_string()),
            Rows::Parquet(p) => p.read_record(rec),
        }
    }

    /// The next `n` rows (or fewer, at the end) as CSV text without a
    /// header, None after the last: what a reader of CSV text parses as
    /// results.csv's rows (`path` names the file in errors).
    pub fn csv_block(
        &mut self,
        n: usize,
        path: &std::path::Path,
    ) -> Result<Option<Vec<u8>>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut rec = csv::StringRecord::new();
        let mut got = 0;
        while got < n
            && self
                .read_record(&mut rec)
                .map_err(|e| Error::input(path, format!("row {}: {e}", got + 1)))?
        {
            w.write_record(&rec).map_err(|e| Error::output(path, e))?;
            got += 1;
        }
        let bytes = w.into_inner().map_err(|e| Error::output(path, e))?;
        Ok((got > 0).then_some(bytes))
    }
}

/// The header of a results file (its first record, or its columns).
pub(crate) fn read_header(path: &std::path::Path) -> Result<csv::StringRecord, Error> {
    RowReader::open(path).map(|r| r.headers().clone())
}

/// Reads a results CSV row by row, never whole: its header, then
/// `visit(id, result, row)` for each row in order (an error of `visit`
/// stops the reading). Returns the header.
pub(crate) fn scan_results(
    path: &std::path::Path,
    visit: &mut dyn FnMut(usize, InstanceResult, &csv::StringRecord) -> Result<(), Error>,
) -> Result<csv::StringRecord, Error> {
    scan_refined(path, &mut |id, r, rec| visit(id, r.result, rec))
}

/// As `scan_results`, each row with its refinement evidence where the file
/// has its columns (its `dt` is NaN otherwise).
pub(crate) fn scan_refined(
    path: &std::path::Path,
    visit: &mut dyn FnMut(usize, Refined, &csv::StringRecord) -> Result<(), Error>,
) -> Result<csv::StringRecord, Error> {
    let file = path.display().to_string();
    let mut rd = RowReader::open(path)?;
    let header = rd.headers().clone();
    let cols = Columns::new(&header, &file)?;
    let mut rec = csv::StringRecord::new();
    let mut line = 0;
    loop {
        match rd.read_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(bad(&file, &format!("row {}", line + 1), "", &e)),
        }
        line += 1;
        let (id, result) = cols.parse(&rec, line, &file)?;
        let instance_steps = cols.work(&rec, id, &file)?;
        let refined = match cols.evidence(&rec, id, &file)? {
            Some((dt, ev)) => Refined {
                result,
                dt,
                evidence: Some(ev),
                instance_steps,
            },
            None => Refined::fixed(result, f64::NAN, instance_steps),
        };
        visit(id, refined, &rec)?;
    }
    Ok(header)
}

/// The SHA-256 of a file (lower-case hex), read a block at a time: the
/// checksum a manifest records of its results.csv.
pub(crate) fn sha256_file(path: &std::path::Path) -> Result<String, Error> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let k = f.read(&mut buf).map_err(|e| Error::io(path, e))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
    }
    Ok(hex(&h.finalize()))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// A writer that hashes what passes through it (the merged results.csv's
/// checksum, taken as it is written).
pub(crate) struct HashingWriter<W> {
    pub inner: W,
    hasher: sha2::Sha256,
    bytes: u64,
}

impl<W> HashingWriter<W> {
    pub fn new(inner: W) -> Self {
        use sha2::Digest;
        HashingWriter {
            inner,
            hasher: sha2::Sha256::new(),
            bytes: 0,
        }
    }

    /// How many bytes were written.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// The SHA-256 (hex) of everything written.
    pub fn checksum(&self) -> String {
        use sha2::Digest;
        hex(&self.hasher.clone().finalize())
    }
}

impl<W: std::io::Write> std::io::Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        use sha2::Digest;
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_rows_leave_diverged_indices_empty() {
        let row = results_row(3, &[Value::Num(0.5)], &InstanceResult::diverged(0.2, 0.1));
        assert_eq!(row[0], "3");
        assert_eq!(row[1], "0.5");
        assert!(row[2..10].iter().all(|s| s.is_empty()));
        assert_eq!(row[10], "diverged");
        assert_eq!(row[11], "0.2");
        assert_eq!(row[12], "0.1");
        assert_eq!(results_header(&["control.kp".into()]).len(), 13);
    }

    #[test]
    fn parses_ok_diverged_and_fallen_rows() {
        let text =
            "id,control.kf_low,E_av,T_L,F_L,tau_p,eps_xH,eps_yH,eps_xF,eps_yF,status,stopped_at,min_clearance\n\
                    0,0.0,,,,,,,,,diverged,0.429,0.3\n\
                    1,0.9,1,2,3,4,5,6,7,8,ok,,0.4\n\
                    2,0.05,,,,,,,,,fallen,0.7,-0.01\n";
        let t = parse_results(text, "r.csv").unwrap();
        assert_eq!(t.ids, vec![0, 1, 2]);
        assert_eq!(
            (&t.header[0], t.rows.len(), &t.rows[2][10]),
            ("id", 3, "fallen")
        );
        assert_eq!(t.results[0].status, Status::Diverged);
        assert_eq!(t.results[0].stopped_at, Some(0.429));
        assert_eq!(t.results[1].min_clearance, 0.4);
        assert_eq!(t.results[2].status, Status::Fallen);
        assert_eq!(t.results[2].stopped_at, Some(0.7));
        assert_eq!(t.results[2].min_clearance, -0.01);
        assert_eq!(t.results[1].indices.unwrap().eps_yf, 8.0);
        let e = parse_results("id,status\n0,ok\n", "r.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.csv") && e.contains("E_av"), "{e}");
    }
}
