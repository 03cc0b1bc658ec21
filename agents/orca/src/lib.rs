//! The bundled `orca` agent: ORCA (van den Berg et al. 2011, through the `dodgy_2d` port of RVO2)
//! on a unicycle, routed through the passages by `sds-walker`.
//!
//! Each tick the walker's preferred velocity (along the shortest route, at `speed`) goes into
//! ORCA with the nearest others as discs moving at the velocity of their last action, and the
//! walls and world bounds as polygon obstacles; the collision-free velocity ORCA returns is then
//! realised by the unicycle tracker (turn at most 2 deg/tick, move along the heading, never
//! into a wall). Units: ORCA's time step is one tick, so its velocities are px/tick and its
//! horizons ticks.
//!
//! Scenario parameters (all numbers): `speed` (preferred speed, px/tick, default 1.12),
//! `time_horizon` (ticks, default 120), `obstacle_horizon` (ticks, default 30), `neighbour_distance`
//! (px, default 150), `max_neighbours` (default 10), `margin` (px added to everyone's radius,
//! default 0.5), `responsibility` (share of avoidance taken against live agents, default 0.5;
//! ghosts never react, so against them it is always 1), `give_way` (`true` or `false`, default
//! `true`: wait at a single-file door for whoever is coming through, `sds_walker::door`),
//! `keep_clear` (`true` or `false`, default `true`: never step into someone,
//! `sds_walker::unicycle::keep_clear`).

use std::borrow::Cow;

use dodgy_2d::{Agent as OrcaDisc, AvoidanceOptions, Obstacle, Vec2 as V};
use sds_sdk::{Action, Agent, AgentInfo, Config, Observation};
use sds_walker::scene::own_velocity;
use sds_walker::{Neighbour, P2, Params, SetupError, Tracker, Walker, neighbours};

/// The parameter keys the agent accepts.
pub const PARAMS: [&str; 9] = [
    "speed",
    "time_horizon",
    "obstacle_horizon",
    "neighbour_distance",
    "max_neighbours",
    "margin",
    "responsibility",
    "give_way",
    "keep_clear",
];

/// ORCA's settings in simulator units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrcaConfig {
    /// Preferred speed, px/tick.
    pub speed: f64,
    /// Horizon for other agents, ticks.
    pub time_horizon: f64,
    /// Horizon for walls, ticks.
    pub obstacle_horizon: f64,
    /// Others farther than this (centre to centre, px) are ignored.
    pub neighbour_distance: f64,
    /// At most this many others, nearest first.
    pub max_neighbours: usize,
    /// Safety margin added to every radius, px.
    pub margin: f64,
    /// Share of the avoidance this agent takes against a live agent.
    pub responsibility: f64,
}

impl OrcaConfig {
    /// Reads the scenario parameters, with the defaults above.
    pub fn from_params(params: &Params) -> Result<Self, SetupError> {
        Ok(Self {
            speed: params.number("speed", 1.12, 0.0, 2.0)?,
            time_horizon: params.number("time_horizon", 120.0, 1.0, 3600.0)?,
            obstacle_horizon: params.number("obstacle_horizon", 30.0, 1.0, 3600.0)?,
            neighbour_distance: params.number("neighbour_distance", 150.0, 0.0, 10_000.0)?,
            max_neighbours: params.number("max_neighbours", 10.0, 0.0, 64.0)? as usize,
            margin: params.number("margin", 0.5, 0.0, 50.0)?,
            responsibility: params.number("responsibility", 0.5, 0.01, 1.0)?,
        })
    }
}

/// The `orca` agent.
pub struct Orca {
    walker: Walker,
    cfg: OrcaConfig,
    tracker: Tracker,
    obstacles: Vec<Cow<'static, Obstacle>>,
}

fn v(p: P2) -> V {
    V::new(p.x as f32, p.y as f32)
}

