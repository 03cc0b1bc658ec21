//! Predicting the other agents: a [`Predictor`] turns the observed history into future actions
//! and the positions they imply; [`ConstantVelocity`] is the paper's baseline.

use crate::geometry::{Obstacles, P2};
use crate::mpc::{State, unicycle_tick};

/// One observation of another agent, as the observation shows it (nothing more is known).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Observation tick.
    pub tick: u64,
    /// Pose: x, y in pixels, heading in degrees.
    pub state: State,
    /// The action that led to this pose, `(v_p, v_r)`, when the observation shows one.
    pub last_action: Option<(f64, f64)>,
    /// Disc radius.
    pub radius: f64,
    /// The agent's social goal, where the observation reveals it.
    pub goal: Option<GoalKind>,
    /// A ghost: the replay of an earlier run, which never saw this run's live agents.
    pub ghost: bool,
}

/// The goal vocabulary, shared with the simulator; a predictor conditions on the five social
/// goals ([`GoalKind::SOCIAL`]), and a point goal is seen as none.
pub use sds_kernel::GoalKind;

/// What has been seen of each other agent, newest last, a bounded window per agent.
#[derive(Debug, Clone, Default)]
pub struct History {
    tracks: Vec<(u32, Vec<Seen>)>,
    me: Vec<Seen>,
    window: usize,
    tick: u64,
}

impl History {
    /// An empty history keeping the last `window` observations per agent.
    pub fn new(window: usize) -> Self {
        Self { tracks: Vec::new(), me: Vec::new(), window: window.max(2), tick: 0 }
    }

    /// Records the observing agent's own pose: to the others it is a neighbour like any other.
    pub fn observe_self(&mut self, seen: Seen) {
        self.me.push(seen);
        if self.me.len() > self.window {
            self.me.remove(0);
        }
    }

    /// The observing agent's own track, oldest first.
    pub fn me(&self) -> &[Seen] {
        &self.me
    }

    /// The latest observed tick.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// How many observations per agent are kept.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Records one tick's observation of the others; agents unseen for a second are forgotten.
    pub fn observe(&mut self, tick: u64, seen: impl IntoIterator<Item = (u32, Seen)>) {
        self.tick = tick;
        for (id, s) in seen {
            match self.tracks.iter_mut().find(|(i, _)| *i == id) {
                Some((_, track)) => {
                    track.push(s);
                    if track.len() > self.window {
                        track.remove(0);
                    }
                }
                None => self.tracks.push((id, vec![s])),
            }
        }
        self.tracks.retain(|(_, t)| t.last().is_some_and(|s| s.tick + 60 >= tick));
    }

    /// Agents seen on the latest tick, with their tracks (oldest first), in first-seen order.
    pub fn current(&self) -> impl Iterator<Item = (u32, &[Seen])> {
        let tick = self.tick;
        self.tracks
            .iter()
            .filter(move |(_, t)| t.last().is_some_and(|s| s.tick == tick))
            .map(|(i, t)| (*i, t.as_slice()))
    }
}

/// One agent's predicted future.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The agent's id.
    pub id: u32,
    /// Its radius.
    pub radius: f64,
    /// Predicted actions `(v_p, v_r)` for ticks t+1 .. t+H.
    pub actions: Vec<(f64, f64)>,
    /// Positions after each predicted action: `positions[k]` is the centre at t+k+1.
    pub positions: Vec<P2>,
}

impl Prediction {
    /// The forecast as the world would let it happen: each tick's move is applied from where
    /// the last one ended, and the disc is pushed out of any wall it would enter. Someone
    /// forecast into a wall then slides along it, as the simulator moves them (and as people
    /// heading for a door beside it turn into it), instead of passing through it.
    pub fn slide_along_walls(&mut self, map: &Obstacles) {
        let mut last: Option<(P2, P2)> = None;
        for p in &mut self.positions {
            let raw = *p;
            let next = last.map_or(raw, |(raw_before, at)| at + (raw - raw_before));
            *p = map.push_out(next, self.radius);
            last = Some((raw, *p));
        }
    }
}

/// Predicts the others' actions over a horizon from what has been observed of them.
pub trait Predictor {
    /// Short name used in scenario parameters (`cv`, `rnn`).
    fn name(&self) -> &'static str;
    /// The predicted actions over `horizon` ticks for every agent seen on the latest tick.
    fn predict(&mut self, history: &History, horizon: usize) -> Vec<Prediction>;
}

