//! `results.parquet`: the results table in a columnar file, for sweeps too
//! large for a CSV to be handy (`sweep --output-format parquet`).
//!
//! The durable working file of a run stays `results.csv.partial` (its
//! chunk boundaries proven by SHA-256, `store::chunked`); once it is
//! complete and verified it is converted here, in two streamed passes, to
//! a Parquet file of the same columns in the same order:
//!
//! - a column whose every non-empty cell is an integer written the way
//!   Rust writes an `i64` is `INT64`; one whose every non-empty cell is a
//!   number written the way Rust writes an `f64` (the shortest text that
//!   reads back to the same number: `0.5`, `1e-7` as `0.0000001`, `NaN`,
//!   `inf`) is `DOUBLE`; anything else is a UTF-8 string (the status, the
//!   verdicts, a gait profile);
//! - an empty cell is a null; a column of empty cells only is `DOUBLE`.
//!
//! So every cell reads back (`ParquetRows`) as exactly the text the CSV
//! held, and every reader of rows (`store::results::RowReader`: the plots,
//! merge, animate, serve, the Python package) sees the same records from
//! either file, and a merge of Parquet shards is bit-identical to one of
//! CSV shards.
//!
//! Snappy compression, row groups of `ROW_GROUP` rows; the reader holds one
//! row group at a time.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use parquet::column::reader::{get_typed_column_reader, ColumnReader};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::error::Error;

/// The columnar results file.
pub const PARQUET: &str = "results.parquet";

/// Rows per row group (what a reader holds at a time).
pub(crate) const ROW_GROUP: usize = 65_536;

/// The format of a folder's results table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// `results.csv` (the default).
    #[default]
    Csv,
    /// `results.parquet`.
    Parquet,
}

impl Format {
    /// Every format, with its word and a line of help (the CLI's choices).
    pub const ALL: [(Format, &'static str, &'static str); 2] = [
        (Format::Csv, "csv", "results.csv"),
        (
            Format::Parquet,
            "parquet",
            "results.parquet: the same columns, written from the verified CSV",
        ),
    ];

    /// The results file of this format.
    pub fn file(self) -> &'static str {
        match self {
            Format::Csv => "results.csv",
            Format::Parquet => PARQUET,
        }
    }

    /// The word the CLI and the Python package take (`csv`, `parquet`).
    pub fn as_str(self) -> &'static str {
        Format::ALL
            .iter()
            .find(|f| f.0 == self)
            .expect("every format is listed")
            .1
    }

    /// The format named `s` (`csv`, `parquet`).
    pub fn parse(s: &str) -> Result<Format, String> {
        match Format::ALL.iter().find(|f| f.1 == s) {
            Some(f) => Ok(f.0),
            None => Err(format!(
                "{:?}: expected csv or parquet",
                crate::error::one_line(s)
            )),
        }
    }
}

/// A column's physical type, as far as its cells so far allow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// Only empty cells so far.
    Empty,
    Int,
    Float,
    Text,
}

/// Whether `s` is an `i64` as Rust writes one: digits, a `-` before all
/// but zero, no leading zero.
fn canonical_int(s: &str) -> bool {
    let digits = s.strip_prefix('-').unwrap_or(s);
    let plain = digits.bytes().all(|b| b.is_ascii_digit())
        && if digits == "0" {
            digits.len() == s.len()
        } else {
            !digits.starts_with('0')
        };
    !digits.is_empty() && plain && s.parse::<i64>().is_ok()
}

/// Whether `s` is an `f64` as Rust writes one (`buf`: room to write it).
fn canonical_float(s: &str, buf: &mut String) -> bool {
    use std::fmt::Write;
    let Ok(v) = s.parse::<f64>() else {
        return false;
    };
    buf.clear();
    let _ = write!(buf, "{v}");
    buf == s
}

/// A column's type, cell by cell: an integer column becomes a number
/// column only while each of its integers is also a canonical `f64`.
#[derive(Clone, Copy)]
struct Infer {
    kind: Kind,
    ints_are_floats: bool,
}

impl Infer {
    fn new() -> Self {
        Infer {
            kind: Kind::Empty,
            ints_are_floats: true,
        }
    }

    fn see(&mut self, s: &str, buf: &mut String) {
        if s.is_empty() || self.kind == Kind::Text {
            return;
        }
        if self.kind <= Kind::Int && canonical_int(s) {
            self.kind = Kind::Int;
            self.ints_are_floats &= canonical_float(s, buf);
        } else if (self.kind < Kind::Int || self.ints_are_floats) && canonical_float(s, buf) {
            self.kind = Kind::Float;
        } else {
            self.kind = Kind::Text;
        }
    }

    fn physical(self) -> Kind {
        match self.kind {
            Kind::Empty => Kind::Float,
            k => k,
        }
    }
}

fn perr(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> Error + '_ {
    move |e| Error::output(path, format!("Parquet: {e}"))
}

fn csv_reader(path: &Path) -> Result<csv::Reader<std::io::BufReader<File>>, Error> {
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    Ok(csv::ReaderBuilder::new().from_reader(std::io::BufReader::with_capacity(1 << 20, f)))
}

