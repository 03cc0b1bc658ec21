//! The others as the velocity models see them: discs with a position and a velocity estimated
//! from their last action.

use sds_planning::P2;
use sds_sdk::{GridMove, Motion, Observation, Pose};

/// Another agent as a disc moving at constant velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its id.
    pub id: u32,
    /// Centre in pixels.
    pub pos: P2,
    /// Estimated velocity in px/tick.
    pub vel: P2,
    /// Radius in pixels.
    pub radius: f64,
    /// A replayed ghost, which never reacts.
    pub ghost: bool,
}

/// Unit vector of a heading in degrees.
pub fn heading_vector(theta: f64) -> P2 {
    let r = theta.to_radians();
    P2::new(libm::cos(r), libm::sin(r))
}

/// The velocity a pose keeps if it repeats `motion`: eq. 6 moves along the heading the agent now
/// has, so the turn already applied is part of the estimate.
pub fn velocity(pose: &Pose, motion: Option<&Motion>) -> P2 {
    match motion {
        Some(Motion::Unicycle(u)) if u.v_p.is_finite() => heading_vector(pose.theta) * u.v_p,
        Some(Motion::Grid(m)) => match m {
            GridMove::Up => P2::new(0.0, 1.0),
            GridMove::Down => P2::new(0.0, -1.0),
            GridMove::Left => P2::new(-1.0, 0.0),
            GridMove::Right => P2::new(1.0, 0.0),
        },
        _ => P2::default(),
    }
}

/// The walker's own velocity now.
pub fn own_velocity(obs: &Observation) -> P2 {
    velocity(&obs.pose, obs.last_action.as_ref())
}

/// Everyone in the observation (nearest first, as the host sends them) with finite poses.
pub fn neighbours(obs: &Observation) -> Vec<Neighbour> {
    obs.others
        .iter()
        .filter(|o| o.pose.x.is_finite() && o.pose.y.is_finite() && o.pose.theta.is_finite())
        .map(|o| Neighbour {
            id: o.id,
            pos: P2::new(o.pose.x, o.pose.y),
            vel: velocity(&o.pose, o.last_action.as_ref()),
            radius: o.radius,
            ghost: o.ghost,
        })
        .collect()
}
