//! The paper's pipeline 1 (Sec. III-D) as a bundled agent: RRT* plans a global path over the
//! static map, MPC follows it while keeping clear of walls and of the others, whose motion a
//! [`Predictor`] (by default the constant-velocity baseline) forecasts.
//!
//! Global planning is spread over ticks (`rrt_per_tick` iterations each) so that no `act` call
//! exceeds its fuel budget; the config carries no spawn pose, so even the first plan starts in
//! the first `act`, and the agent stands until it is ready (a fraction of a second).
//!
//! Parameters (all optional; a name not in [`PARAMETERS`] refuses to play): `preset` (`social`, the default, or `faithful`, the paper's T = 5,
//! κ = 1, Q_c = 5 with sigmoid costs only), which sets every MPC default below; `iterations`
//! (2000), `rrt_per_tick` (300), `horizon` (MPC steps: social 10, faithful 5), `step` (ticks per
//! MPC step: 6, 12), `q_c` (5), `kappa` (1), `w_track`, `w_smooth`, `w_effort`, `wall_margin`
//! (px), `sqp` (QP solves per tick), `clearance` (px beyond the radius that the global path keeps
//! from walls, 5), `max_agents` (11); the social preset's `margin` and `growth` (px of separation
//! beyond contact now and added by the horizon's end from someone walking: 3 and 1, or 6 and 4
//! with `rnn`, whose robot was walked into twice as often with the smaller gap), `standing_margin`
//! (px kept from someone standing, 2), `walking_speed` (px/tick at which the full margin applies,
//! 1), `slow_margin` and `slow_growth` (px added to `margin` and `growth` while the robot itself
//! moves slower than 0.5 px/tick, so that it steps off a walker's line sooner when it cannot dodge
//! at speed; 0 and 0, docs/RESULTS.md "Sixteenth round"), `slack_weight`, `proxemic_weight`, `proxemic_front`, `proxemic_side`, `proxemic_back` (px),
//! `safety_filter` (`true`/`false`), `reference_gap` (px beyond contact that reference points are
//! moved off a predicted neighbour, 12; 0 leaves them on the path) and `standing_speed` (px/tick
//! below which a neighbour counts as standing and the global path is replanned round them when
//! they block it, 0.2; 0 never does); the SCP's `warm_shift` (start each tick from the last
//! plan moved on by one tick), `warm_trust` (and from the trust region the last tick ended
//! with), `wall_stride` (ticks between two ticks whose wall half-planes enter the QP) and
//! `qp_equilibrate` (clarabel rescales each QP), `qp_refine` (clarabel refines each KKT solve;
//! social `false`, faithful `true`), `qp_tolerance` (clarabel's gap and feasibility tolerance for
//! each QP, 1e-6; above 0, at most 0.01); the closing guard's `closing_gap` (px beyond
//! contact inside which the action applied may not move towards a neighbour: it is halved, or
//! the disc stands; social 2, faithful 0, which turns it off), `closing_standing_gap` (the gap
//! from someone standing, at most `closing_gap`, growing to it at 1 px/tick; social 0.5) and
//! `closing_escape` (`true`, the social preset's: back or drive away instead of standing when
//! that keeps a larger predicted gap, and no filter primitive may close in); `row_budget`
//! (constraint rows the SCP's QPs may solve in one tick, the first QP always; 0: no budget);
//! `filter_margins` (`true`, the social preset's: the safety filter steps in at the separation's
//! own gap from someone standing, less half a pixel, instead of 3 px from everyone);
//! `hold_standing` (ticks, 60: with `rnn` and the social preset, someone observed moving slower
//! than `standing_speed` over that many ticks is forecast at constant velocity, i.e. standing
//! on, instead of by the network; 0 never; at most 600, and the history reaches that far back);
//! `blind_ghosts` (`false`; `true`: with `rnn`, a ghost's window holds only the other ghosts as
//! neighbours, since its recording never saw this run's live agents, the robot included);
//! `causal_ghosts` (`false`; `true`: with `rnn`, a ghost's window holds only the ghosts with
//! smaller ids, those recorded before it in its room, whom alone its recording met);
//! `restart_path` (`true`; both presets: a new global path starts from where the disc is when
//! RRT* finishes, not from where it stood when RRT* began: straight to the path's second
//! waypoint when that is in sight, else joining the first leg where it passes nearest; `false`
//! keeps the leg back, as before); `quick_start` (`false`: the first global
//! path grows in batches of `rrt_per_tick` like every later one, and the disc stands for its
//! first ticks; `true` grows it in the first tick, which on validation rooms was faster but
//! touched someone more often, docs/RESULTS.md);
//! `predictor` (`cv`; `rnn` with the models from `sds train predictor` as assets: agents whose
//! goal the observation reveals are predicted by the GRU, the others at constant velocity;
//! `route`, a goal-aware forecast that steers each gem-goer along the shortest route to its gem
//! round the walls (`sds_planning::route_forecast`), with `route_hedge` (`true`: a ghost whose
//! route bends away from constant velocity is forecast both ways); or `oracle`, an analysis bound
//! that reads the ghosts' recorded future, never a default),
//! `rnn_refresh` (ticks between two network passes for one agent, 12), `rnn_near` (px; with
//! `rnn`, whoever is this near the robot is forecast afresh every `rnn_near_refresh` ticks
//! instead; social 80, faithful 0, which turns it off) and `rnn_near_refresh` (1);
//! `forecast_walls` (`false`; `true`: every forecast but the oracle's slides along the walls it
//! runs into, as the simulator moves people, instead of passing through them);
//! `space_time` (ticks, 0 by default: off; else a multiple of 9 up to 300; past the GRU's 60
//! ticks its forecast holds each neighbour's last predicted action):
//! when walking the global path at top speed would come within the gap of someone's forecast
//! within that many ticks, the MPC's references come instead from a space-time search over
//! those ticks (`sds_planning::space_time`), which may wait or step aside before the one-second
//! horizon sees the conflict; `space_time_gap` and `space_time_growth` (px beyond contact that
//! search keeps at the first step, 3, and adds per second ahead, 2).
//!
//! Every number is checked at `init`: a negative weight, a horizon of 0 or one longer than the
//! predictor's forecast refuses to play, naming the parameter.

