//! The native trainer (feature `train`): ε-greedy episodes on `sds-core` with grid kinematics,
//! experience replay, and the optional improvements (target network, Double DQN, Huber loss,
//! n-step returns, reward scaling). Pure and deterministic: no IO, no clock, one seed.
//!
//! A grid move is a macro action: the simulator walks it at 2 px per tick over `ceil(step / 2)`
//! ticks, so one decision is one transition, and [`macro_case`] turns the move's ticks into the
//! one eq. 22 reward of that transition.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use sds_core::agent::{ActOutput, Outcome};
use sds_core::dynamics::{Action, GridMove, Kinematics, Vec2, grid_move_ticks};
use sds_core::episode::{Episode, SpawnError};
use sds_core::recording::Recording;
use sds_core::scenario::Scenario;
use sds_nn::{Adam, Grads, Rng, masked_huber, masked_mse};

use crate::checkpoint::{Checkpoint, CheckpointMeta};
use crate::features::{FeatureKind, FeatureSpec, features};
use crate::qnet::{PAPER_HIDDEN, QNet, argmax};
use crate::reward::{RewardCase, RewardConfig, move_reward};

/// The regression loss on the taken action's Q value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loss {
    /// Mean squared error (the paper).
    Mse,
    /// Huber with this threshold.
    Huber(f32),
}

/// Everything that shapes training. [`DqnConfig::faithful`] is Table A.1 and eq. 22 as printed;
/// [`DqnConfig::improved`] adds the changes that make it converge.
#[derive(Debug, Clone, PartialEq)]
pub struct DqnConfig {
    /// Name written to checkpoints (`faithful`, `improved`, `rich`, or an ablation's).
    pub variant: String,
    /// Own state or own state plus neighbours.
    pub features: FeatureKind,
    /// Hidden layer widths (Table A.1: 600, 600, 800).
    pub hidden: Vec<usize>,
    /// Grid step in px per move (the paper: 1).
    pub grid_step: f64,
    /// Moves per training episode at most (the paper: the step budget, 15,000 or 50,000).
    pub max_steps: u64,
    /// Discount factor γ (0.9).
    pub gamma: f32,
    /// Adam learning rate (0.001).
    pub lr: f32,
    /// The learning rate is multiplied by this after every episode (1 = constant, the paper).
    pub lr_decay: f32,
    /// The learning rate never falls below this.
    pub lr_min: f32,
    /// ε at the start.
    pub epsilon_start: f32,
    /// ε never falls below this.
    pub epsilon_min: f32,
    /// ε is multiplied by this after every move (0.999).
    pub epsilon_decay: f32,
    /// Replay capacity in transitions.
    pub replay: usize,
    /// Minibatch size (the paper: 10 to 20).
    pub batch: usize,
    /// Train once every this many moves.
    pub train_every: u64,
    /// Copy the online network to the target network every this many moves; 0 = no target net.
    pub target_sync: u64,
    /// Double DQN: the online network picks the next action, the target network values it.
    pub double: bool,
    /// Loss on the taken action.
    pub loss: Loss,
    /// n-step returns (1 = one-step Q-learning).
    pub n_step: usize,
    /// Eq. 22's constants and scaling.
    pub reward: RewardConfig,
    /// Clip the gradient's global norm (None in the paper).
    pub clip_norm: Option<f32>,
    /// Neighbour positions are scaled by this many px (rich features).
    pub neighbour_range: f64,
    /// 0: the position as two scaled coordinates (the paper); `n`: one-hot over `n` columns and
    /// `n` rows ([`FeatureSpec::position_cells`]).
    pub position_cells: usize,
    /// End a training episode (as terminal) on a contact onset with another agent or a ghost
    /// after the first move (a ghost passing the spawn point at tick 0 is the room's doing).
    pub end_on_contact: bool,
    /// With several rooms ([`Trainer::with_rooms`]), episodes spent in one room before the next.
    pub room_block: u64,
}

