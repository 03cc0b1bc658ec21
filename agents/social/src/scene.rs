//! The brain's own plain input and output types, independent of the SDK and of the simulator.

use crate::geom::{Rect, Vec2};

/// Position in pixels and heading in degrees (counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x in pixels.
    pub x: f64,
    /// y in pixels, growing north.
    pub y: f64,
    /// Heading in degrees, in [-180, 180).
    pub theta: f64,
}

impl Pose {
    /// Builds a pose.
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// The position part.
    pub fn position(self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
}

pub use sds_sdk::kernel::{GemColor, GoalKind};

/// A goal and its target where it has one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The kind of goal.
    pub kind: GoalKind,
    /// The target point, if the goal names one.
    pub target: Option<Vec2>,
}

/// A gem on the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gem {
    /// Its colour.
    pub color: GemColor,
    /// Its centre.
    pub position: Vec2,
}

/// The static map: bounds `[0, width] x [0, height]` block like walls.
#[derive(Debug, Clone, PartialEq)]
pub struct MapInfo {
    /// World width in pixels.
    pub width: f64,
    /// World height in pixels.
    pub height: f64,
    /// Solid axis-aligned walls.
    pub walls: Vec<Rect>,
    /// Gems.
    pub gems: Vec<Gem>,
}

impl MapInfo {
    /// The paper's default map, `three_rooms`.
    pub fn three_rooms() -> Self {
        use sds_sdk::kernel::world;
        Self {
            width: world::WIDTH,
            height: world::HEIGHT,
            walls: world::WALLS.iter().map(|&[x, y, w, h]| Rect::from_xywh(x, y, w, h)).collect(),
            gems: world::GEMS.iter().map(|&(color, [x, y])| Gem { color, position: Vec2::new(x, y) }).collect(),
        }
    }

    /// Distance from `p` to the nearest wall or bound (negative outside the bounds).
    pub fn clearance(&self, p: Vec2) -> f64 {
        let bounds = (p.x).min(self.width - p.x).min(p.y).min(self.height - p.y);
        self.walls.iter().map(|w| w.distance_to(p)).fold(bounds, f64::min)
    }

    /// Where the gem of `color` lies, if the map has one.
    pub fn gem(&self, color: GemColor) -> Option<Vec2> {
        self.gems.iter().find(|g| g.color == color).map(|g| g.position)
    }
}

/// When goals count as reached: the simulator's own rules, from the shared kernel.
pub use sds_sdk::kernel::GoalRules as Rules;

/// Everything the brain is told once, before the first tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Own disc radius in pixels.
    pub radius: f64,
    /// The goal at spawn.
    pub goal: Goal,
    /// The static map.
    pub map: MapInfo,
    /// Goal rules.
    pub rules: Rules,
    /// Seed for personal variation and noise.
    pub seed: u64,
}

/// What another agent did last tick, as far as the observation says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LastMotion {
    /// A unicycle command (px/tick, deg/tick).
    Unicycle {
        /// Forward speed.
        v_p: f64,
        /// Turn rate.
        v_r: f64,
    },
    /// A grid move, as its displacement in pixels.
    Grid(Vec2),
}

/// Another agent as seen this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Other {
    /// Its id, stable over the episode.
    pub id: u32,
    /// Its pose.
    pub pose: Pose,
    /// Its last action, if known.
    pub last: Option<LastMotion>,
    /// Its disc radius.
    pub radius: f64,
    /// True for a replay of an earlier player, which will not yield.
    pub ghost: bool,
}

/// What the brain sees at the start of a tick.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// Tick number.
    pub tick: u64,
    /// Own pose.
    pub pose: Pose,
    /// Own current goal (it may change during an episode).
    pub goal: Goal,
    /// Everyone else.
    pub others: &'a [Other],
}

/// The unicycle command the brain answers with; both parts lie in [-2, 2].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward speed in px/tick.
    pub v_p: f64,
    /// Turn rate in deg/tick.
    pub v_r: f64,
}