use sds_planning::geometry::path_length;
use sds_planning::mpc::reference_along;
use sds_planning::predict::{ConstantVelocity, Prediction};
use sds_planning::{
    History, Mpc, MpcConfig, MpcProblem, MpcStatus, Obstacles, Oracle, P2, Predictor, Proxemics, Rect, RouteForecast,
    RrtConfig, RrtStar, Seen, Separation, SpaceTimeConfig, SpaceTimeGrid, State, predictor_by_name,
};
use sds_predictor::{ModelSet, PredictorModel, RnnPredictor};
use sds_sdk::{
    Action, Agent, AgentInfo, Config, GemColor, Goal, GoalKind, GoalRules, Kinematics, Motion, Observation, Vec2,
    kernel,
};

/// Ticks between two global replans triggered by a lost line of sight.
const REPLAN_COOLDOWN: u64 = 30;
/// Ticks over which too little progress counts as stuck.
const STUCK_WINDOW: u64 = 120;
/// Standing neighbours farther than this (px) do not enter the global plan.
const STANDING_RANGE: f64 = 250.0;
/// A standing neighbour this close to the next stretch of the path (px along it) blocks it.
const BLOCK_LOOKAHEAD: f64 = 150.0;
/// Gap (px beyond contact) the global plan keeps from a standing neighbour.
const STANDING_GAP: f64 = 3.0;

/// The RRT* + MPC agent's state for one episode.
pub struct RrtMpc {
    radius: f64,
    rules: GoalRules,
    gems: Vec<(GemColor, P2)>,
    map: Obstacles,
    rrt: RrtConfig,
    rrt_per_tick: usize,
    mpc: Mpc,
    predictor: Box<dyn Predictor>,
    history: History,
    seed: u64,
    replans: u64,
    goal: Option<Goal>,
    target: Option<P2>,
    target_chosen_at: u64,
    path: Vec<P2>,
    cursor: usize,
    pending: Option<RrtStar>,
    /// Whether the pending tree routes round standing neighbours (and may find no way at all).
    pending_round_people: bool,
    last_replan: u64,
    progress_mark: (u64, P2),
    last_action: (f64, f64),
    spots: Vec<P2>,
    /// Gap beyond contact (px) a reference point is moved to from a predicted neighbour; 0 keeps
    /// the references on the path.
    reference_gap: f64,
    /// A neighbour whose forecast moves less than this (px/tick, averaged over the horizon) is
    /// standing, and the global plan routes round it as round a wall; 0 never does.
    standing_speed: f64,
    /// Observed ticks over which a neighbour who moved slower than `standing_speed` is taken to
    /// go on standing: a learned forecast of them is replaced by constant velocity; 0 never is.
    hold_standing: usize,
    /// A path RRT* found from where the disc stood when it began planning starts from where the
    /// disc is now (or where it is nearest the first leg) instead of leading back first.
    restart_path: bool,
    /// The first global path is grown in one tick instead of in batches of `rrt_per_tick`.
    quick_start: bool,
    /// Forecasts are slid along the walls they run into (the oracle's are the truth already).
    forecast_walls: bool,
    /// The space-time search that replaces the path's references when walking the path would
    /// meet someone's forecast within its look-ahead; `None` when off.
    space_time: Option<(SpaceTimeConfig, SpaceTimeGrid)>,
}

fn param<T: std::str::FromStr>(config: &Config, key: &str, default: T) -> Result<T, String> {
    match config.param(key) {
        None => Ok(default),
        Some(v) => v.trim().parse().map_err(|_| format!("parameter `{key}`: cannot parse `{v}`")),
    }
}

/// A finite number of at least `min` (`min` itself allowed when `inclusive`).
fn number(config: &Config, key: &str, default: f64, min: f64, inclusive: bool) -> Result<f64, String> {
    let x: f64 = param(config, key, default)?;
    let ok = x.is_finite() && if inclusive { x >= min } else { x > min };
    if ok {
        Ok(x)
    } else {
        let bound = if inclusive { "at least" } else { "above" };
        Err(format!("parameter `{key}`: {x} must be a finite number {bound} {min}"))
    }
}

/// The QP tolerance: a finite number above 0 and at most 0.01, beyond which a "solved" step
/// would no longer be the QP's.
fn tolerance(config: &Config, default: f64) -> Result<f64, String> {
    let x = number(config, "qp_tolerance", default, 0.0, false)?;
    if x > 0.01 {
        return Err(format!("parameter `qp_tolerance`: {x} must be at most 0.01"));
    }
    Ok(x)
}

/// A count of at least `min`.
fn count(config: &Config, key: &str, default: usize, min: usize) -> Result<usize, String> {
    let x: usize = param(config, key, default)?;
    if x < min {
        return Err(format!("parameter `{key}`: {x} must be at least {min}"));
    }
    Ok(x)
}

/// Longest `hold_standing` window, ticks (10 s): the history keeps that many states per neighbour.
const LONGEST_HOLD: usize = 600;

