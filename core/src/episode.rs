//! Episodes: spawning a scenario's agents among ghosts, driving controllers tick by tick, and results.

use std::sync::Arc;

use crate::agent::{AgentConfig, AgentFault, Asset, Controller, FaultKind, KeyEvent, Outcome};
use crate::dynamics::{DT, Pose, Vec2};
use crate::goal::{Goal, GoalKind};
use crate::map::Map;
use crate::metrics::{self, AgentMetrics};
use crate::recording::Recording;
use crate::rng::{Rng, derive_seed};
use crate::scenario::{GoalSpec, Scenario, Spawn};
use crate::world::{Answer, Body, Event, LiveAgent, LiveStats, Role, StepConfig, StepReport, World, step};

/// Why a scenario could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpawnError {
    /// No free spot was found.
    #[error("agent `{agent}`: no free spot to spawn in {place} after {tries} tries")]
    NoRoom {
        /// Agent name.
        agent: String,
        /// Room or region description.
        place: String,
        /// Attempts made.
        tries: u32,
    },
    /// A fixed spawn overlaps another agent or a ghost.
    #[error("agent `{agent}`: spawn point ({x}, {y}) overlaps another agent")]
    Overlap {
        /// Agent name.
        agent: String,
        /// x.
        x: f64,
        /// y.
        y: f64,
    },
}

/// A live agent's setup as handed to its controller, plus the scenario parameters for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// What the controller's `init` receives (assets still empty: the caller fills them).
    pub config: AgentConfig,
    /// Kind named in the scenario.
    pub kind: String,
    /// Human-driven.
    pub human: bool,
    /// Sandbox limits from the scenario.
    pub limits: crate::scenario::Limits,
}

/// An episode in progress.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The world.
    pub world: World,
    /// Rules applied each tick.
    pub config: StepConfig,
    /// Per live agent, in slot order.
    pub setups: Vec<Setup>,
    /// Scenario name, for recordings.
    pub scenario: String,
    /// Episode seed.
    pub seed: u64,
    /// Every event so far.
    pub events: Vec<Event>,
}

/// What a finished episode produced.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    /// Episode seed.
    pub seed: u64,
    /// One recording per live agent.
    pub recordings: Vec<Recording>,
    /// One metrics row per live agent.
    pub metrics: Vec<AgentMetrics>,
    /// Every event.
    pub events: Vec<Event>,
    /// Ticks simulated.
    pub ticks: u64,
}

const SPAWN_TRIES: u32 = 2000;
/// Keys held for a human grid agent during one move at most (a move of 10 px lasts 5 ticks).
const MAX_HELD_KEYS: usize = 64;
/// Clearance kept between spawned discs.
const SPAWN_GAP: f64 = 2.0;

fn goal_for(spec: GoalSpec, map: &Map, rng: &mut Rng) -> Goal {
    let kind = match spec {
        GoalSpec::Fixed(kind, target) => {
            return Goal { kind, target: target.or_else(|| kind.gem().and_then(|c| map.gem(c)).map(|g| g.position)) };
        }
        GoalSpec::Random => {
            let choices: Vec<GoalKind> =
                GoalKind::SOCIAL.into_iter().filter(|k| k.gem().is_none_or(|c| map.gem(c).is_some())).collect();
            choices[rng.below(choices.len() as u64) as usize]
        }
    };
    Goal { kind, target: kind.gem().and_then(|c| map.gem(c)).map(|g| g.position) }
}

