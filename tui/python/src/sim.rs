//! The simulation behind the Python environments: an [`Episode`] of a scenario in which some
//! agents (the learners) take the actions Python gives and the others are the scenario's own
//! WASM agents and the room's ghosts, stepped exactly as `sds run` steps them.
//!
//! No Python here: `lib.rs` wraps this in a `pyclass`, so the rules can be read (and reasoned
//! about) apart from the bindings.

use std::collections::{BTreeSet, VecDeque};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use sds_core::agent::{ActOutput, AgentConfig, AgentFault, AgentInfo, Controller, FaultKind, Observation, Outcome};
use sds_core::dynamics::{ACTION_LIMIT, Action, GridMove, Kinematics, grid_move_ticks};
use sds_core::episode::Episode;
use sds_core::metrics::AgentMetrics;
use sds_core::recording::Recording;
use sds_dqn::train::{TickSeen, macro_case};
use sds_dqn::{RewardConfig, move_reward};
use sds_run::agents::Agents;
use sds_run::catalog::Loaded;
use sds_run::store::Store;

use crate::features;

/// Why the simulation refused a request; `lib.rs` maps each to a Python exception.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Bad arguments: unknown scenario, agent or room, a bad option (Python `ValueError`).
    #[error("{0}")]
    Argument(String),
    /// An action of the wrong shape or value (Python `ValueError`).
    #[error("{0}")]
    Action(String),
    /// A call out of order: stepping before `reset` or after the end (Python `RuntimeError`).
    #[error("{0}")]
    State(String),
    /// Setting up the episode or its agents failed (Python `RuntimeError`).
    #[error("{0}")]
    Setup(String),
    /// Reading or writing the data directory failed (Python `OSError`).
    #[error("{0}")]
    Io(String),
}

/// Which reward the learners get.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RewardKind {
    /// Eq. 22 of the paper, as `agents/dqn` computes it.
    Eq22,
    /// Eq. 22 plus penalties for contacts with people and for time inside personal space.
    Social,
}

/// Everything `Sim::new` needs.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// A bundled scenario name or a path to a `.toml` file.
    pub scenario: String,
    /// The room whose ghosts are replayed; `None`: the scenario's `ghosts` room.
    pub room: Option<String>,
    /// Replay no ghosts at all.
    pub no_ghosts: bool,
    /// The data directory holding the rooms; `None`: the one `sds` uses.
    pub data_dir: Option<PathBuf>,
    /// Names of the agents Python drives; empty: the human agent, else the first; `["*"]`: all.
    pub learners: Vec<String>,
    /// How many nearest others an observation lists.
    pub k: usize,
    /// Reward kind.
    pub reward: RewardKind,
    /// Eq. 22's `M`; `None`: the decision budget (ticks of the time limit per decision), as the paper.
    pub goal_reward: Option<f32>,
    /// Social reward: added on a step that starts a contact with a person.
    pub contact_penalty: f32,
    /// Social reward: added per tick with someone inside personal space.
    pub personal_space_penalty: f32,
    /// Cell size in px for eq. 22's "visited" case of unicycle agents (a grid agent's cell is its step).
    pub cell: f64,
    /// Keep each learner's scenario controller to answer [`Sim::expert_action`].
    pub expert: bool,
    /// Positions kept per body for drawing trails.
    pub trail: usize,
}

/// What one learner got from one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnerStep {
    /// The reward.
    pub reward: f64,
    /// The run ended for a reason of its own (goal, collision, fault).
    pub terminated: bool,
    /// The time limit ended the run.
    pub truncated: bool,
}

/// The action slot a learner's stand-in controller reads.
type Slot = Arc<Mutex<Option<Action>>>;

/// The controller of a learner: answers with whatever Python put in its slot.
struct Puppet {
    action: Slot,
}

impl Controller for Puppet {
    fn init(&mut self, _config: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        Ok(AgentInfo { name: "python".into(), version: env!("CARGO_PKG_VERSION").into(), description: String::new() })
    }

