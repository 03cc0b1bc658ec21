//! The bundled `social-force` agent: the Helbing-Molnar social force model on a unicycle, with
//! the exponential forces and parameters of Helbing, Farkas & Vicsek (2000) and an anisotropic
//! (field of view) weight, routed through the passages by `sds-walker`.
//!
//! Per unit mass, with every quantity converted at [`PX_PER_M`] px/m and 60 ticks/s:
//!
//! ```text
//! dv/dt = (v0 e - v) / tau
//!       + sum_j [A exp((r_ij - d_ij) / B) w(phi_ij) + k g(r_ij - d_ij)] n_ij
//!       + sum_j beta [cos phi_ij]+ [A exp((r_ij - d_ij) / B) w(phi_ij) + k g(r_ij - d_ij)] right(e)
//!       + sum_W [A exp((r_i - d_iW) / B) + k g(r_i - d_iW)] n_iW + xi
//! w(phi) = lambda + (1 - lambda) (1 + cos phi) / 2,  g(x) = max(x, 0)
//! ```
//!
//! `e` is the direction of the route, `v` the walker's own velocity (its last `v_p` along its
//! heading), `n_ij` the unit vector from `j` to `i`, `phi_ij` the angle between `e` and the
//! direction to `j`, `s_ij` = -1 when `j` is to the walker's right (`right(e) · n_ij < 0`) and +1
//! otherwise (evade away from the side they are on, right on a tie), and `xi` a small seeded fluctuation that breaks exact symmetries (two walkers
//! on one line would otherwise stop nose to nose). The velocity after one tick is capped at
//! `1.3 v0` and realised by the unicycle tracker. Parameters, in physical units (docs/DESIGN.md):
//! `speed` (v0, px/tick, default 1.12 = 1.34 m/s), `tau` (s, 0.5), `a` (A/m, m/s^2, 25),
//! `b` (B, m, 0.08), `k` (k/m, 1/s^2, 1500), `lambda` (0.5), `noise` (m/s^2, 0.1), `bias` (0.3, the
//! sideways share of the push from someone ahead), `margin` (px added to r_ij, 2), `give_way`
//! (default `true`: wait at a single-file door for whoever is coming through, `sds_walker::door`),
//! `keep_clear` (default `true`: never step into someone, `sds_walker::unicycle::keep_clear`).

use sds_sdk::kernel::SplitMix64;
use sds_sdk::{Action, Agent, AgentInfo, Config, Observation};
use sds_walker::scene::own_velocity;
use sds_walker::{Neighbour, P2, Params, SetupError, Tracker, Walker, neighbours};

/// The length scale: a 10 px disc is a 0.2 m body, a 50 px passage a 1 m door, and the preferred
/// 1.34 m/s is 1.12 px/tick (the simulator's top speed of 2 px/tick is 2.4 m/s).
pub const PX_PER_M: f64 = 50.0;
/// Ticks per second.
pub const TICKS_PER_S: f64 = 60.0;

/// The parameter keys the agent accepts.
pub const PARAMS: [&str; 11] =
    ["speed", "tau", "a", "b", "k", "lambda", "noise", "bias", "margin", "give_way", "keep_clear"];

/// Route clearance beyond the radius, px, where the map leaves room for it.
const SF_ROUTE_MARGIN: f64 = 8.0;

/// The route band (px) the margin leaves in a map's narrowest door at most: what 8 px leaves in
/// the three rooms' 50 px passages for a 10 px body.
const ROUTE_BAND: f64 = 14.0;

/// The route margin for a body of `radius` on `map`: 8 px, or less where the narrowest door
/// (`sds_walker::door`) would keep less than 14 px of route band with it (never below 0).
pub fn route_margin(map: &sds_sdk::StaticMap, radius: f64) -> f64 {
    let narrowest = sds_walker::Doors::new(map, radius).doors().iter().map(|d| d.width()).fold(f64::INFINITY, f64::min);
    ((narrowest - 2.0 * radius - ROUTE_BAND) / 2.0).clamp(0.0, SF_ROUTE_MARGIN)
}