impl DqnConfig {
    /// Table A.1 and eq. 22 as printed: 1 px moves, `M` = the step budget, MSE, no target
    /// network, batch 16, an update after every move.
    #[must_use]
    pub fn faithful(budget: u64, width: f64) -> Self {
        #[expect(clippy::cast_precision_loss, reason = "budgets are small")]
        let m = budget as f32;
        #[expect(clippy::cast_possible_truncation, reason = "the world width is small")]
        let w = width as f32;
        Self {
            variant: "faithful".into(),
            features: FeatureKind::Own,
            hidden: PAPER_HIDDEN.to_vec(),
            grid_step: 1.0,
            max_steps: budget,
            gamma: 0.9,
            lr: 1e-3,
            lr_decay: 1.0,
            lr_min: 0.0,
            epsilon_start: 1.0,
            epsilon_min: 0.01,
            epsilon_decay: 0.999,
            replay: 50_000,
            batch: 16,
            train_every: 1,
            target_sync: 0,
            double: false,
            loss: Loss::Mse,
            n_step: 1,
            reward: RewardConfig::paper(m, w),
            clip_norm: None,
            neighbour_range: 100.0,
            position_cells: 0,
            end_on_contact: false,
            room_block: 1,
        }
    }

    /// The converging version: 10 px moves, 400-move episodes, `M = 10`, target network synced
    /// every 500 moves, Double DQN, Huber loss, 3-step returns, batch 32, an update every 2 moves,
    /// γ = 0.99, ε decay 0.99993 per move, the learning rate × 0.997 per episode down to 10⁻⁴,
    /// −3 on a contact onset, the position one-hot over 60 columns and 60 rows, and hidden layers
    /// of 128, 128, 128 (25 times cheaper per update than Table A.1's widths, which `hidden` can
    /// restore). docs/RESULTS.md measures what each of these does.
    #[must_use]
    pub fn improved(width: f64) -> Self {
        let mut c = Self::faithful(400, width);
        c.variant = "improved".into();
        c.grid_step = 10.0;
        c.reward.goal = 10.0;
        c.target_sync = 500;
        c.double = true;
        c.loss = Loss::Huber(1.0);
        c.n_step = 3;
        c.batch = 32;
        c.train_every = 2;
        c.clip_norm = Some(10.0);
        c.hidden = vec![128, 128, 128];
        c.gamma = 0.99;
        c.epsilon_decay = 0.999_93;
        c.lr_decay = 0.997;
        c.lr_min = 1e-4;
        c.reward.contact_onset = -3.0;
        c.position_cells = 60;
        c
    }

    /// [`DqnConfig::improved`] with the 4 nearest others in the features.
    #[must_use]
    pub fn rich(width: f64) -> Self {
        let mut c = Self::improved(width);
        c.variant = "rich".into();
        c.features = FeatureKind::Rich { k: 4 };
        c
    }

    /// The configuration as metadata strings (stored in checkpoints).
    #[must_use]
    pub fn describe(&self) -> BTreeMap<String, String> {
        let loss = match self.loss {
            Loss::Mse => "mse".to_string(),
            Loss::Huber(d) => format!("huber({d})"),
        };
        let hidden = self.hidden.iter().map(ToString::to_string).collect::<Vec<_>>().join("x");
        BTreeMap::from([
            ("hidden".into(), hidden),
            ("gamma".into(), self.gamma.to_string()),
            ("lr".into(), self.lr.to_string()),
            ("lr_decay".into(), self.lr_decay.to_string()),
            ("lr_min".into(), self.lr_min.to_string()),
            ("contact_onset".into(), self.reward.contact_onset.to_string()),
            ("room_block".into(), self.room_block.to_string()),
            ("epsilon_decay".into(), self.epsilon_decay.to_string()),
            ("batch".into(), self.batch.to_string()),
            ("train_every".into(), self.train_every.to_string()),
            ("target_sync".into(), self.target_sync.to_string()),
            ("double".into(), self.double.to_string()),
            ("loss".into(), loss),
            ("n_step".into(), self.n_step.to_string()),
            ("goal_reward".into(), self.reward.goal.to_string()),
            ("reward_scale".into(), self.reward.scale.to_string()),
            ("max_steps".into(), self.max_steps.to_string()),
            // Moves were one tick before they became macro actions; this says which world the
            // weights learned in.
            ("grid_ticks_per_move".into(), grid_move_ticks(self.grid_step).to_string()),
            ("end_on_contact".into(), self.end_on_contact.to_string()),
        ])
    }
}

