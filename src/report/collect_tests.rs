//! Tests of `report::collect`.
use super::*;
use crate::model::indices::{Indices, N_INDICES};
use crate::report::pareto::PARETO_BLOCK;
use crate::sweep::tune::pareto_front;

#[test]
fn the_front_kept_a_block_at_a_time_is_the_front_of_all() {
    let mut rng = crate::sweep::points::SplitMix64::new(9);
    let results: Vec<InstanceResult> = (0..3 * PARETO_BLOCK + 17)
        .map(|i| {
            if i % 97 == 0 {
                return InstanceResult::diverged(0.1, 0.0);
            }
            let mut v = [0.0; N_INDICES];
            // a trade-off with coarse values: a long front, with ties
            // and duplicates on it
            let u = rng.next_f64();
            v[0] = (u * 200.0).floor();
            v[4] = ((1.0 - u) * 200.0 + rng.next_f64() * 20.0).floor();
            InstanceResult::ok(Indices::from_array(v), 0.1)
        })
        .collect();
    let want: Vec<usize> = pareto_front(&results, 0, 4);
    let mut s = ParetoStream::new(0, 4);
    for (i, r) in results.iter().enumerate() {
        s.push(i, *r);
    }
    let got: Vec<usize> = s.finish().into_iter().map(|(i, _)| i).collect();
    assert!(want.len() > 100, "{}", want.len());
    assert_eq!(got, want);
}

#[test]
fn strides_keep_at_most_the_cap() {
    assert_eq!(stride_for(10, 100), 1);
    assert_eq!(stride_for(100, 100), 1);
    assert_eq!(stride_for(101, 100), 2);
    assert_eq!(stride_for(50_000_000, PLOT_ROWS), 200);
    assert_eq!(ordinal(2), "2nd");
    assert_eq!(ordinal(11), "11th");
    assert_eq!(ordinal(23), "23rd");
}
