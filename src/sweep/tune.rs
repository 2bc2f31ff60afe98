//! Ranking logic: the Pareto front of two indices and the objective of
//! `hexsweep tune`.

use crate::backend::batch::InstanceResult;
use crate::model::params::Value;

use super::job::Job;

/// The non-dominated ok instances for two minimised indices, sorted by the
/// first. Returns instance positions.
pub(crate) fn pareto_front(results: &[InstanceResult], a: usize, b: usize) -> Vec<usize> {
    let mut pts: Vec<(usize, f64, f64)> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.indices.map(|ix| {
                let v = ix.to_array();
                (i, v[a], v[b])
            })
        })
        // an infinite value is still ordered (a non-empty set always has
        // a non-dominated row); only NaN has no place
        .filter(|(_, x, y)| !x.is_nan() && !y.is_nan())
        .collect();
    pts.sort_by(|p, q| p.1.total_cmp(&q.1).then(p.2.total_cmp(&q.2)));
    let mut front = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    for (i, x, y) in pts {
        let keep = match best {
            None => true,
            Some((bx, by)) => y < by || (y == by && x == bx),
        };
        if keep {
            front.push(i);
            best = Some((x, y));
        }
    }
    front
}

#[cfg(test)]
mod front_tests {
    use super::*;
    use crate::model::indices::{Indices, N_INDICES};

    #[test]
    fn a_front_over_infinite_values_is_not_empty() {
        let row = |a: f64, b: f64| {
            let mut v = [1.0; N_INDICES];
            v[0] = a;
            v[3] = b;
            InstanceResult::ok(Indices::from_array(v), 0.1)
        };
        let all_inf = [row(f64::INFINITY, 2.0), row(f64::INFINITY, 1.0)];
        assert_eq!(pareto_front(&all_inf, 0, 3), vec![1]);
        let both = [
            row(f64::INFINITY, f64::INFINITY),
            row(f64::INFINITY, f64::INFINITY),
        ];
        assert_eq!(pareto_front(&both, 0, 3), vec![0, 1]);
        let mixed = [
            row(1.0, f64::INFINITY),
            row(f64::INFINITY, 1.0),
            row(2.0, 2.0),
        ];
        assert_eq!(pareto_front(&mixed, 0, 3), vec![0, 2, 1]);
    }
}

/// The tuning objective of `hexsweep tune`: J = eps_xH² + eps_yH², the
/// square of the summed RMS hip errors in x and in y (the paper's "mean
/// square error of the hip trajectory"). `None` for a diverged instance.
pub(crate) fn tune_objective(r: &InstanceResult) -> Option<f64> {
    r.indices
        .map(|ix| ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh)
        .filter(|j| j.is_finite())
}

/// The axes (of three or more values) on whose first or last value the
/// point `id` lies: `(key, "first" | "last")`.
pub fn edge_axes(job: &Job, id: usize) -> Vec<(String, String)> {
    job.axes
        .iter()
        .enumerate()
        .filter(|(_, a)| a.numeric && a.values.len() >= 3)
        .filter_map(|(k, a)| {
            let v = &job.expanded.points.value(id, k);
            if Some(v) == a.values.first() {
                Some((a.key.clone(), "first".to_string()))
            } else if Some(v) == a.values.last() {
                Some((a.key.clone(), "last".to_string()))
            } else {
                None
            }
        })
        .collect()
}

/// A `[sweep]` grid around the point `id`: each numeric axis narrowed to
/// the values next to the point's (as many values as before, at least 3,
/// on the same scale), every other axis fixed at the point's value.
pub fn refined_grid(job: &Job, id: usize) -> toml::Table {
    let mut axes = toml::Table::new();
    for (k, a) in job.axes.iter().enumerate() {
        let v = &job.expanded.points.value(id, k);
        let entry = match (v, a.numeric) {
            (Value::Num(x), true) if a.values.len() >= 2 => {
                let nums: Vec<f64> = a.values.iter().map(Value::as_f64).collect();
                let lo = nums.iter().copied().filter(|y| y < x).fold(*x, |m, y| {
                    if m == *x {
                        y
                    } else {
                        m.max(y)
                    }
                });
                let hi = nums.iter().copied().filter(|y| y > x).fold(*x, |m, y| {
                    if m == *x {
                        y
                    } else {
                        m.min(y)
                    }
                });
                let mut t = toml::Table::new();
                t.insert("start".into(), toml::Value::Float(lo));
                t.insert("stop".into(), toml::Value::Float(hi));
                t.insert(
                    "steps".into(),
                    toml::Value::Integer(a.values.len().max(3) as i64),
                );
                if a.log {
                    t.insert("scale".into(), toml::Value::String("log".into()));
                }
                toml::Value::Table(t)
            }
            (Value::Num(x), _) => toml::Value::Array(vec![toml::Value::Float(*x)]),
            (Value::Profile(p), _) => {
                toml::Value::Array(vec![toml::Value::String(p.as_str().into())])
            }
        };
        axes.insert(a.key.clone(), entry);
    }
    let mut t = toml::Table::new();
    t.insert("axes".into(), toml::Value::Table(axes));
    t
}

/// One row of `hexsweep tune`'s ranking.
#[derive(Clone, Debug)]
pub struct Ranked {
    /// The instance's sweep id.
    pub id: usize,
    /// Its objective J = eps_xH² + eps_yH², m² (lower is better).
    pub objective: f64,
}

/// Ranks ok instances by the tuning objective (`crate::sweep::tune::tune_objective`),
/// best first; diverged instances are excluded.
pub fn rank(results: &[InstanceResult]) -> Vec<Ranked> {
    let mut v: Vec<Ranked> = results
        .iter()
        .enumerate()
        .filter_map(|(id, r)| {
            crate::sweep::tune::tune_objective(r).map(|objective| Ranked { id, objective })
        })
        .collect();
    v.sort_by(|a, b| a.objective.total_cmp(&b.objective).then(a.id.cmp(&b.id)));
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::indices::{Indices, N_INDICES};

    #[test]
    fn pareto_front_keeps_non_dominated_ok_instances() {
        let r = |a: f64, b: f64| {
            let mut v = [1.0; N_INDICES];
            v[0] = a;
            v[4] = b;
            InstanceResult::ok(Indices::from_array(v), 0.3)
        };
        let results = vec![
            r(1.0, 5.0),
            r(2.0, 2.0),
            r(3.0, 3.0), // dominated by (2, 2)
            InstanceResult::diverged(0.1, 0.2),
            r(4.0, 1.0),
            r(2.0, 2.0), // equal to a front point: kept
        ];
        assert_eq!(pareto_front(&results, 4, 0), vec![4, 1, 5, 0]);
        assert_eq!(pareto_front(&results, 0, 4), vec![0, 1, 5, 4]);
    }
    #[test]
    fn ranking_excludes_diverged_and_sorts() {
        let r = |e: f64| {
            let mut v = [1.0; N_INDICES];
            v[4] = e;
            v[5] = 0.0;
            InstanceResult::ok(crate::model::indices::Indices::from_array(v), 0.3)
        };
        let res = vec![r(3.0), InstanceResult::diverged(0.1, 0.2), r(1.0), r(2.0)];
        let ids: Vec<usize> = rank(&res).iter().map(|x| x.id).collect();
        assert_eq!(ids, vec![2, 3, 0]);
        assert_eq!(rank(&res)[0].objective, 1.0);
    }
}