/// Longest horizon the constant-velocity and oracle forecasts serve, ticks (5 s).
const LONGEST_HORIZON: usize = 300;

/// The MPC settings: the preset's, with every parameter the scenario gives checked and applied.
fn mpc_config(config: &Config, forecast: usize, predictor: &str) -> Result<MpcConfig, String> {
    let d = match config.param("preset").unwrap_or("social") {
        // The GRU keeps the wider gap: with the smaller one its robot was walked into twice as
        // often on validation rooms (MpcConfig::social_learned).
        "social" if predictor == "rnn" => MpcConfig::social_learned(),
        "social" => MpcConfig::social(),
        "faithful" => MpcConfig::faithful(),
        other => return Err(format!("parameter `preset`: unknown preset `{other}`; known: social, faithful")),
    };
    let horizon = count(config, "horizon", d.horizon, 1)?;
    let step = count(config, "step", d.step, 1)?;
    if horizon.saturating_mul(step) > forecast {
        return Err(format!(
            "parameter `horizon`: {horizon} steps × {step} ticks = {} ticks is longer than the `{predictor}` forecast of {forecast} ticks",
            horizon.saturating_mul(step)
        ));
    }
    let separation = match d.separation {
        Some(s) => Some(Separation {
            margin: number(config, "margin", s.margin, 0.0, true)?,
            growth: number(config, "growth", s.growth, 0.0, true)?,
            standing_margin: number(config, "standing_margin", s.standing_margin, 0.0, true)?,
            walking_speed: number(config, "walking_speed", s.walking_speed, 0.0, true)?,
            slack_weight: number(config, "slack_weight", s.slack_weight, 0.0, false)?,
            slow_margin: number(config, "slow_margin", s.slow_margin, 0.0, true)?,
            slow_growth: number(config, "slow_growth", s.slow_growth, 0.0, true)?,
            ..s
        }),
        None => None,
    };
    let proxemics = match d.proxemics {
        Some(p) => Some(Proxemics {
            weight: number(config, "proxemic_weight", p.weight, 0.0, true)?,
            front: number(config, "proxemic_front", p.front, 0.0, false)?,
            side: number(config, "proxemic_side", p.side, 0.0, false)?,
            back: number(config, "proxemic_back", p.back, 0.0, false)?,
        }),
        None => None,
    };
    Ok(MpcConfig {
        horizon,
        step,
        q_c: number(config, "q_c", d.q_c, 0.0, true)?,
        kappa: number(config, "kappa", d.kappa, 0.0, false)?,
        w_track: number(config, "w_track", d.w_track, 0.0, true)?,
        w_smooth: number(config, "w_smooth", d.w_smooth, 0.0, true)?,
        w_effort: number(config, "w_effort", d.w_effort, 0.0, true)?,
        wall_margin: number(config, "wall_margin", d.wall_margin, 0.0, true)?,
        iterations: count(config, "sqp", d.iterations, 0)?,
        trust: d.trust,
        max_agents: count(config, "max_agents", d.max_agents, 0)?,
        separation,
        proxemics,
        safety_filter: param(config, "safety_filter", d.safety_filter)?,
        warm_shift: param(config, "warm_shift", d.warm_shift)?,
        warm_trust: param(config, "warm_trust", d.warm_trust)?,
        qp_equilibrate: param(config, "qp_equilibrate", d.qp_equilibrate)?,
        qp_refine: param(config, "qp_refine", d.qp_refine)?,
        qp_tolerance: tolerance(config, d.qp_tolerance)?,
        wall_stride: count(config, "wall_stride", d.wall_stride, 1)?,
        closing_gap: number(config, "closing_gap", d.closing_gap, 0.0, true)?,
        closing_standing_gap: number(config, "closing_standing_gap", d.closing_standing_gap, 0.0, true)?,
        closing_escape: param(config, "closing_escape", d.closing_escape)?,
        row_budget: count(config, "row_budget", d.row_budget, 0)?,
        filter_margins: param(config, "filter_margins", d.filter_margins)?,
    })
}

fn p2(v: Vec2) -> P2 {
    P2::new(v.x, v.y)
}

fn v2(p: P2) -> Vec2 {
    Vec2::new(p.x, p.y)
}

fn gem_color(kind: GoalKind) -> Option<GemColor> {
    kernel::GoalKind::from(kind).gem().map(GemColor::from)
}

impl RrtMpc {
    /// The path the agent follows now, from its start to its target.
    pub fn path(&self) -> &[P2] {
        &self.path
    }

