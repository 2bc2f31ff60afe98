//! The Pareto figure of a sweep (`pareto.png`): every instance over two
//! minimised indices with the non-dominated front. When the sweep has a
//! categorical axis (e.g. `gait.profile` cycloid vs sinusoid, any
//! non-numeric axis with two or more values), each category gets its own
//! marker shape and colour, its front points filled and larger, and a
//! legend entry `gait.profile = cycloid`.

use crate::backend::batch::InstanceResult;
use crate::model::indices::index_label;
use crate::model::indices::INDEX_NAMES;
use crate::model::params::Value;
use crate::report::plot::{self, Category, Scatter};
use crate::sweep::refine::Refined;
use crate::sweep::tune::pareto_front;

/// The columns of `keys` that are categorical: some value is not a
/// number, and there are two or more distinct values.
pub(crate) fn categorical_columns(keys: &[String], points: &[Vec<Value>]) -> Vec<usize> {
    (0..keys.len())
        .filter(|&k| {
            // linear: two distinct values are enough to know
            let mut first: Option<&Value> = None;
            let (mut numeric, mut two) = (true, false);
            for p in points {
                let Some(v) = p.get(k) else { continue };
                numeric &= matches!(v, Value::Num(_));
                match first {
                    None => first = Some(v),
                    Some(f) => two |= f != v,
                }
            }
            !numeric && two
        })
        .collect()
}

/// A category's label: `gait.profile = cycloid` (the categorical columns
/// `cols` of `point`).
pub(crate) fn category_label(keys: &[String], cols: &[usize], point: &[Value]) -> String {
    cols.iter()
        .filter_map(|&c| point.get(c).map(|v| format!("{} = {v}", keys[c])))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The counts of a whole sweep when the scatter draws a thinned sample of
/// it (about one in `stride` instances, the front always).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Totals {
    pub(crate) stride: usize,
    /// Instances without indices (diverged or fallen).
    pub stopped: usize,
    /// Instances with indices, in all and per category label.
    pub ok: usize,
    pub(crate) ok_by_category: std::collections::HashMap<String, usize>,
}

/// The Pareto scatter of indices `a` (x) and `b` (y) over `results` (with
/// their `points` over `keys`), `front` the ids of the non-dominated ones
/// in the front's order; `totals` when they are a thinned sample.
pub(crate) fn scatter(
    keys: &[String],
    points: &[Vec<Value>],
    results: &[InstanceResult],
    front: &[usize],
    a: usize,
    b: usize,
    totals: Option<&Totals>,
) -> Scatter {
    let n = results.len();
    let val = |r: &InstanceResult, k: usize| r.indices.map(|ix| ix.to_array()[k]);
    let xy = |i: usize| Some((val(&results[i], a)?, val(&results[i], b)?));
    let all: Vec<(f64, f64)> = (0..n).filter_map(xy).collect();
    let fr: Vec<(f64, f64)> = front.iter().filter_map(|&i| xy(i)).collect();
    let drawn_stopped = results.iter().filter(|r| r.indices.is_none()).count();
    let n_div = totals.map_or(drawn_stopped, |t| t.stopped);
    // the categories, in the order of their first instance
    let cols = categorical_columns(keys, points);
    let mut categories: Vec<(Vec<&Value>, Category, usize)> = Vec::new();
    if !cols.is_empty() {
        let on_front: std::collections::HashSet<usize> = front.iter().copied().collect();
        for (i, p) in points.iter().enumerate().take(n) {
            let key: Vec<&Value> = cols.iter().filter_map(|&c| p.get(c)).collect();
            let pos = match categories.iter().position(|c| c.0 == key) {
                Some(pos) => pos,
                None => {
                    let label = category_label(keys, &cols, p);
                    categories.push((
                        key,
                        Category {
                            label,
                            rest: Vec::new(),
                            front: Vec::new(),
                        },
                        0,
                    ));
                    categories.len() - 1
                }
            };
            let Some(q) = xy(i) else { continue };
            let c = &mut categories[pos];
            c.2 += 1;
            if on_front.contains(&i) {
                c.1.front.push(q);
            } else {
                c.1.rest.push(q);
            }
        }
    }
    let categories: Vec<Category> = categories
        .into_iter()
        .map(|(_, mut c, ok)| {
            let ok = totals
                .and_then(|t| t.ok_by_category.get(&c.label).copied())
                .unwrap_or(ok);
            c.label = format!("{}: {} of {ok} on the front", c.label, c.front.len());
            c
        })
        .collect();
    let x_log = plot::wants_log(all.iter().map(|p| p.0), 30.0);
    let y_log = plot::wants_log(all.iter().map(|p| p.1), 30.0);
    let log_note = |log: bool| if log { " — log scale" } else { "" };
    Scatter {
        title: format!(
            "Pareto front: {} against {} (both minimised){}",
            symbol(INDEX_NAMES[b]),
            symbol(INDEX_NAMES[a]),
            if n_div > 0 {
                format!(" — {n_div} diverged instances not shown")
            } else {
                String::new()
            }
        ) + &match totals {
            Some(t) if t.stride > 1 => format!(" — about 1 in {} instances drawn", t.stride),
            _ => String::new(),
        },
        x_label: format!("{}{}", index_label(INDEX_NAMES[a]), log_note(x_log)),
        y_label: format!("{}{}", index_label(INDEX_NAMES[b]), log_note(y_log)),
        all,
        front: fr,
        all_label: match totals {
            Some(t) => format!("ok instances ({} drawn of {})", n - drawn_stopped, t.ok),
            None => format!("ok instances ({})", n - n_div),
        },
        front_label: if categories.is_empty() {
            format!("non-dominated ({})", front.len())
        } else {
            format!("non-dominated ({}, filled markers)", front.len())
        },
        categories,
        x_log,
        y_log,
        flagged: Vec::new(),
    }
}