/// The kinds of the columns of the CSV at `src` (a pass over its rows),
/// with its header.
fn infer(src: &Path) -> Result<(csv::StringRecord, Vec<Kind>), Error> {
    let mut rd = csv_reader(src)?;
    let header = rd
        .headers()
        .map_err(|e| Error::input(src, e.to_string()))?
        .clone();
    let mut kinds = vec![Infer::new(); header.len()];
    let mut rec = csv::StringRecord::new();
    while rd
        .read_record(&mut rec)
        .map_err(|e| Error::input(src, e.to_string()))?
    {
        let mut buf = String::new();
        for (k, cell) in kinds.iter_mut().zip(rec.iter()) {
            k.see(cell, &mut buf);
        }
    }
    Ok((header, kinds.into_iter().map(Infer::physical).collect()))
}

fn schema(
    header: &csv::StringRecord,
    kinds: &[Kind],
) -> Result<Type, parquet::errors::ParquetError> {
    let mut fields = Vec::with_capacity(kinds.len());
    for (name, kind) in header.iter().zip(kinds) {
        let (physical, logical) = match kind {
            Kind::Int => (Physical::INT64, None),
            Kind::Text => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
            _ => (Physical::DOUBLE, None),
        };
        let t = Type::primitive_type_builder(name, physical)
            .with_repetition(Repetition::OPTIONAL)
            .with_logical_type(logical)
            .build()?;
        fields.push(Arc::new(t));
    }
    Type::group_type_builder("hexsweep_results")
        .with_fields(fields)
        .build()
}

/// One column of a row group, as it is written (its cells parsed as they
/// are read from the CSV) or read back: its non-null values and each row's
/// definition level.
struct Cells {
    values: Values,
    def: Vec<i16>,
}

enum Values {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Text(Vec<ByteArray>),
}

impl Cells {
    fn new(kind: Kind) -> Cells {
        let values = match kind {
            Kind::Int => Values::Int(Vec::with_capacity(ROW_GROUP)),
            Kind::Text => Values::Text(Vec::with_capacity(ROW_GROUP)),
            _ => Values::Float(Vec::with_capacity(ROW_GROUP)),
        };
        Cells {
            values,
            def: Vec::with_capacity(ROW_GROUP),
        }
    }

    /// Adds a cell; false if it no longer parses as the column's kind
    /// (the file changed between the two passes).
    fn push(&mut self, s: &str) -> bool {
        self.def.push(i16::from(!s.is_empty()));
        if s.is_empty() {
            return true;
        }
        match &mut self.values {
            Values::Int(v) => s.parse().map(|x| v.push(x)).is_ok(),
            Values::Float(v) => s.parse().map(|x| v.push(x)).is_ok(),
            Values::Text(v) => {
                v.push(ByteArray::from(s));
                true
            }
        }
    }

    fn clear(&mut self) {
        self.def.clear();
        match &mut self.values {
            Values::Int(v) => v.clear(),
            Values::Float(v) => v.clear(),
            Values::Text(v) => v.clear(),
        }
    }
}

fn write_group<W: std::io::Write + Send>(
    w: &mut SerializedFileWriter<W>,
    group: &[Cells],
) -> Result<(), parquet::errors::ParquetError> {
    let mut rg = w.next_row_group()?;
    for c in group {
        let mut col = rg.next_column()?.expect("a column per header field");
        let def = Some(c.def.as_slice());
        match &c.values {
            Values::Int(v) => col.typed::<Int64Type>().write_batch(v, def, None)?,
            Values::Float(v) => col.typed::<DoubleType>().write_batch(v, def, None)?,
            Values::Text(v) => col.typed::<ByteArrayType>().write_batch(v, def, None)?,
        };
        col.close()?;
    }
    rg.close()?;
    Ok(())
}

/// Writes the rows of the CSV at `src` (a complete, verified results
/// file) to `out` as Parquet, streamed: a pass to type the columns, a pass
/// to write them, a row group at a time (`dst` names `out` in errors).
pub(crate) fn write_parquet<W: std::io::Write + Send>(
    src: &Path,
    out: W,
    dst: &Path,
) -> Result<(), Error> {
    let (header, kinds) = infer(src)?;
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_max_row_group_row_count(Some(ROW_GROUP))
        .build();
    let e = perr(dst);
    let mut w = SerializedFileWriter::new(
        out,
        Arc::new(schema(&header, &kinds).map_err(&e)?),
        Arc::new(props),
    )
    .map_err(&e)?;
    let mut rd = csv_reader(src)?;
    let mut rec = csv::StringRecord::new();
    let mut group: Vec<Cells> = kinds.iter().map(|&k| Cells::new(k)).collect();
    let mut rows = 0;
    loop {
        let more = rd
            .read_record(&mut rec)
            .map_err(|e| Error::input(src, e.to_string()))?;
        if more {
            if !group
                .iter_mut()
                .zip(rec.iter())
                .all(|(c, cell)| c.push(cell))
            {
                return Err(Error::input(
                    src,
                    "changed while it was converted to Parquet",
                ));
            }
            rows += 1;
        }
        if rows == ROW_GROUP || (!more && rows > 0) {
            write_group(&mut w, &group).map_err(&e)?;
            group.iter_mut().for_each(Cells::clear);
            rows = 0;
        }
        if !more {
            break;
        }
    }
    w.close().map_err(&e)?;
    Ok(())
}

