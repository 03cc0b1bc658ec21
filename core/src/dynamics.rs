//! Agent kinematics: the paper's unicycle model (eq. 6) and the DQN's grid moves (eq. 20-21).

use serde::{Deserialize, Serialize};

/// Simulation time step in seconds (the paper's dt).
pub const DT: f64 = 1.0 / 60.0;

/// Bound on both unicycle action components (eq. 5 and 14).
pub const ACTION_LIMIT: f64 = 2.0;

/// A plain 2D vector in world pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    /// Horizontal coordinate, growing to the east.
    pub x: f64,
    /// Vertical coordinate, growing to the north (y points up, as in the paper's PyArcade world).
    pub y: f64,
}

impl Vec2 {
    /// Builds a vector from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean length.
    pub fn length(self) -> f64 {
        libm::hypot(self.x, self.y)
    }

    /// Euclidean distance to `other`.
    pub fn distance(self, other: Vec2) -> f64 {
        (self - other).length()
    }

    /// Squared distance to `other`; cheaper when only comparisons are needed.
    pub fn distance_squared(self, other: Vec2) -> f64 {
        let d = self - other;
        d.x * d.x + d.y * d.y
    }

    /// Dot product.
    pub fn dot(self, other: Vec2) -> f64 {
        self.x * other.x + self.y * other.y
    }

    /// True when both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

/// An agent's state (eq. 1): position in pixels and heading in degrees in [-180, 180).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// x coordinate in pixels.
    pub x: f64,
    /// y coordinate in pixels.
    pub y: f64,
    /// Heading in degrees, counter-clockwise from the +x axis, in [-180, 180).
    pub theta: f64,
}

impl Pose {
    /// Builds a pose, wrapping the heading into [-180, 180).
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta: wrap_degrees(theta) }
    }

    /// The position part of the pose.
    pub fn position(self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// One of the four moves of the grid kinematics (eq. 20).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GridMove {
    /// +y.
    Up,
    /// -y.
    Down,
    /// -x.
    Left,
    /// +x.
    Right,
}

impl GridMove {
    /// All moves, in the order the DQN's output layer uses.
    pub const ALL: [GridMove; 4] = [GridMove::Up, GridMove::Down, GridMove::Left, GridMove::Right];

    /// Unit displacement of the move.
    pub fn delta(self) -> Vec2 {
        match self {
            GridMove::Up => Vec2::new(0.0, 1.0),
            GridMove::Down => Vec2::new(0.0, -1.0),
            GridMove::Left => Vec2::new(-1.0, 0.0),
            GridMove::Right => Vec2::new(1.0, 0.0),
        }
    }

    /// Heading the agent faces after the move, in degrees.
    pub fn heading(self) -> f64 {
        match self {
            GridMove::Up => 90.0,
            GridMove::Down => -90.0,
            GridMove::Left => -180.0,
            GridMove::Right => 0.0,
        }
    }
}

/// What an agent does during one tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Action {
    /// Unicycle command: linear speed `v_p` in px/tick and turn rate `v_r` in degrees/tick.
    Unicycle {
        /// Linear speed in px per tick, in [-2, 2].
        v_p: f64,
        /// Turn rate in degrees per tick, in [-2, 2].
        v_r: f64,
    },
    /// A grid move of `step` pixels (the agent's kinematics fixes the step).
    Grid(GridMove),
}

impl Action {
    /// Standing still, for unicycle agents.
    pub const STOP: Action = Action::Unicycle { v_p: 0.0, v_r: 0.0 };

    /// The action as the (v_p, v_r) pair the predictor features use (eq. 9).
    ///
    /// A grid move is reported as its speed along the heading it leaves the agent in, with no turn.
    pub fn as_unicycle(self, kinematics: Kinematics) -> (f64, f64) {
        match (self, kinematics) {
            (Action::Unicycle { v_p, v_r }, _) => (v_p, v_r),
            (Action::Grid(_), Kinematics::Grid { step }) => (step, 0.0),
            (Action::Grid(_), Kinematics::Unicycle) => (1.0, 0.0),
        }
    }
}

/// How an agent moves.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "type")]
pub enum Kinematics {
    /// The paper's unicycle (eq. 6).
    #[default]
    Unicycle,
    /// Axis-aligned moves of `step` pixels per tick (eq. 20-21; the paper's step is 1).
    Grid {
        /// Pixels per move.
        step: f64,
    },
}

/// Why an action was refused before it reached the dynamics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// A component is NaN or infinite.
    #[error("action is not finite (v_p = {v_p}, v_r = {v_r})")]
    NotFinite {
        /// Offending linear speed.
        v_p: f64,
        /// Offending turn rate.
        v_r: f64,
    },
    /// A component lies outside [-2, 2] by more than rounding.
    #[error("action out of range [-2, 2] (v_p = {v_p}, v_r = {v_r})")]
    OutOfRange {
        /// Offending linear speed.
        v_p: f64,
        /// Offending turn rate.
        v_r: f64,
    },
    /// A grid move for a unicycle agent, or the reverse.
    #[error("{given} action given to an agent with {expected} kinematics")]
    WrongKinematics {
        /// The kind of action received.
        given: &'static str,
        /// The agent's kinematics.
        expected: &'static str,
    },
}

