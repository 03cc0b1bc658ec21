//! The world state and the fixed-timestep `step`: motion, walls, ghosts, contacts, goals, metrics.
//!
//! All state lives in [`World`] and is passed to [`step`] explicitly, so a cloned world is a
//! snapshot that continues identically.

use std::sync::Arc;

use crate::agent::{
    ActOutput, AgentFault, FaultKind, KeyEvent, MAX_DEBUG_POINTS, MAX_DEBUG_POLYLINES, Observation, OtherView, Outcome,
};
use crate::broadphase::Grid;
use crate::dynamics::{Action, GridMove, Kinematics, Pose, Vec2, free_motion_tick, grid_move_ticks, validate_action};
use crate::goal::{Goal, GoalRules, GoalTracker, Surroundings};
use crate::map::Map;
use crate::recording::{Frame, Recording};

/// Per-episode rules that `step` applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig {
    /// Goal and personal-space thresholds.
    pub rules: GoalRules,
    /// End an agent's run on its first contact with another agent or a ghost.
    pub end_on_collision: bool,
    /// Episode length in ticks.
    pub time_limit: u64,
    /// Whether observations reveal other agents' goals.
    pub goals_visible: bool,
    /// Observations list at most this many others, nearest first.
    pub observe_limit: usize,
}

/// Whether a body is driven live or replayed from a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Driven by a controller; `slot` indexes [`World::live`].
    Live {
        /// Index into the live agents.
        slot: usize,
    },
    /// Replayed; `track` indexes [`World::ghosts`].
    Ghost {
        /// Index into the ghost recordings.
        track: usize,
    },
}

/// A disc in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Id, unique in the episode: live agents first, then ghosts.
    pub id: u32,
    /// Live or ghost.
    pub role: Role,
    /// Current pose.
    pub pose: Pose,
    /// Disc radius.
    pub radius: f64,
    /// The goal it pursues.
    pub goal: Goal,
    /// Action taken on the previous tick.
    pub last_action: Option<Action>,
    /// Whether it is in the world now (ghosts outside their recording, finished agents are not).
    pub present: bool,
}

/// A live agent's running state.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveAgent {
    /// Body id.
    pub id: u32,
    /// Display name.
    pub name: String,
    /// Agent kind as named in the scenario.
    pub kind: String,
    /// Driven by a person.
    pub human: bool,
    /// Kinematics.
    pub kinematics: Kinematics,
    /// `None` while running.
    pub outcome: Option<Outcome>,
    /// Tick at which the run ended.
    pub end_tick: Option<u64>,
    /// Goal progress state.
    pub tracker: GoalTracker,
    /// The fault that stopped it, if any.
    pub fault: Option<AgentFault>,
    /// Contacts (body ids) at the end of the previous tick, sorted.
    pub contacts: Vec<u32>,
    /// Whether a wall blocked the previous tick's motion.
    pub wall_blocked: bool,
    /// Metrics accumulated so far.
    pub stats: LiveStats,
    /// The run so far, one frame per tick.
    pub frames: Vec<Frame>,
    /// Fuel per act, when metered.
    pub fuel: Vec<u64>,
    /// Latest debug drawing.
    pub debug: Vec<crate::agent::Polyline>,
    /// The grid move under way, if its last tick is still to come; the agent is asked for a
    /// decision only when this is `None`.
    pub grid_move: Option<MoveInProgress>,
    /// Keys pressed while a grid move was under way, handed over with the next decision.
    pub held_keys: Vec<KeyEvent>,
}

/// A grid move spanning several ticks (a macro action): one decision, then the world walks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MoveInProgress {
    /// The move decided.
    pub action: GridMove,
    /// Ticks of it already walked (at least 1, fewer than [`grid_move_ticks`]).
    pub ticks_done: u32,
}

/// Raw per-agent counters; [`crate::metrics`] turns them into reported metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LiveStats {
    /// Ticks spent running.
    pub ticks: u64,
    /// Distance travelled in pixels.
    pub path_length: f64,
    /// Wall contact onsets.
    pub wall_contacts: u32,
    /// Contact onsets with live agents.
    pub agent_contacts: u32,
    /// Contact onsets with ghosts.
    pub ghost_contacts: u32,
    /// Smallest centre distance to any other present body seen.
    pub min_distance: f64,
    /// Ticks with another body's centre inside personal space.
    pub personal_space_ticks: u64,
    /// Contact onsets with people, split by who closed in ([`ContactBlame`]).
    pub blame: BlameCounts,
    /// Smallest time to collision seen, ticks ([`time_to_collision`]); infinite if never on course.
    pub min_ttc_ticks: f64,
}