/// All `n` rows of a column chunk: its non-null values, and each row's
/// definition level into `def`.
fn read_column<T: parquet::data_type::DataType>(
    r: ColumnReader,
    n: usize,
    def: &mut Vec<i16>,
) -> Result<Vec<T::T>, parquet::errors::ParquetError> {
    let mut v = Vec::with_capacity(n);
    get_typed_column_reader::<T>(r).read_records(n, Some(def), None, &mut v)?;
    Ok(v)
}

/// A results.parquet read a row group at a time, each row as the
/// `StringRecord` its results.csv would hold.
pub(crate) struct ParquetRows {
    reader: SerializedFileReader<File>,
    header: csv::StringRecord,
    group: usize,
    /// The current group's columns, and each column's next value.
    columns: Vec<(Cells, usize)>,
    row: usize,
    rows: usize,
    /// Room to write a cell's text.
    buf: String,
}

impl ParquetRows {
    /// Opens `path` (its footer and schema; no rows yet).
    pub(crate) fn open(path: &Path) -> Result<ParquetRows, Error> {
        let f = File::open(path).map_err(|e| Error::input(path, e.to_string()))?;
        let reader = SerializedFileReader::new(f)
            .map_err(|e| Error::input(path, format!("not a Parquet file hexsweep reads: {e}")))?;
        let schema = reader.metadata().file_metadata().schema_descr();
        let header = csv::StringRecord::from(
            schema
                .columns()
                .iter()
                .map(|c| c.name().to_string())
                .collect::<Vec<_>>(),
        );
        Ok(ParquetRows {
            reader,
            header,
            group: 0,
            columns: Vec::new(),
            row: 0,
            rows: 0,
            buf: String::new(),
        })
    }

    /// The column names, as results.csv's header.
    pub(crate) fn headers(&self) -> &csv::StringRecord {
        &self.header
    }

    fn load_group(&mut self) -> Result<(), String> {
        let e = |err: parquet::errors::ParquetError| format!("Parquet: {err}");
        let rg = self.reader.get_row_group(self.group).map_err(&e)?;
        let n = rg.metadata().num_rows() as usize;
        let mut columns = Vec::with_capacity(self.header.len());
        for i in 0..self.header.len() {
            let mut def = Vec::with_capacity(n);
            let values = match rg.get_column_reader(i).map_err(&e)? {
                r @ ColumnReader::Int64ColumnReader(_) => {
                    Values::Int(read_column::<Int64Type>(r, n, &mut def).map_err(&e)?)
                }
                r @ ColumnReader::DoubleColumnReader(_) => {
                    Values::Float(read_column::<DoubleType>(r, n, &mut def).map_err(&e)?)
                }
                r @ ColumnReader::ByteArrayColumnReader(_) => {
                    Values::Text(read_column::<ByteArrayType>(r, n, &mut def).map_err(&e)?)
                }
                _ => {
                    return Err(format!(
                        "column {}: not a type hexsweep writes (INT64, DOUBLE or a UTF-8 string)",
                        &self.header[i]
                    ))
                }
            };
            if def.len() != n {
                return Err(format!(
                    "column {}: {} rows, its row group {n}",
                    &self.header[i],
                    def.len()
                ));
            }
            columns.push((Cells { values, def }, 0));
        }
        self.columns = columns;
        self.row = 0;
        self.rows = n;
        self.group += 1;
        Ok(())
    }

    /// The next row into `rec`; false after the last (an error: what is
    /// wrong, for the caller to say of the file).
    pub(crate) fn read_record(&mut self, rec: &mut csv::StringRecord) -> Result<bool, String> {
        while self.row == self.rows {
            if self.group == self.reader.num_row_groups() {
                return Ok(false);
            }
            self.load_group()?;
        }
        use std::fmt::Write;
        rec.clear();
        let r = self.row;
        let buf = &mut self.buf;
        for (col, next) in &mut self.columns {
            if col.def[r] == 0 {
                rec.push_field("");
                continue;
            }
            buf.clear();
            let there = match &col.values {
                Values::Int(v) => v.get(*next).map(|x| write!(buf, "{x}")).is_some(),
                Values::Float(v) => v.get(*next).map(|x| write!(buf, "{x}")).is_some(),
                Values::Text(v) => v
                    .get(*next)
                    .map(|x| buf.push_str(&String::from_utf8_lossy(x.data())))
                    .is_some(),
            };
            if !there {
                return Err(format!("row group {}: fewer values than rows", self.group));
            }
            *next += 1;
            rec.push_field(buf);
        }
        self.row += 1;
        Ok(true)
    }
}

#[cfg(test)]
#[path = "columnar_tests.rs"]
mod tests;
