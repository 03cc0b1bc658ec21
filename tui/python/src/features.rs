//! The observation vector a learner gets: its own pose, action and goal, then the `k` nearest
//! others relative to it (docs/DESIGN.md, "Python environments"), in `f64` so that it is the
//! world's numbers, bit for bit, only scaled.

use sds_core::agent::Observation;
use sds_core::dynamics::{ACTION_LIMIT, Action, GRID_SPEED, Vec2};
use sds_core::goal::GoalKind;
use sds_core::map::Map;

/// Entries about the agent itself.
pub const OWN: usize = 12 + GOALS.len();
/// Entries per listed other.
pub const PER_OTHER: usize = 7;
/// The goal kinds of the one-hot block, in this order.
pub const GOALS: [GoalKind; 6] =
    [GoalKind::BlueGem, GoalKind::GreenGem, GoalKind::RedGem, GoalKind::Isolate, GoalKind::Socialize, GoalKind::Point];

/// Length of the vector for `k` others.
pub fn len(k: usize) -> usize {
    OWN + PER_OTHER * k
}

/// Velocity in px per tick that an action gives at heading `theta_deg` (a grid move: its full
/// ticks' speed along the move).
fn velocity(action: Option<Action>, theta_deg: f64) -> Vec2 {
    match action {
        None => Vec2::new(0.0, 0.0),
        Some(Action::Unicycle { v_p, .. }) => {
            let t = theta_deg.to_radians();
            Vec2::new(v_p * t.cos(), v_p * t.sin())
        }
        Some(Action::Grid(m)) => m.delta() * GRID_SPEED,
    }
}

/// Writes the observation of `obs` into `out` (cleared first):
///
/// own: `x/W, y/H, cos θ, sin θ, v_p/2, v_r/2, (gx−x)/W, (gy−y)/H, |g−p|/W, has target,
/// goal progress, tick/time limit`, then the goal kind one-hot ([`GOALS`]); then per other,
/// nearest first, zeros where fewer than `k` are in view: `present, (ox−x)/W, (oy−y)/H,
/// distance/W, vx/2, vy/2, ghost` (its velocity in px/tick from its last action, world axes).
pub fn encode(obs: &Observation, map: &Map, time_limit: u64, k: usize, out: &mut Vec<f64>) {
    out.clear();
    let (w, h) = (map.width, map.height);
    let p = obs.pose.position();
    let t = obs.pose.theta.to_radians();
    let (v_p, v_r) = match obs.last_action {
        Some(Action::Unicycle { v_p, v_r }) => (v_p, v_r),
        Some(Action::Grid(_)) => (GRID_SPEED, 0.0),
        None => (0.0, 0.0),
    };
    let target = obs.goal.target;
    let g = target.map_or(Vec2::new(0.0, 0.0), |g| g - p);
    #[expect(clippy::cast_precision_loss, reason = "ticks are far below 2^52")]
    let time = obs.tick as f64 / time_limit.max(1) as f64;
    out.extend_from_slice(&[
        p.x / w,
        p.y / h,
        t.cos(),
        t.sin(),
        v_p / ACTION_LIMIT,
        v_r / ACTION_LIMIT,
        g.x / w,
        g.y / h,
        g.length() / w,
        f64::from(u8::from(target.is_some())),
        obs.goal_progress,
        time,
    ]);
    out.extend(GOALS.iter().map(|&kind| f64::from(u8::from(obs.goal.kind == kind))));
    for o in obs.others.iter().take(k) {
        let q = o.pose.position() - p;
        let v = velocity(o.last_action, o.pose.theta);
        out.extend_from_slice(&[
            1.0,
            q.x / w,
            q.y / h,
            q.length() / w,
            v.x / ACTION_LIMIT,
            v.y / ACTION_LIMIT,
            f64::from(u8::from(o.ghost)),
        ]);
    }
    out.resize(len(k), 0.0);
}