/// Who closed in at a contact onset with another agent or a ghost.
///
/// At the onset tick the closing speed along the line between the two centres is split into
/// this agent's share (its own displacement this tick towards the other) and the other's; the
/// larger share closed in. An agent that barely moved (under [`STANDING_SPEED`] px this tick)
/// was standing, whoever it was hit by. SEAN and HuNavSim report contacts split this way,
/// because a replayed person can walk into a robot that stands still.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactBlame {
    /// The agent closed in faster than the other: an at-fault contact.
    Agent,
    /// The other closed in at least as fast.
    Other,
    /// The agent was standing.
    Standing,
    /// Nobody closed in: the two already overlapped on the tick before, when one of them
    /// appeared there (a fixed start over a ghost's first frame, or a ghost entering its
    /// recording on top of the agent).
    AtSpawn,
}

/// Displacement per tick below which an agent counts as standing at a contact onset, px.
pub const STANDING_SPEED: f64 = 0.05;

/// Contact onsets by [`ContactBlame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct BlameCounts {
    /// The agent closed in (at fault).
    pub agent: u32,
    /// The other closed in.
    pub other: u32,
    /// The agent was standing.
    pub standing: u32,
    /// Nobody closed in: they touched from the tick one of them appeared ([`ContactBlame::AtSpawn`]).
    pub at_spawn: u32,
}

impl BlameCounts {
    /// Onsets that somebody's move began: at fault, the other's, or on the agent standing; not a
    /// contact present from the tick one of them appeared.
    pub fn started(&self) -> u32 {
        self.agent + self.other + self.standing
    }
}

/// Who closed in at the onset of a contact between `me` and `other`, from their positions on
/// the tick before (`*_before`) and at the onset tick.
pub fn contact_blame(me_before: Vec2, me: Vec2, other_before: Vec2, other: Vec2) -> ContactBlame {
    let my_move = me - me_before;
    if my_move.length() < STANDING_SPEED {
        return ContactBlame::Standing;
    }
    let line = other - me;
    let d = line.length();
    if d < 1e-12 {
        // Centres coincide: no line to split along; whoever moved more closed in.
        return if my_move.length() > (other - other_before).length() {
            ContactBlame::Agent
        } else {
            ContactBlame::Other
        };
    }
    let u = line * (1.0 / d);
    let mine = my_move.dot(u);
    let theirs = -(other - other_before).dot(u);
    if mine >= theirs { ContactBlame::Agent } else { ContactBlame::Other }
}

/// Ticks until two discs moving at constant velocity (px per tick) first touch: 0 when they
/// already touch, infinite when they never will.
pub fn time_to_collision(p: Vec2, v: Vec2, q: Vec2, w: Vec2, reach: f64) -> f64 {
    let d = q - p;
    let rel = w - v;
    let c = d.dot(d) - reach * reach;
    if c <= 0.0 {
        return 0.0;
    }
    let a = rel.dot(rel);
    let b = 2.0 * d.dot(rel);
    if a <= 0.0 || b >= 0.0 {
        return f64::INFINITY;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // The smaller root, written to avoid cancellation: 2c / (−b + √disc).
    2.0 * c / (-b + disc.sqrt())
}

/// How far ahead the time-to-collision metric looks for neighbours: at the largest closing
/// speed (two walkers at 2 px/tick head-on) this is 2.5 s away.
pub const TTC_RANGE: f64 = 600.0;

/// Something that happened during a tick; golden logs of these are snapshot-tested.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// An agent started touching another agent or a ghost.
    Contact {
        /// Tick at which contact was observed.
        tick: u64,
        /// The live agent.
        agent: u32,
        /// The body touched.
        other: u32,
        /// True if the body touched is a ghost.
        ghost: bool,
    },
    /// A wall started blocking an agent.
    WallContact {
        /// Tick.
        tick: u64,
        /// The live agent.
        agent: u32,
    },
    /// An agent's run ended.
    Finished {
        /// Tick.
        tick: u64,
        /// The live agent.
        agent: u32,
        /// How.
        outcome: Outcome,
    },
    /// An agent faulted; it stays in place as an obstacle.
    Fault {
        /// Tick.
        tick: u64,
        /// The live agent.
        agent: u32,
        /// Category.
        kind: FaultKind,
        /// Reason.
        message: String,
    },
}