    /// The name of the predictor in use.
    pub fn predictor_name(&self) -> &'static str {
        self.predictor.name()
    }

    /// The MPC settings in use: the preset's, with the scenario's parameters applied.
    pub fn mpc_config(&self) -> &MpcConfig {
        &self.mpc.cfg
    }

    /// Where the current goal wants the agent to be.
    fn choose_target(&mut self, obs: &Observation) -> Option<P2> {
        let me = p2(obs.pose.position());
        let others: Vec<(P2, f64)> = obs.others.iter().map(|o| (p2(o.pose.position()), o.radius)).collect();
        let fixed = obs.goal.target.map(p2).or_else(|| {
            let color = gem_color(obs.goal.kind)?;
            self.gems.iter().find(|(c, _)| *c == color).map(|&(_, p)| p)
        });
        match obs.goal.kind {
            GoalKind::Isolate => {
                let far = self.rules.isolate_distance + 50.0;
                // Fewer than 20 ticks after the last choice, keep it: chasing a moving optimum never settles.
                if self.target.is_some() && obs.tick < self.target_chosen_at + 20 {
                    return self.target;
                }
                let score = |s: P2| {
                    let clear = others.iter().map(|(o, _)| o.distance(s)).fold(far, f64::min);
                    clear - 0.1 * s.distance(me)
                };
                if others.is_empty() {
                    return Some(self.target.unwrap_or(me));
                }
                let best = self.spots.iter().copied().max_by(|a, b| score(*a).total_cmp(&score(*b)))?;
                let keep = self.target.filter(|t| score(*t) >= score(best) - 15.0);
                self.target_chosen_at = obs.tick;
                Some(keep.unwrap_or(best))
            }
            GoalKind::Socialize => {
                let (o, r) = others.first().copied()?;
                let gap = (self.rules.socialize_distance * 0.6)
                    .max(self.radius + r + 12.0)
                    .min(self.rules.socialize_distance - 5.0);
                let away = me - o;
                let dir = if away.length() > 1e-6 { away * (1.0 / away.length()) } else { P2::new(1.0, 0.0) };
                let spot = o + dir * gap;
                self.map.nearest_free(spot)
            }
            _ => fixed,
        }
    }

    /// Starts, continues or adopts global plans; bounded work per tick. `standing` are the
    /// neighbours predicted to stand still (centre, radius).
    fn update_plan(&mut self, tick: u64, me: P2, target: P2, standing: &[(P2, f64)]) {
        let end_moved = self.path.last().is_none_or(|e| e.distance(target) > 10.0);
        let pending_stale = self.pending.as_ref().is_some_and(|t| t.goal().distance(target) > 10.0);
        if pending_stale {
            self.pending = None;
        }
        let next = self.path.get(self.cursor + 1).copied();
        let blind = next.is_some_and(|n| !self.map.segment_free(me, n) && !self.map.segment_free(me, target));
        let stuck = tick >= self.progress_mark.0 + STUCK_WINDOW && me.distance(self.progress_mark.1) < 4.0;
        if stuck || tick >= self.progress_mark.0 + STUCK_WINDOW {
            self.progress_mark = (tick, me);
        }
        let cooled = tick >= self.last_replan + REPLAN_COOLDOWN;
        let far = me.distance(target) > self.rules.reach_distance;
        // Someone standing on the next stretch of the path: the MPC alone would queue behind
        // them for as long as they stand (its horizon is one second), so the path goes round.
        let slow = self.last_action.0.abs() < 0.5;
        let blocked = slow && far && cooled && !end_moved && self.pending.is_none() && self.path_blocked(me, standing);
        if self.pending.is_none() && (end_moved || (far && cooled && (blind || stuck || blocked))) {
            self.start_plan(tick, me, target, standing);
        }
        if let Some(tree) = self.pending.as_mut() {
            let left = self.rrt.iterations.saturating_sub(tree.iterations());
            // With no path yet the disc can only stand while the tree grows in batches, so the
            // first tree grows in one tick; later ones grow while the old path is followed.
            let batch = if self.quick_start && self.path.is_empty() { left } else { left.min(self.rrt_per_tick) };
            tree.run(batch);
            if tree.iterations() >= self.rrt.iterations {
                let found = tree.path();
                self.pending = None;
                match found {
                    Some(p) => self.adopt(me, p.waypoints),
                    // No way round the people standing there (a passage they fill): keep the
                    // old path and wait, or, with no path at all, plan round the walls only.
                    None if self.pending_round_people && self.path.is_empty() => {
                        self.start_plan(tick, me, target, &[]);
                    }
                    None => {}
                }
            }
        }
    }

    /// Whether a standing neighbour is within reach of the path's next [`BLOCK_LOOKAHEAD`] px.
    fn path_blocked(&self, me: P2, standing: &[(P2, f64)]) -> bool {
        if standing.is_empty() {
            return false;
        }
        let mut from = me;
        let mut left = BLOCK_LOOKAHEAD;
        for &to in self.path.iter().skip(self.cursor + 1) {
            let len = from.distance(to);
            let end = if len > left { from + (to - from) * (left / len) } else { to };
            if standing.iter().any(|&(a, r)| segment_distance(a, from, end) < self.radius + r + STANDING_GAP) {
                return true;
            }
            left -= len;
            if left <= 0.0 {
                break;
            }
            from = to;
        }
        false
    }

    /// The planning map with each standing neighbour as a square obstacle whose grown size keeps
    /// [`STANDING_GAP`] beyond contact.
    fn map_round(&self, standing: &[(P2, f64)]) -> Obstacles {
        let mut walls = self.map.walls.clone();
        for &(a, r) in standing {
            let half = (self.radius + r + STANDING_GAP - self.map.clearance).max(1.0);
            walls.push(Rect { min: P2::new(a.x - half, a.y - half), max: P2::new(a.x + half, a.y + half) });
        }
        Obstacles::new(self.map.width, self.map.height, walls, self.map.clearance)
    }

    fn start_plan(&mut self, tick: u64, me: P2, target: P2, standing: &[(P2, f64)]) {
        self.last_replan = tick;
        let people = self.map_round(standing);
        // Someone standing on the target itself: the plan cannot end there, so it ignores people.
        let round_people = !standing.is_empty() && people.point_free(target);
        let map = if round_people { &people } else { &self.map };
        let (Some(start), Some(goal)) = (map.nearest_free(me), map.nearest_free(target)) else {
            self.path = vec![me, target];
            self.cursor = 0;
            return;
        };
        if map.segment_free(start, goal) {
            self.adopt(me, vec![start, goal]);
            return;
        }
        self.replans += 1;
        let cfg = RrtConfig { seed: self.seed ^ self.replans.wrapping_mul(0x9E37_79B9_7F4A_7C15), ..self.rrt.clone() };
        self.pending = RrtStar::new(map, start, goal, cfg);
        self.pending_round_people = round_people;
        if self.pending.is_none() && round_people {
            return self.start_plan(tick, me, target, &[]);
        }
        if self.path.last().is_none_or(|e| e.distance(target) > 10.0) {
            // The old path leads elsewhere: stand until the tree is grown.
            self.path.clear();
            self.cursor = 0;
        }
    }

    fn adopt(&mut self, me: P2, mut waypoints: Vec<P2>) {
        // RRT* plans over several ticks from where the disc stood when it began, and the disc
        // has moved on since. A path that first led back to that spot put the first references
        // behind the disc, and the MPC then found "turn a little, wait one step, then go" again
        // every tick, standing until the stuck check replanned (3 s, in a tenth of the crossings
        // of an empty room). From where the disc is, go straight for the second waypoint, or,
        // where a corner hides it, join the first leg where it passes nearest.
        if self.restart_path && waypoints.len() >= 2 {
            let (a, b) = (waypoints[0], waypoints[1]);
            waypoints[0] = if self.map.segment_free(me, b) { me } else { nearest_on_segment(me, a, b) };
        }
        if waypoints.first().is_some_and(|s| s.distance(me) > 1e-6) {
            waypoints.insert(0, me);
        }
        self.path = waypoints;
        self.cursor = 0;
    }

    fn observe_others(&mut self, obs: &Observation) {
        let seen = obs.others.iter().map(|o| {
            let last_action = match o.last_action {
                Some(Motion::Unicycle(a)) => Some((a.v_p, a.v_r)),
                _ => None,
            };
            let state = State { x: o.pose.x, y: o.pose.y, theta: o.pose.theta };
            let goal = o.goal.and_then(social_goal);
            (o.id, Seen { tick: obs.tick, state, last_action, radius: o.radius, goal, ghost: o.ghost })
        });
        self.history.observe(obs.tick, seen);
        let last_action = match obs.last_action {
            Some(Motion::Unicycle(a)) => Some((a.v_p, a.v_r)),
            _ => None,
        };
        let state = State { x: obs.pose.x, y: obs.pose.y, theta: obs.pose.theta };
        let goal = social_goal(obs.goal.kind);
        self.history.observe_self(Seen { tick: obs.tick, state, last_action, radius: self.radius, goal, ghost: false });
    }
}

