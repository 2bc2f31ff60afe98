//! External forces on a leg: body compliance between hip segments (F_RH) and
//! foot–ground contact (F_RF) (docs/MODEL.md §5–6).

use nalgebra::Vector2;

use super::N_LEGS;
use crate::model::params::Params;

/// The seven spring–dashpots of the body: along each side and across.
pub(crate) const BODY_EDGES: [(usize, usize); 7] =
    [(0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)];

/// F_RH for every hip. For edge (i, j): e = p_Hi − p_Hj − [X_i − X_j, 0],
/// f = [−K_bx·e_x − B_bx·ė_x, −K_by·e_y − B_by·ė_y] on i and −f on j.
pub(crate) fn body_forces(
    p: &Params,
    hip_pos: &[Vector2<f64>; N_LEGS],
    hip_vel: &[Vector2<f64>; N_LEGS],
) -> [Vector2<f64>; N_LEGS] {
    let mut f = [Vector2::zeros(); N_LEGS];
    for &(i, j) in BODY_EDGES.iter() {
        let nominal = super::gait::hip_offset(p, i) - super::gait::hip_offset(p, j);
        let e = hip_pos[i] - hip_pos[j] - Vector2::new(nominal, 0.0);
        let ed = hip_vel[i] - hip_vel[j];
        let fij = Vector2::new(
            -p.body_kx * e.x - p.body_bx * ed.x,
            -p.body_ky * e.y - p.body_by * ed.y,
        );
        f[i] += fij;
        f[j] -= fij;
    }
    f
}

/// Spring energy stored in the body (for the energy tests).
pub fn body_spring_energy(p: &Params, hip_pos: &[Vector2<f64>; N_LEGS]) -> f64 {
    BODY_EDGES
        .iter()
        .map(|&(i, j)| {
            let nominal = super::gait::hip_offset(p, i) - super::gait::hip_offset(p, j);
            let e = hip_pos[i] - hip_pos[j] - Vector2::new(nominal, 0.0);
            0.5 * (p.body_kx * e.x * e.x + p.body_ky * e.y * e.y)
        })
        .sum()
}

/// Contact state of one foot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// Whether the foot is in contact, y_F < 0 (strictly), as of the last update.
    pub in_contact: bool,
    /// x_A, the foot's x when the contact began.
    pub anchor_x: f64,
}

/// Updates the contact of a foot at position `pf` (in contact when y_F < 0;
/// a new contact sets the anchor) and returns the ground force F_RF:
/// F_x = −K_gx·(x_F − x_A) − B_gx·ẋ_F, F_y = max(0, −K_gy·y_F − B_gy·ẏ_F).
pub(crate) fn ground_force(
    p: &Params,
    contact: &mut Contact,
    pf: Vector2<f64>,
    vf: Vector2<f64>,
) -> Vector2<f64> {
    let now = pf.y < 0.0;
    if now && !contact.in_contact {
        contact.anchor_x = pf.x;
    }
    contact.in_contact = now;
    if !now {
        return Vector2::zeros();
    }
    Vector2::new(
        -p.ground_kx * (pf.x - contact.anchor_x) - p.ground_bx * vf.x,
        (-p.ground_ky * pf.y - p.ground_by * vf.y).max(0.0),
    )
}
