//! Rows binned per screen cell, for folders too large to send whole
//! (`BIN_ABOVE` rows): two numeric columns cut into `nx` × `ny` equal
//! cells over their finite range, and in each cell the number of rows,
//! of stopped ones (status not `ok`), and the mean, least and greatest of
//! a third column over its finite values. `members` lists the rows of one
//! cell, by the same cut.

use super::table::Table;

/// Above this many rows the page asks for bins instead of the rows.
pub const BIN_ABOVE: usize = 50_000;
/// The most cells along an axis.
pub const MAX_BINS: u64 = 512;

/// One axis of the cut: its column's finite range in `n` cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cut {
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
}

impl Cut {
    /// The cut of `v` into `n` cells (None when no value is finite).
    pub fn of(v: &[f64], n: usize) -> Option<Cut> {
        let (lo, hi) = v
            .iter()
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        (lo <= hi).then_some(Cut { lo, hi, n })
    }

    /// The cell of `x`, or None when it is not finite.
    pub fn cell(&self, x: f64) -> Option<usize> {
        if !x.is_finite() {
            return None;
        }
        let w = self.hi - self.lo;
        let k = if w > 0.0 {
            ((x - self.lo) / w * self.n as f64).floor() as usize
        } else {
            0
        };
        Some(k.min(self.n - 1))
    }

    /// Where cell `k` starts and ends.
    pub fn edges(&self, k: usize) -> (f64, f64) {
        let w = (self.hi - self.lo) / self.n as f64;
        (self.lo + w * k as f64, self.lo + w * (k + 1) as f64)
    }
}

/// What one cell holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Bin {
    pub i: usize,
    pub j: usize,
    pub count: usize,
    /// Rows whose status is not `ok`.
    pub stopped: usize,
    /// Over the finite values of the coloured column (None when none).
    pub mean: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// The columns `x`, `y` and `c` as numbers, or the name of one that is not.
#[cfg(test)]
fn numbers<'a>(t: &'a Table, names: [&str; 3]) -> Result<[&'a [f64]; 3], String> {
    let get = |n: &str| {
        t.col(n)
            .and_then(|c| c.numbers())
            .ok_or_else(|| n.to_string())
    };
    Ok([get(names[0])?, get(names[1])?, get(names[2])?])
}

/// The non-empty cells of `x` × `y`, row by row of the cut, with the
/// statistics of `c`.
pub fn bins(t: &Table, [x, y, c]: [&[f64]; 3], cx: Cut, cy: Cut) -> Vec<Bin> {
    let stopped = stopped_of(t);
    let mut acc = vec![
        (
            0usize,
            0usize,
            0usize,
            0.0f64,
            f64::INFINITY,
            f64::NEG_INFINITY
        );
        cx.n * cy.n
    ];
    for r in 0..t.len {
        let (Some(i), Some(j)) = (cx.cell(x[r]), cy.cell(y[r])) else {
            continue;
        };
        let a = &mut acc[j * cx.n + i];
        a.0 += 1;
        a.1 += usize::from(stopped.get(r).copied().unwrap_or(false));
        if c[r].is_finite() {
            a.2 += 1;
            a.3 += c[r];
            a.4 = a.4.min(c[r]);
            a.5 = a.5.max(c[r]);
        }
    }
    acc.iter()
        .enumerate()
        .filter(|(_, a)| a.0 > 0)
        .map(|(k, a)| Bin {
            i: k % cx.n,
            j: k / cx.n,
            count: a.0,
            stopped: a.1,
            mean: (a.2 > 0).then(|| a.3 / a.2 as f64),
            min: (a.2 > 0).then_some(a.4),
            max: (a.2 > 0).then_some(a.5),
        })
        .collect()
}

/// Whether each row stopped (its status is not `ok`).
fn stopped_of(t: &Table) -> Vec<bool> {
    match t.col("status") {
        Some(s) => (0..t.len).map(|r| s.text(r) != "ok").collect(),
        None => Vec::new(),
    }
}

/// The rows in cell (`i`, `j`), in order: how many, and the first `limit`.
pub fn members(
    x: &[f64],
    y: &[f64],
    cx: Cut,
    cy: Cut,
    (i, j): (usize, usize),
    limit: usize,
) -> (usize, Vec<usize>) {
    let mut n = 0;
    let mut first = Vec::new();
    for r in 0..x.len() {
        if cx.cell(x[r]) == Some(i) && cy.cell(y[r]) == Some(j) {
            n += 1;
            if first.len() < limit {
                first.push(r);
            }
        }
    }
    (n, first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_finite_row_falls_in_one_cell_and_the_statistics_are_its_rows() {
        let csv = "id,a,b,status,E\n0,0,0,ok,1\n1,1,0,ok,3\n2,0.49,0.2,fallen,\n3,0.5,1,ok,5\n4,NaN,0,ok,2\n";
        let t = Table::read(csv.as_bytes()).unwrap();
        let [x, y, c] = numbers(&t, ["a", "b", "E"]).unwrap();
        let (cx, cy) = (Cut::of(x, 2).unwrap(), Cut::of(y, 2).unwrap());
        assert_eq!((cx.lo, cx.hi), (0.0, 1.0));
        assert_eq!(cx.cell(1.0), Some(1), "the top edge is the last cell's");
        assert_eq!(cx.cell(0.5), Some(1));
        assert_eq!(cx.cell(f64::NAN), None);
        let b = bins(&t, [x, y, c], cx, cy);
        let at = |i, j| b.iter().find(|b| b.i == i && b.j == j).cloned();
        let first = at(0, 0).unwrap();
        assert_eq!(
            (first.count, first.stopped, first.mean, first.min),
            (2, 1, Some(1.0), Some(1.0))
        );
        assert_eq!(at(1, 0).unwrap().mean, Some(3.0));
        assert_eq!(at(1, 1).unwrap().max, Some(5.0));
        assert_eq!(
            b.iter().map(|b| b.count).sum::<usize>(),
            4,
            "the NaN row is in none"
        );
        assert_eq!(members(x, y, cx, cy, (0, 0), 1), (2, vec![0]));
        assert_eq!(members(x, y, cx, cy, (0, 0), 9), (2, vec![0, 2]));
        assert!(numbers(&t, ["a", "status", "E"]).unwrap_err() == "status");
        // one value only: a single cell
        let one = Cut::of(&[2.0, 2.0], 8).unwrap();
        assert_eq!(one.cell(2.0), Some(0));
        assert!(Cut::of(&[f64::NAN], 4).is_none());
        assert_eq!(cx.edges(1), (0.5, 1.0));
    }
}
