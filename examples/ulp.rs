// Sensitivity of the f64 reference to a one-ulp change of the initial state.
use hexsweep::batch::{IndexSums, Windows};
use hexsweep::config::{Params, Profile, SimSettings};
use hexsweep::reference::{accumulate, ReferenceSim};
use rand::{Rng, SeedableRng};
fn parity_set(n: usize, seed: u64) -> Vec<Params> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| Params {
            kp: rng.random_range(1000.0..4000.0),
            kd: rng.random_range(20.0..100.0),
            kf_low: rng.random_range(0.2..0.95),
            kf_high: rng.random_range(0.5..1.0),
            foot_threshold: rng.random_range(0.0..0.03),
            profile: if i % 2 == 0 {
                Profile::Cycloid
            } else {
                Profile::Sinusoid
            },
            foot_clearance: rng.random_range(0.05..0.15),
            duty_factor: rng.random_range(0.5..0.62),
            velocity: rng.random_range(0.8..1.2),
            ..Params::default()
        })
        .collect()
}
fn run(p: &Params, sim: &SimSettings, bump: bool) -> [f64; 8] {
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    if bump {
        s.legs[0].q[1] = f64::from_bits(s.legs[0].q[1].to_bits() + 1);
    }
    let mut sums = IndexSums::default();
    for k in 0..w.total() {
        let rec = s.step();
        if w.in_eval(k) {
            accumulate(&mut sums, &rec, sim.dt);
        }
    }
    sums.finish(p, sim, w.eval).to_array()
}
fn main() {
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 1.0,
    };
    let ps = parity_set(64, 20261213);
    for i in [2usize, 18, 23, 46, 57, 31] {
        let a = run(&ps[i], &sim, false);
        let b = run(&ps[i], &sim, true);
        let e: Vec<String> = a
            .iter()
            .zip(b)
            .map(|(x, y)| format!("{:.0e}", (x - y).abs() / x.abs()))
            .collect();
        println!(
            "{i:2} one-ulp y_H bump: {} scan {:?}",
            e.join(" "),
            scan(&ps[i], &sim)
        );
    }
}
#[allow(dead_code)]
pub fn scan(p: &Params, sim: &SimSettings) -> (f64, f64, u64) {
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    let (mut m0, mut m1, mut kk) = (f64::INFINITY, f64::INFINITY, 0);
    for k in 0..w.total() {
        let rec = s.step();
        for l in rec.legs.iter() {
            if l.foot.y.abs() < m0 {
                m0 = l.foot.y.abs();
                kk = k;
            }
            m1 = m1.min((l.foot.y - p.foot_threshold).abs());
        }
    }
    (m0, m1, kk)
}
