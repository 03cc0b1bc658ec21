//! What a walker walks to: a fixed target (gem or point), a quiet spot (isolate) or the nearest
//! person (socialize), checked at init so an unreachable goal is an error, not a stand-still.

use sds_planning::P2;
use sds_sdk::{Config, GemColor, GoalKind, GoalRules};

use crate::{Neighbour, Router, SetupError};

/// Ticks between re-choosing an isolation spot: often enough to dodge newcomers, rarely enough
/// not to dither between two equally quiet corners.
const ISOLATE_REPICK: u64 = 60;
/// Spacing of the candidate isolation spots in pixels.
const SPOT_SPACING: f64 = 40.0;

/// What the walker wants this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Intent {
    /// Walk to `target` and stop `stop_within` pixels of route short of it.
    Go {
        /// The point to reach.
        target: P2,
        /// Route length at which to stop.
        stop_within: f64,
    },
    /// Stand still (alone with a socialize goal, or already close enough).
    Hold,
}

/// The goal logic of one walker.
#[derive(Debug, Clone)]
pub struct Goals {
    kind: GoalKind,
    target: Option<P2>,
    rules: GoalRules,
    spots: Vec<P2>,
    spot: Option<P2>,
    picked_at: Option<u64>,
}

/// The scenario name of the goal of reaching a gem of colour `c`.
fn gem_name(c: GemColor) -> &'static str {
    sds_sdk::kernel::GoalKind::reach(c.into()).name()
}

/// The goal's scenario name.
pub fn goal_name(kind: GoalKind) -> &'static str {
    sds_sdk::kernel::GoalKind::from(kind).name()
}

impl Goals {
    /// Resolves and checks the configured goal: the target must lie in the world, a disc of the
    /// agent's radius must fit within reach of it, and at least one room must have a route to it.
    pub fn new(config: &Config, router: &Router) -> Result<Self, SetupError> {
        let map = &config.map;
        let kind = config.goal.kind;
        let gem = |c: GemColor| {
            map.gems
                .iter()
                .find(|g| g.color == c)
                .map(|g| P2::new(g.position.x, g.position.y))
                .ok_or_else(|| SetupError::NoGem(gem_name(c).to_owned()))
        };
        let target = match kind {
            GoalKind::BlueGem => Some(gem(GemColor::Blue)?),
            GoalKind::GreenGem => Some(gem(GemColor::Green)?),
            GoalKind::RedGem => Some(gem(GemColor::Red)?),
            GoalKind::Point => {
                let t = config.goal.target.as_ref().ok_or(SetupError::NoTarget)?;
                Some(P2::new(t.x, t.y))
            }
            GoalKind::Isolate | GoalKind::Socialize => None,
        };
        if let Some(t) = target {
            check_target(config, router, goal_name(kind), t)?;
        }
        let spots = if kind == GoalKind::Isolate { spots(router, map.width, map.height) } else { Vec::new() };
        Ok(Self { kind, target, rules: config.rules, spots, spot: None, picked_at: None })
    }

    /// The goal kind.
    pub fn kind(&self) -> GoalKind {
        self.kind
    }

    /// The fixed target, for gem and point goals.
    pub fn target(&self) -> Option<P2> {
        self.target
    }

    /// What to do at `tick` from `pos`, with `others` around.
    pub fn intent(&mut self, tick: u64, pos: P2, others: &[Neighbour], router: &Router) -> Intent {
        if let Some(target) = self.target {
            return Intent::Go { target, stop_within: 0.0 };
        }
        match self.kind {
            GoalKind::Socialize => {
                let Some(n) = others
                    .iter()
                    .min_by(|a, b| a.pos.distance(pos).total_cmp(&b.pos.distance(pos)).then(a.id.cmp(&b.id)))
                else {
                    return Intent::Hold;
                };
                // Conversation distance, kept well clear of contact: three quarters of the rule's.
                let chat = 0.75 * self.rules.socialize_distance;
                if n.pos.distance(pos) <= chat { Intent::Hold } else { Intent::Go { target: n.pos, stop_within: chat } }
            }
            _ => {
                let due = self.picked_at.is_none_or(|t| tick >= t + ISOLATE_REPICK);
                if due {
                    self.spot = self.quietest(pos, others, router).or(self.spot);
                    self.picked_at = Some(tick);
                }
                match self.spot {
                    Some(target) => Intent::Go { target, stop_within: 2.0 },
                    None => Intent::Hold,
                }
            }
        }
    }

