//! Ranking logic: the Pareto front of two indices and the objective of
//! `hexsweep tune`.

use crate::backend::batch::InstanceResult;
use crate::error::ConfigError;
use crate::model::indices::INDEX_NAMES;

/// The index (of `INDEX_NAMES`) called `name`, or a ConfigError.
pub fn index_position(name: &str, what: &str) -> Result<usize, ConfigError> {
    INDEX_NAMES.iter().position(|n| *n == name).ok_or_else(|| {
        ConfigError::key(
            what,
            name,
            name,
            format!("unknown index (expected one of {})", INDEX_NAMES.join(", ")),
        )
    })
}

/// The non-dominated ok instances for two minimised indices, sorted by the
/// first. Returns instance positions.
pub fn pareto_front(results: &[InstanceResult], a: usize, b: usize) -> Vec<usize> {
    let mut pts: Vec<(usize, f64, f64)> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.indices.map(|ix| {
                let v = ix.to_array();
                (i, v[a], v[b])
            })
        })
        .filter(|(_, x, y)| x.is_finite() && y.is_finite())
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

/// The tuning objective of `hexsweep tune`: J = eps_xH² + eps_yH², the
/// square of the summed RMS hip errors in x and in y (the paper's "mean
/// square error of the hip trajectory"). `None` for a diverged instance.
pub fn tune_objective(r: &InstanceResult) -> Option<f64> {
    r.indices
        .map(|ix| ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh)
        .filter(|j| j.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::indices::Indices;

    #[test]
    fn pareto_front_keeps_non_dominated_ok_instances() {
        let r = |a: f64, b: f64| {
            let mut v = [1.0; 8];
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
}