/// Integration steps per tick.
const SUBSTEPS: usize = 4;

/// Pairs farther apart than this many `B` beyond contact exert nothing measurable (e^-15).
const CUTOFF_B: f64 = 15.0;

/// The model's parameters in simulator units (px, ticks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceConfig {
    /// Desired speed v0, px/tick.
    pub speed: f64,
    /// Relaxation time tau, ticks.
    pub tau: f64,
    /// Interaction strength A/m, px/tick^2.
    pub a: f64,
    /// Interaction range B, px.
    pub b: f64,
    /// Body force k/m, 1/tick^2 (per px of overlap, px/tick^2).
    pub k: f64,
    /// Weight of interactions from behind, in [0, 1].
    pub lambda: f64,
    /// Fluctuation amplitude, px/tick^2.
    pub noise: f64,
    /// Share of the repulsion from someone ahead that turns into a step to the walker's right.
    pub bias: f64,
    /// Pixels added to every other person's radius, as the `orca` agent does.
    pub margin: f64,
}

impl ForceConfig {
    /// Reads the scenario parameters (physical units) and converts them.
    pub fn from_params(params: &Params) -> Result<Self, SetupError> {
        let per_s2 = PX_PER_M / (TICKS_PER_S * TICKS_PER_S);
        Ok(Self {
            speed: params.number("speed", 1.12, 0.0, 2.0)?,
            tau: params.number("tau", 0.5, 0.02, 10.0)? * TICKS_PER_S,
            a: params.number("a", 25.0, 0.0, 1000.0)? * per_s2,
            b: params.number("b", 0.08, 0.001, 2.0)? * PX_PER_M,
            k: params.number("k", 1500.0, 0.0, 100_000.0)? / (TICKS_PER_S * TICKS_PER_S),
            lambda: params.number("lambda", 0.5, 0.0, 1.0)?,
            noise: params.number("noise", 0.1, 0.0, 10.0)? * per_s2,
            bias: params.number("bias", 0.3, 0.0, 1.0)?,
            margin: params.number("margin", 2.0, 0.0, 50.0)?,
        })
    }
}

/// The `social-force` agent.
pub struct SocialForce {
    walker: Walker,
    cfg: ForceConfig,
    tracker: Tracker,
    /// The fluctuation's source, seeded from the agent's seed.
    noise: SplitMix64,
    walls: Vec<(f64, P2)>,
    /// The model's own velocity, px/tick: integrated from its forces, not read back from the
    /// unicycle, so a sideways push accumulates while the walker turns to follow it.
    vel: Option<P2>,
}

impl SocialForce {
    /// Builds the agent from a configuration, or says which field is wrong.
    pub fn new(config: &Config) -> Result<Self, SetupError> {
        let params = Params::new(&config.params, &PARAMS)?;
        let cfg = ForceConfig::from_params(&params)?;
        // Corners hugged at 3 px would sit where the wall force (25 e^{-3/4} m/s^2) is four times
        // the driving force, and the walker would bounce off its own route; at 8 px they balance.
        // But in a door of 40 px, 8 px leaves a band of 4 px that a walker pushed off at the mouth
        // sways before and never regains, so a map with such doors gets a smaller margin.
        let margin = route_margin(&config.map, config.radius);
        let walker = Walker::new(config, &params, cfg.speed, margin)?;
        Ok(Self {
            walker,
            cfg,
            tracker: Tracker::default(),
            noise: SplitMix64::new(config.seed),
            walls: Vec::new(),
            vel: None,
        })
    }

