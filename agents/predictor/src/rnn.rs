//! The learned predictor for the planner: [`RnnPredictor`] runs a [`ModelSet`] on the observed history.
//!
//! Every agent seen on the latest tick for which the set holds a model (a per-goal or the
//! conditioned one when the observation reveals its goal, else the goal-free one) gets the
//! network's prediction; the others get constant velocity. Windows of
//! all agents served by one model go through one batched forward pass. The predicted actions
//! (each spanning `horizon_stride` ticks) are expanded tick by tick, the last held beyond the
//! model's 60 ticks, and rolled out through eq. 6 from the agent's latest observed pose.
//!
//! Cost control: the network costs about 0.26-0.4 ms per agent natively (GRU(64) → GRU(64) over
//! 30 steps; measured with `examples/predict_bench.rs` on the shared 2-core machine), so 11
//! agents every tick would be about 3-4 ms natively and 15-20 ms inside wasm. An agent's
//! network prediction is therefore refreshed only every `refresh` ticks (default:
//! `horizon_stride`, 6, the span of one predicted action), on the ticks where
//! `(tick + id) % refresh == 0`, so the work is spread evenly over ticks (about 2 of 11 agents
//! per tick, 0.7-0.9 ms natively) instead of arriving all at once; new agents are predicted at
//! once. In between, the cached actions are shifted by the ticks elapsed (holding the last one)
//! and rolled out again from the newest observed pose, so positions never lag the observation.
//! A forecast that old is worse than constant velocity, though, and worst where the observer
//! needs it most: beside it, as someone turns towards it or into the door it waits at (the
//! planner's forecasts were 13.7 px off within 45 px of the west passage's mouth, against 11.7
//! fresh and 12.5 for constant velocity). So with [`RnnPredictor::near_refresh`] the agents
//! within a reach of the observer are forecast afresh more often (rrt-mpc: within 80 px, every
//! tick).
//!
//! A ghost replays a run that never saw this one's live agents, so with [`RnnPredictor::blind_ghosts`]
//! a ghost's window holds only other ghosts as neighbours: the network, which learnt that people
//! make way for whoever is near, would otherwise forecast a ghost stepping round the robot. With
//! [`RnnPredictor::causal_ghosts`] it holds only the ghosts recorded before it: a room's players
//! are recorded one after another, each among the ghosts of the earlier ones, and the host numbers
//! a room's ghosts in that order, so a ghost never reacted to one with a larger id.

use sds_planning::predict::{ConstantVelocity, History, Prediction, Predictor, rollout};
use sds_planning::{GoalKind, Seen};

use crate::features::{FeatureConfig, Neighbour, TrackPoint, baseline_actions, track_from_seen, window};
use crate::model::{GoalScope, ModelError, PredictorModel};

/// Id given to the observing agent itself when it is a neighbour in someone's window.
pub const SELF_ID: u32 = u32::MAX;

/// A blob of [`ModelSet::from_blobs`] that is not a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("model {index}: {source}")]
pub struct ModelSetError {
    /// Position of the blob in the list.
    pub index: usize,
    /// What is wrong with it.
    pub source: ModelError,
}

/// The models a predictor can use: at most one per goal, one conditioned and one goal-free.
#[derive(Debug, Clone, Default)]
pub struct ModelSet {
    per_goal: [Option<PredictorModel>; 5],
    conditioned: Option<PredictorModel>,
    any: Option<PredictorModel>,
}

/// Slot of the goal-free model in [`ModelSet`]'s numbering (0..5 per goal, 5 conditioned).
const ANY_SLOT: usize = 6;

impl ModelSet {
    /// An empty set (everything falls back to constant velocity).
    pub fn new() -> Self {
        Self::default()
    }

    /// Reads every blob as a model (the planner's assets); a later model of the same scope replaces an earlier one.
    pub fn from_blobs<B: AsRef<[u8]>>(blobs: &[B]) -> Result<Self, ModelSetError> {
        let mut set = Self::new();
        for (index, b) in blobs.iter().enumerate() {
            set.insert(PredictorModel::from_bytes(b.as_ref()).map_err(|source| ModelSetError { index, source })?);
        }
        Ok(set)
    }

    /// Adds a model in the slot its scope names.
    pub fn insert(&mut self, model: PredictorModel) {
        match model.meta.scope {
            GoalScope::Goal(g) => {
                // A point goal has no slot: no scope names it (its name is refused when read).
                if let Some(i) = g.0.social_index() {
                    self.per_goal[i] = Some(model);
                }
            }
            GoalScope::Conditioned => self.conditioned = Some(model),
            GoalScope::Any => self.any = Some(model),
        }
    }

    /// True if the set holds no model.
    pub fn is_empty(&self) -> bool {
        self.conditioned.is_none() && self.any.is_none() && self.per_goal.iter().all(Option::is_none)
    }

