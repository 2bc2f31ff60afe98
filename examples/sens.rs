use hexsweep::config::{Params, SimSettings};
fn main() {
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 0.5,
        eval_cycles: 1.0,
    };
    let base = hexsweep::reference::simulate(&Params::default(), &sim)
        .indices
        .unwrap();
    for (name, f) in [("kp", 0usize), ("body_height", 1), ("g_ky", 2), ("l1", 3)] {
        let mut p = Params::default();
        let e = 1e-7;
        match f {
            0 => p.kp *= 1.0 + e,
            1 => p.body_height *= 1.0 + e,
            2 => p.ground_ky *= 1.0 + e,
            _ => p.l1 *= 1.0 + e,
        }
        let r = hexsweep::reference::simulate(&p, &sim).indices.unwrap();
        let rel: Vec<String> = r
            .to_array()
            .iter()
            .zip(base.to_array())
            .map(|(a, b)| format!("{:.1e}", (a - b).abs() / b))
            .collect();
        println!("{name}: {}", rel.join(" "));
    }
}
