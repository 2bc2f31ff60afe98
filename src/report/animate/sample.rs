//! The robot sampled at the playback instants, and the caption of a
//! frame (a pure function of the frame's pose and status).

use crate::backend::batch::Status;
use crate::backend::reference::ReferenceSim;
use crate::model::params::Params;

use super::geometry::{robot_geometry, Pose};

/// The names of the legs (docs/MODEL.md §2).
pub(crate) const LEG_NAMES: [&str; 6] = [
    "left front",
    "left middle",
    "left rear",
    "right front",
    "right middle",
    "right rear",
];

/// Why and when an instance stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub status: Status,
    pub at: f64,
}

impl Stop {
    /// "FALLEN at t = 1.234 s".
    pub fn text(&self) -> String {
        format!(
            "{} at t = {:.3} s",
            self.status.to_string().to_uppercase(),
            self.at
        )
    }
}

/// The poses of one robot at the requested times.
#[derive(Clone, Debug)]
pub struct Sampled {
    /// One pose per time reached (all of them unless it stopped).
    pub(crate) poses: Vec<Pose>,
    /// The last finite state, when it stopped.
    pub last: Option<Pose>,
    pub stop: Option<Stop>,
}

impl Sampled {
    /// The pose of frame j, and whether it is held after a stop.
    pub fn frame(&self, j: usize) -> (&Pose, Option<Stop>) {
        match self.poses.get(j) {
            Some(p) => (p, None),
            None => (
                self.last
                    .as_ref()
                    .or(self.poses.last())
                    .expect("a stopped run has a last pose"),
                self.stop,
            ),
        }
    }
}

/// Runs the reference and keeps the pose of the first step at or after
/// each of `times` (ascending), stopping as `reference::simulate_observed`
/// does (docs/MODEL.md §10).
pub fn sample(p: &Params, dt: f64, times: &[f64]) -> Sampled {
    let mut s = ReferenceSim::new(p, dt);
    let mut poses = Vec::with_capacity(times.len());
    while poses.len() < times.len() {
        let rec = s.step();
        while poses.len() < times.len() && rec.t >= times[poses.len()] - 0.5 * dt {
            poses.push(robot_geometry(p, &rec));
        }
        let at = (rec.k + 1) as f64 * dt;
        let status = if !s.is_sane() {
            Some(Status::Diverged)
        } else if s.clearance() < 0.0 {
            Some(Status::Fallen)
        } else {
            None
        };
        if let Some(status) = status {
            return Sampled {
                poses,
                last: Some(robot_geometry(p, &rec)),
                stop: Some(Stop { status, at }),
            };
        }
    }
    Sampled {
        poses,
        last: None,
        stop: None,
    }
}

/// What a frame's caption says.
pub(crate) struct CaptionInput<'a> {
    pub params: &'a Params,
    pub(crate) pose: &'a Pose,
    /// The swept or `--set` values of this robot.
    pub label: &'a str,
    /// The leg whose torques are shown.
    pub leg: usize,
    /// Set on the frames held after a stop.
    pub stop: Option<Stop>,
}

/// The caption lines of a frame: time and gait phase, the robot's values,
/// the chosen leg's torques, and the status of a stopped instance.
pub(crate) fn caption_lines(c: &CaptionInput) -> Vec<String> {
    let t = c.pose.t;
    let cycle = t / c.params.cycle_time();
    let swing = c.pose.swinging();
    let swing = if swing.is_empty() {
        "none".to_string()
    } else {
        swing
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let l = &c.pose.legs[c.leg];
    let mut v = vec![
        format!(
            "t = {t:.3} s   cycle {:.0}, phase {:.2}   legs in transfer: {swing}",
            cycle.floor(),
            cycle - cycle.floor()
        ),
        c.label.to_string(),
        format!(
            "leg {} ({}): τ_m1 = {:+.1} N·m (hip), τ_m2 = {:+.1} N·m (knee)",
            c.leg, LEG_NAMES[c.leg], l.torque.x, l.torque.y
        ),
    ];
    if let Some(s) = c.stop {
        v.push(s.text());
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fallen_robot_ends_on_a_caption_with_its_status() {
        // Kf_low = 0 collapses the robot (tests/cli_simulate.rs)
        let p = Params {
            kf_low: 0.0,
            ..Params::default()
        };
        let times: Vec<f64> = (0..=40).map(|j| j as f64 * 0.05).collect();
        let r = sample(&p, 1e-4, &times);
        let stop = r.stop.expect("Kf_low = 0 falls");
        assert_eq!(stop.status, Status::Fallen);
        assert!(r.poses.len() < times.len());
        let (pose, held) = r.frame(times.len() - 1);
        let lines = caption_lines(&CaptionInput {
            params: &p,
            pose,
            label: "control.kf_low = 0",
            leg: 0,
            stop: held,
        });
        let last = lines.last().unwrap();
        assert!(last.starts_with("FALLEN at t = "), "{lines:?}");
        assert!(last.contains(&format!("{:.3}", stop.at)));
        // a frame before the fall carries no status
        let (pose, held) = r.frame(0);
        assert!(held.is_none());
        let lines = caption_lines(&CaptionInput {
            params: &p,
            pose,
            label: "x",
            leg: 3,
            stop: held,
        });
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("t = 0.000 s"), "{lines:?}");
        assert!(lines[2].starts_with("leg 3 (right front)"), "{lines:?}");
    }

    #[test]
    fn an_upright_robot_is_sampled_at_every_time() {
        let p = Params::default();
        let times = [0.0, 0.1, 0.25, 0.5];
        let r = sample(&p, 1e-4, &times);
        assert!(r.stop.is_none());
        assert_eq!(r.poses.len(), 4);
        for (pose, t) in r.poses.iter().zip(times) {
            assert!((pose.t - t).abs() < 0.51e-4, "{} vs {t}", pose.t);
        }
    }
}