impl Episode {
    /// Spawns the scenario's agents among `ghosts`; everything random derives from `seed`.
    pub fn new(scenario: &Scenario, ghosts: &[Arc<Recording>], seed: u64) -> Result<Episode, SpawnError> {
        let map = Arc::new(scenario.map.clone());
        let mut placed: Vec<(Vec2, f64)> =
            ghosts.iter().filter_map(|g| g.frame_at(0).map(|f| (f.pose.position(), g.agent.radius))).collect();
        let ghost_count = placed.len();
        let mut live = Vec::new();
        let mut setups = Vec::new();
        for (slot, spec) in scenario.agents.iter().enumerate() {
            let mut rng = Rng::new(derive_seed(seed, &[slot as u64, 1]));
            let goal = goal_for(spec.goal, &map, &mut rng);
            let r = spec.radius;
            let clear = |p: Vec2, placed: &[(Vec2, f64)]| {
                map.disc_is_free(p, r) && placed.iter().all(|&(q, rq)| q.distance(p) >= r + rq + SPAWN_GAP)
            };
            let pose = match &spec.spawn {
                Spawn::At(pose) => {
                    // A fixed start is the scenario's word: it must be clear of walls and of the
                    // other live agents, but a ghost passing there at tick 0 is just an early contact.
                    let live_only = &placed[ghost_count..];
                    if !clear(pose.position(), live_only) {
                        return Err(SpawnError::Overlap { agent: spec.name.clone(), x: pose.x, y: pose.y });
                    }
                    *pose
                }
                Spawn::Region { area, heading, room } => {
                    let mut found = None;
                    for _ in 0..SPAWN_TRIES {
                        let x = rng.range(area.min.x + r, (area.max.x - r).max(area.min.x + r));
                        let y = rng.range(area.min.y + r, (area.max.y - r).max(area.min.y + r));
                        let theta = heading.unwrap_or_else(|| rng.range(-180.0, 180.0));
                        if clear(Vec2::new(x, y), &placed) {
                            found = Some(Pose::new(x, y, theta));
                            break;
                        }
                    }
                    found.ok_or_else(|| SpawnError::NoRoom {
                        agent: spec.name.clone(),
                        place: room.as_ref().map_or_else(|| "its region".to_string(), |n| format!("room `{n}`")),
                        tries: SPAWN_TRIES,
                    })?
                }
            };
            placed.push((pose.position(), r));
            let agent_seed = derive_seed(seed, &[slot as u64, 2]);
            setups.push(Setup {
                config: AgentConfig {
                    id: slot as u32,
                    name: spec.name.clone(),
                    kinematics: spec.kinematics,
                    radius: r,
                    goal,
                    map: (*map).clone(),
                    rules: scenario.rules,
                    params: spec.params.clone(),
                    seed: agent_seed,
                    assets: Vec::<Asset>::new(),
                    dt: DT,
                    time_limit: scenario.time_limit,
                },
                kind: spec.kind.clone(),
                human: spec.human,
                limits: spec.limits,
            });
            let agent = LiveAgent {
                id: 0,
                name: spec.name.clone(),
                kind: spec.kind.clone(),
                human: spec.human,
                kinematics: spec.kinematics,
                outcome: None,
                end_tick: None,
                tracker: Default::default(),
                fault: None,
                contacts: Vec::new(),
                wall_blocked: false,
                stats: LiveStats::default(),
                frames: Vec::new(),
                fuel: Vec::new(),
                debug: Vec::new(),
                grid_move: None,
                held_keys: Vec::new(),
            };
            let body =
                Body { id: 0, role: Role::Live { slot }, pose, radius: r, goal, last_action: None, present: true };
            live.push((agent, body));
        }
        let world = World::new(map, live, ghosts.to_vec());
        let config = StepConfig {
            rules: scenario.rules,
            end_on_collision: scenario.end_on_collision,
            time_limit: scenario.time_limit,
            goals_visible: scenario.goals_visible,
            observe_limit: scenario.observe_limit,
        };
        Ok(Episode { world, config, setups, scenario: scenario.name.clone(), seed, events: Vec::new() })
    }

    /// True once every live agent has finished or time is up.
    pub fn is_done(&self) -> bool {
        self.world.live.iter().all(|a| a.outcome.is_some()) || self.world.tick >= self.config.time_limit
    }

    /// Calls `init` on every controller; a failing init faults that agent at tick 0.
    pub fn init(&mut self, controllers: &mut [Box<dyn Controller>]) {
        for (slot, c) in controllers.iter_mut().enumerate() {
            let result = c.init(&self.setups[slot].config);
            if let Err(fault) = result {
                // Keep the host's precise kind (out of fuel, memory) when it has one.
                let kind = if fault.kind == FaultKind::Other { FaultKind::Init } else { fault.kind };
                self.fault(slot, AgentFault { kind, message: fault.message });
            }
        }
    }

