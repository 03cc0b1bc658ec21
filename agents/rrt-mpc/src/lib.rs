//! The paper's pipeline 1 (Sec. III-D) as a bundled agent: RRT* plans a global path over the
//! static map, MPC follows it while keeping clear of walls and of the others, whose motion a
//! [`Predictor`] (by default the constant-velocity baseline) forecasts.
//!
//! Global planning is spread over ticks (`rrt_per_tick` iterations each) so that no `act` call
//! exceeds its fuel budget; the config carries no spawn pose, so even the first plan starts in
//! the first `act`, and the agent stands until it is ready (a fraction of a second).
//!
//! Parameters (all optional): `iterations` (2000), `rrt_per_tick` (300), `horizon` (MPC steps,
//! 5), `step` (ticks per MPC step, 12), `q_c` (5), `kappa` (1), `w_track`, `w_smooth`, `w_effort`,
//! `wall_margin` (px), `sqp` (QP solves per tick), `clearance` (px beyond the radius that the
//! global path keeps from walls, 5), `max_agents` (11), `predictor` (`cv`, or `rnn` with the
//! models from `sds train predictor` as assets: agents whose goal the observation reveals are
//! predicted by the GRU, the others at constant velocity), `rnn_refresh` (ticks between two
//! network passes for one agent, 12).

use sds_planning::geometry::path_length;
use sds_planning::mpc::reference_along;
use sds_planning::{
    History, Mpc, MpcConfig, MpcProblem, MpcStatus, Obstacles, P2, Predictor, Rect, RrtConfig, RrtStar, Seen,
    SocialGoal, State, predictor_by_name,
};
use sds_predictor::{ModelSet, PredictorModel, RnnPredictor};
use sds_sdk::{
    Action, Agent, AgentInfo, Config, GemColor, Goal, GoalKind, GoalRules, Kinematics, Motion, Observation, Vec2,
};

/// Ticks between two global replans triggered by a lost line of sight.
const REPLAN_COOLDOWN: u64 = 30;
/// Ticks over which too little progress counts as stuck.
const STUCK_WINDOW: u64 = 120;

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
    last_replan: u64,
    progress_mark: (u64, P2),
    last_action: (f64, f64),
    spots: Vec<P2>,
}

fn param<T: std::str::FromStr>(config: &Config, key: &str, default: T) -> Result<T, String> {
    match config.param(key) {
        None => Ok(default),
        Some(v) => v.trim().parse().map_err(|_| format!("parameter `{key}`: cannot parse `{v}`")),
    }
}

fn p2(v: Vec2) -> P2 {
    P2::new(v.x, v.y)
}

fn v2(p: P2) -> Vec2 {
    Vec2::new(p.x, p.y)
}

fn gem_color(kind: GoalKind) -> Option<GemColor> {
    match kind {
        GoalKind::BlueGem => Some(GemColor::Blue),
        GoalKind::GreenGem => Some(GemColor::Green),
        GoalKind::RedGem => Some(GemColor::Red),
        _ => None,
    }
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
                    let clear = others.iter().map(|(o, _)| o.dist(s)).fold(far, f64::min);
                    clear - 0.1 * s.dist(me)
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
                let dir = if away.norm() > 1e-6 { away * (1.0 / away.norm()) } else { P2::new(1.0, 0.0) };
                let spot = o + dir * gap;
                self.map.nearest_free(spot)
            }
            _ => fixed,
        }
    }

    /// Starts, continues or adopts global plans; bounded work per tick.
    fn update_plan(&mut self, tick: u64, me: P2, target: P2) {
        let end_moved = self.path.last().is_none_or(|e| e.dist(target) > 10.0);
        let pending_stale = self.pending.as_ref().is_some_and(|t| t.goal().dist(target) > 10.0);
        if pending_stale {
            self.pending = None;
        }
        let next = self.path.get(self.cursor + 1).copied();
        let blind = next.is_some_and(|n| !self.map.segment_free(me, n) && !self.map.segment_free(me, target));
        let stuck = tick >= self.progress_mark.0 + STUCK_WINDOW && me.dist(self.progress_mark.1) < 4.0;
        if stuck || tick >= self.progress_mark.0 + STUCK_WINDOW {
            self.progress_mark = (tick, me);
        }
        let cooled = tick >= self.last_replan + REPLAN_COOLDOWN;
        let far = me.dist(target) > self.rules.reach_distance;
        if self.pending.is_none() && (end_moved || (far && cooled && (blind || stuck))) {
            self.start_plan(tick, me, target);
        }
        if let Some(tree) = self.pending.as_mut() {
            let left = self.rrt.iterations.saturating_sub(tree.iterations());
            tree.run(left.min(self.rrt_per_tick));
            if tree.iterations() >= self.rrt.iterations {
                if let Some(p) = tree.path() {
                    self.adopt(me, p.waypoints);
                }
                self.pending = None;
            }
        }
    }

    fn start_plan(&mut self, tick: u64, me: P2, target: P2) {
        self.last_replan = tick;
        let (Some(start), Some(goal)) = (self.map.nearest_free(me), self.map.nearest_free(target)) else {
            self.path = vec![me, target];
            self.cursor = 0;
            return;
        };
        if self.map.segment_free(start, goal) {
            self.adopt(me, vec![start, goal]);
            return;
        }
        self.replans += 1;
        let cfg = RrtConfig { seed: self.seed ^ self.replans.wrapping_mul(0x9E37_79B9_7F4A_7C15), ..self.rrt.clone() };
        self.pending = RrtStar::new(&self.map, start, goal, cfg);
        if self.path.last().is_none_or(|e| e.dist(target) > 10.0) {
            // The old path leads elsewhere: stand until the tree is grown.
            self.path.clear();
            self.cursor = 0;
        }
    }

    fn adopt(&mut self, me: P2, mut waypoints: Vec<P2>) {
        if waypoints.first().is_some_and(|s| s.dist(me) > 1e-6) {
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
            (o.id, Seen { tick: obs.tick, state, last_action, radius: o.radius, goal: o.goal.and_then(social_goal) })
        });
        self.history.observe(obs.tick, seen);
        let last_action = match obs.last_action {
            Some(Motion::Unicycle(a)) => Some((a.v_p, a.v_r)),
            _ => None,
        };
        let state = State { x: obs.pose.x, y: obs.pose.y, theta: obs.pose.theta };
        let goal = social_goal(obs.goal.kind);
        self.history.observe_self(Seen { tick: obs.tick, state, last_action, radius: self.radius, goal });
    }
}