/// What one `step` did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReport {
    /// Events in a deterministic order (by agent id within each kind).
    pub events: Vec<Event>,
    /// True once every live agent has finished or the time limit has passed.
    pub done: bool,
}

/// The whole mutable state of an episode.
#[derive(Debug, Clone)]
pub struct World {
    /// The static map.
    pub(crate) map: Arc<Map>,
    /// Current tick; poses describe the world at this tick.
    pub(crate) tick: u64,
    /// Every body, live agents first (id = index).
    pub(crate) bodies: Vec<Body>,
    /// Live agents by slot.
    pub(crate) live: Vec<LiveAgent>,
    /// Ghost recordings by track.
    pub(crate) ghosts: Vec<Arc<Recording>>,
    /// Broad-phase scratch; not part of the state's meaning.
    grid: Grid,
    /// Tick at which `grid` was last rebuilt.
    grid_tick: Option<u64>,
    max_radius: f64,
}

/// One tick of free motion followed by wall resolution: the motion model everyone shares.
///
/// Returns the new pose and whether a wall blocked the motion. For a grid move this is its first
/// tick; [`advance_tick`] walks the others.
pub fn advance(map: &Map, pose: Pose, radius: f64, action: Action, kinematics: Kinematics) -> (Pose, bool) {
    advance_tick(map, pose, radius, action, kinematics, 0)
}

/// Tick `k` (from 0) of an action, walls resolved: [`advance`] for any tick of a grid move.
pub fn advance_tick(
    map: &Map,
    pose: Pose,
    radius: f64,
    action: Action,
    kinematics: Kinematics,
    k: u32,
) -> (Pose, bool) {
    let (delta, theta) = free_motion_tick(pose, action, kinematics, k);
    let moved = map.move_disc(pose.position(), radius, delta);
    (Pose { x: moved.end.x, y: moved.end.y, theta }, moved.blocked)
}

impl World {
    /// The static map.
    pub fn map(&self) -> &Arc<Map> {
        &self.map
    }

    /// Current tick; poses describe the world at this tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Every body, live agents first (id = index).
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Live agents by slot.
    pub fn live(&self) -> &[LiveAgent] {
        &self.live
    }

    /// Ghost recordings by track.
    pub fn ghosts(&self) -> &[Arc<Recording>] {
        &self.ghosts
    }

    /// Takes the live agent in `slot` and its body out of a world that is discarded, to place
    /// them in another (a player joining a live room spawns alone first, among obstacles).
    pub fn into_agent(mut self, slot: usize) -> Option<(LiveAgent, Body)> {
        let agent = (slot < self.live.len()).then(|| self.live.swap_remove(slot))?;
        let body = self.bodies.get(agent.id as usize)?.clone();
        Some((agent, body))
    }

    /// Names the kind of agent that drives `slot` (a controller supplied from outside the
    /// scenario's kinds, such as a Python learner), as metrics and recordings report it.
    pub fn set_kind(&mut self, slot: usize, kind: &str) {
        if let Some(a) = self.live.get_mut(slot) {
            a.kind = kind.to_string();
        }
    }

    /// A copy for display: every live agent's frames and fuel log left out (the bulk of a long
    /// run, which no view reads), and the clock shown as `tick` (a live room's clock within its
    /// round). The copy is for drawing and observing only, never for stepping on.
    pub fn view(&self, tick: u64) -> World {
        let live = self.live.iter().map(|a| LiveAgent { frames: Vec::new(), fuel: Vec::new(), ..a.clone() }).collect();
        World { live, tick, ..self.clone_without_live() }
    }

    fn clone_without_live(&self) -> World {
        World {
            map: Arc::clone(&self.map),
            tick: self.tick,
            bodies: self.bodies.clone(),
            live: Vec::new(),
            ghosts: self.ghosts.clone(),
            grid: self.grid.clone(),
            grid_tick: self.grid_tick,
            max_radius: self.max_radius,
        }
    }