    /// Marks an agent faulted at the current tick (used for init failures).
    pub fn fault(&mut self, slot: usize, fault: AgentFault) {
        let tick = self.world.tick;
        let agent = &mut self.world.live[slot];
        if agent.outcome.is_some() {
            return;
        }
        self.events.push(Event::Fault { tick, agent: agent.id, kind: fault.kind, message: fault.message.clone() });
        self.events.push(Event::Finished { tick, agent: agent.id, outcome: Outcome::Fault });
        agent.outcome = Some(Outcome::Fault);
        agent.end_tick = Some(tick);
        agent.fault = Some(fault);
    }

    /// Ends a live agent's run at the current tick with `outcome`, as the world ends runs itself:
    /// the outcome and end tick are set, a `Finished` event is logged and the body leaves the
    /// world. A player who quits or leaves mid-run ends with [`Outcome::Timeout`], so the run is
    /// recorded and replays as a ghost. Returns false, changing nothing, when that run had
    /// already ended or there is no such slot.
    pub fn end_run(&mut self, slot: usize, outcome: Outcome) -> bool {
        let tick = self.world.tick;
        let Some(agent) = self.world.live.get_mut(slot) else { return false };
        if agent.outcome.is_some() {
            return false;
        }
        agent.outcome = Some(outcome);
        agent.end_tick = Some(tick);
        let id = agent.id;
        self.events.push(Event::Finished { tick, agent: id, outcome });
        self.world.remove_body(id, &self.config.rules);
        true
    }

    /// Asks every controller that [`World::awaits_decision`] for its action and steps the world
    /// once; a grid agent in the middle of a move is not asked (one decision per move).
    ///
    /// `keys(slot)` supplies keyboard events for human agents, every tick; keys that arrive during
    /// a grid move are held and handed over with the next decision, so no press is lost.
    pub fn tick(
        &mut self,
        controllers: &mut [Box<dyn Controller>],
        keys: &mut dyn FnMut(usize) -> Vec<KeyEvent>,
    ) -> StepReport {
        let answers: Vec<Answer> = (0..self.world.live.len())
            .map(|slot| {
                if !self.world.is_running(slot) {
                    return None;
                }
                let k = if self.setups[slot].human { keys(slot) } else { Vec::new() };
                let held = &mut self.world.live[slot].held_keys;
                held.extend(k);
                // A long move must not hoard keys without bound; the newest carry the intent.
                let excess = held.len().saturating_sub(MAX_HELD_KEYS);
                held.drain(..excess);
                if !self.world.awaits_decision(slot) {
                    return None;
                }
                let k = std::mem::take(&mut self.world.live[slot].held_keys);
                let obs = self.world.observe(slot, &self.config, k);
                Some(controllers[slot].act(&obs))
            })
            .collect();
        self.step_with(&answers)
    }

    /// Steps the world with answers computed elsewhere (for callers that run agents in parallel).
    pub fn step_with(&mut self, answers: &[Answer]) -> StepReport {
        let report = step(&mut self.world, answers, &self.config);
        self.events.extend(report.events.iter().cloned());
        report
    }

    /// Ends the episode: tells controllers their outcome, and returns recordings and metrics.
    pub fn finish(self, controllers: &mut [Box<dyn Controller>]) -> EpisodeResult {
        for (slot, c) in controllers.iter_mut().enumerate() {
            c.end_episode(self.world.live[slot].outcome.unwrap_or(Outcome::Timeout));
        }
        self.result()
    }

    /// Recordings and metrics of the episode as it stands.
    pub fn result(&self) -> EpisodeResult {
        EpisodeResult {
            seed: self.seed,
            recordings: self.world.recordings(&self.scenario, self.seed),
            metrics: metrics::collect(&self.world),
            events: self.events.clone(),
            ticks: self.world.tick,
        }
    }
}

/// Runs an episode to the end with no keyboard input.
pub fn run_episode(mut episode: Episode, controllers: &mut [Box<dyn Controller>]) -> EpisodeResult {
    episode.init(controllers);
    while !episode.is_done() {
        episode.tick(controllers, &mut |_| Vec::new());
    }
    episode.finish(controllers)
}