/// The `predictor` parameter: `cv`, or `rnn` with every asset read as a model (per goal or
/// goal-conditioned); also how many past ticks per agent the predictor needs.
fn predictor_from_config(config: &Config) -> Result<(Box<dyn Predictor>, usize), String> {
    let name = config.param("predictor").unwrap_or("cv");
    if name != "rnn" {
        let p = predictor_by_name(name).ok_or_else(|| format!("unknown predictor `{name}`; known: cv, rnn"))?;
        return Ok((p, 0));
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
    // Each agent passes through the network every `rnn_refresh` ticks, staggered by id; in between
    // its cached forecast is shifted and rolled out from its newest pose. 12 ticks is one MPC step.
    let refresh = param(config, "rnn_refresh", 12usize)?.max(1);
    Ok((Box::new(RnnPredictor::with_refresh(models, refresh)), ticks))
}

/// The goal a learned predictor conditions on; a point goal has no social meaning.
fn social_goal(kind: GoalKind) -> Option<SocialGoal> {
    match kind {
        GoalKind::BlueGem => Some(SocialGoal::BlueGem),
        GoalKind::GreenGem => Some(SocialGoal::GreenGem),
        GoalKind::RedGem => Some(SocialGoal::RedGem),
        GoalKind::Isolate => Some(SocialGoal::Isolate),
        GoalKind::Socialize => Some(SocialGoal::Socialize),
        GoalKind::Point => None,
    }
}

impl Agent for RrtMpc {
    fn init(config: Config) -> Result<Self, String> {
        if !matches!(config.kinematics, Kinematics::Unicycle) {
            return Err("rrt-mpc drives a unicycle; grid kinematics is not supported".into());
        }
        let (predictor, history_ticks) = predictor_from_config(&config)?;
        let d = MpcConfig::default();
        let mpc_cfg = MpcConfig {
            horizon: param(&config, "horizon", d.horizon)?.max(1),
            step: param(&config, "step", d.step)?.max(1),
            q_c: param(&config, "q_c", d.q_c)?,
            kappa: param(&config, "kappa", d.kappa)?,
            w_track: param(&config, "w_track", d.w_track)?,
            w_smooth: param(&config, "w_smooth", d.w_smooth)?,
            w_effort: param(&config, "w_effort", d.w_effort)?,
            wall_margin: param(&config, "wall_margin", d.wall_margin)?,
            iterations: param(&config, "sqp", d.iterations)?,
            trust: d.trust,
            max_agents: param(&config, "max_agents", d.max_agents)?,
        };
        let rrt = RrtConfig {
            iterations: param(&config, "iterations", 2000usize)?,
            seed: config.seed,
            ..RrtConfig::default()
        };
        let clearance = config.radius + param(&config, "clearance", 5.0f64)?;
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
        let mut agent = RrtMpc {
            radius: config.radius,
            rules: config.rules,
            gems: config.map.gems.iter().map(|g| (g.color, p2(g.position))).collect(),
            map,
            rrt,
            rrt_per_tick: param(&config, "rrt_per_tick", 300usize)?.max(1),
            mpc: Mpc::new(mpc_cfg),
            predictor,
            history: History::new(horizon_ticks.clamp(8, 64).max(history_ticks)),
            seed: config.seed,
            replans: 0,
            goal: None,
            target: None,
            target_chosen_at: 0,
            path: Vec::new(),
            cursor: 0,
            pending: None,
            last_replan: 0,
            progress_mark: (0, P2::new(f64::NAN, f64::NAN)),
            last_action: (0.0, 0.0),
            spots,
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
        if self.target.is_none_or(|t| t.dist(target) > 1e-9) {
            self.target = Some(target);
        }
        self.update_plan(obs.tick, me, target);
        if self.path.is_empty() {
            self.last_action = (0.0, 0.0);
            self.mpc.reset();
            return Action::stop();
        }

        let cfg = &self.mpc.cfg;
        let (steps, step) = (cfg.horizon, cfg.step);
        let spacing = 2.0 * step as f64;
        let reference = reference_along(&self.path, me, &mut self.cursor, spacing, steps);
        let mut predictions = self.predictor.predict(&self.history, steps * step);
        predictions.sort_by(|a, b| {
            let da = a.positions.first().map_or(f64::INFINITY, |p| p.dist(me));
            let db = b.positions.first().map_or(f64::INFINITY, |p| p.dist(me));
            da.total_cmp(&db).then(a.id.cmp(&b.id))
        });
        predictions.truncate(cfg.max_agents);
        let state = State { x: obs.pose.x, y: obs.pose.y, theta: obs.pose.theta };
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
        action.with_debug("mpc", out.trajectory.iter().step_by(2).map(|&q| v2(q)).collect())
    }
}

impl RrtMpc {
    /// Length of the current global path.
    pub fn path_length(&self) -> f64 {
        path_length(&self.path)
    }
}

sds_sdk::export_agent!(RrtMpc);
