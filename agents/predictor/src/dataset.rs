//! Training samples from a room's recordings, rebuilding what each player saw when it ran.
//!
//! A room is an ordered list of recordings, and a run replays every earlier recording of the
//! room as a ghost, aligned by episode tick: ghost `i` shows `frame_at(t)` at tick `t`, from its
//! own `start_tick` to its last frame (`tui/run/src/seed.rs::generate_room`, `core/src/world.rs`).
//! Recordings saved from one episode (consecutive recordings with the same scenario and seed)
//! were live together, so they are each other's neighbours too. So the agents around recording
//! `j` at tick `t` are the recordings of earlier episodes and of its own episode that have a
//! frame at `t`. Live agents that were not saved (the scenario's company in `sds play`) are
//! not in any recording and cannot be rebuilt.
//!
//! A sample is taken every `sample_every` ticks of each recording whose goal is social, while
//! the recording still reaches `t + horizon_ticks()` (the targets need every future action).
//! Windows are stored without the goal one-hot ([`FeatureConfig::base`]); a conditioned model
//! appends it ([`Dataset::windows_for`]). Rooms are never split: a dataset holds whole rooms.

use sds_core::dynamics::Action;
use sds_core::goal::GoalKind;
use sds_core::recording::Recording;

use crate::features::{FeatureConfig, Neighbour, TrackPoint, action_of, append_onehot, point_at, targets, window};

/// How samples are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatasetConfig {
    /// The feature shape (its one-hot flag is ignored: windows are stored without it).
    pub features: FeatureConfig,
    /// Ticks between samples of one recording (consecutive ticks are near-duplicates).
    pub sample_every: usize,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self { features: FeatureConfig::default(), sample_every: 5 }
    }
}

/// The social goal of a recorded goal kind; a point goal has none.
pub fn social_goal(kind: GoalKind) -> Option<GoalKind> {
    kind.social_index().map(|_| kind)
}

/// A recording as a neutral track: the pose of each frame and the action that led to it.
pub fn track_from_recording(rec: &Recording) -> Vec<TrackPoint> {
    let kin = rec.agent.kinematics;
    let mut prev: Option<Action> = None;
    rec.frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let p = TrackPoint {
                tick: rec.start_tick + k as u64,
                x: f.pose.x,
                y: f.pose.y,
                theta: f.pose.theta,
                action: prev.map(|a| a.as_unicycle(kin)),
            };
            prev = f.action;
            p
        })
        .collect()
}

/// Samples of one or more whole rooms, parallel arrays indexed by sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    /// The shape, always without the one-hot.
    pub features: FeatureConfig,
    /// `len() × window_len()` floats.
    pub windows: Vec<f32>,
    /// `len() × outputs()` floats (eq. 11 layout).
    pub targets: Vec<f32>,
    /// Each sample's goal.
    pub goals: Vec<GoalKind>,
    /// The pose `(x, y, θ°)` at the sample tick.
    pub starts: Vec<(f64, f64, f64)>,
    /// The action that led to that pose (what constant velocity keeps).
    pub last_actions: Vec<(f64, f64)>,
    /// True positions at ticks `t + 1 ..= t + horizon_ticks()`, `horizon_ticks()` pairs per sample.
    pub futures: Vec<(f64, f64)>,
    /// Room names, in the order they were added.
    pub rooms: Vec<String>,
    /// Each sample's index into `rooms`.
    pub room_of: Vec<u32>,
}

impl Dataset {
    /// An empty dataset of `features` (one-hot dropped).
    pub fn empty(features: FeatureConfig) -> Self {
        Self { features: features.base(), ..Self::default() }
    }

    /// Samples.
    pub fn len(&self) -> usize {
        self.goals.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.goals.is_empty()
    }