    /// Takes a body out of the world now (a run that ended between ticks), keeping the grid
    /// invariant: the broad-phase grid holds exactly the bodies present, so observations made
    /// before the next step already see it gone.
    pub fn remove_body(&mut self, id: u32, rules: &GoalRules) {
        let Some(body) = self.bodies.get_mut(id as usize) else { return };
        if !body.present {
            return;
        }
        body.present = false;
        self.rebuild_grid(rules);
    }

    /// The broad-phase grid of the bodies present now, with the cell size a step uses.
    fn rebuild_grid(&mut self, rules: &GoalRules) {
        let cell = (4.0 * self.max_radius).max(rules.personal_space);
        let present = self.bodies.iter().filter(|b| b.present).map(|b| (b.id, b.pose.position()));
        self.grid.rebuild(self.map.width, self.map.height, cell, present);
        self.grid_tick = Some(self.tick);
    }

    /// A world at `tick` made of runs already under way and a (new) set of ghosts: what a live room
    /// needs when players join or leave and its ghosts change. Each carried agent keeps its whole
    /// state (frames, stats, goal progress), renumbered to its new slot; every ghost is placed at
    /// `tick` as a step would place it, and the grid is rebuilt, so the first observations are
    /// those of a world that had always been so. Contact lists hold body ids of the old world:
    /// the caller maps them, since only it knows which old body is which new one.
    pub fn resume(
        map: Arc<Map>,
        carried: Vec<(LiveAgent, Body)>,
        ghosts: Vec<Arc<Recording>>,
        tick: u64,
        rules: &GoalRules,
    ) -> Self {
        let saved = carried.clone();
        let mut world = World::new(map, carried, ghosts);
        // `new` starts every agent afresh: put back what the runs have done so far.
        for (slot, (mut agent, mut body)) in saved.into_iter().enumerate() {
            agent.id = slot as u32;
            body.id = slot as u32;
            body.role = Role::Live { slot };
            world.bodies[slot] = body;
            world.live[slot] = agent;
        }
        world.tick = tick;
        world.place_ghosts(tick);
        world.rebuild_grid(rules);
        world
    }

    /// Every ghost at its recorded pose of `tick`, with the action that brought it there (the
    /// others' velocities in observations and on screen come from it), or absent outside its run.
    fn place_ghosts(&mut self, tick: u64) {
        for body in self.bodies.iter_mut() {
            if let Role::Ghost { track } = body.role {
                let rec = &self.ghosts[track];
                match rec.frame_at(tick) {
                    Some(f) => {
                        body.pose = f.pose;
                        body.present = true;
                        body.last_action =
                            tick.checked_sub(rec.start_tick + 1).and_then(|k| rec.frames[k as usize].action);
                    }
                    None => body.present = false,
                }
            }
        }
    }

    /// Moves a world of ghosts only (a replay) to `tick`, as stepping there would have left it:
    /// every ghost at its pose of that tick with its last action, the grid rebuilt. Live agents
    /// cannot be sought (their future is not recorded), so a world with any is left unchanged
    /// and this returns false.
    pub fn seek(&mut self, tick: u64, rules: &GoalRules) -> bool {
        if !self.live.is_empty() {
            return false;
        }
        self.tick = tick;
        self.place_ghosts(tick);
        self.rebuild_grid(rules);
        true
    }

    /// Builds a world from already placed live bodies and ghost recordings.
    pub fn new(map: Arc<Map>, live: Vec<(LiveAgent, Body)>, ghosts: Vec<Arc<Recording>>) -> Self {
        let mut bodies = Vec::with_capacity(live.len() + ghosts.len());
        let mut agents = Vec::with_capacity(live.len());
        for (slot, (mut agent, mut body)) in live.into_iter().enumerate() {
            body.id = slot as u32;
            body.role = Role::Live { slot };
            agent.id = body.id;
            agent.tracker = GoalTracker::new(&body.goal, body.pose.position());
            agent.stats.min_distance = f64::INFINITY;
            agent.stats.min_ttc_ticks = f64::INFINITY;
            agent.frames = vec![Frame { pose: body.pose, action: None }];
            bodies.push(body);
            agents.push(agent);
        }
        for (track, rec) in ghosts.iter().enumerate() {
            let id = bodies.len() as u32;
            let frame = rec.frame_at(0);
            bodies.push(Body {
                id,
                role: Role::Ghost { track },
                pose: frame.map_or(rec.frames[0].pose, |f| f.pose),
                radius: rec.agent.radius,
                goal: rec.agent.goal,
                last_action: None,
                present: frame.is_some(),
            });
        }
        let max_radius = bodies.iter().map(|b| b.radius).fold(1.0, f64::max);
        Self { map, tick: 0, bodies, live: agents, ghosts, grid: Grid::default(), grid_tick: None, max_radius }
    }

