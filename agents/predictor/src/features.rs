//! The predictor's inputs and targets (eq. 9-11), computed by one function for the planner and the datasets.
//!
//! A window describes one *target* agent at its latest tick `t`; it is `history` steps of
//! `inputs()` features, oldest first. Step `k` (0-based) samples tick
//! `s_k = t − (history − 1 − k) · history_stride`, so the newest step is `t` itself.
//! Each step is eq. 9-10: `(p_x, p_y, sin p_θ, cos p_θ, v_p, v_r)` of the target, then
//! `(p_obs,x − p_x, p_obs,y − p_y)` for each neighbour slot, then (conditioned models only) the
//! target's goal as a five-way one-hot. Positions are pixels in the world frame, the heading is
//! degrees converted to radians for sin and cos, and `(v_p, v_r)` is the action that *led to*
//! the pose at `s_k` (px/tick, deg/tick), as an observation shows it.
//!
//! Decisions (copied into docs/DESIGN.md):
//! - **Strides.** The MPC looks 60 ticks ahead (5 steps × 12 ticks), so ten single-tick actions
//!   (1/6 s) would leave most of its horizon to guesswork. `horizon_stride = 6`: target `k` is
//!   the mean action over ticks `t + 6k … t + 6k + 5` and is rolled out by holding it for 6
//!   ticks, so the ten targets cover the MPC's 60 ticks. `history_stride = 2`: the 30 history
//!   steps span 59 ticks (about one second), the same scale as the future, at half the cost of
//!   30 consecutive ticks and without stretching H beyond what the planner's `History` keeps.
//!   The planner needs `FeatureConfig::history_ticks()` (60) observations per agent.
//! - **Neighbours.** The `neighbours` (11) other agents nearest to the target at `t` (centre
//!   distance, ties by id), among those present at exactly `t`, nearest first. Each keeps its
//!   slot over the whole window, so a slot is one person's relative trajectory.
//! - **Fewer neighbours, or a neighbour not seen at a step.** The slot holds the relative position
//!   `FAR = (+600, +600)` px: beyond any interaction in a 600 × 600 world (no two agents can
//!   really be that far apart in both axes), whereas `(0, 0)` would mean "on top of me". A
//!   neighbour seen before `s_k` but not at it (a gap in the observations) holds its latest pose
//!   at or before `s_k`.
//! - **A short target track** (the agent just appeared, or the window reaches before its first
//!   observation): the steps before the first known pose repeat that pose with zero actions, as
//!   if the agent had stood there. A gap inside the track holds the latest earlier pose and its action.
//! - **A missing action** is inferred from two consecutive poses as `ConstantVelocity` does
//!   (displacement projected on the old heading, wrapped heading change, clamped to ±2), else 0.
//! - **Targets (eq. 11)** are laid out as the paper's 2 × T matrix read row by row: the ten
//!   `v_p` first, then the ten `v_r`.
//!
//! Both callers convert into the neutral [`TrackPoint`] list: [`track_from_seen`] for the
//! planner's `History`, and the dataset's conversion of a recording (feature `train`).

use sds_planning::mpc::unicycle_tick;
use sds_planning::predict::wrap_degrees;
use sds_planning::{GoalKind, Seen, State};
use serde::{Deserialize, Serialize};

/// Version of the feature definition; a model trained on another version is refused.
pub const FEATURE_VERSION: u32 = 1;

/// Relative position of an empty neighbour slot, in pixels: farther than any real neighbour.
pub const FAR: (f32, f32) = (600.0, 600.0);

/// Number of social goals in the one-hot.
pub const GOALS: usize = GoalKind::SOCIAL.len();

/// Features of the target agent itself per step (eq. 9).
pub const AGENT_FEATURES: usize = 6;

