//! The greedy baseline: heads straight for its goal, ignoring walls and manners.
//!
//! Gem and point goals: turn towards the target and walk. Isolate: walk away from the nearest
//! agent. Socialize: walk towards the nearest agent and stop at a polite distance.

use sds_sdk::{
    Action, Agent, AgentInfo, Config, GoalKind, GridMove, Kinematics, Observation, Vec2, clamp_action, wrap_degrees,
};

/// The greedy agent's state for one episode.
#[derive(Debug, Clone)]
pub struct Greedy {
    kinematics: Kinematics,
    reach: f64,
    socialize_distance: f64,
    radius: f64,
    /// Which way the next step of marking time goes on the grid; alternated per decision, since
    /// a grid move spans several ticks.
    mark_left: bool,
}

impl Greedy {
    /// Where the agent wants to go this tick, as a direction (not normalised); `None` to stand.
    fn desired(&self, obs: &Observation) -> Option<Vec2> {
        let me = obs.pose.position();
        let nearest =
            obs.others.iter().map(|o| o.pose.position()).min_by(|a, b| me.distance(*a).total_cmp(&me.distance(*b)));
        match obs.goal.kind {
            GoalKind::Isolate => nearest.map(|n| me - n),
            GoalKind::Socialize => {
                let n = nearest?;
                // Close in to well inside the socialize distance, but never touch.
                let stop = (self.socialize_distance * 0.6).max(3.0 * self.radius);
                (me.distance(n) > stop).then(|| n - me)
            }
            _ => {
                let target = obs.goal.target?;
                (me.distance(target) > self.reach * 0.5).then(|| target - me)
            }
        }
    }
}

impl Agent for Greedy {
    fn init(config: Config) -> Result<Self, String> {
        config.refuse_unknown_params(&[])?;
        Ok(Greedy {
            kinematics: config.kinematics,
            reach: config.rules.reach_distance,
            socialize_distance: config.rules.socialize_distance,
            radius: config.radius,
            mark_left: false,
        })
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("greedy", env!("CARGO_PKG_VERSION"), "heads straight for its goal")
    }

    fn act(&mut self, obs: &Observation) -> Action {
        let Some(direction) = self.desired(obs) else {
            return match self.kinematics {
                Kinematics::Unicycle => Action::stop(),
                // A grid agent cannot stand still; it steps back and forth in place.
                Kinematics::Grid(_) => {
                    self.mark_left = !self.mark_left;
                    Action::grid(if self.mark_left { GridMove::Left } else { GridMove::Right })
                }
            };
        };
        match self.kinematics {
            Kinematics::Unicycle => {
                let turn = wrap_degrees(direction.heading() - obs.pose.theta);
                let v_p = if turn.abs() < 60.0 { 2.0 * (1.0 - turn.abs() / 60.0) } else { 0.0 };
                Action::unicycle(clamp_action(v_p), clamp_action(turn))
            }
            Kinematics::Grid(_) => Action::grid(if direction.x.abs() >= direction.y.abs() {
                if direction.x >= 0.0 { GridMove::Right } else { GridMove::Left }
            } else if direction.y >= 0.0 {
                GridMove::Up
            } else {
                GridMove::Down
            }),
        }
    }
}

sds_sdk::export_agent!(Greedy);