    /// The samples of one room, given its recordings in play order.
    pub fn from_room(name: &str, recordings: &[Recording], cfg: &DatasetConfig) -> Self {
        let f = cfg.features.base();
        let mut out = Self::empty(f);
        out.rooms.push(name.to_string());
        let tracks: Vec<Vec<TrackPoint>> = recordings.iter().map(track_from_recording).collect();
        // Episode groups: consecutive recordings of the same scenario and seed.
        let mut group = Vec::with_capacity(recordings.len());
        for (i, r) in recordings.iter().enumerate() {
            let same = i > 0 && recordings[i - 1].seed == r.seed && recordings[i - 1].scenario == r.scenario;
            group.push(if same { group[i - 1] } else { i });
        }
        let every = cfg.sample_every.max(1) as u64;
        let horizon = f.horizon_ticks() as u64;
        for (j, rec) in recordings.iter().enumerate() {
            let Some(goal) = social_goal(rec.agent.goal.kind) else { continue };
            let g = group[j];
            let end_group = group.iter().position(|&x| x > g).unwrap_or(recordings.len());
            let others: Vec<Neighbour<'_>> = (0..end_group)
                .filter(|&i| i != j)
                .map(|i| Neighbour { id: i as u32, points: tracks[i].as_slice() })
                .collect();
            let track = &tracks[j];
            let mut t = rec.start_tick;
            while t + horizon <= rec.end_tick() {
                if let Some(y) = targets(&f, t, track)
                    && window(&f, t, track, &others, Some(goal), &mut out.windows)
                {
                    out.targets.extend_from_slice(&y);
                    out.goals.push(goal);
                    let k = (t - rec.start_tick) as usize;
                    let p = track[k];
                    out.starts.push((p.x, p.y, p.theta));
                    out.last_actions.push(action_of(track, k));
                    out.futures
                        .extend((1..=horizon).map(|d| point_at(track, t + d).map_or((p.x, p.y), |q| (q.x, q.y))));
                    out.room_of.push(0);
                }
                t += every;
            }
        }
        out
    }

    /// Appends another dataset's samples (another room); shapes must agree.
    pub fn extend(&mut self, other: Dataset) {
        if self.is_empty() && self.rooms.is_empty() {
            *self = other;
            return;
        }
        let base = self.rooms.len() as u32;
        self.windows.extend(other.windows);
        self.targets.extend(other.targets);
        self.goals.extend(other.goals);
        self.starts.extend(other.starts);
        self.last_actions.extend(other.last_actions);
        self.futures.extend(other.futures);
        self.room_of.extend(other.room_of.into_iter().map(|r| r + base));
        self.rooms.extend(other.rooms);
    }

    /// The samples whose index `keep` accepts, in order.
    pub fn select(&self, keep: impl Fn(usize) -> bool) -> Dataset {
        let f = self.features;
        let (w, o, h) = (f.window_len(), f.outputs(), f.horizon_ticks());
        let mut out = Dataset { features: f, rooms: self.rooms.clone(), ..Dataset::default() };
        for i in (0..self.len()).filter(|&i| keep(i)) {
            out.windows.extend_from_slice(&self.windows[i * w..(i + 1) * w]);
            out.targets.extend_from_slice(&self.targets[i * o..(i + 1) * o]);
            out.goals.push(self.goals[i]);
            out.starts.push(self.starts[i]);
            out.last_actions.push(self.last_actions[i]);
            // Datasets built for training alone (ETH/UCY) carry no futures.
            if let Some(f) = self.futures.get(i * h..(i + 1) * h) {
                out.futures.extend_from_slice(f);
            }
            out.room_of.push(self.room_of[i]);
        }
        out
    }

    /// The samples of one goal (all samples for `None`).
    pub fn for_goal(&self, goal: Option<GoalKind>) -> Dataset {
        self.select(|i| goal.is_none_or(|g| self.goals[i] == g))
    }

    /// Samples per goal, in one-hot order.
    pub fn goal_counts(&self) -> [usize; 5] {
        let mut c = [0; 5];
        for i in self.goals.iter().filter_map(|g| g.social_index()) {
            c[i] += 1;
        }
        c
    }

    /// The windows in the shape `cfg` asks for (with the one-hot when it is set).
    pub fn windows_for(&self, cfg: &FeatureConfig) -> Vec<f32> {
        if cfg.goal_onehot { append_onehot(cfg, &self.windows, &self.goals) } else { self.windows.clone() }
    }
}