/// The shape of windows and targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FeatureConfig {
    /// History steps H.
    pub history: usize,
    /// Ticks between history steps.
    pub history_stride: usize,
    /// Predicted actions T.
    pub horizon: usize,
    /// Ticks each predicted action spans (averaged in targets, held in rollouts).
    pub horizon_stride: usize,
    /// Neighbour slots.
    pub neighbours: usize,
    /// Append the target's goal as a one-hot to every step (the goal-conditioned model).
    pub goal_onehot: bool,
    /// Describe every step in the target's newest frame instead of the world's: positions
    /// relative to its newest pose and rotated so that its heading points along +x, headings
    /// relative to its newest heading, neighbours' offsets rotated alike.
    ///
    /// Off for the simulator's world, where the walls make absolute positions informative; on
    /// for ETH/UCY, where every scene has its own coordinates and main walking directions, and
    /// a model trained on four scenes must carry over to the fifth.
    #[serde(default)]
    pub relative: bool,
    /// The network predicts each action minus the constant-velocity actions of
    /// [`baseline_actions`], so an output of zero is the constant-velocity forecast.
    #[serde(default)]
    pub residual: bool,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            history: 30,
            history_stride: 2,
            horizon: 10,
            horizon_stride: 6,
            neighbours: 11,
            goal_onehot: false,
            relative: false,
            residual: false,
        }
    }
}

impl FeatureConfig {
    /// The default shape with the goal one-hot (33 inputs).
    pub fn conditioned() -> Self {
        Self { goal_onehot: true, ..Self::default() }
    }

    /// The same shape without the goal one-hot.
    pub fn base(&self) -> Self {
        Self { goal_onehot: false, ..*self }
    }

    /// Features per step: 6 + 2 · neighbours (+ 5 with the one-hot).
    pub fn inputs(&self) -> usize {
        AGENT_FEATURES + 2 * self.neighbours + if self.goal_onehot { GOALS } else { 0 }
    }

    /// Outputs of the network: `2 · horizon`.
    pub fn outputs(&self) -> usize {
        2 * self.horizon
    }

    /// Floats in one window: `history · inputs()`.
    pub fn window_len(&self) -> usize {
        self.history * self.inputs()
    }

    /// Observations per agent the planner's history must keep: the window plus one pose to infer an action.
    pub fn history_ticks(&self) -> usize {
        self.history.saturating_sub(1) * self.history_stride.max(1) + 2
    }

    /// Ticks the predicted actions cover: `horizon · horizon_stride`.
    pub fn horizon_ticks(&self) -> usize {
        self.horizon * self.horizon_stride.max(1)
    }
}

/// One observed pose of an agent: the neutral track both the planner and the datasets convert into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Tick of the observation.
    pub tick: u64,
    /// x, pixels.
    pub x: f64,
    /// y, pixels.
    pub y: f64,
    /// Heading, degrees.
    pub theta: f64,
    /// The action `(v_p, v_r)` that led to this pose, when known.
    pub action: Option<(f64, f64)>,
}

/// A track as the planner's `History` holds it.
pub fn track_from_seen(track: &[Seen]) -> Vec<TrackPoint> {
    track
        .iter()
        .map(|s| TrackPoint { tick: s.tick, x: s.state.x, y: s.state.y, theta: s.state.theta, action: s.last_action })
        .collect()
}

/// Index of the latest point at or before `tick` (points sorted by tick).
fn at_or_before(points: &[TrackPoint], tick: u64) -> Option<usize> {
    points.partition_point(|p| p.tick <= tick).checked_sub(1)
}

/// The point at exactly `tick`, if observed.
pub fn point_at(points: &[TrackPoint], tick: u64) -> Option<&TrackPoint> {
    at_or_before(points, tick).map(|i| &points[i]).filter(|p| p.tick == tick)
}

/// The action that led to `points[i]`: as observed, else inferred from the previous tick's pose, else standing.
pub fn action_of(points: &[TrackPoint], i: usize) -> (f64, f64) {
    let p = points[i];
    if let Some(a) = p.action {
        return a;
    }
    match i.checked_sub(1).map(|j| points[j]) {
        Some(prev) if prev.tick + 1 == p.tick => {
            let (s, c) = libm::sincos(prev.theta.to_radians());
            let v = (p.x - prev.x) * c + (p.y - prev.y) * s;
            let w = wrap_degrees(p.theta - prev.theta);
            (v.clamp(-2.0, 2.0), w.clamp(-2.0, 2.0))
        }
        _ => (0.0, 0.0),
    }
}