    /// The model for agents with `goal`: the per-goal one (the paper's choice), else the
    /// conditioned one, else the goal-free one.
    pub fn model_for(&self, goal: GoalKind) -> Option<&PredictorModel> {
        self.slot_for(Some(goal)).and_then(|s| self.slot(s))
    }

    /// Slot of the model for an agent whose goal is `goal` (`None`: not revealed): 0..5 per
    /// goal, 5 conditioned, 6 goal-free.
    fn slot_for(&self, goal: Option<GoalKind>) -> Option<usize> {
        match goal {
            Some(g) if g.social_index().is_some_and(|i| self.per_goal[i].is_some()) => g.social_index(),
            Some(_) if self.conditioned.is_some() => Some(5),
            _ => self.any.as_ref().map(|_| ANY_SLOT),
        }
    }

    fn slot(&self, slot: usize) -> Option<&PredictorModel> {
        match slot {
            0..5 => self.per_goal[slot].as_ref(),
            5 => self.conditioned.as_ref(),
            _ => self.any.as_ref(),
        }
    }

    /// Observations per agent the planner's [`History`] must keep for these models.
    pub fn history_ticks(&self) -> usize {
        self.per_goal
            .iter()
            .chain([&self.conditioned, &self.any])
            .flatten()
            .map(|m| m.features().history_ticks())
            .max()
            .unwrap_or(2)
    }

    /// Ticks ahead every model forecasts: the shortest of their horizons (a planner horizon
    /// beyond it would plan against a held last action, not a forecast).
    pub fn horizon_ticks(&self) -> usize {
        self.per_goal
            .iter()
            .chain([&self.conditioned, &self.any])
            .flatten()
            .map(|m| m.features().horizon_ticks())
            .min()
            .unwrap_or(0)
    }
}

/// A cached network prediction of one agent.
#[derive(Debug, Clone)]
struct Cached {
    id: u32,
    tick: u64,
    slot: usize,
    /// Tick-by-tick actions from `tick + 1` on, covering the model's horizon.
    actions: Vec<(f64, f64)>,
}

/// The paper's learned predictor (`predictor = "rnn"`).
#[derive(Debug, Clone)]
pub struct RnnPredictor {
    models: ModelSet,
    refresh: u64,
    cache: Vec<Cached>,
    blind_ghosts: bool,
    causal_ghosts: bool,
    /// `(reach, refresh)`: agents within `reach` px of the observer are refreshed every
    /// `refresh` ticks instead.
    near: Option<(f64, u64)>,
    /// Forward passes run so far (one per model per tick that needed one), for tests and benchmarks.
    pub forward_passes: u64,
}

impl RnnPredictor {
    /// A predictor over `models`, refreshing each agent every `horizon_stride` ticks.
    pub fn new(models: ModelSet) -> Self {
        let refresh =
            (0..=ANY_SLOT).filter_map(|s| models.slot(s)).map(|m| m.features().horizon_stride).min().unwrap_or(1);
        Self::with_refresh(models, refresh)
    }

    /// A predictor that re-runs the network for an agent every `refresh` ticks (1 = every tick).
    pub fn with_refresh(models: ModelSet, refresh: usize) -> Self {
        Self {
            models,
            refresh: refresh.max(1) as u64,
            cache: Vec::new(),
            blind_ghosts: false,
            causal_ghosts: false,
            near: None,
            forward_passes: 0,
        }
    }

    /// Whether a ghost's window leaves out the live agents (the observer included), whom its
    /// recording never saw; off by default.
    pub fn blind_ghosts(mut self, on: bool) -> Self {
        self.blind_ghosts = on;
        self
    }

    /// Whether a ghost's window holds only the ghosts with smaller ids, the ones recorded before
    /// it, whom alone its recording saw (and none of the live agents); off by default.
    pub fn causal_ghosts(mut self, on: bool) -> Self {
        self.causal_ghosts = on;
        self
    }

    /// Agents whose centre is within `reach` px of the observer's get a fresh forward pass every
    /// `refresh` ticks (1: every tick), the others every [`RnnPredictor::with_refresh`] ticks.
    /// A cached forecast goes stale where it matters most: beside the observer, as someone
    /// turns towards it or into the door it waits at. `reach` 0 (the default) is off.
    pub fn near_refresh(mut self, reach: f64, refresh: usize) -> Self {
        self.near = (reach > 0.0).then_some((reach, refresh.max(1) as u64));
        self
    }

    /// The models in use.
    pub fn models(&self) -> &ModelSet {
        &self.models
    }

    fn due(&self, id: u32, slot: usize, tick: u64, near: bool) -> bool {
        match self.cache.iter().find(|c| c.id == id) {
            Some(c) if c.slot == slot && c.tick <= tick => {
                let every = match self.near {
                    Some((_, every)) if near => every.min(self.refresh),
                    _ => self.refresh,
                };
                tick - c.tick >= every || (tick + u64::from(id)).is_multiple_of(self.refresh)
            }
            _ => true,
        }
    }
}

