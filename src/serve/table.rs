//! results.csv held by column: a number column as f64s (NaN where the
//! field is empty or not finite), a text column (status, the verdicts) as
//! codes into its distinct values. A million rows of the eight indices and
//! two keys take about 100 MB this way, against several times that as
//! parsed records.

use std::io::Read;

use crate::error::Error;

/// One column of the table.
#[derive(Clone, Debug)]
pub enum Col {
    /// Every field reads as a number (or is empty).
    Num(Vec<f64>),
    /// Text: each row's code into `values`.
    Text {
        values: Vec<String>,
        codes: Vec<u32>,
    },
}

/// results.csv, by column.
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// The header.
    pub names: Vec<String>,
    /// The columns, in the header's order.
    pub cols: Vec<Col>,
    /// The rows (row i is instance i of the rows read).
    pub len: usize,
}

impl Col {
    /// Row `i` as JSON: a number (null where not finite; a whole number
    /// below 2^53 without a fraction, as `id` is written), or the text.
    pub fn json(&self, i: usize) -> serde_json::Value {
        match self {
            Col::Num(v) if v[i].fract() == 0.0 && v[i].abs() < 9.007_199_254_740_992e15 => {
                serde_json::Value::from(v[i] as i64)
            }
            Col::Num(v) => serde_json::Number::from_f64(v[i])
                .map_or(serde_json::Value::Null, serde_json::Value::Number),
            Col::Text { values, codes } => {
                serde_json::Value::String(values[codes[i] as usize].clone())
            }
        }
    }

    /// Row `i` as text (a number as Rust writes the f64, which is the
    /// shortest text that reads back as it; the empty field where NaN).
    pub fn text(&self, i: usize) -> String {
        match self {
            Col::Num(v) if v[i].is_nan() => String::new(),
            Col::Num(v) => v[i].to_string(),
            Col::Text { values, codes } => values[codes[i] as usize].clone(),
        }
    }

    /// The numbers, when the column holds numbers.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            Col::Num(v) => Some(v),
            Col::Text { .. } => None,
        }
    }

    fn push(&mut self, field: &str) {
        if let Col::Num(v) = self {
            match field {
                "" => return v.push(f64::NAN),
                f => match f.parse::<f64>() {
                    Ok(x) => return v.push(x),
                    // the first text in the column: it is a text column
                    Err(_) => *self = Col::as_text(v),
                },
            }
        }
        if let Col::Text { values, codes } = self {
            let code = match values.iter().position(|x| x == field) {
                Some(c) => c,
                None => {
                    values.push(field.to_string());
                    values.len() - 1
                }
            };
            codes.push(code as u32);
        }
    }

    fn as_text(nums: &[f64]) -> Col {
        let mut c = Col::Text {
            values: Vec::new(),
            codes: Vec::new(),
        };
        for x in nums {
            let t = if x.is_nan() {
                String::new()
            } else {
                x.to_string()
            };
            c.push(&t);
        }
        c
    }
}

impl Table {
    /// An empty table with this header.
    pub fn with_header(names: Vec<String>) -> Table {
        let cols = names.iter().map(|_| Col::Num(Vec::new())).collect();
        Table {
            names,
            cols,
            len: 0,
        }
    }

    /// Appends the rows of `csv` (no header line) to the table.
    pub fn extend(&mut self, csv: impl Read) -> Result<(), String> {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(csv);
        self.extend_from(&mut r)
    }

    fn extend_from<R: Read>(&mut self, r: &mut csv::Reader<R>) -> Result<(), String> {
        let mut rec = csv::StringRecord::new();
        while r.read_record(&mut rec).map_err(|e| e.to_string())? {
            self.push_record(&rec)?;
        }
        Ok(())
    }

    /// Reads a whole results file of either format (`RowReader`).
    pub fn read_rows(path: &std::path::Path) -> Result<Table, Error> {
        let mut r = crate::store::results::RowReader::open(path)?;
        let names = r.headers().iter().map(str::to_string).collect();
        let mut t = Table::with_header(names);
        let mut rec = csv::StringRecord::new();
        while r
            .read_record(&mut rec)
            .map_err(|e| Error::input(path, format!("row {}: {e}", t.len + 1)))?
        {
            t.push_record(&rec).map_err(|e| Error::input(path, e))?;
        }
        Ok(t)
    }

    fn push_record(&mut self, rec: &csv::StringRecord) -> Result<(), String> {
        if rec.len() != self.names.len() {
            return Err(format!(
                "row {} has {} fields, the header {}",
                self.len,
                rec.len(),
                self.names.len()
            ));
        }
        for (c, field) in self.cols.iter_mut().zip(rec.iter()) {
            c.push(field);
        }
        self.len += 1;
        Ok(())
    }

    /// Reads a whole CSV: its header, then its rows.
    pub fn read(csv: impl Read) -> Result<Table, String> {
        let mut r = csv::Reader::from_reader(csv);
        let names = r
            .headers()
            .map_err(|e| e.to_string())?
            .iter()
            .map(str::to_string)
            .collect();
        let mut t = Table::with_header(names);
        t.extend_from(&mut r)?;
        Ok(t)
    }

    /// The column named `name`.
    pub fn col(&self, name: &str) -> Option<&Col> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.cols[i])
    }

    /// Row `i`, column by column.
    pub fn row_json(&self, i: usize) -> serde_json::Map<String, serde_json::Value> {
        self.names
            .iter()
            .zip(&self.cols)
            .map(|(n, c)| (n.clone(), c.json(i)))
            .collect()
    }

    /// The bytes the table takes (its columns).
    pub fn bytes(&self) -> usize {
        self.cols
            .iter()
            .map(|c| match c {
                Col::Num(v) => v.len() * 8,
                Col::Text { values, codes } => {
                    codes.len() * 4 + values.iter().map(String::len).sum::<usize>()
                }
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_text_and_empty_fields_keep_their_values() {
        let csv = "id,k,status,E_av\n0,0.1,ok,1.5\n1,2e-3,fallen,\n2,1e300,ok,NaN\n";
        let t = Table::read(csv.as_bytes()).unwrap();
        assert_eq!(t.len, 3);
        assert_eq!(t.col("k").unwrap().numbers().unwrap(), &[0.1, 2e-3, 1e300]);
        assert_eq!(
            t.col("status").unwrap().json(1),
            serde_json::json!("fallen")
        );
        assert_eq!(t.col("E_av").unwrap().json(1), serde_json::Value::Null);
        assert_eq!(t.col("E_av").unwrap().json(2), serde_json::Value::Null);
        assert_eq!(t.col("E_av").unwrap().text(0), "1.5");
        assert_eq!(t.col("k").unwrap().text(1), "0.002");
        // a column turns to text at its first text, keeping what came before
        let t = Table::read("a,b\n1,0\n2.5,0\nx,0\n1,0\n".as_bytes()).unwrap();
        let a = t.col("a").unwrap();
        assert_eq!(
            (0..4).map(|i| a.text(i)).collect::<Vec<_>>(),
            ["1", "2.5", "x", "1"]
        );
        assert!(a.numbers().is_none());
        let short = Table::read("a,b\n1\n".as_bytes()).unwrap_err();
        assert!(short.contains("fields"), "{short}");
    }
}