/// The `predictor` parameter: `cv`, `oracle` with the host's ghost tracks, or `rnn` with every
/// asset read as a model (per goal or goal-conditioned); also how many past ticks per agent the
/// predictor needs and how many ticks ahead it forecasts.
fn predictor_from_config(config: &Config) -> Result<(Box<dyn Predictor>, usize, usize), String> {
    let name = config.param("predictor").unwrap_or("cv");
    // Read whatever the predictor, so a bad value is an error even where it would not act. Off by
    // default: on validation rooms it changed nothing beyond noise (docs/RESULTS.md, "Eighth round").
    let blind: bool = param(config, "blind_ghosts", false)?;
    let causal: bool = param(config, "causal_ghosts", false)?;
    // On by default: the route forecast alone made more contacts than constant velocity on the
    // Fig. 3 validation rooms, hedged for ghosts it made fewer (docs/RESULTS.md, "Eighteenth round").
    let hedge: bool = param(config, "route_hedge", true)?;
    if name == "oracle" {
        let asset = config.assets.iter().find(|a| a.name == "oracle-ghosts").ok_or(
            "predictor `oracle` needs the ghosts' recordings, which the host attaches only to agents \
             with `predictor = \"oracle\"` in sds run, tournaments and sessions",
        )?;
        let oracle = Oracle::from_bytes(&asset.data).map_err(|e| e.to_string())?;
        return Ok((Box::new(oracle), 0, LONGEST_HORIZON));
    }
    if name == "route" {
        let walls = config.map.walls.iter().map(|w| Rect { min: p2(w.min), max: p2(w.max) }).collect();
        let gems = config
            .map
            .gems
            .iter()
            .map(|g| (kernel::GoalKind::reach(kernel::GemColor::from(g.color)), p2(g.position)))
            .collect();
        let route = RouteForecast::new(config.map.width, config.map.height, walls, gems).hedged(hedge);
        return Ok((Box::new(route), 0, LONGEST_HORIZON));
    }
    if name != "rnn" {
        let p = predictor_by_name(name).ok_or_else(|| {
            format!("parameter `predictor`: unknown predictor `{name}`; known: cv, route, rnn, oracle")
        })?;
        return Ok((p, 0, LONGEST_HORIZON));
    }
    if config.assets.is_empty() {
        return Err("predictor `rnn` needs model weights: give the agent `assets = { model = \"FILE.safetensors\" }` \
                    (from `sds train predictor`)"
            .into());
    }
    let mut models = ModelSet::new();
    for asset in &config.assets {
        let model = PredictorModel::from_bytes(&asset.data).map_err(|e| format!("asset `{}`: {e}", asset.name))?;
        models.insert(model);
    }
    let ticks = models.history_ticks() + 1;
    let forecast = models.horizon_ticks();
    // Each agent passes through the network every `rnn_refresh` ticks, staggered by id; in between
    // its cached forecast is shifted and rolled out from its newest pose (12 ticks: two MPC steps
    // of the social preset, one of the faithful). Chosen on validation rooms (docs/RESULTS.md,
    // "Fourteenth round"): with the social preset, whoever is within `rnn_near` px (80: a second
    // of walking and two bodies) is forecast afresh every `rnn_near_refresh` ticks (1), because a
    // forecast eleven ticks old is worse than constant velocity right where it matters, beside
    // the robot. The faithful preset keeps the paper's forecasts: 0 turns it off.
    let refresh = count(config, "rnn_refresh", 12, 1)?;
    let faithful = config.param("preset").is_some_and(|p| p.trim() == "faithful");
    let near = number(config, "rnn_near", if faithful { 0.0 } else { 80.0 }, 0.0, true)?;
    let near_refresh = count(config, "rnn_near_refresh", 1, 1)?;
    Ok((
        Box::new(
            RnnPredictor::with_refresh(models, refresh)
                .near_refresh(near, near_refresh)
                .blind_ghosts(blind)
                .causal_ghosts(causal),
        ),
        ticks,
        forecast,
    ))
}