fn symbol(name: &str) -> String {
    let l = index_label(name);
    l.split(" (").next().unwrap_or(name).to_string()
}

/// The Pareto front of two minimised indices, computed over blocks of rows:
/// the front of the rows so far and the next block is the front of all of
/// them (a dominated row stays dominated), so memory is the front and one
/// block.
#[derive(Clone, Debug)]
pub(crate) struct ParetoStream {
    a: usize,
    b: usize,
    ids: Vec<usize>,
    results: Vec<InstanceResult>,
    /// Each held row's step and evidence (`sim.dt = "auto"`).
    refined: Vec<Refined>,
    /// How many of the held rows are the front (the rest is the block).
    front: usize,
}

pub(crate) const PARETO_BLOCK: usize = 1 << 16;

impl ParetoStream {
    pub fn new(a: usize, b: usize) -> ParetoStream {
        ParetoStream {
            a,
            b,
            ids: Vec::new(),
            results: Vec::new(),
            refined: Vec::new(),
            front: 0,
        }
    }

    #[cfg(test)]
    pub fn push(&mut self, id: usize, r: InstanceResult) {
        self.push_refined(id, Refined::fixed(r, f64::NAN, None));
    }

    /// As `push`, keeping the row's step and evidence.
    pub(crate) fn push_refined(&mut self, id: usize, rr: Refined) {
        if rr.result.indices.is_none() {
            return;
        }
        self.ids.push(id);
        self.results.push(rr.result);
        self.refined.push(rr);
        if self.ids.len() - self.front >= PARETO_BLOCK {
            self.reduce();
        }
    }

    fn reduce(&mut self) {
        // pareto_front keeps equal rows in input order: ids stay ascending
        let mut keep = pareto_front(&self.results, self.a, self.b);
        keep.sort_unstable();
        self.ids = keep.iter().map(|&i| self.ids[i]).collect();
        self.results = keep.iter().map(|&i| self.results[i]).collect();
        self.refined = keep.iter().map(|&i| self.refined[i]).collect();
        self.front = self.ids.len();
    }

    /// The front's sweep ids and rows, sorted as `pareto_front` sorts.
    pub fn finish(mut self) -> Vec<(usize, Refined)> {
        self.reduce();
        pareto_front(&self.results, self.a, self.b)
            .into_iter()
            .map(|i| (self.ids[i], self.refined[i]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::indices::{Indices, N_INDICES};
    use crate::model::params::Profile;

    #[test]
    fn pareto_scatter_names_each_category_in_its_legend() {
        let keys = vec!["gait.profile".to_string(), "control.kf_low".to_string()];
        let mut points = Vec::new();
        let mut results = Vec::new();
        for (k, prof) in [Profile::Cycloid, Profile::Sinusoid]
            .into_iter()
            .enumerate()
        {
            for i in 0..12 {
                let x = i as f64 / 11.0;
                points.push(vec![Value::Profile(prof), Value::Num(x)]);
                let mut v = [1.0; N_INDICES];
                v[0] = 300.0 + 100.0 * x + 20.0 * k as f64;
                v[4] = 0.02 * (1.0 - x) + 0.001 * ((i * 5 % 7) as f64);
                results.push(InstanceResult::ok(Indices::from_array(v), 0.1));
            }
        }
        results.push(InstanceResult::diverged(0.5, 0.0));
        points.push(vec![Value::Profile(Profile::Cycloid), Value::Num(0.5)]);
        assert_eq!(categorical_columns(&keys, &points), vec![0]);
        let front = crate::sweep::tune::pareto_front(&results, 0, 4);
        let sc = scatter(&keys, &points, &results, &front, 0, 4, None);
        assert_eq!(sc.categories.len(), 2);
        let n: usize = sc
            .categories
            .iter()
            .map(|c| c.rest.len() + c.front.len())
            .sum();
        assert_eq!(n, 24);
        assert_eq!(
            sc.categories.iter().map(|c| c.front.len()).sum::<usize>(),
            front.len()
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pareto.png");
        plot::scatter(&p, &sc).unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        let text = crate::report::plot::tests::svg_text(&p.with_extension("svg"));
        assert!(text.contains("gait.profile = cycloid"), "{text}");
        assert!(text.contains("gait.profile = sinusoid"), "{text}");
        assert!(text.contains("1 diverged instances not shown"), "{text}");
    }

    #[test]
    fn numeric_or_single_valued_axes_are_not_categories() {
        let keys = vec!["gait.profile".to_string(), "control.kf_low".to_string()];
        let points: Vec<Vec<Value>> = (0..4)
            .map(|i| vec![Value::Profile(Profile::Cycloid), Value::Num(i as f64)])
            .collect();
        assert!(categorical_columns(&keys, &points).is_empty());
    }
}