    fn act(&mut self, _observation: &Observation) -> Result<ActOutput, AgentFault> {
        let action = self.action.lock().ok().and_then(|mut a| a.take());
        action.map(ActOutput::action).ok_or_else(|| AgentFault::new(FaultKind::Other, "no action from python"))
    }
}

/// A learner's per-episode reward bookkeeping.
#[derive(Debug, Clone, Default)]
struct Track {
    visited: BTreeSet<(i64, i64)>,
    cell: (i64, i64),
    /// The end of its run has been reported to Python.
    reported: bool,
}

/// One episode in progress.
struct Running {
    episode: Episode,
    controllers: Vec<Box<dyn Controller>>,
    /// Per learner: its puppet's slot, its expert, its bookkeeping.
    slots: Vec<Slot>,
    experts: Vec<Option<Box<dyn Controller>>>,
    tracks: Vec<Track>,
    trails: Vec<VecDeque<sds_core::dynamics::Vec2>>,
}

/// The simulation a Python environment steps.
pub struct Sim {
    loaded: Loaded,
    ghosts: Vec<Arc<Recording>>,
    room: Option<String>,
    store: Store,
    agents: Agents,
    /// Learner slots, in the order given.
    learners: Vec<usize>,
    options: SimOptions,
    seed: u64,
    /// Index of the next episode under `seed`, as `sds run --episodes` counts them.
    next: u64,
    running: Option<Running>,
}

/// A set-up error from `sds-run` as its one-line text, causes included.
fn setup_error(e: sds_run::Error) -> SimError {
    SimError::Setup(sds_run::error_line(&e))
}

impl Sim {
    /// Loads the scenario and the room, and resolves the learners; no episode runs yet.
    pub fn new(options: SimOptions) -> Result<Self, SimError> {
        let mut loaded =
            sds_run::catalog::load(&options.scenario).map_err(|e| SimError::Argument(sds_run::error_line(&e)))?;
        let store = Store::new(options.data_dir.clone().unwrap_or_else(sds_run::store::default_data_dir));
        let room =
            if options.no_ghosts { None } else { options.room.clone().or_else(|| loaded.scenario.ghosts.clone()) };
        let ghosts = match &room {
            Some(r) => store.load_room(r).map_err(|e| SimError::Argument(format!("room `{r}`: {e}")))?.recordings,
            None => Vec::new(),
        };
        let names: Vec<&str> = loaded.scenario.agents.iter().map(|a| a.name.as_str()).collect();
        let learners = if options.learners == ["*"] {
            (0..names.len()).collect()
        } else if options.learners.is_empty() {
            let first = loaded.scenario.agents.iter().position(|a| a.human).unwrap_or(0);
            vec![first]
        } else {
            let mut slots = Vec::new();
            for name in &options.learners {
                let slot = names.iter().position(|n| n == name).ok_or_else(|| {
                    SimError::Argument(format!(
                        "scenario `{}` has no agent `{name}` (agents: {})",
                        loaded.scenario.name,
                        names.join(", ")
                    ))
                })?;
                if slots.contains(&slot) {
                    return Err(SimError::Argument(format!("agent `{name}` is listed twice")));
                }
                slots.push(slot);
            }
            slots
        };
        if names.is_empty() {
            return Err(SimError::Argument(format!("scenario `{}` has no agents to learn", loaded.scenario.name)));
        }
        if options.k == 0 || options.k > 64 {
            return Err(SimError::Argument(format!("k = {} is out of range (1 to 64)", options.k)));
        }
        if !(options.cell.is_finite() && options.cell > 0.0) {
            return Err(SimError::Argument(format!("cell = {} must be a positive number of px", options.cell)));
        }
        let agents = Agents::new(loaded.base.clone(), Default::default()).map_err(setup_error)?;
        // Learners are nobody's keyboard: they take no keys, and their runs are not marked human.
        for &slot in &learners {
            loaded.scenario.agents[slot].human = false;
        }
        Ok(Self { loaded, ghosts, room, store, agents, learners, options, seed: 0, next: 0, running: None })
    }

    /// Names of every live agent of the scenario, in slot order.
    pub fn agent_names(&self) -> Vec<String> {
        self.loaded.scenario.agents.iter().map(|a| a.name.clone()).collect()
    }