impl Orca {
    /// Builds the agent from a configuration, or says which field is wrong.
    pub fn new(config: &Config) -> Result<Self, SetupError> {
        let params = Params::new(&config.params, &PARAMS)?;
        let cfg = OrcaConfig::from_params(&params)?;
        let walker = Walker::new(config, &params, cfg.speed, sds_walker::ROUTE_MARGIN)?;
        let (w, h) = (config.map.width as f32, config.map.height as f32);
        // dodgy_2d keeps agents out of counter-clockwise loops and inside clockwise ones.
        let mut obstacles: Vec<Cow<'static, Obstacle>> = config
            .map
            .walls
            .iter()
            .map(|r| {
                let (a, b) = (r.min, r.max);
                let vertices = vec![
                    V::new(a.x as f32, a.y as f32),
                    V::new(b.x as f32, a.y as f32),
                    V::new(b.x as f32, b.y as f32),
                    V::new(a.x as f32, b.y as f32),
                ];
                Cow::Owned(Obstacle::Closed { vertices })
            })
            .collect();
        obstacles.push(Cow::Owned(Obstacle::Closed {
            vertices: vec![V::new(0.0, 0.0), V::new(0.0, h), V::new(w, h), V::new(w, 0.0)],
        }));
        Ok(Self { walker, cfg, tracker: Tracker::default(), obstacles })
    }

    /// The ORCA velocity for this observation (px/tick), before the unicycle.
    pub fn orca_velocity(&mut self, obs: &Observation, others: &[Neighbour]) -> P2 {
        let preferred = self.walker.preferred_velocity(obs, others);
        let pos = P2::new(obs.pose.x, obs.pose.y);
        let me = OrcaDisc {
            position: v(pos),
            velocity: v(own_velocity(obs)),
            radius: (self.walker.radius + self.cfg.margin) as f32,
            avoidance_responsibility: self.cfg.responsibility as f32,
        };
        let near: Vec<Cow<'_, OrcaDisc>> = others
            .iter()
            // Coincident centres would send dodgy_2d to its (unseeded) random direction.
            .filter(|o| o.pos.distance(pos) <= self.cfg.neighbour_distance && o.pos.distance(pos) > 1e-3)
            .take(self.cfg.max_neighbours)
            .map(|o| {
                Cow::Owned(OrcaDisc {
                    position: v(o.pos),
                    velocity: v(o.vel),
                    radius: (o.radius + self.cfg.margin) as f32,
                    // Responsibility is shared as mine / (mine + theirs): a ghost takes none.
                    avoidance_responsibility: if o.ghost { 0.0 } else { 1.0 - self.cfg.responsibility as f32 },
                })
            })
            .collect();
        let options = AvoidanceOptions {
            obstacle_margin: (self.walker.radius + 1.0) as f32,
            time_horizon: self.cfg.time_horizon as f32,
            obstacle_time_horizon: self.cfg.obstacle_horizon as f32,
        };
        let out =
            me.compute_avoiding_velocity(&near, &self.obstacles, v(preferred), self.cfg.speed as f32, 1.0, &options);
        let out = P2::new(f64::from(out.x), f64::from(out.y));
        if out.is_finite() { out } else { P2::default() }
    }

    /// The action for this observation.
    pub fn decide(&mut self, obs: &Observation) -> (f64, f64) {
        let others = neighbours(obs);
        let want = self.orca_velocity(obs, &others);
        self.walker.act(&self.tracker, obs, want, &others)
    }
}

impl Agent for Orca {
    fn init(config: Config) -> Result<Self, String> {
        Orca::new(&config).map_err(|e| e.to_string())
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("orca", env!("CARGO_PKG_VERSION"), "ORCA (dodgy_2d) on a unicycle, routed through the passages")
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let (v_p, v_r) = self.decide(obs);
        Action::unicycle(v_p, v_r)
    }
}

sds_sdk::export_agent!(Orca);