/// A candidate neighbour: an id (for ties) and its track.
#[derive(Debug, Clone, Copy)]
pub struct Neighbour<'a> {
    /// Id; ties in distance go to the smaller id.
    pub id: u32,
    /// Its observed poses, sorted by tick.
    pub points: &'a [TrackPoint],
}

/// The up to `cfg.neighbours` candidates present at `tick`, nearest to `(x, y)` first.
fn nearest<'a>(cfg: &FeatureConfig, tick: u64, x: f64, y: f64, candidates: &[Neighbour<'a>]) -> Vec<&'a [TrackPoint]> {
    let mut near: Vec<(f64, u32, &'a [TrackPoint])> = candidates
        .iter()
        .filter_map(|n| point_at(n.points, tick).map(|p| ((p.x - x).hypot(p.y - y), n.id, n.points)))
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.truncate(cfg.neighbours);
    near.into_iter().map(|(_, _, p)| p).collect()
}

/// Appends the window of `target` at its tick `tick` to `out` (`cfg.window_len()` floats).
///
/// `target` must hold a point at or before `tick`; otherwise nothing is appended and `false`
/// is returned. `candidates` are the other agents (the target itself must not be among them);
/// the nearest present at `tick` fill the slots. `goal` fills the one-hot when
/// `cfg.goal_onehot` (all zeros when unknown).
pub fn window(
    cfg: &FeatureConfig,
    tick: u64,
    target: &[TrackPoint],
    candidates: &[Neighbour<'_>],
    goal: Option<GoalKind>,
    out: &mut Vec<f32>,
) -> bool {
    let Some(last) = at_or_before(target, tick) else { return false };
    let me = target[last];
    let slots = nearest(cfg, tick, me.x, me.y, candidates);
    let stride = cfg.history_stride.max(1) as u64;
    out.reserve(cfg.window_len());
    // The frame of the newest pose: rotation by −θ (identity in the world frame).
    let (rs, rc) = if cfg.relative { libm::sincos(-me.theta.to_radians()) } else { (0.0, 1.0) };
    let rot = |dx: f64, dy: f64| (dx * rc - dy * rs, dx * rs + dy * rc);
    for k in 0..cfg.history {
        let back = (cfg.history - 1 - k) as u64 * stride;
        let s = tick.checked_sub(back);
        // Before the track (or before tick 0): the oldest pose, standing.
        let (p, (v, w)) = match s.and_then(|s| at_or_before(target, s)) {
            Some(i) => (target[i], action_of(target, i)),
            None => (target[0], (0.0, 0.0)),
        };
        // libm, not the platform's: the same bits natively and inside wasm.
        let heading = if cfg.relative { p.theta - me.theta } else { p.theta };
        let (sin, cos) = libm::sincos(heading.to_radians());
        let (px, py) = if cfg.relative { rot(p.x - me.x, p.y - me.y) } else { (p.x, p.y) };
        out.extend_from_slice(&[px as f32, py as f32, sin as f32, cos as f32, v as f32, w as f32]);
        for n in 0..cfg.neighbours {
            let rel = slots.get(n).and_then(|pts| s.and_then(|s| at_or_before(pts, s)).map(|i| &pts[i]));
            match rel {
                Some(o) => {
                    let (dx, dy) = rot(o.x - p.x, o.y - p.y);
                    out.extend_from_slice(&[dx as f32, dy as f32]);
                }
                None => out.extend_from_slice(&[FAR.0, FAR.1]),
            }
        }
        if cfg.goal_onehot {
            push_onehot(goal, out);
        }
    }
    true
}

/// Blocks that move less than this (pixels) are standing: no move, no turn.
pub const STANDING_PX: f64 = 1.0;

/// The constant action `(v_p, v_r)` held for `ticks` ticks that takes `from` closest to `to`:
/// the circular arc through both points tangent to the current heading (backwards when `to`
/// lies behind), clamped to ±2; standing still under [`STANDING_PX`].
pub fn arc_action(from: State, to: (f64, f64), ticks: usize) -> (f64, f64) {
    let (dx, dy) = (to.0 - from.x, to.1 - from.y);
    let len = (dx * dx + dy * dy).sqrt();
    // Annotation jitter of a person standing still is not a turn to learn.
    if len < STANDING_PX {
        return (0.0, 0.0);
    }
    let alpha = wrap_degrees(libm::atan2(dy, dx).to_degrees() - from.theta);
    // A point behind is reached backwards: the same arc geometry on the reversed heading.
    let (alpha, sign) = if alpha.abs() > 90.0 { (wrap_degrees(alpha - 180.0), -1.0) } else { (alpha, 1.0) };
    let a = alpha.to_radians();
    let arc = if a.abs() < 1e-9 { len } else { len * a / libm::sin(a) };
    let n = ticks.max(1) as f64;
    ((sign * arc / n).clamp(-2.0, 2.0), (2.0 * alpha / n).clamp(-2.0, 2.0))
}

/// The constant-velocity actions of `target` at `tick` that residual models add to their
/// output, one per horizon block: the last `history_stride` ticks' displacement repeated, each
/// block reached by the arc of [`arc_action`] from where the previous block ends. Rolled out,
/// they retrace constant velocity in positions from the current pose and heading, so a
/// residual of zero *is* the constant-velocity forecast. A target seen for less than a stride
/// stands.
pub fn baseline_actions(cfg: &FeatureConfig, tick: u64, target: &[TrackPoint]) -> Vec<(f64, f64)> {
    let stride = cfg.horizon_stride.max(1);
    let mut out = vec![(0.0, 0.0); cfg.horizon];
    let Some(i) = at_or_before(target, tick) else { return out };
    let p = target[i];
    let back = tick.checked_sub(cfg.history_stride.max(1) as u64).and_then(|s| at_or_before(target, s));
    let Some(q) = back.map(|j| target[j]).filter(|q| q.tick < p.tick) else { return out };
    let per = stride as f64 / (p.tick - q.tick) as f64;
    let (dx, dy) = ((p.x - q.x) * per, (p.y - q.y) * per);
    let mut state = State { x: p.x, y: p.y, theta: p.theta };
    for (k, slot) in out.iter_mut().enumerate() {
        let to = (p.x + (k + 1) as f64 * dx, p.y + (k + 1) as f64 * dy);
        let (v, w) = arc_action(state, to, stride);
        for _ in 0..stride {
            state = unicycle_tick(state, v, w);
        }
        *slot = (v, w);
    }
    out
}

/// Appends the five-way one-hot of `goal` (zeros when unknown).
fn push_onehot(goal: Option<GoalKind>, out: &mut Vec<f32>) {
    for g in GoalKind::SOCIAL {
        out.push(if Some(g) == goal { 1.0 } else { 0.0 });
    }
}

/// Windows of `cfg.base()` with the one-hot of each sample's goal appended to every step.
pub fn append_onehot(cfg: &FeatureConfig, base: &[f32], goals: &[GoalKind]) -> Vec<f32> {
    let step = cfg.base().inputs();
    let mut out = Vec::with_capacity(goals.len() * cfg.history * (step + GOALS));
    for (w, &g) in base.chunks_exact(cfg.history * step).zip(goals) {
        for s in w.chunks_exact(step) {
            out.extend_from_slice(s);
            push_onehot(Some(g), &mut out);
        }
    }
    out
}

/// The targets of eq. 11 after tick `tick`: mean actions over each `horizon_stride` block,
/// `v_p` block first; `None` when the track does not reach `tick + horizon_ticks()`.
///
/// The action taken at tick `τ` is the one that led to the pose at `τ + 1`, so this needs the
/// points at ticks `tick + 1 ..= tick + horizon_ticks()` with their actions.
pub fn targets(cfg: &FeatureConfig, tick: u64, target: &[TrackPoint]) -> Option<Vec<f32>> {
    let stride = cfg.horizon_stride.max(1);
    let first = at_or_before(target, tick + 1).filter(|&i| target[i].tick == tick + 1)?;
    let needed = cfg.horizon_ticks();
    let future = target.get(first..first + needed)?;
    if future.iter().enumerate().any(|(k, p)| p.tick != tick + 1 + k as u64 || p.action.is_none()) {
        return None;
    }
    let mut out = vec![0.0f32; cfg.outputs()];
    for (k, block) in future.chunks_exact(stride).enumerate() {
        let (mut v, mut w) = (0.0, 0.0);
        for p in block {
            let (a, b) = p.action.unwrap_or((0.0, 0.0));
            v += a;
            w += b;
        }
        out[k] = (v / stride as f64) as f32;
        out[cfg.horizon + k] = (w / stride as f64) as f32;
    }
    Some(out)
}

/// Per-feature normalisation fitted on the training set; stored with the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    /// Mean of each input feature (`inputs()` values).
    pub in_mean: Vec<f32>,
    /// Standard deviation of each input feature (never 0).
    pub in_std: Vec<f32>,
    /// Mean of each target (`outputs()` values).
    pub out_mean: Vec<f32>,
    /// Standard deviation of each target (never 0).
    pub out_std: Vec<f32>,
}