    /// The model's acceleration (px/tick^2) at `pos` with velocity `vel`, desired velocity
    /// `desired`, among `others`.
    pub fn acceleration(&mut self, pos: P2, vel: P2, desired: P2, others: &[Neighbour]) -> P2 {
        let c = self.cfg;
        let r = self.walker.radius;
        let mut f = (desired - vel) * (1.0 / c.tau);
        let e = {
            let d = if desired.length() > 1e-9 { desired } else { vel };
            let n = d.length();
            if n > 1e-9 { d * (1.0 / n) } else { P2::default() }
        };
        for o in others {
            // At the published A and B two walkers closing at 2.8 m/s stop a fraction of a pixel from
            // contact; the margin (a 0.04 m bigger body) keeps that a gap.
            let rij = r + o.radius + c.margin;
            let diff = pos - o.pos;
            let d = diff.length();
            if d < 1e-9 || d - rij > CUTOFF_B * c.b {
                continue;
            }
            let n = diff * (1.0 / d);
            // cos phi between the walking direction and the direction towards the other (-n).
            let cos_phi = -e.dot(n);
            let w = c.lambda + (1.0 - c.lambda) * (1.0 + cos_phi) / 2.0;
            let push = c.a * libm::exp((rij - d) / c.b) * w + c.k * (rij - d).max(0.0);
            f = f + n * push;
            // The circular model has no sideways force for a pair exactly head-on: they would
            // stop nose to nose. People evade to one side, so someone ahead also pushes the
            // walker sideways, in proportion to how much ahead they are: away from the side the
            // other is already on, and only on an exact tie to the right (the convention whose
            // asymmetry Helbing & Molnar 1995 use for lanes). A fixed "always right" would, for
            // a pair offset the other way by about `bias` times their distance, cancel the
            // radial push's sideways part exactly and hold both still.
            if cos_phi > 0.0 {
                let right = P2::new(e.y, -e.x);
                let side = if right.dot(n) < 0.0 { -1.0 } else { 1.0 };
                f = f + right * (side * c.bias * push * cos_phi);
            }
        }
        self.walker.guard.walls_near(pos, r + CUTOFF_B * c.b, &mut self.walls);
        for &(d, q) in &self.walls {
            if d < 1e-9 {
                continue;
            }
            let n = (pos - q) * (1.0 / d);
            let push = c.a * libm::exp((r - d) / c.b) + c.k * (r - d).max(0.0);
            f = f + n * push;
        }
        f + P2::new(self.noise.signed(), self.noise.signed()) * c.noise
    }

    /// The velocity the model wants after this tick (px/tick), before the unicycle.
    pub fn model_velocity(&mut self, obs: &Observation, others: &[Neighbour]) -> P2 {
        let desired = self.walker.preferred_velocity(obs, others);
        let pos = P2::new(obs.pose.x, obs.pose.y);
        let cap = 1.3 * self.cfg.speed;
        let mut v = self.vel.unwrap_or_else(|| own_velocity(obs));
        let (mut p, mut moved, mut step) = (pos, others.to_vec(), P2::default());
        let h = 1.0 / SUBSTEPS as f64;
        // Explicit Euler over a whole tick overshoots the 4 px range B when two walkers close
        // at 2-3 px/tick; sub-steps (the others moving at their estimated velocities) keep the
        // integration of the same equations stable. The wanted velocity is the tick's mean.
        for _ in 0..SUBSTEPS {
            let a = self.acceleration(p, v, desired, &moved);
            v = v + a * h;
            let n = v.length();
            if n > cap {
                v = v * (cap / n);
            }
            if !v.is_finite() {
                v = P2::default();
            }
            step = step + v * h;
            p = p + v * h;
            for m in &mut moved {
                m.pos = m.pos + m.vel * h;
            }
        }
        self.vel = Some(v);
        step
    }

    /// The action for this observation.
    pub fn decide(&mut self, obs: &Observation) -> (f64, f64) {
        let others = neighbours(obs);
        let want = self.model_velocity(obs, &others);
        self.walker.act(&self.tracker, obs, want, &others)
    }
}

impl Agent for SocialForce {
    fn init(config: Config) -> Result<Self, String> {
        SocialForce::new(&config).map_err(|e| e.to_string())
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new(
            "social-force",
            env!("CARGO_PKG_VERSION"),
            "the Helbing-Molnar social force model on a unicycle, routed through the passages",
        )
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let (v_p, v_r) = self.decide(obs);
        Action::unicycle(v_p, v_r)
    }
}

sds_sdk::export_agent!(SocialForce);