/// Moves each reference point that a predicted neighbour will occupy at that step sideways off
/// the path, to the side away from the neighbour (left when it stands exactly on the path), so
/// the plan is led round someone standing on the path instead of queueing behind them for ever.
fn shift_reference(
    mut reference: Vec<P2>,
    me: P2,
    others: &[sds_planning::Prediction],
    // The agent's radius plus the gap to keep beyond contact.
    radius: f64,
    step: usize,
) -> Vec<P2> {
    let mut prev = me;
    for (i, r) in reference.iter_mut().enumerate() {
        let along = *r - prev;
        prev = *r;
        let len = along.length();
        if len < 1e-9 {
            continue;
        }
        let (dir, left) = (along * (1.0 / len), P2::new(-along.y / len, along.x / len));
        for o in others {
            let Some(&a) = o.positions.get(((i + 1) * step).saturating_sub(1)) else { continue };
            let need = radius + o.radius;
            let off = *r - a;
            if off.length() >= need {
                continue;
            }
            let side = off.dot(left);
            let sign = if side >= 0.0 { 1.0 } else { -1.0 };
            // Keep the point's progress along the path; move it just clear of the neighbour.
            let ahead = off.dot(dir);
            let lateral = (need * need - ahead * ahead).max(0.0).sqrt();
            *r = a + dir * ahead + left * (sign * lateral);
        }
    }
    reference
}

/// The `space_time` parameters: `None` when off (0, the default).
///
/// The search may look past a learned forecast: the GRU's predictor holds each neighbour's last
/// predicted action beyond its 60 ticks. With it a 90-tick search was safer in some validation
/// rooms and less safe in others, no safer over twenty (docs/RESULTS.md, "Twentieth round"). Its
/// limit is the longest forecast the other predictors serve.
fn space_time_config(config: &Config) -> Result<Option<SpaceTimeConfig>, String> {
    let d = SpaceTimeConfig::default();
    let ticks = count(config, "space_time", 0, 0)?;
    let gap = number(config, "space_time_gap", d.gap, 0.0, true)?;
    let growth = number(config, "space_time_growth", d.growth, 0.0, true)?;
    if ticks == 0 {
        return Ok(None);
    }
    if ticks % d.step != 0 {
        return Err(format!(
            "parameter `space_time`: {ticks} ticks must be a multiple of the search's step, {}",
            d.step
        ));
    }
    if ticks > LONGEST_HORIZON {
        return Err(format!(
            "parameter `space_time`: {ticks} ticks must be at most {LONGEST_HORIZON} (5 s, the longest forecast)"
        ));
    }
    Ok(Some(SpaceTimeConfig { steps: ticks / d.step, gap, growth, ..d }))
}

/// The MPC's references from a space-time plan, one per MPC step, and the plan's positions, when
/// walking the global path at top speed would come within the search's gap of someone's
/// forecast; `None` when it would not (the path's own references stand) or no plan is found.
#[allow(clippy::too_many_arguments)]
fn space_time_reference(
    st: &SpaceTimeConfig,
    grid: &mut SpaceTimeGrid,
    path: &[P2],
    cursor: usize,
    state: State,
    radius: f64,
    target: P2,
    arrive: f64,
    others: &[Prediction],
    steps: usize,
    step: usize,
) -> Option<(Vec<P2>, Vec<P2>)> {
    let me = P2::new(state.x, state.y);
    let mut walk = vec![me];
    let mut cursor = cursor;
    walk.extend(reference_along(path, me, &mut cursor, st.speed * st.step as f64, st.steps));
    if grid.route_clear(st, &walk, radius, others) {
        return None;
    }
    if grid.target().is_none_or(|t| t.distance(target) > 10.0) {
        grid.set_target(target);
    }
    let plan = grid.plan(st, state, radius, arrive, others)?;
    let reference = (1..=steps).map(|i| plan.at((i * step) as f64, st.step)).collect();
    Some((reference, plan.positions))
}

/// Mean distance per tick along a forecast, px/tick.
fn mean_speed(positions: &[P2]) -> f64 {
    if positions.len() < 2 {
        return 0.0;
    }
    positions.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>() / (positions.len() - 1) as f64
}

/// The point of the segment `a`-`b` nearest `p`.
fn nearest_on_segment(p: P2, a: P2, b: P2) -> P2 {
    let ab = b - a;
    let len2 = ab.length_sq();
    let t = if len2 > 1e-12 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    a + ab * t
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: P2, a: P2, b: P2) -> f64 {
    p.distance(nearest_on_segment(p, a, b))
}

/// The goal a learned predictor conditions on; a point goal has no social meaning.
fn social_goal(kind: GoalKind) -> Option<kernel::GoalKind> {
    Some(kernel::GoalKind::from(kind)).filter(|g| g.social_index().is_some())
}