    /// True while the live agent in `slot` still acts.
    pub fn is_running(&self, slot: usize) -> bool {
        self.live[slot].outcome.is_none()
    }

    /// True when the live agent in `slot` runs and must be asked for an action this tick: not in
    /// the middle of a grid move, which the world walks on by itself.
    pub fn awaits_decision(&self, slot: usize) -> bool {
        self.is_running(slot) && self.live[slot].grid_move.is_none()
    }

    /// The observation the live agent in `slot` gets at the current tick.
    pub fn observe(&self, slot: usize, cfg: &StepConfig, keys: Vec<KeyEvent>) -> Observation {
        let agent = &self.live[slot];
        let body = &self.bodies[agent.id as usize];
        // The grid holds the bodies present at this tick (rebuilt at the end of every step).
        let mut near = Vec::new();
        if self.grid_tick == Some(self.tick) {
            self.grid.k_nearest(body.pose.position(), cfg.observe_limit, body.id, &mut near);
        } else {
            let p = body.pose.position();
            near = self
                .bodies
                .iter()
                .filter(|b| b.present && b.id != body.id)
                .map(|b| (b.id, b.pose.position().distance(p)))
                .collect();
            near.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            near.truncate(cfg.observe_limit);
        }
        let others = near
            .iter()
            .map(|&(id, _)| &self.bodies[id as usize])
            .map(|b| OtherView {
                id: b.id,
                pose: b.pose,
                last_action: b.last_action,
                radius: b.radius,
                ghost: matches!(b.role, Role::Ghost { .. }),
                goal: cfg.goals_visible.then_some(b.goal.kind),
            })
            .collect();
        Observation {
            tick: self.tick,
            pose: body.pose,
            last_action: body.last_action,
            goal: body.goal,
            goal_progress: agent.tracker.progress(&body.goal, &cfg.rules, body.pose.position()),
            others,
            keys,
        }
    }

    /// Recordings of every live agent's run so far (complete once the episode is done).
    pub fn recordings(&self, scenario: &str, seed: u64) -> Vec<Recording> {
        self.live
            .iter()
            .map(|a| {
                let body = &self.bodies[a.id as usize];
                Recording {
                    format: crate::recording::RECORDING_FORMAT.to_string(),
                    version: crate::recording::RECORDING_VERSION,
                    scenario: scenario.to_string(),
                    seed,
                    agent: crate::recording::RecordedAgent {
                        name: a.name.clone(),
                        kind: a.kind.clone(),
                        human: a.human,
                        goal: body.goal,
                        radius: body.radius,
                        kinematics: a.kinematics,
                    },
                    start_tick: 0,
                    outcome: a.outcome.unwrap_or(Outcome::Timeout),
                    frames: a.frames.clone(),
                    fuel: a.fuel.clone(),
                }
            })
            .collect()
    }
}

/// What a controller answered for one live agent this tick.
pub type Answer = Option<Result<ActOutput, AgentFault>>;

fn check_debug(out: &ActOutput) -> Result<(), AgentFault> {
    let points: usize = out.debug.iter().map(|p| p.points.len()).sum();
    if out.debug.len() > MAX_DEBUG_POLYLINES || points > MAX_DEBUG_POINTS {
        return Err(AgentFault::new(
            FaultKind::OversizedDebug,
            format!(
                "debug drawing has {} polylines and {points} points (limits {MAX_DEBUG_POLYLINES} and {MAX_DEBUG_POINTS})",
                out.debug.len()
            ),
        ));
    }
    Ok(())
}