/// The paper's baseline: every agent keeps its last observed action.
#[derive(Debug, Clone, Copy, Default)]
pub struct ConstantVelocity;

impl ConstantVelocity {
    /// The last action: as observed, else inferred from the last two poses, else standing.
    pub(crate) fn last_action(track: &[Seen]) -> (f64, f64) {
        let Some(last) = track.last() else { return (0.0, 0.0) };
        if let Some(a) = last.last_action {
            return a;
        }
        match track.len().checked_sub(2).map(|i| track[i]) {
            // Under eq. 6 the position moves along the old heading, so the displacement projected on it is v_p.
            Some(prev) if last.tick == prev.tick + 1 => {
                let (s, c) = prev.state.theta.to_radians().sin_cos();
                let v = (last.state.x - prev.state.x) * c + (last.state.y - prev.state.y) * s;
                let w = wrap_degrees(last.state.theta - prev.state.theta);
                (v.clamp(-2.0, 2.0), w.clamp(-2.0, 2.0))
            }
            _ => (0.0, 0.0),
        }
    }
}

impl Predictor for ConstantVelocity {
    fn name(&self) -> &'static str {
        "cv"
    }

    fn predict(&mut self, history: &History, horizon: usize) -> Vec<Prediction> {
        history
            .current()
            .map(|(id, track)| {
                let last = track[track.len() - 1];
                let action = Self::last_action(track);
                let actions = vec![action; horizon];
                Prediction { id, radius: last.radius, positions: rollout(last.state, &actions), actions }
            })
            .collect()
    }
}

/// The positions a sequence of actions implies from `state` under the unicycle, ignoring walls.
pub fn rollout(state: State, actions: &[(f64, f64)]) -> Vec<P2> {
    let mut s = state;
    actions
        .iter()
        .map(|&(v, w)| {
            s = unicycle_tick(s, v, w);
            P2::new(s.x, s.y)
        })
        .collect()
}

/// The planners' angle wrap: the rounding one they were tuned and measured with (the kernel
/// says why it is not the exact one yet).
pub use sds_kernel::wrap_degrees_rounding as wrap_degrees;

/// The predictor called `name` (`cv`); `None` for an unknown name.
pub fn predictor_by_name(name: &str) -> Option<Box<dyn Predictor>> {
    match name {
        "cv" | "constant-velocity" => Some(Box::new(ConstantVelocity)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(tick: u64, x: f64, y: f64, theta: f64, last_action: Option<(f64, f64)>) -> Seen {
        Seen { tick, state: State { x, y, theta }, last_action, radius: 10.0, goal: None, ghost: false }
    }

    fn check_prediction(track: Vec<Seen>, expected_action: (f64, f64), expected_end: P2) {
        let mut h = History::new(8);
        for s in track {
            h.observe(s.tick, [(7, s)]);
        }
        let p = ConstantVelocity.predict(&h, 10);
        assert_eq!(p.len(), 1);
        let (v, w) = p[0].actions[9];
        assert!((v - expected_action.0).abs() < 1e-9 && (w - expected_action.1).abs() < 1e-9, "{:?}", p[0]);
        assert!(p[0].positions[9].distance(expected_end) < 1e-9, "{:?}", p[0].positions[9]);
    }

    #[test]
    fn keeps_the_observed_action() {
        check_prediction(vec![seen(3, 100.0, 100.0, 0.0, Some((2.0, 0.0)))], (2.0, 0.0), P2::new(120.0, 100.0));
    }

    #[test]
    fn infers_the_action_from_two_poses_when_none_is_shown() {
        let track = vec![seen(3, 100.0, 100.0, 90.0, None), seen(4, 100.0, 101.5, 90.0, None)];
        check_prediction(track, (1.5, 0.0), P2::new(100.0, 116.5));
    }

    #[test]
    fn a_single_pose_without_action_stands_still() {
        check_prediction(vec![seen(3, 50.0, 60.0, 10.0, None)], (0.0, 0.0), P2::new(50.0, 60.0));
    }

    #[test]
    fn forgets_agents_not_seen_on_the_latest_tick() {
        let mut h = History::new(4);
        h.observe(1, [(1, seen(1, 0.0, 0.0, 0.0, None)), (2, seen(1, 5.0, 0.0, 0.0, None))]);
        h.observe(2, [(2, seen(2, 6.0, 0.0, 0.0, None))]);
        let ids: Vec<u32> = ConstantVelocity.predict(&h, 3).iter().map(|p| p.id).collect();
        assert_eq!(ids, vec![2]);
    }
}