    /// Names of the learners, in the order given.
    pub fn learner_names(&self) -> Vec<String> {
        self.learners.iter().map(|&s| self.loaded.scenario.agents[s].name.clone()).collect()
    }

    /// Number of learners.
    pub fn learner_count(&self) -> usize {
        self.learners.len()
    }

    /// The grid step of learner `i`, or `None` for a unicycle.
    pub fn grid_step(&self, i: usize) -> Option<f64> {
        match self.loaded.scenario.agents[self.learners[i]].kinematics {
            Kinematics::Grid { step } => Some(step),
            Kinematics::Unicycle => None,
        }
    }

    /// The scenario's name.
    pub fn scenario_name(&self) -> &str {
        &self.loaded.scenario.name
    }

    /// The room whose ghosts play, if any.
    pub fn room(&self) -> Option<&str> {
        self.room.as_deref()
    }

    /// Number of ghosts replayed.
    pub fn ghost_count(&self) -> usize {
        self.ghosts.len()
    }

    /// The map's width and height in px.
    pub fn map_size(&self) -> (f64, f64) {
        (self.loaded.scenario.map.width, self.loaded.scenario.map.height)
    }

    /// Length of one observation vector.
    pub fn observation_len(&self) -> usize {
        features::len(self.options.k)
    }

    /// The seed of the episode in progress (as `sds run` derives it).
    pub fn episode_seed(&self) -> Option<u64> {
        self.running.as_ref().map(|r| r.episode.seed)
    }