/// Every parameter rrt-mpc reads. Any other name refuses to play, so a misspelt parameter (or one a
/// newer build knows) is an error naming it instead of a default silently kept.
pub const PARAMETERS: [&str; 53] = [
    "blind_ghosts",
    "causal_ghosts",
    "clearance",
    "closing_escape",
    "closing_gap",
    "closing_standing_gap",
    "filter_margins",
    "forecast_walls",
    "growth",
    "hold_standing",
    "horizon",
    "iterations",
    "kappa",
    "margin",
    "max_agents",
    "predictor",
    "preset",
    "proxemic_back",
    "proxemic_front",
    "proxemic_side",
    "proxemic_weight",
    "q_c",
    "qp_equilibrate",
    "qp_refine",
    "qp_tolerance",
    "quick_start",
    "reference_gap",
    "restart_path",
    "rnn_near",
    "rnn_near_refresh",
    "rnn_refresh",
    "row_budget",
    "route_hedge",
    "rrt_per_tick",
    "safety_filter",
    "slack_weight",
    "slow_growth",
    "slow_margin",
    "space_time",
    "space_time_gap",
    "space_time_growth",
    "sqp",
    "standing_margin",
    "standing_speed",
    "step",
    "w_effort",
    "w_smooth",
    "w_track",
    "walking_speed",
    "wall_margin",
    "wall_stride",
    "warm_shift",
    "warm_trust",
];