/// Expands strided actions to ticks: each held `stride` ticks.
fn per_tick(actions: &[(f64, f64)], stride: usize) -> Vec<(f64, f64)> {
    actions.iter().flat_map(|&a| std::iter::repeat_n(a, stride.max(1))).collect()
}

/// `len` actions from `actions[skip..]`, holding the last (or standing if there is none).
fn horizon_actions(actions: &[(f64, f64)], skip: usize, len: usize) -> Vec<(f64, f64)> {
    let hold = actions.last().copied().unwrap_or((0.0, 0.0));
    actions.iter().skip(skip).copied().chain(std::iter::repeat(hold)).take(len).collect()
}

impl Predictor for RnnPredictor {
    fn name(&self) -> &'static str {
        "rnn"
    }

    fn predict(&mut self, history: &History, horizon: usize) -> Vec<Prediction> {
        let tick = history.tick();
        let current: Vec<(u32, &[Seen])> = history.current().collect();
        let tracks: Vec<(u32, Vec<TrackPoint>)> = current
            .iter()
            .map(|(id, t)| (*id, track_from_seen(t)))
            .chain((!history.me().is_empty()).then(|| (SELF_ID, track_from_seen(history.me()))))
            .collect();
        // The observer itself is live; `tracks` ends with it when it has been seen.
        let ghost: Vec<bool> = current
            .iter()
            .map(|(_, t)| t.last().is_some_and(|s| s.ghost))
            .chain(std::iter::repeat(false))
            .take(tracks.len())
            .collect();
        // Which agents the network serves, and which of them need a fresh forward pass.
        let mut batches: [Vec<usize>; ANY_SLOT + 1] = Default::default();
        let mut served = Vec::new();
        let me = history.me().last().map(|s| (s.state.x, s.state.y));
        for (i, (id, t)) in current.iter().enumerate() {
            let Some(slot) = self.models.slot_for(t.last().and_then(|s| s.goal)) else { continue };
            served.push(*id);
            let near = match (self.near, me, t.last()) {
                (Some((reach, _)), Some((x, y)), Some(s)) => (s.state.x - x).hypot(s.state.y - y) <= reach,
                _ => false,
            };
            if self.due(*id, slot, tick, near) {
                batches[slot].push(i);
            }
        }
        for (slot, members) in batches.iter().enumerate() {
            let Some(model) = self.models.slot(slot).filter(|_| !members.is_empty()) else { continue };
            let cfg: &FeatureConfig = model.features();
            let mut windows = Vec::with_capacity(members.len() * cfg.window_len());
            for &i in members {
                let (id, target) = (&tracks[i].0, &tracks[i].1);
                let only_ghosts = (self.blind_ghosts || self.causal_ghosts) && ghost[i];
                let only_earlier = self.causal_ghosts && ghost[i];
                let others: Vec<Neighbour<'_>> = tracks
                    .iter()
                    .zip(&ghost)
                    .filter(|((o, _), g)| o != id && (**g || !only_ghosts) && (!only_earlier || o < id))
                    .map(|((o, p), _)| Neighbour { id: *o, points: p.as_slice() })
                    .collect();
                let goal = current[i].1.last().and_then(|s| s.goal);
                window(cfg, tick, target, &others, goal, &mut windows);
            }
            let mut actions = model.predict_actions(&windows, members.len());
            let baselines: Vec<Vec<(f64, f64)>> =
                members.iter().map(|&i| baseline_actions(cfg, tick, &tracks[i].1)).collect();
            model.add_baselines(&mut actions, &baselines);
            self.forward_passes += 1;
            for (k, &i) in members.iter().enumerate() {
                let id = current[i].0;
                let strided = &actions[k * cfg.horizon..(k + 1) * cfg.horizon];
                let entry = Cached { id, tick, slot, actions: per_tick(strided, cfg.horizon_stride) };
                match self.cache.iter_mut().find(|c| c.id == id) {
                    Some(c) => *c = entry,
                    None => self.cache.push(entry),
                }
            }
        }
        // Forget agents no longer seen, so the cache stays as small as the scene.
        self.cache.retain(|c| served.contains(&c.id));
        let mut cv = ConstantVelocity;
        let fallback = cv.predict(history, horizon);
        fallback
            .into_iter()
            .map(|p| {
                let Some(c) = self.cache.iter().find(|c| c.id == p.id) else { return p };
                let Some((_, track)) = current.iter().find(|(id, _)| *id == p.id) else { return p };
                let last = track[track.len() - 1];
                let skip = usize::try_from(tick.saturating_sub(c.tick)).unwrap_or(usize::MAX);
                let actions = horizon_actions(&c.actions, skip, horizon);
                let positions = rollout(last.state, &actions);
                Prediction { id: p.id, radius: p.radius, actions, positions }
            })
            .collect()
    }
}