/// Why training could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    /// The scenario needs exactly one agent with a point goal.
    #[error("scenario `{scenario}`: {reason}")]
    Scenario {
        /// Scenario name.
        scenario: String,
        /// What is wrong.
        reason: String,
    },
    /// The episode could not be spawned.
    #[error(transparent)]
    Spawn(#[from] SpawnError),
}

/// What one training episode did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    /// Episode index, from 0.
    pub episode: u64,
    /// Moves made.
    pub steps: u64,
    /// Sum of rewards (undiscounted).
    pub ret: f64,
    /// Reached the goal.
    pub success: bool,
    /// Contact onsets with other agents and ghosts.
    pub contacts: u32,
    /// ε at the end of the episode.
    pub epsilon: f32,
    /// Mean training loss over the episode's updates (0 without updates).
    pub loss: f32,
    /// Distance to the goal at the end, px.
    pub final_distance: f64,
}

/// The result of a greedy rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rollout {
    /// Reached the goal.
    pub success: bool,
    /// Contact onsets with other agents and ghosts.
    pub contacts: u32,
    /// Moves a wall or the world bounds started blocking.
    pub wall_contacts: u32,
    /// Moves made.
    pub steps: u64,
    /// Ticks simulated: `ceil(step / 2)` per move, fewer if the run ended mid-move.
    pub ticks: u64,
    /// Distance to the goal at the end, px.
    pub final_distance: f64,
}

/// Transitions for experience replay, in a ring.
#[derive(Debug, Clone)]
struct Replay {
    inputs: usize,
    capacity: usize,
    next: usize,
    len: usize,
    s: Vec<f32>,
    a: Vec<u8>,
    r: Vec<f32>,
    /// `γⁿ`, or 0 for terminal transitions.
    discount: Vec<f32>,
    s2: Vec<f32>,
}

impl Replay {
    fn new(inputs: usize, capacity: usize) -> Self {
        Self {
            inputs,
            capacity,
            next: 0,
            len: 0,
            s: Vec::new(),
            a: Vec::new(),
            r: Vec::new(),
            discount: Vec::new(),
            s2: Vec::new(),
        }
    }

    fn push(&mut self, s: &[f32], a: usize, r: f32, discount: f32, s2: &[f32]) {
        let a = u8::try_from(a).unwrap_or(0);
        if self.len < self.capacity {
            self.s.extend_from_slice(s);
            self.s2.extend_from_slice(s2);
            self.a.push(a);
            self.r.push(r);
            self.discount.push(discount);
            self.len += 1;
        } else {
            let i = self.next;
            let n = self.inputs;
            self.s[i * n..(i + 1) * n].copy_from_slice(s);
            self.s2[i * n..(i + 1) * n].copy_from_slice(s2);
            self.a[i] = a;
            self.r[i] = r;
            self.discount[i] = discount;
        }
        self.next = (self.next + 1) % self.capacity.max(1);
    }
}

/// Trains a Q-network on one scenario among fixed ghosts.
#[derive(Debug, Clone)]
pub struct Trainer {
    scenario: Scenario,
    /// One ghost set per room; episodes go through them in blocks of `cfg.room_block`.
    rooms: Vec<Vec<Arc<Recording>>>,
    cfg: DqnConfig,
    seed: u64,
    spec: FeatureSpec,
    goal: Vec2,
    rng: Rng,
    online: QNet,
    target: QNet,
    adam: Adam,
    grads: Grads,
    replay: Replay,
    epsilon: f32,
    steps: u64,
    episodes: u64,
}

