//! Shared plumbing of the velocity-based walkers (`orca`, `social-force`): what to walk to, how to get there through the passages, and how a unicycle realises a wanted velocity.
//!
//! Both models think in holonomic velocities (px/tick); this crate supplies the preferred
//! velocity they start from ([`Walker::preferred_velocity`]), the others as discs with velocities
//! ([`neighbours`]), and the conversion of the model's answer into a legal `(v_p, v_r)`
//! ([`unicycle::Tracker::track`]). It names only the SDK's plain types, so it runs natively in tests
//! exactly as inside the components.

pub mod door;
pub mod error;
pub mod goal;
pub mod params;
pub mod route;
pub mod scene;
pub mod testing;
pub mod unicycle;

pub use door::Doors;
pub use error::SetupError;
pub use goal::{Goals, Intent};
pub use params::Params;
pub use route::Router;
pub use scene::{Neighbour, neighbours};
pub use sds_planning::P2;
pub use unicycle::{Tracker, WallGuard};

use sds_sdk::{Config, Kinematics, Observation};

/// Margin, beyond the radius, that routes keep from walls by default: the centre band of a 50 px
/// passage stays 24 px wide for a 10 px disc, enough to pass someone coming the other way.
pub const ROUTE_MARGIN: f64 = 3.0;

/// Distance from the final target within which the preferred speed ramps down, in pixels.
pub const ARRIVAL: f64 = 20.0;

/// Goal, route and speed: everything a velocity-based walker needs before its own model.
#[derive(Debug, Clone)]
pub struct Walker {
    /// Preferred (desired) speed in px/tick.
    pub speed: f64,
    /// The agent's radius in pixels.
    pub radius: f64,
    /// The goal logic.
    pub goals: Goals,
    /// Routing through the passages.
    pub router: Router,
    /// The real walls, for the tracker's guard and the models' wall terms.
    pub guard: WallGuard,
    /// The map's doors, when the walker gives way at them (`give_way`, on by default).
    pub doors: Option<Doors>,
    /// The agent's id, which breaks ties at a door.
    pub id: u32,
    /// Whether the walker's own step may never end in someone's way (`keep_clear`, on by
    /// default; [`unicycle::keep_clear`]).
    pub keep_clear: bool,
}

impl Walker {
    /// Builds the shared part of a walker from its configuration, refusing goals it cannot reach.
    /// It reads the manners both models share from `params`: `give_way` (wait at doors for people
    /// coming through, [`door`]) and `keep_clear` (never step into someone,
    /// [`unicycle::keep_clear`]), both `true` unless set to `false`.
    pub fn new(config: &Config, params: &Params, speed: f64, route_margin: f64) -> Result<Self, SetupError> {
        let give_way = params.flag("give_way", true)?;
        let keep_clear = params.flag("keep_clear", true)?;
        if let Kinematics::Grid(_) = config.kinematics {
            return Err(SetupError::Grid);
        }
        let radius = config.radius;
        let router = Router::new(&config.map, radius + route_margin);
        let guard = WallGuard::new(&config.map, radius);
        let goals = Goals::new(config, &router)?;
        let doors = give_way.then(|| Doors::new(&config.map, radius));
        Ok(Self { speed, radius, goals, router, guard, doors, id: config.id, keep_clear })
    }

    /// The velocity (px/tick) the walker wants before its avoidance model: along the route to its
    /// current intent at the preferred speed, slowing on arrival; zero when holding still, and
    /// backing off or standing while it gives way at a door.
    pub fn preferred_velocity(&mut self, obs: &Observation, others: &[Neighbour]) -> P2 {
        let pos = P2::new(obs.pose.x, obs.pose.y);
        match self.goals.intent(obs.tick, pos, others, &self.router) {
            Intent::Hold => P2::default(),
            Intent::Go { target, stop_within } => {
                let Some(path) = self.router.path(pos, target) else {
                    return P2::default();
                };
                if let Some(wait) =
                    self.doors.as_ref().and_then(|d| d.give_way(self.id, pos, &path, others, self.speed))
                {
                    return wait;
                }
                let (aim, remaining) = route::waypoint_on(&path, pos);
                let to = aim - pos;
                let len = to.length();
                if len < 1e-9 {
                    return P2::default();
                }
                let ramp = ((remaining - stop_within) / ARRIVAL).clamp(0.0, 1.0);
                to * (self.speed * ramp / len)
            }
        }
    }

    /// The action that realises the model's velocity `want` (px/tick) through `tracker`: never
    /// into a wall, and with `keep_clear` never a step into someone among `others`.
    pub fn act(&self, tracker: &Tracker, obs: &Observation, want: P2, others: &[Neighbour]) -> (f64, f64) {
        let pos = P2::new(obs.pose.x, obs.pose.y);
        let (v_p, v_r) = tracker.track(pos, obs.pose.theta, want, &self.guard);
        if self.keep_clear {
            (unicycle::keep_clear(pos, obs.pose.theta, self.radius, v_p, others), v_r)
        } else {
            (v_p, v_r)
        }
    }
}