/// Advances the world by one tick. `answers[slot]` is the live agent's answer (`None` if not asked).
///
/// An agent that [`World::awaits_decision`] must answer; one in the middle of a grid move walks
/// its next tick whatever it answers, so it should not be asked.
pub fn step(world: &mut World, answers: &[Answer], cfg: &StepConfig) -> StepReport {
    let mut report = StepReport::default();
    let tick = world.tick;
    let map = Arc::clone(&world.map);
    // Where everyone was before this tick: contact blame and time to collision need velocities.
    let before: Vec<Option<Vec2>> = world.bodies.iter().map(|b| b.present.then(|| b.pose.position())).collect();

    // 1. Live agents move (or fault) using the answers to the observation of this tick.
    for slot in 0..world.live.len() {
        if world.live[slot].outcome.is_some() {
            continue;
        }
        let id = world.live[slot].id as usize;
        let kinematics = world.live[slot].kinematics;
        let under_way = world.live[slot].grid_move;
        let validated = match under_way {
            // The move decided earlier goes on; nobody is asked, so there is nothing to validate.
            Some(m) => Ok((Action::Grid(m.action), None)),
            None => {
                let answer = answers
                    .get(slot)
                    .cloned()
                    .flatten()
                    .unwrap_or_else(|| Err(AgentFault::new(FaultKind::Other, "no answer for a running agent")));
                answer.and_then(|out| {
                    check_debug(&out)?;
                    let action = validate_action(out.action, kinematics)
                        .map_err(|e| AgentFault::new(FaultKind::InvalidAction, e.to_string()))?;
                    Ok((action, Some(out)))
                })
            }
        };
        match validated {
            Ok((action, out)) => {
                let body = &mut world.bodies[id];
                let k = under_way.map_or(0, |m| m.ticks_done);
                let (pose, blocked) = advance_tick(&map, body.pose, body.radius, action, kinematics, k);
                let agent = &mut world.live[slot];
                agent.grid_move = match (action, kinematics) {
                    (Action::Grid(m), Kinematics::Grid { step }) if k + 1 < grid_move_ticks(step) => {
                        Some(MoveInProgress { action: m, ticks_done: k + 1 })
                    }
                    _ => None,
                };
                agent.stats.path_length += pose.position().distance(body.pose.position());
                if blocked && !agent.wall_blocked {
                    agent.stats.wall_contacts += 1;
                    report.events.push(Event::WallContact { tick: tick + 1, agent: body.id });
                }
                agent.wall_blocked = blocked;
                if let Some(last) = agent.frames.last_mut() {
                    last.action = Some(action);
                }
                agent.frames.push(Frame { pose, action: None });
                // Fuel and the debug drawing come with a decision; between decisions they stand.
                if let Some(out) = out {
                    if let Some(f) = out.fuel {
                        agent.fuel.push(f);
                    }
                    agent.debug = out.debug;
                }
                agent.stats.ticks += 1;
                body.pose = pose;
                body.last_action = Some(action);
            }
            Err(fault) => {
                // A faulted agent freezes where it is and stays an obstacle.
                let agent = &mut world.live[slot];
                report.events.push(Event::Fault {
                    tick,
                    agent: agent.id,
                    kind: fault.kind,
                    message: fault.message.clone(),
                });
                report.events.push(Event::Finished { tick, agent: agent.id, outcome: Outcome::Fault });
                agent.outcome = Some(Outcome::Fault);
                agent.end_tick = Some(tick);
                agent.fault = Some(fault);
                // Metered runs keep one fuel entry per decision; the failed call has none.
                agent.fuel.truncate(agent.frames.len() - 1);
                world.bodies[id].last_action = None;
            }
        }
    }

    // 2. Ghosts move to their recorded poses for the next tick.
    let next = tick + 1;
    world.place_ghosts(next);
    world.tick = next;

    // 3. Contacts, distances and goals, on the positions at the new tick.
    let (w, h) = (map.width, map.height);
    let cell = (4.0 * world.max_radius).max(cfg.rules.personal_space);
    let present = world.bodies.iter().filter(|b| b.present).map(|b| (b.id, b.pose.position()));
    world.grid.rebuild(w, h, cell, present);
    world.grid_tick = Some(next);
    let mut finished = Vec::new();
    for slot in 0..world.live.len() {
        if world.live[slot].outcome.is_some() {
            continue;
        }
        let id = world.live[slot].id;
        let body = &world.bodies[id as usize];
        let p = body.pose.position();
        let r = body.radius;
        let mut contacts = Vec::new();
        world.grid.for_each_within(p, r + world.max_radius, |other, q| {
            if other != id && q.distance(p) < r + world.bodies[other as usize].radius {
                contacts.push(other);
            }
        });
        contacts.sort_unstable();
        let nearest = world.grid.nearest(p, id).map_or(f64::INFINITY, |(_, d)| d);
        // A body that just appeared (a ghost entering its recording) has no velocity yet.
        let velocity = |b: u32, now: Vec2| before[b as usize].map_or(Vec2::new(0.0, 0.0), |was| now - was);
        let mine = velocity(id, p);
        let mut ttc = f64::INFINITY;
        world.grid.for_each_within(p, TTC_RANGE, |other, q| {
            if other != id {
                let reach = r + world.bodies[other as usize].radius;
                ttc = ttc.min(time_to_collision(p, mine, q, velocity(other, q), reach));
            }
        });
        let agent = &mut world.live[slot];
        agent.stats.min_ttc_ticks = agent.stats.min_ttc_ticks.min(ttc);
        let mut collided = false;
        for &other in &contacts {
            if agent.contacts.binary_search(&other).is_err() {
                let ghost = matches!(world.bodies[other as usize].role, Role::Ghost { .. });
                if ghost {
                    agent.stats.ghost_contacts += 1;
                } else {
                    agent.stats.agent_contacts += 1;
                }
                let q = world.bodies[other as usize].pose.position();
                let q_before = q - velocity(other, q);
                // Not in contact last tick by the contact list, yet overlapping there: the list
                // starts empty and a ghost that just appeared has no last tick, so one of the two
                // appeared on the other, and no move of either closed in.
                let reach = r + world.bodies[other as usize].radius;
                let blame = if (p - mine).distance(q_before) < reach {
                    ContactBlame::AtSpawn
                } else {
                    contact_blame(p - mine, p, q_before, q)
                };
                match blame {
                    ContactBlame::Agent => agent.stats.blame.agent += 1,
                    ContactBlame::Other => agent.stats.blame.other += 1,
                    ContactBlame::Standing => agent.stats.blame.standing += 1,
                    ContactBlame::AtSpawn => agent.stats.blame.at_spawn += 1,
                }
                collided = true;
                report.events.push(Event::Contact { tick: next, agent: id, other, ghost });
            }
        }
        agent.stats.min_distance = agent.stats.min_distance.min(nearest);
        if nearest < cfg.rules.personal_space {
            agent.stats.personal_space_ticks += 1;
        }
        let around = Surroundings { nearest, in_contact: !contacts.is_empty() };
        agent.contacts = contacts;
        let goal = world.bodies[id as usize].goal;
        let reached = agent.tracker.update(&goal, &cfg.rules, p, around);
        let outcome = if reached {
            Some(Outcome::Success)
        } else if collided && cfg.end_on_collision {
            Some(Outcome::Collision)
        } else if next >= cfg.time_limit {
            Some(Outcome::Timeout)
        } else {
            None
        };
        if let Some(outcome) = outcome {
            agent.outcome = Some(outcome);
            agent.end_tick = Some(next);
            finished.push((slot, id, outcome));
        }
    }
    let someone_left = !finished.is_empty();
    for (_, id, outcome) in finished {
        // Finished agents leave the world, as players leave the game.
        world.bodies[id as usize].present = false;
        report.events.push(Event::Finished { tick: next, agent: id, outcome });
    }
    if someone_left {
        // Observations read the grid, so it must hold exactly the bodies still present.
        let present = world.bodies.iter().filter(|b| b.present).map(|b| (b.id, b.pose.position()));
        world.grid.rebuild(w, h, cell, present);
    }
    // Faulted agents stay as obstacles but no longer run; the episode ends when nobody runs.
    report.done = world.live.iter().all(|a| a.outcome.is_some()) || next >= cfg.time_limit;
    if next >= cfg.time_limit {
        for agent in world.live.iter_mut().filter(|a| a.outcome.is_none()) {
            agent.outcome = Some(Outcome::Timeout);
            agent.end_tick = Some(next);
            report.events.push(Event::Finished { tick: next, agent: agent.id, outcome: Outcome::Timeout });
        }
    }
    report
}
