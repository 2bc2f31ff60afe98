//! Axis labels of the indices and config keys.

/// The unit of an index, for axis labels.
pub fn index_unit(name: &str) -> &'static str {
    match name {
        "E_av" => "J/m",
        "T_L" => "N·m·s^½/m",
        "F_L" => "N·s^½/m",
        "tau_p" => "N·m",
        _ => "m",
    }
}

/// A label for an index: its symbol and unit, e.g. `ε_xH (m)`.
pub fn index_label(name: &str) -> String {
    let sym = match name {
        "E_av" => "E_av",
        "T_L" => "T_L",
        "F_L" => "F_L",
        "tau_p" => "τ_p",
        "eps_xH" => "ε_xH",
        "eps_yH" => "ε_yH",
        "eps_xF" => "ε_xF",
        "eps_yF" => "ε_yF",
        other => other,
    };
    format!("{sym} ({})", index_unit(name))
}

/// A label for a config key, with the paper's symbol where it has one.
pub fn key_label(key: &str) -> String {
    let (sym, unit) = match key {
        "control.kf_low" => ("Kf_low", ""),
        "control.kf_high" => ("Kf_high", ""),
        "control.foot_threshold" => ("y_F0", "m"),
        "control.kp" => ("Kp", "N·m/rad"),
        "control.kd" => ("Kd", "N·m·s/rad"),
        "control.tau_max" => ("τ_max", "N·m"),
        "gait.velocity" => ("V_F", "m/s"),
        "gait.step_length" => ("L_S", "m"),
        "gait.duty_factor" => ("β", ""),
        "gait.body_height" => ("H_B", "m"),
        "gait.foot_clearance" => ("F_C", "m"),
        "gait.foot_offset" => ("O", "m"),
        "robot.l1" => ("L1", "m"),
        "robot.l2" => ("L2", "m"),
        "robot.m1" => ("M1", "kg"),
        "robot.m2" => ("M2", "kg"),
        "robot.body_mass" => ("M_b", "kg"),
        "robot.stroke_pitch" => ("S_P", "m"),
        k if k.ends_with(".kx") || k.ends_with(".ky") => ("", "N/m"),
        k if k.ends_with(".bx") || k.ends_with(".by") => ("", "N·s/m"),
        _ => ("", ""),
    };
    match (sym.is_empty(), unit.is_empty()) {
        (true, true) => key.to_string(),
        (true, false) => format!("{key} ({unit})"),
        (false, true) => format!("{sym} ({key})"),
        (false, false) => format!("{sym} ({key}, {unit})"),
    }
}