    /// Starts an episode: with `seed`, the first of `sds run --seed SEED`; without, the next one.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(), SimError> {
        if let Some(s) = seed {
            self.seed = s;
            self.next = 0;
        }
        let episode_seed = sds_run::run::episode_seed(self.seed, self.next);
        self.next += 1;
        // The previous episode's controllers hear how it ended, as `run_episode` tells them.
        self.close();
        let mut episode = Episode::new(&self.loaded.scenario, &self.ghosts, episode_seed)
            .map_err(|e| SimError::Setup(format!("scenario `{}`: spawning: {e}", self.loaded.scenario.name)))?;
        sds_run::run::fill_assets(&self.loaded, &mut episode).map_err(setup_error)?;
        let mut slots = Vec::new();
        let mut controllers = Vec::with_capacity(episode.setups.len());
        for (slot, setup) in episode.setups.iter().enumerate() {
            if self.learners.contains(&slot) {
                let cell: Slot = Arc::new(Mutex::new(None));
                slots.push((slot, Arc::clone(&cell)));
                controllers.push(Box::new(Puppet { action: cell }) as Box<dyn Controller>);
            } else {
                controllers.push(self.agents.controller(setup).map_err(setup_error)?);
            }
        }
        let slots: Vec<Slot> = self
            .learners
            .iter()
            .map(|l| slots.iter().find(|(s, _)| s == l).map(|(_, c)| Arc::clone(c)).unwrap_or_default())
            .collect();
        let mut experts = Vec::new();
        for &l in &self.learners {
            if self.options.expert {
                let mut c = self.agents.controller(&episode.setups[l]).map_err(setup_error)?;
                // An expert that cannot start gives no advice; the learner is unaffected.
                let ok = c.init(&episode.setups[l].config).is_ok();
                experts.push(ok.then_some(c));
            } else {
                experts.push(None);
            }
        }
        // The learners' recordings and metrics say who really played them (after the experts,
        // which are the scenario's kind, were built).
        for &l in &self.learners {
            episode.setups[l].kind = "python".into();
            episode.world.set_kind(l, "python");
        }
        episode.init(&mut controllers);
        let tracks = self
            .learners
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                let c = self.cell_of(&episode, i, l);
                let mut t = Track { cell: c, ..Track::default() };
                t.visited.insert(c);
                t
            })
            .collect();
        let trails = vec![VecDeque::new(); episode.world.bodies().len()];
        let mut running = Running { episode, controllers, slots, experts, tracks, trails };
        push_trails(&mut running, self.options.trail);
        self.running = Some(running);
        Ok(())
    }

    fn cell_of(&self, episode: &Episode, i: usize, slot: usize) -> (i64, i64) {
        let size = self.grid_step(i).unwrap_or(self.options.cell);
        let p = episode.world.bodies()[episode.world.live()[slot].id as usize].pose.position();
        #[expect(clippy::cast_possible_truncation, reason = "cells of a world of at most a few thousand px")]
        ((p.x / size).round() as i64, (p.y / size).round() as i64)
    }

    fn running(&self) -> Result<&Running, SimError> {
        self.running.as_ref().ok_or_else(|| SimError::State("no episode: call reset() first".into()))
    }

    /// Whether learner `i` still acts in the episode in progress.
    pub fn is_running(&self, i: usize) -> Result<bool, SimError> {
        let r = self.running()?;
        Ok(r.episode.world.is_running(self.learners[i]) && !r.episode.is_done())
    }

    /// Whether the episode is over for every learner.
    pub fn all_done(&self) -> Result<bool, SimError> {
        let r = self.running()?;
        Ok(r.episode.is_done() || self.learners.iter().all(|&l| !r.episode.world.is_running(l)))
    }

    /// Learner `i`'s observation vector at the current tick ([`features`]).
    pub fn observe(&self, i: usize, out: &mut Vec<f64>) -> Result<(), SimError> {
        let r = self.running()?;
        let ep = &r.episode;
        let obs = ep.world.observe(self.learners[i], &ep.config, Vec::new());
        features::encode(&obs, ep.world.map(), ep.config.time_limit, self.options.k, out);
        Ok(())
    }

    /// What learner `i`'s scenario controller would do now (`expert` must be on).
    pub fn expert_action(&mut self, i: usize) -> Result<Action, SimError> {
        if !self.options.expert {
            return Err(SimError::State("no expert: make the environment with expert=True".into()));
        }
        let slot = self.learners[i];
        let r = self.running.as_mut().ok_or_else(|| SimError::State("no episode: call reset() first".into()))?;
        let ep = &r.episode;
        if !ep.world.is_running(slot) {
            return Err(SimError::State("the agent's run is over".into()));
        }
        let obs = ep.world.observe(slot, &ep.config, Vec::new());
        let expert = r.experts[i].as_mut().ok_or_else(|| SimError::State("the expert failed to start".into()))?;
        expert.act(&obs).map(|o| o.action).map_err(|f| SimError::State(format!("the expert faulted: {f}")))
    }

    /// Checks and clamps a unicycle action (`Box(-2, 2, (2,))`): finite, then clamped to the box.
    pub fn unicycle(v_p: f64, v_r: f64) -> Result<Action, SimError> {
        if !v_p.is_finite() || !v_r.is_finite() {
            return Err(SimError::Action(format!("action must be finite, got [{v_p}, {v_r}]")));
        }
        // Policies with unbounded outputs overshoot the box; the box's edge is what they meant.
        Ok(Action::Unicycle {
            v_p: v_p.clamp(-ACTION_LIMIT, ACTION_LIMIT),
            v_r: v_r.clamp(-ACTION_LIMIT, ACTION_LIMIT),
        })
    }

    /// A grid move from `Discrete(4)`: 0 up (+y), 1 down, 2 left (-x), 3 right.
    pub fn grid(index: i64) -> Result<Action, SimError> {
        usize::try_from(index)
            .ok()
            .and_then(|i| GridMove::ALL.get(i))
            .map(|&m| Action::Grid(m))
            .ok_or_else(|| SimError::Action(format!("grid action must be 0, 1, 2 or 3, got {index}")))
    }

    /// The actions of every learner that acts now, checked against its kinematics.
    fn check(&self, actions: &[Option<Action>]) -> Result<(), SimError> {
        let r = self.running()?;
        if actions.len() != self.learners.len() {
            return Err(SimError::Action(format!("{} actions for {} agents", actions.len(), self.learners.len())));
        }
        for (i, (&slot, a)) in self.learners.iter().zip(actions).enumerate() {
            if !r.episode.world.awaits_decision(slot) || r.episode.is_done() {
                continue;
            }
            let name = &self.loaded.scenario.agents[slot].name;
            match (a, self.grid_step(i)) {
                (None, _) => return Err(SimError::Action(format!("agent `{name}` acts now but was given no action"))),
                (Some(Action::Unicycle { .. }), None) | (Some(Action::Grid(_)), Some(_)) => {}
                (Some(Action::Grid(_)), None) => {
                    return Err(SimError::Action(format!("agent `{name}` is a unicycle: give [v_p, v_r]")));
                }
                (Some(Action::Unicycle { .. }), Some(_)) => {
                    return Err(SimError::Action(format!("agent `{name}` moves on the grid: give 0, 1, 2 or 3")));
                }
            }
        }
        Ok(())
    }

    /// Steps until some running learner must decide again or the episode ends, with `actions`
    /// (one per learner; those that are mid-move or done are ignored). Returns one result per
    /// learner; a learner whose run had already been reported over gets `None`.
    pub fn step(&mut self, actions: &[Option<Action>]) -> Result<Vec<Option<LearnerStep>>, SimError> {
        self.check(actions)?;
        let (reward_kind, contact_penalty, personal_space_penalty, trail, cell) = (
            self.options.reward,
            self.options.contact_penalty,
            self.options.personal_space_penalty,
            self.options.trail,
            self.options.cell,
        );
        let budgets: Vec<f32> = (0..self.learners.len()).map(|i| self.goal_reward(i)).collect();
        let learners = self.learners.clone();
        let cells: Vec<f64> = (0..learners.len()).map(|i| self.grid_step(i).unwrap_or(cell)).collect();
        let r = self.running.as_mut().ok_or_else(|| SimError::State("no episode: call reset() first".into()))?;
        if r.tracks.iter().all(|t| t.reported) {
            return Err(SimError::State("the episode is over: call reset() to start another".into()));
        }
        let active: Vec<bool> = learners.iter().map(|&l| r.episode.world.is_running(l)).collect();
        for ((&l, slot), a) in learners.iter().zip(&r.slots).zip(actions) {
            if r.episode.world.awaits_decision(l)
                && let Ok(mut s) = slot.lock()
            {
                *s = *a;
            }
        }
        let mut seen: Vec<Vec<TickSeen>> = vec![Vec::new(); learners.len()];
        let mut crowded = vec![0u64; learners.len()];
        loop {
            let before: Vec<(u32, u64)> = learners
                .iter()
                .map(|&l| {
                    let s = r.episode.world.live()[l].stats;
                    (s.agent_contacts + s.ghost_contacts, s.personal_space_ticks)
                })
                .collect();
            r.episode.tick(&mut r.controllers, &mut |_| Vec::new());
            push_trails(r, trail);
            for (i, &l) in learners.iter().enumerate() {
                if !active[i] {
                    continue;
                }
                let live = &r.episode.world.live()[l];
                // Ticks after its run ended are not the learner's.
                if live.end_tick.is_some_and(|t| t < r.episode.world.tick()) {
                    continue;
                }
                let s = live.stats;
                seen[i].push(TickSeen {
                    at_goal: live.outcome == Some(Outcome::Success),
                    wall_blocked: live.wall_blocked,
                    touching: !live.contacts.is_empty(),
                    onset: s.agent_contacts + s.ghost_contacts > before[i].0,
                });
                crowded[i] += s.personal_space_ticks - before[i].1;
            }
            let world = &r.episode.world;
            let decide = learners.iter().any(|&l| world.awaits_decision(l));
            if r.episode.is_done() || decide || learners.iter().all(|&l| !world.is_running(l)) {
                break;
            }
        }
        let done = r.episode.is_done();
        let mut out = Vec::with_capacity(learners.len());
        for (i, &l) in learners.iter().enumerate() {
            if r.tracks[i].reported {
                out.push(None);
                continue;
            }
            let ep = &r.episode;
            let live = &ep.world.live()[l];
            let body = &ep.world.bodies()[live.id as usize];
            let p = body.pose.position();
            #[expect(clippy::cast_possible_truncation, reason = "cells of a world of at most a few thousand px")]
            let cell = ((p.x / cells[i]).round() as i64, (p.y / cells[i]).round() as i64);
            let track = &mut r.tracks[i];
            // Eq. 22's revisit: moving onto a cell visited before; standing in one's cell is not.
            let visited = cell != track.cell && !track.visited.insert(cell);
            track.cell = cell;
            let distance = body.goal.target.map_or(0.0, |g| g.distance(p));
            let (case, onset) = macro_case(&seen[i], visited);
            let mut cfg = RewardConfig::paper(budgets[i], ep.world.map().width as f32);
            if reward_kind == RewardKind::Social {
                cfg.contact_onset = contact_penalty;
            }
            let mut reward = f64::from(move_reward(&cfg, case, distance, onset));
            if reward_kind == RewardKind::Social {
                reward += f64::from(personal_space_penalty) * crowded[i] as f64;
            }
            let outcome = live.outcome.or(done.then_some(Outcome::Timeout));
            let (terminated, truncated) = match outcome {
                None => (false, false),
                Some(Outcome::Timeout) => (false, true),
                Some(_) => (true, false),
            };
            if terminated || truncated {
                track.reported = true;
            }
            out.push(Some(LearnerStep { reward, terminated, truncated }));
        }
        Ok(out)
    }

    /// Eq. 22's `M` for learner `i`.
    fn goal_reward(&self, i: usize) -> f32 {
        self.options.goal_reward.unwrap_or_else(|| {
            let per = self.grid_step(i).map_or(1, grid_move_ticks);
            #[expect(clippy::cast_precision_loss, reason = "budgets are far below 2^24")]
            let budget = (self.loaded.scenario.time_limit / u64::from(per)) as f32;
            budget
        })
    }

    /// The metrics of every live agent so far (final for an agent whose run is over), as
    /// `sds run` reports them.
    pub fn metrics(&self) -> Result<Vec<AgentMetrics>, SimError> {
        Ok(sds_core::metrics::collect(&self.running()?.episode.world))
    }

    /// Every live agent's recording so far.
    pub fn recordings(&self) -> Result<Vec<Recording>, SimError> {
        let ep = &self.running()?.episode;
        let mut recs = ep.world.recordings(&ep.scenario, ep.seed);
        for (rec, a) in recs.iter_mut().zip(ep.world.live()) {
            // A run still under way is saved as it stands, ended now.
            rec.outcome = a.outcome.unwrap_or(Outcome::Timeout);
        }
        Ok(recs)
    }

    /// Saves the learners' runs of the episode in progress to `room`, so they become ghosts.
    pub fn save(&self, room: &str, all: bool) -> Result<Vec<PathBuf>, SimError> {
        let recs = self.recordings()?;
        let mut paths = Vec::new();
        for (slot, rec) in recs.iter().enumerate() {
            if all || self.learners.contains(&slot) {
                paths.push(
                    self.store.save(room, rec).map_err(|e| SimError::Io(format!("saving to room `{room}`: {e}")))?,
                );
            }
        }
        Ok(paths)
    }

    /// The episode in progress and the trails, for drawing.
    pub fn view(&self) -> Result<(&Episode, &[VecDeque<sds_core::dynamics::Vec2>]), SimError> {
        let r = self.running()?;
        Ok((&r.episode, &r.trails))
    }

    /// Learner slot of learner `i`.
    pub fn learner_slot(&self, i: usize) -> usize {
        self.learners[i]
    }

    /// Tells every controller how its run ended and drops the episode.
    pub fn close(&mut self) {
        if let Some(mut r) = self.running.take() {
            for (slot, c) in r.controllers.iter_mut().enumerate() {
                c.end_episode(r.episode.world.live()[slot].outcome.unwrap_or(Outcome::Timeout));
            }
        }
    }
}

fn push_trails(r: &mut Running, keep: usize) {
    if keep == 0 {
        return;
    }
    for (b, trail) in r.episode.world.bodies().iter().zip(r.trails.iter_mut()) {
        if b.present {
            trail.push_back(b.pose.position());
            if trail.len() > keep {
                trail.pop_front();
            }
        } else {
            trail.clear();
        }
    }
}
