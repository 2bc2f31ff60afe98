//! Conditioning of the parity set: how far the f64 reference moves when every
//! contact anchor gets a random ±AMP m error (mode 0), or every hip x
//! velocity a ±AMP m/s kick each step (mode 1).
//! `cargo run --release --example anchor_sensitivity -- 0 3e-8`
use hexsweep::backend::reference::{accumulate, ReferenceSim};
use hexsweep::catalogue::parity_set;
use hexsweep::model::indices::{IndexSums, N_INDICES};
use hexsweep::model::params::Windows;
use hexsweep::model::params::{Params, SimSettings};
use rand::{Rng, SeedableRng};
fn run(p: &Params, sim: &SimSettings, amp: f64, which: u32) -> [f64; N_INDICES] {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    let mut prev = [false; 6];
    let mut sums = IndexSums::default();
    for k in 0..w.total() {
        let rec = s.step();
        for (i, was) in prev.iter_mut().enumerate() {
            if which == 0 && rec.legs[i].in_contact && !*was {
                s.legs[i].contact.anchor_x += amp * if rng.random::<bool>() { 1.0 } else { -1.0 };
            }
            if which == 1 {
                s.legs[i].qd[0] += amp * if rng.random::<bool>() { 1.0 } else { -1.0 };
            }
            *was = rec.legs[i].in_contact;
        }
        if w.in_eval(k) {
            accumulate(&mut sums, &rec, sim.dt);
        }
    }
    sums.finish(p, sim, w.eval).to_array()
}
fn main() {
    use rayon::prelude::*;
    let which: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let amp: f64 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3e-8);
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 1.0,
    };
    let ps = parity_set(64, 20261213);
    let rows: Vec<[f64; N_INDICES]> = ps
        .par_iter()
        .map(|p| {
            let a = run(p, &sim, 0.0, which);
            let b = run(p, &sim, amp, which);
            let mut e = [0.0; N_INDICES];
            for k in 0..N_INDICES {
                e[k] = (a[k] - b[k]).abs() / a[k].abs();
            }
            e
        })
        .collect();
    let mut worst = [0.0f64; N_INDICES];
    for e in &rows {
        for k in 0..N_INDICES {
            worst[k] = worst[k].max(e[k]);
        }
    }
    println!(
        "which {which} amp {amp:e}: worst {:?}",
        worst.map(|x| format!("{x:.1e}"))
    );
    println!("instance 2: {:?}", rows[2].map(|x| format!("{x:.0e}")));
    println!(
        "instance 2 first differing decision: {:?}",
        first_difference(&ps[2], &sim, amp)
    );
}

/// Steps of instance `i` where the contact flag or the gain decision differ
/// between the unperturbed reference and one with ±amp anchor errors.
#[allow(dead_code)]
pub fn first_difference(
    p: &Params,
    sim: &SimSettings,
    amp: f64,
) -> Option<(u64, usize, f64, f64, bool, bool)> {
    let run = |amp: f64| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let w = Windows::new(p, sim);
        let mut s = ReferenceSim::new(p, sim.dt);
        let mut prev = [false; 6];
        let mut out = Vec::new();
        for _ in 0..w.total() {
            let rec = s.step();
            for (i, was) in prev.iter_mut().enumerate() {
                if rec.legs[i].in_contact && !*was {
                    s.legs[i].contact.anchor_x +=
                        amp * if rng.random::<bool>() { 1.0 } else { -1.0 };
                }
                *was = rec.legs[i].in_contact;
            }
            out.push(rec.legs.map(|l| (l.foot.y, l.in_contact)));
        }
        out
    };
    let a = run(0.0);
    let b = run(amp);
    for (k, (ra, rb)) in a.iter().zip(&b).enumerate() {
        for i in 0..6 {
            let ga = ra[i].0 <= p.foot_threshold;
            let gb = rb[i].0 <= p.foot_threshold;
            if ra[i].1 != rb[i].1 || ga != gb {
                return Some((k as u64, i, ra[i].0, rb[i].0, ra[i].1, ga));
            }
        }
    }
    None
}