/// Standard deviations below this are replaced by 1 (a constant feature is only centred).
pub const MIN_STD: f64 = 1e-6;

fn moments(data: &[f32], width: usize, keep: impl Fn(usize) -> bool) -> (Vec<f32>, Vec<f32>) {
    let rows = data.len() / width.max(1);
    let mut sum = vec![0.0f64; width];
    let mut sq = vec![0.0f64; width];
    for row in data.chunks_exact(width) {
        for (j, &x) in row.iter().enumerate() {
            sum[j] += f64::from(x);
            sq[j] += f64::from(x) * f64::from(x);
        }
    }
    let n = rows.max(1) as f64;
    let mut mean = Vec::with_capacity(width);
    let mut std = Vec::with_capacity(width);
    for j in 0..width {
        let m = sum[j] / n;
        let var = (sq[j] / n - m * m).max(0.0);
        let sd = var.sqrt();
        if keep(j) && rows > 0 {
            mean.push(m as f32);
            std.push(if sd < MIN_STD { 1.0 } else { sd as f32 });
        } else {
            mean.push(0.0);
            std.push(1.0);
        }
    }
    (mean, std)
}

impl Normalizer {
    /// The identity normalisation for `cfg`.
    pub fn identity(cfg: &FeatureConfig) -> Self {
        Self {
            in_mean: vec![0.0; cfg.inputs()],
            in_std: vec![1.0; cfg.inputs()],
            out_mean: vec![0.0; cfg.outputs()],
            out_std: vec![1.0; cfg.outputs()],
        }
    }