/// Slack allowed beyond the action bound before an action counts as out of range.
///
/// Solvers return values like 2.0000000001; those are clamped, not punished.
pub const ACTION_TOLERANCE: f64 = 1e-6;

/// Checks an action against the agent's kinematics and the bounds of eq. 14, returning it clamped.
pub fn validate_action(action: Action, kinematics: Kinematics) -> Result<Action, ActionError> {
    match (action, kinematics) {
        (Action::Unicycle { v_p, v_r }, Kinematics::Unicycle) => {
            if !v_p.is_finite() || !v_r.is_finite() {
                return Err(ActionError::NotFinite { v_p, v_r });
            }
            let limit = ACTION_LIMIT + ACTION_TOLERANCE;
            if v_p.abs() > limit || v_r.abs() > limit {
                return Err(ActionError::OutOfRange { v_p, v_r });
            }
            Ok(Action::Unicycle {
                v_p: v_p.clamp(-ACTION_LIMIT, ACTION_LIMIT),
                v_r: v_r.clamp(-ACTION_LIMIT, ACTION_LIMIT),
            })
        }
        (Action::Grid(m), Kinematics::Grid { .. }) => Ok(Action::Grid(m)),
        (Action::Grid(_), Kinematics::Unicycle) => {
            Err(ActionError::WrongKinematics { given: "grid", expected: "unicycle" })
        }
        (Action::Unicycle { .. }, Kinematics::Grid { .. }) => {
            Err(ActionError::WrongKinematics { given: "unicycle", expected: "grid" })
        }
    }
}

/// Wraps an angle in degrees into [-180, 180).
pub fn wrap_degrees(theta: f64) -> f64 {
    if (-180.0..180.0).contains(&theta) {
        return theta;
    }
    let wrapped = (theta + 180.0).rem_euclid(360.0) - 180.0;
    // rem_euclid can round up to exactly 360 for tiny negative inputs.
    if wrapped >= 180.0 { wrapped - 360.0 } else { wrapped }
}

/// The free motion of eq. 6 / eq. 21, before walls are taken into account.
///
/// Returns the displacement and the new heading. Units: v_p in px per tick and v_r in
/// degrees per tick, so the paper's `dt` is one tick (see docs/DESIGN.md).
pub fn free_motion(pose: Pose, action: Action, kinematics: Kinematics) -> (Vec2, f64) {
    match (action, kinematics) {
        (Action::Unicycle { v_p, v_r }, _) => {
            let rad = pose.theta.to_radians();
            let delta = Vec2::new(v_p * libm::cos(rad), v_p * libm::sin(rad));
            (delta, wrap_degrees(pose.theta + v_r))
        }
        (Action::Grid(m), Kinematics::Grid { step }) => (m.delta() * step, m.heading()),
        (Action::Grid(m), Kinematics::Unicycle) => (m.delta(), m.heading()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap_keeps_range() {
        assert_eq!(wrap_degrees(180.0), -180.0);
        assert_eq!(wrap_degrees(-180.0), -180.0);
        assert_eq!(wrap_degrees(190.0), -170.0);
        assert_eq!(wrap_degrees(-190.0), 170.0);
        assert_eq!(wrap_degrees(720.0), 0.0);
    }

    #[test]
    fn validate_rejects_nan_and_range() {
        let u = Kinematics::Unicycle;
        assert!(validate_action(Action::Unicycle { v_p: f64::NAN, v_r: 0.0 }, u).is_err());
        assert!(validate_action(Action::Unicycle { v_p: 2.5, v_r: 0.0 }, u).is_err());
        assert_eq!(
            validate_action(Action::Unicycle { v_p: 2.0 + 1e-9, v_r: -2.0 }, u),
            Ok(Action::Unicycle { v_p: 2.0, v_r: -2.0 })
        );
        assert!(validate_action(Action::Grid(GridMove::Up), u).is_err());
    }

    proptest! {
        #[test]
        fn wrap_is_in_range(theta in -1e6f64..1e6) {
            let w = wrap_degrees(theta);
            prop_assert!((-180.0..180.0).contains(&w), "{theta} -> {w}");
        }

        #[test]
        fn free_motion_respects_speed(theta in -180f64..180.0, v_p in -2f64..=2.0, v_r in -2f64..=2.0) {
            let (d, h) = free_motion(Pose::new(0.0, 0.0, theta), Action::Unicycle { v_p, v_r }, Kinematics::Unicycle);
            prop_assert!(d.length() <= v_p.abs() + 1e-12);
            prop_assert!((-180.0..180.0).contains(&h));
        }
    }
}