/// The scenario with its first agent on grid moves of `step` px.
fn grid_scenario(scenario: &Scenario, step: f64) -> Result<(Scenario, Vec2), TrainError> {
    let bad = |reason: &str| TrainError::Scenario { scenario: scenario.name.clone(), reason: reason.into() };
    let mut s = scenario.clone();
    if s.agents.len() != 1 {
        return Err(bad("the dqn trainer needs exactly one live agent (ghosts come from a room)"));
    }
    let goal = match s.agents[0].goal {
        sds_core::scenario::GoalSpec::Fixed(_, Some(t)) => t,
        _ => return Err(bad("the dqn agent needs a point goal with a `target`")),
    };
    s.agents[0].kinematics = Kinematics::Grid { step };
    s.agents[0].human = false;
    Ok((s, goal))
}

impl Trainer {
    /// A trainer for `scenario` (one agent with a point goal) among `ghosts`; `seed` decides the
    /// initial weights, exploration and replay sampling.
    pub fn new(
        scenario: &Scenario,
        ghosts: Vec<Arc<Recording>>,
        cfg: DqnConfig,
        seed: u64,
    ) -> Result<Self, TrainError> {
        Self::with_rooms(scenario, vec![ghosts], cfg, seed)
    }

    /// A trainer that changes rooms: episode `e` plays among `rooms[(e / room_block) % len]`, so
    /// a policy cannot memorise one replay (the observation-rich variant). No rooms means no
    /// ghosts.
    pub fn with_rooms(
        scenario: &Scenario,
        rooms: Vec<Vec<Arc<Recording>>>,
        cfg: DqnConfig,
        seed: u64,
    ) -> Result<Self, TrainError> {
        let (scenario, goal) = grid_scenario(scenario, cfg.grid_step)?;
        let rooms = if rooms.is_empty() { vec![Vec::new()] } else { rooms };
        for ghosts in &rooms {
            Episode::new(&scenario, ghosts, seed)?;
        }
        #[expect(clippy::cast_precision_loss, reason = "budgets are small")]
        let pm_scale = move_budget(cfg.max_steps, &scenario, cfg.grid_step).max(1) as f64;
        let spec = FeatureSpec {
            kind: cfg.features,
            width: scenario.map.width,
            height: scenario.map.height,
            pm_scale,
            neighbour_range: cfg.neighbour_range,
            position_cells: cfg.position_cells,
        };
        let mut rng = Rng::new(seed);
        let online = QNet::new(spec.inputs(), &cfg.hidden, &mut rng);
        let grads = Grads::zeros(&online.mlp);
        let mut adam = Adam::new(cfg.lr);
        adam.clip_norm = cfg.clip_norm;
        Ok(Self {
            target: online.clone(),
            replay: Replay::new(spec.inputs(), cfg.replay),
            epsilon: cfg.epsilon_start,
            scenario,
            rooms,
            seed,
            spec,
            goal,
            rng,
            online,
            adam,
            grads,
            cfg,
            steps: 0,
            episodes: 0,
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &DqnConfig {
        &self.cfg
    }

    /// The online network.
    #[must_use]
    pub fn net(&self) -> &QNet {
        &self.online
    }

    /// The feature layout.
    #[must_use]
    pub fn spec(&self) -> &FeatureSpec {
        &self.spec
    }

    /// The learning rate the next episode trains with.
    #[must_use]
    pub fn learning_rate(&self) -> f32 {
        self.lr_at(self.episodes)
    }

    /// The number of training rooms.
    #[must_use]
    pub fn rooms(&self) -> usize {
        self.rooms.len()
    }

    /// Episodes trained so far.
    #[must_use]
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The scenario as trained (grid kinematics applied).
    #[must_use]
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The current weights and metadata as safetensors bytes.
    #[must_use]
    pub fn checkpoint(&self) -> Vec<u8> {
        Checkpoint {
            net: self.online.clone(),
            meta: CheckpointMeta {
                variant: self.cfg.variant.clone(),
                features: self.spec,
                grid_step: self.cfg.grid_step,
                scenario: self.scenario.name.clone(),
                episode: self.episodes,
                seed: self.seed,
                extra: self.cfg.describe(),
            },
        }
        .to_bytes()
    }

    fn max_steps(&self) -> u64 {
        move_budget(self.cfg.max_steps, &self.scenario, self.cfg.grid_step)
    }

    /// The room of the next training episode.
    fn room(&self) -> &[Arc<Recording>] {
        let n = self.rooms.len() as u64;
        #[expect(clippy::cast_possible_truncation, reason = "the index is below the number of rooms")]
        let i = ((self.episodes / self.cfg.room_block.max(1)) % n) as usize;
        &self.rooms[i]
    }

    /// The learning rate of episode `e`.
    #[expect(clippy::cast_possible_truncation, reason = "episode counts are small")]
    fn lr_at(&self, e: u64) -> f32 {
        if self.cfg.lr_decay >= 1.0 {
            return self.cfg.lr;
        }
        (self.cfg.lr * self.cfg.lr_decay.powi(e.min(i32::MAX as u64) as i32)).max(self.cfg.lr_min)
    }

    /// Plays one ε-greedy episode, learning as it goes.
    pub fn train_episode(&mut self) -> Result<EpisodeStats, TrainError> {
        self.adam.lr = self.lr_at(self.episodes);
        let mut ep = Episode::new(&self.scenario, self.room(), self.seed)?;
        let mut moves = 0u64;
        let mut visited = BTreeSet::new();
        visited.insert(cell(&ep, self.cfg.grid_step));
        let mut s = observe(&ep, &self.spec, moves);
        let mut window: VecDeque<(Vec<f32>, usize, f32)> = VecDeque::new();
        let (mut ret, mut loss_sum, mut updates) = (0.0f64, 0.0f64, 0u32);
        let mut success = false;
        for _ in 0..self.max_steps() {
            let a = if self.rng.next_f32() < self.epsilon { self.rng.below(4) } else { self.online.greedy(&s) };
            let out = move_once(&mut ep, a, self.cfg.grid_step, &mut visited, self.goal);
            moves += 1;
            let r = move_reward(&self.cfg.reward, out.case, out.distance, out.contact);
            ret += f64::from(r);
            let s2 = observe(&ep, &self.spec, moves);
            success = out.case == RewardCase::Goal;
            let terminal = success || out.ended_other || (self.cfg.end_on_contact && out.contact && moves > 1);
            let ended = terminal || out.timed_out || moves >= self.max_steps();
            window.push_back((s, a, r));
            self.flush(&mut window, &s2, terminal, ended);
            self.steps += 1;
            if self.replay.len >= self.cfg.batch.max(1) && self.steps.is_multiple_of(self.cfg.train_every.max(1)) {
                loss_sum += f64::from(self.learn());
                updates += 1;
            }
            self.epsilon = (self.epsilon * self.cfg.epsilon_decay).max(self.cfg.epsilon_min);
            if self.cfg.target_sync > 0 && self.steps.is_multiple_of(self.cfg.target_sync) {
                self.target = self.online.clone();
            }
            s = s2;
            if ended {
                break;
            }
        }
        let stats = EpisodeStats {
            episode: self.episodes,
            steps: moves,
            ret,
            success,
            contacts: contacts(&ep),
            epsilon: self.epsilon,
            #[expect(clippy::cast_possible_truncation, reason = "loss is f32")]
            loss: if updates == 0 { 0.0 } else { (loss_sum / f64::from(updates)) as f32 },
            final_distance: position(&ep).distance(self.goal),
        };
        self.episodes += 1;
        Ok(stats)
    }

    /// Emits n-step transitions from `window` (oldest first) into the replay buffer.
    fn flush(&mut self, window: &mut VecDeque<(Vec<f32>, usize, f32)>, s2: &[f32], terminal: bool, ended: bool) {
        let n = self.cfg.n_step.max(1);
        let gamma = self.cfg.gamma;
        while window.len() >= n || (ended && !window.is_empty()) {
            let mut ret = 0.0f32;
            let mut g = 1.0f32;
            for (_, _, r) in window.iter() {
                ret += g * r;
                g *= gamma;
            }
            let discount = if terminal { 0.0 } else { g };
            if let Some((s0, a0, _)) = window.pop_front() {
                self.replay.push(&s0, a0, ret, discount, s2);
            }
            if !ended {
                break;
            }
        }
    }

    /// One minibatch update; returns the loss.
    fn learn(&mut self) -> f32 {
        let b = self.cfg.batch;
        let n = self.spec.inputs();
        let mut s = Vec::with_capacity(b * n);
        let mut s2 = Vec::with_capacity(b * n);
        let mut picks = Vec::with_capacity(b);
        for _ in 0..b {
            let i = self.rng.below(self.replay.len);
            s.extend_from_slice(&self.replay.s[i * n..(i + 1) * n]);
            s2.extend_from_slice(&self.replay.s2[i * n..(i + 1) * n]);
            picks.push(i);
        }
        let (q, tape) = self.online.mlp.forward_train(&s, b);
        let bootstrap = if self.cfg.target_sync > 0 { &self.target } else { &self.online };
        let q_next = bootstrap.mlp.forward(&s2, b);
        let chooser = if self.cfg.double { Some(self.online.mlp.forward(&s2, b)) } else { None };
        let mut target = q.clone();
        let mut mask = vec![false; q.len()];
        for (row, &i) in picks.iter().enumerate() {
            let next = &q_next[row * 4..row * 4 + 4];
            let value = match &chooser {
                Some(c) => next[argmax(&c[row * 4..row * 4 + 4])],
                None => next.iter().copied().fold(f32::NEG_INFINITY, f32::max),
            };
            let a = usize::from(self.replay.a[i]);
            target[row * 4 + a] = self.replay.r[i] + self.replay.discount[i] * value;
            mask[row * 4 + a] = true;
        }
        let (loss, grad) = match self.cfg.loss {
            Loss::Mse => masked_mse(&q, &target, &mask),
            Loss::Huber(d) => masked_huber(&q, &target, &mask, d),
        };
        self.grads.zero();
        self.online.mlp.backward(&tape, &grad, &mut self.grads);
        self.adam.step(&mut self.online.mlp, &self.grads);
        loss
    }

    /// A greedy rollout of the current network among `ghosts` (the first training room's if
    /// `None`).
    pub fn evaluate(&self, ghosts: Option<&[Arc<Recording>]>) -> Result<Rollout, TrainError> {
        greedy_rollout(
            &self.scenario,
            ghosts.unwrap_or(&self.rooms[0]),
            &self.online,
            &self.spec,
            self.cfg.grid_step,
            self.max_steps(),
            self.seed,
        )
    }
}

/// Moves that fit in an episode: at most `max_steps`, and no more than the scenario's time limit
/// (in ticks) holds at `ceil(step / 2)` ticks per move.
#[must_use]
pub fn move_budget(max_steps: u64, scenario: &Scenario, step: f64) -> u64 {
    max_steps.min(scenario.time_limit / u64::from(grid_move_ticks(step)))
}

/// What the trainer saw on one tick of a move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TickSeen {
    /// The run reached the goal on this tick (it ends there).
    pub at_goal: bool,
    /// A wall or the world bounds blocked this tick's motion.
    pub wall_blocked: bool,
    /// The agent ended the tick touching another agent or a ghost.
    pub touching: bool,
    /// A contact with another agent or a ghost began on this tick.
    pub onset: bool,
}

/// Eq. 22's case for a whole move from its ticks, given whether the cell it ends on was visited
/// before, and whether the move started a contact.
///
/// One decision is one transition with one eq. 22 reward, as when a move took one tick, so the
/// rewards keep the scale the preset's constants were tuned on: the goal if any tick reached it
/// (the run ends there); an obstacle if on any tick a wall blocked the agent or it touched
/// someone (walking through a person mid-move is not free); else the revisit or step case of
/// the cell the move ends on, the step cost charged once with `d` at the move's end. The
/// contact-onset penalty is charged once per move that starts one or more contacts.
#[must_use]
pub fn macro_case(ticks: &[TickSeen], visited: bool) -> (RewardCase, bool) {
    let at_goal = ticks.iter().any(|t| t.at_goal);
    let obstacle = ticks.iter().any(|t| t.wall_blocked || t.touching);
    (RewardCase::classify(at_goal, obstacle, visited), ticks.iter().any(|t| t.onset))
}

/// What one move did.
struct Moved {
    case: RewardCase,
    distance: f64,
    timed_out: bool,
    ended_other: bool,
    /// A new contact began this move.
    contact: bool,
}

fn position(ep: &Episode) -> Vec2 {
    ep.world.bodies()[ep.world.live()[0].id as usize].pose.position()
}

fn contacts(ep: &Episode) -> u32 {
    let s = ep.world.live()[0].stats;
    s.agent_contacts + s.ghost_contacts
}

#[expect(clippy::cast_possible_truncation, reason = "cells of a 600 px world")]
fn cell(ep: &Episode, step: f64) -> (i64, i64) {
    let p = position(ep);
    ((p.x / step).round() as i64, (p.y / step).round() as i64)
}

/// The features of the live agent in `ep` after `moves` moves.
fn observe(ep: &Episode, spec: &FeatureSpec, moves: u64) -> Vec<f32> {
    let p = position(ep);
    let others: Vec<(u32, [f64; 2])> = match spec.kind {
        FeatureKind::Own => Vec::new(),
        FeatureKind::Rich { .. } => {
            ep.world.observe(0, &ep.config, Vec::new()).others.iter().map(|o| (o.id, [o.pose.x, o.pose.y])).collect()
        }
    };
    features(spec, [p.x, p.y], moves, &others)
}

/// Steps `ep` through the whole move `a` (one decision, then the ticks the world walks it on
/// its own, until the move is done or the run ends) and classifies it by eq. 22 ([`macro_case`]).
fn move_once(ep: &mut Episode, a: usize, step: f64, visited: &mut BTreeSet<(i64, i64)>, goal: Vec2) -> Moved {
    let action = Action::Grid(GridMove::ALL[a.min(3)]);
    let mut answer = Some(Ok(ActOutput::action(action)));
    let mut ticks = Vec::with_capacity(grid_move_ticks(step) as usize);
    loop {
        let before = contacts(ep);
        ep.step_with(&[answer.take()]);
        let live = &ep.world.live()[0];
        ticks.push(TickSeen {
            at_goal: live.outcome == Some(Outcome::Success),
            wall_blocked: live.wall_blocked,
            touching: !live.contacts.is_empty(),
            onset: contacts(ep) > before,
        });
        if live.outcome.is_some() || ep.world.awaits_decision(0) {
            break;
        }
    }
    let live = &ep.world.live()[0];
    let fresh = visited.insert(cell(ep, step));
    let (case, contact) = macro_case(&ticks, !fresh);
    Moved {
        case,
        distance: position(ep).distance(goal),
        timed_out: live.outcome == Some(Outcome::Timeout),
        ended_other: matches!(live.outcome, Some(Outcome::Collision | Outcome::Fault)),
        contact,
    }
}

/// Plays `net` greedily on `scenario` (already on grid moves) among `ghosts`.
pub fn greedy_rollout(
    scenario: &Scenario,
    ghosts: &[Arc<Recording>],
    net: &QNet,
    spec: &FeatureSpec,
    step: f64,
    max_steps: u64,
    seed: u64,
) -> Result<Rollout, TrainError> {
    let (scenario, goal) = grid_scenario(scenario, step)?;
    let mut ep = Episode::new(&scenario, ghosts, seed)?;
    let mut visited = BTreeSet::new();
    let mut success = false;
    let mut moves = 0;
    while moves < move_budget(max_steps, &scenario, step) {
        let a = net.greedy(&observe(&ep, spec, moves));
        let out = move_once(&mut ep, a, step, &mut visited, goal);
        moves += 1;
        success = out.case == RewardCase::Goal;
        if success || ep.world.live()[0].outcome.is_some() {
            break;
        }
    }
    Ok(Rollout {
        success,
        contacts: contacts(&ep),
        wall_contacts: ep.world.live()[0].stats.wall_contacts,
        steps: moves,
        ticks: ep.world.tick(),
        final_distance: position(&ep).distance(goal),
    })
}