impl Agent for RrtMpc {
    fn init(config: Config) -> Result<Self, String> {
        if !matches!(config.kinematics, Kinematics::Unicycle) {
            return Err("rrt-mpc drives a unicycle; grid kinematics is not supported".into());
        }
        config.refuse_unknown_params(&PARAMETERS)?;
        let (predictor, history_ticks, forecast) = predictor_from_config(&config)?;
        let mpc_cfg = mpc_config(&config, forecast, predictor.name())?;
        let rrt =
            RrtConfig { iterations: count(&config, "iterations", 2000, 1)?, seed: config.seed, ..RrtConfig::default() };
        let clearance = config.radius + number(&config, "clearance", 5.0, 0.0, true)?;
        let walls = config
            .map
            .walls
            .iter()
            .map(|w| Rect { min: P2::new(w.min.x, w.min.y), max: P2::new(w.max.x, w.max.y) })
            .collect();
        let map = Obstacles::new(config.map.width, config.map.height, walls, clearance);
        let spacing = 30.0;
        let spots = (0..(config.map.width / spacing) as usize)
            .flat_map(|i| (0..(config.map.height / spacing) as usize).map(move |j| (i, j)))
            .map(|(i, j)| P2::new((i as f64 + 0.5) * spacing, (j as f64 + 0.5) * spacing))
            .filter(|p| map.point_free(*p))
            .collect();
        let horizon_ticks = mpc_cfg.horizon * mpc_cfg.step;
        let space_time = space_time_config(&config)?.map(|c| {
            let grid = SpaceTimeGrid::new(&map, config.radius, c.cell);
            (c, grid)
        });
        let hold_standing = count(&config, "hold_standing", 60, 0)?;
        if hold_standing > LONGEST_HOLD {
            return Err(format!(
                "parameter `hold_standing`: {hold_standing} ticks must be at most {LONGEST_HOLD} (10 s of history per neighbour)"
            ));
        }
        // The hold compares a neighbour's position `hold_standing` ticks ago with now, so where it
        // acts the history must reach that far back, or nobody would ever be held.
        let holds = mpc_cfg.separation.is_some() && predictor.name() == "rnn";
        let held_back = if holds { hold_standing + 1 } else { 0 };
        let mut agent = RrtMpc {
            radius: config.radius,
            rules: config.rules,
            gems: config.map.gems.iter().map(|g| (g.color, p2(g.position))).collect(),
            map,
            rrt,
            rrt_per_tick: count(&config, "rrt_per_tick", 300, 1)?,
            mpc: Mpc::new(mpc_cfg),
            predictor,
            history: History::new(horizon_ticks.clamp(8, 64).max(history_ticks).max(held_back)),
            seed: config.seed,
            replans: 0,
            goal: None,
            target: None,
            target_chosen_at: 0,
            path: Vec::new(),
            cursor: 0,
            pending: None,
            pending_round_people: false,
            last_replan: 0,
            progress_mark: (0, P2::new(f64::NAN, f64::NAN)),
            last_action: (0.0, 0.0),
            spots,
            reference_gap: number(&config, "reference_gap", 12.0, 0.0, true)?,
            standing_speed: number(&config, "standing_speed", 0.2, 0.0, true)?,
            hold_standing,
            restart_path: param(&config, "restart_path", true)?,
            quick_start: param(&config, "quick_start", false)?,
            forecast_walls: param(&config, "forecast_walls", false)?,
            space_time,
        };
        agent.goal = Some(config.goal);
        Ok(agent)
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new(
            "rrt-mpc",
            env!("CARGO_PKG_VERSION"),
            "rrt* global path, mpc local control, predicted neighbours",
        )
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let me = p2(obs.pose.position());
        if !self.progress_mark.1.is_finite() {
            self.progress_mark = (obs.tick, me);
        }
        self.observe_others(obs);
        let same =
            |a: &Goal, b: &Goal| a.kind == b.kind && a.target.map(|t| (t.x, t.y)) == b.target.map(|t| (t.x, t.y));
        if !self.goal.as_ref().is_some_and(|g| same(g, &obs.goal)) {
            self.goal = Some(obs.goal);
            self.target = None;
            self.target_chosen_at = 0;
        }
        let Some(target) = self.choose_target(obs) else {
            self.last_action = (0.0, 0.0);
            return Action::stop();
        };
        if self.target.is_none_or(|t| t.distance(target) > 1e-9) {
            self.target = Some(target);
        }
        let (steps, step) = (self.mpc.cfg.horizon, self.mpc.cfg.step);
        let look_ahead = self.space_time.as_ref().map_or(0, |(c, _)| c.ticks()).max(steps * step);
        let mut predictions = self.predictor.predict(&self.history, look_ahead);
        // The faithful preset keeps the paper's forecasts as they come.
        if self.hold_standing > 0 && self.mpc.cfg.separation.is_some() && self.predictor.name() == "rnn" {
            self.hold_the_standing(&mut predictions, steps * step);
        }
        if self.forecast_walls && self.predictor.name() != "oracle" {
            for p in &mut predictions {
                p.slide_along_walls(&self.map);
            }
        }
        predictions.sort_by(|a, b| {
            let da = a.positions.first().map_or(f64::INFINITY, |p| p.distance(me));
            let db = b.positions.first().map_or(f64::INFINITY, |p| p.distance(me));
            da.total_cmp(&db).then(a.id.cmp(&b.id))
        });
        predictions.truncate(self.mpc.cfg.max_agents);
        // The space-time search reads the long forecasts; the MPC and the rest its own horizon's.
        let long = if look_ahead > steps * step {
            let long = predictions.clone();
            for p in &mut predictions {
                p.positions.truncate(steps * step);
                p.actions.truncate(steps * step);
            }
            long
        } else {
            Vec::new()
        };
        // The faithful preset is the paper's planner: its global path ignores people.
        let standing: Vec<(P2, f64)> = if self.mpc.cfg.separation.is_some() {
            predictions
                .iter()
                .filter(|o| o.positions.first().is_some_and(|a| a.distance(me) < STANDING_RANGE))
                .filter(|o| mean_speed(&o.positions[..o.positions.len().min(steps * step)]) < self.standing_speed)
                .map(|o| (o.positions[0], o.radius))
                .collect()
        } else {
            Vec::new()
        };
        self.update_plan(obs.tick, me, target, &standing);
        if self.path.is_empty() {
            self.last_action = (0.0, 0.0);
            self.mpc.reset();
            return Action::stop();
        }

        let cfg = &self.mpc.cfg;
        let spacing = 2.0 * step as f64;
        let reference = reference_along(&self.path, me, &mut self.cursor, spacing, steps);
        let state = State { x: obs.pose.x, y: obs.pose.y, theta: obs.pose.theta };
        let timed = match self.space_time.as_mut() {
            Some((st, grid)) => {
                let others = if long.is_empty() { &predictions } else { &long };
                space_time_reference(
                    st,
                    grid,
                    &self.path,
                    self.cursor,
                    state,
                    self.radius,
                    target,
                    self.rules.reach_distance,
                    others,
                    steps,
                    step,
                )
            }
            None => None,
        };
        let reference = match timed.clone() {
            Some((r, _)) => r,
            None if cfg.separation.is_some() && self.reference_gap > 0.0 => {
                shift_reference(reference, me, &predictions, self.radius + self.reference_gap, step)
            }
            None => reference,
        };
        let problem = MpcProblem {
            state,
            last_action: self.last_action,
            radius: self.radius,
            reference: &reference,
            map: &self.map,
            others: &predictions,
        };
        let out = self.mpc.solve(&problem);
        if out.status == MpcStatus::Fallback {
            sds_sdk::log(sds_sdk::LogLevel::Debug, "mpc fell back to braking");
        }
        self.last_action = out.action;

        let mut plan = vec![v2(me)];
        plan.extend(self.path.iter().skip(self.cursor + 1).map(|&p| v2(p)));
        let mut action = Action::unicycle(out.action.0, out.action.1).with_debug("plan", plan);
        for p in &predictions {
            let pts: Vec<Vec2> = p.positions.iter().step_by(3).map(|&q| v2(q)).collect();
            action = action.with_debug("prediction", pts);
        }
        if let Some((_, plan)) = timed {
            action = action.with_debug("space-time", plan.into_iter().map(v2).collect());
        }
        action.with_debug("mpc", out.trajectory.iter().step_by(2).map(|&q| v2(q)).collect())
    }
}

impl RrtMpc {
    /// Replaces the forecast of everyone observed standing over the last `hold_standing` ticks by
    /// constant velocity (standing on).
    fn hold_the_standing(&self, predictions: &mut [Prediction], horizon: usize) {
        let window = self.hold_standing;
        let at = |s: State| P2::new(s.x, s.y);
        let still: Vec<u32> = self
            .history
            .current()
            .filter(|(_, t)| {
                let last = t[t.len() - 1];
                t.len() > window
                    && t[t.len() - 1 - window..].windows(2).all(|w| w[1].tick == w[0].tick + 1)
                    && at(t[t.len() - 1 - window].state).distance(at(last.state)) < self.standing_speed * window as f64
            })
            .map(|(id, _)| id)
            .collect();
        if still.is_empty() {
            return;
        }
        let cv = ConstantVelocity.predict(&self.history, horizon);
        for p in predictions.iter_mut().filter(|p| still.contains(&p.id)) {
            if let Some(c) = cv.iter().find(|c| c.id == p.id) {
                *p = c.clone();
            }
        }
    }

    /// Length of the current global path.
    pub fn path_length(&self) -> f64 {
        path_length(&self.path)
    }
}

sds_sdk::export_agent!(RrtMpc);