    /// Means and deviations of `windows` (per feature, over every step of every window) and
    /// `targets`; the goal one-hot is left as it is.
    pub fn fit(cfg: &FeatureConfig, windows: &[f32], targets: &[f32]) -> Self {
        let onehot_from = cfg.base().inputs();
        let (in_mean, in_std) = moments(windows, cfg.inputs(), |j| j < onehot_from);
        let (out_mean, out_std) = moments(targets, cfg.outputs(), |_| true);
        Self { in_mean, in_std, out_mean, out_std }
    }

    /// Normalises windows in place.
    pub fn apply_inputs(&self, windows: &mut [f32]) {
        let width = self.in_mean.len().max(1);
        for row in windows.chunks_exact_mut(width) {
            for ((x, m), s) in row.iter_mut().zip(&self.in_mean).zip(&self.in_std) {
                *x = (*x - m) / s;
            }
        }
    }

    /// Normalises targets in place.
    pub fn apply_targets(&self, targets: &mut [f32]) {
        let width = self.out_mean.len().max(1);
        for row in targets.chunks_exact_mut(width) {
            for ((x, m), s) in row.iter_mut().zip(&self.out_mean).zip(&self.out_std) {
                *x = (*x - m) / s;
            }
        }
    }

    /// Maps normalised outputs back to actions, in place.
    pub fn invert_targets(&self, outputs: &mut [f32]) {
        let width = self.out_mean.len().max(1);
        for row in outputs.chunks_exact_mut(width) {
            for ((x, m), s) in row.iter_mut().zip(&self.out_mean).zip(&self.out_std) {
                *x = *x * s + m;
            }
        }
    }
}
