//! Agent kinematics: the paper's unicycle model (eq. 6) and the DQN's grid moves (eq. 20-21).

use serde::{Deserialize, Serialize};

/// Simulation time step in seconds (the paper's dt).
pub const DT: f64 = 1.0 / 60.0;

/// Bound on both unicycle action components (eq. 5 and 14).
pub const ACTION_LIMIT: f64 = 2.0;

/// The speed limit of a grid move in px per tick: the unicycle's full speed, so a grid agent
/// walks no faster than anyone else (a move of `step` px takes [`grid_move_ticks`] ticks).
pub const GRID_SPEED: f64 = ACTION_LIMIT;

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
    /// A grid move is reported as its speed along the heading it leaves the agent in, with no turn:
    /// the speed of its full ticks, since a move of `step` px is walked at [`GRID_SPEED`].
    pub fn as_unicycle(self, kinematics: Kinematics) -> (f64, f64) {
        match (self, kinematics) {
            (Action::Unicycle { v_p, v_r }, _) => (v_p, v_r),
            (Action::Grid(_), Kinematics::Grid { step }) => (step.min(GRID_SPEED), 0.0),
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
    /// Axis-aligned moves of `step` pixels (eq. 20-21; the paper's step is 1), each walked at
    /// [`GRID_SPEED`] over [`grid_move_ticks`] ticks with one decision per move.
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

pub use sds_kernel::wrap_degrees;

/// Ticks a grid move of `step` px lasts: `ceil(step / GRID_SPEED)`, at least one.
pub fn grid_move_ticks(step: f64) -> u32 {
    let ticks = (step / GRID_SPEED).ceil();
    // A scenario only allows finite positive steps; a bad one from elsewhere is one tick.
    if ticks.is_finite() && ticks >= 1.0 { ticks.min(f64::from(u32::MAX)) as u32 } else { 1 }
}

/// Pixels a grid move of `step` px covers on its tick `k` (from 0): [`GRID_SPEED`] until the
/// remainder, so the ticks add up to `step` exactly for steps that are multiples of 2.
pub fn grid_tick_length(step: f64, k: u32) -> f64 {
    (step - GRID_SPEED * f64::from(k)).clamp(0.0, GRID_SPEED)
}

/// The free motion of tick `k` (from 0) of an action, before walls are taken into account.
///
/// A unicycle action is one tick, so `k` does not matter; a grid move covers
/// [`grid_tick_length`] px of its direction on tick `k` and faces that direction from its first
/// tick. Returns the displacement and the new heading.
pub fn free_motion_tick(pose: Pose, action: Action, kinematics: Kinematics, k: u32) -> (Vec2, f64) {
    match (action, kinematics) {
        (Action::Grid(m), Kinematics::Grid { step }) => (m.delta() * grid_tick_length(step, k), m.heading()),
        _ => free_motion(pose, action, kinematics),
    }
}

/// The free motion of a whole action (eq. 6 / eq. 21), before walls are taken into account.
///
/// Returns the displacement and the new heading. Units: v_p in px per tick and v_r in
/// degrees per tick, so the paper's `dt` is one tick (see docs/DESIGN.md). A grid move is its
/// whole `step`; the simulator walks it over several ticks with [`free_motion_tick`], and only
/// recordings of format version 1 made it in one.
pub fn free_motion(pose: Pose, action: Action, kinematics: Kinematics) -> (Vec2, f64) {
    match (action, kinematics) {
        (Action::Unicycle { v_p, v_r }, _) => {
            let ((dx, dy), theta) = sds_kernel::unicycle_step(pose.theta, v_p, v_r);
            (Vec2::new(dx, dy), theta)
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
    fn a_grid_move_takes_ceil_step_over_two_ticks() {
        let ticks: Vec<u32> = [1.0, 2.0, 2.5, 10.0, 11.0].map(grid_move_ticks).to_vec();
        assert_eq!(ticks, [1, 1, 2, 5, 6]);
        assert_eq!([0.0, -1.0, f64::NAN, f64::INFINITY].map(grid_move_ticks), [1; 4]);
        assert_eq!((0..6).map(|k| grid_tick_length(11.0, k)).collect::<Vec<_>>(), [2.0, 2.0, 2.0, 2.0, 2.0, 1.0]);
        let up = Action::Grid(GridMove::Up);
        let (d, h) = free_motion_tick(Pose::new(0.0, 0.0, 0.0), up, Kinematics::Grid { step: 10.0 }, 4);
        assert_eq!((d, h), (Vec2::new(0.0, 2.0), 90.0));
        assert_eq!(up.as_unicycle(Kinematics::Grid { step: 10.0 }), (2.0, 0.0));
        assert_eq!(up.as_unicycle(Kinematics::Grid { step: 1.0 }), (1.0, 0.0));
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
        fn a_grid_move_never_exceeds_the_speed_limit_and_adds_up_to_its_step(step in 0.1f64..100.0) {
            let n = grid_move_ticks(step);
            let lengths: Vec<f64> = (0..n + 3).map(|k| grid_tick_length(step, k)).collect();
            prop_assert!(lengths.iter().all(|&l| (0.0..=GRID_SPEED).contains(&l)), "{lengths:?}");
            prop_assert!(lengths[..n as usize].iter().all(|&l| l > 0.0), "a tick of the move stands still");
            prop_assert!(lengths[n as usize..].iter().all(|&l| l == 0.0), "the move goes on past its ticks");
            prop_assert!((lengths.iter().sum::<f64>() - step).abs() < 1e-9);
        }

        #[test]
        fn free_motion_respects_speed(theta in -180f64..180.0, v_p in -2f64..=2.0, v_r in -2f64..=2.0) {
            let (d, h) = free_motion(Pose::new(0.0, 0.0, theta), Action::Unicycle { v_p, v_r }, Kinematics::Unicycle);
            prop_assert!(d.length() <= v_p.abs() + 1e-12);
            prop_assert!((-180.0..180.0).contains(&h));
        }
    }
}