    /// The candidate spot farthest from everyone else, preferring the current spot unless another
    /// is clearly quieter and nearer spots on ties, so the choice is stable and deterministic.
    fn quietest(&self, pos: P2, others: &[Neighbour], router: &Router) -> Option<P2> {
        let clearance = |p: P2| others.iter().map(|o| o.pos.distance(p)).fold(f64::INFINITY, f64::min);
        let score = |p: P2| clearance(p).min(1.5 * self.rules.isolate_distance) - 0.1 * p.distance(pos);
        let best = self.spots.iter().copied().max_by(|a, b| score(*a).total_cmp(&score(*b)))?;
        match self.spot {
            Some(s) if score(s) + 20.0 >= score(best) => Some(s),
            _ => router.endpoint(best),
        }
    }
}

/// Points a side of the lattice over a room that [`check_target`] tries when the room's centre
/// does not route to the target.
const ROOM_PROBES: usize = 8;

fn check_target(config: &Config, router: &Router, goal: &str, t: P2) -> Result<(), SetupError> {
    let map = &config.map;
    if !(t.is_finite() && t.x >= 0.0 && t.y >= 0.0 && t.x <= map.width && t.y <= map.height) {
        return Err(SetupError::TargetOutside { x: t.x, y: t.y, width: map.width, height: map.height });
    }
    let reach = config.rules.reach_distance;
    let end = router.endpoint(t).filter(|e| e.distance(t) < reach);
    let Some(end) = end else {
        return Err(SetupError::TargetBlocked { goal: goal.to_owned(), x: t.x, y: t.y, reach, radius: config.radius });
    };
    // Without the spawn (the interface does not send it) the check is per room: a target that no
    // room can route to is unreachable wherever the walker starts. A room routes to it when its
    // centre does, or else any point of a lattice over it: a room's centre can stand in a pocket
    // walled off from the rest of the room (or its nearest free point can), which says nothing
    // about where the walker will spawn.
    let mut unreachable = None;
    for room in &map.rooms {
        let (lo, hi) = (room.area.min, room.area.max);
        let centre = P2::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0);
        let lattice = (0..ROOM_PROBES * ROOM_PROBES).map(|k| {
            let (i, j) = ((k % ROOM_PROBES) as f64 + 0.5, (k / ROOM_PROBES) as f64 + 0.5);
            let n = ROOM_PROBES as f64;
            P2::new(lo.x + (hi.x - lo.x) * i / n, lo.y + (hi.y - lo.y) * j / n)
        });
        let routes = |c: P2, probe: bool| {
            // The centre may stand in a wall (it then starts from the nearest free point); a
            // lattice point only counts where a walker could stand.
            let from = if probe { router.obstacles().point_free(c).then_some(c) } else { router.endpoint(c) };
            from.is_some_and(|from| router.path(from, end).is_some())
        };
        if routes(centre, false) || lattice.into_iter().any(|c| routes(c, true)) {
            return Ok(());
        }
        unreachable = unreachable.or(Some(room.name.clone()));
    }
    match unreachable {
        Some(room) => Err(SetupError::Unreachable { goal: goal.to_owned(), x: t.x, y: t.y, room }),
        None => Ok(()),
    }
}

/// Candidate isolation spots: a lattice over the free space.
fn spots(router: &Router, width: f64, height: f64) -> Vec<P2> {
    let obstacles = router.obstacles();
    let mut out = Vec::new();
    let mut y = SPOT_SPACING / 2.0;
    while y < height {
        let mut x = SPOT_SPACING / 2.0;
        while x < width {
            let p = P2::new(x, y);
            if obstacles.point_free(p) {
                out.push(p);
            }
            x += SPOT_SPACING;
        }
        y += SPOT_SPACING;
    }
    out
}
