//! Metrics per agent per episode, and their aggregates over episodes with 95% intervals.

use serde::Serialize;

use crate::agent::{FaultKind, Outcome};
use crate::dynamics::{DT, wrap_degrees};
use crate::goal::GoalKind;
use crate::recording::Frame;
use crate::stats::{Estimate, mean_ci, proportion_ci};
use crate::world::{BlameCounts, World};

/// Contact onsets by what was touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Collisions {
    /// Walls and world bounds.
    pub wall: u32,
    /// Other live agents.
    pub agent: u32,
    /// Ghosts.
    pub ghost: u32,
}

impl Collisions {
    /// Agent and ghost contacts: the ones that count as collisions with people.
    pub fn with_people(&self) -> u32 {
        self.agent + self.ghost
    }
}

/// One agent's numbers for one episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentMetrics {
    /// Agent name.
    pub agent: String,
    /// Agent kind.
    pub kind: String,
    /// Goal pursued.
    pub goal: GoalKind,
    /// How the run ended.
    pub outcome: Outcome,
    /// Seconds to the goal, on success.
    pub time_to_goal: Option<f64>,
    /// Seconds the agent ran.
    pub time: f64,
    /// Distance travelled, pixels.
    pub path_length: f64,
    /// Contact onsets.
    pub collisions: Collisions,
    /// Smallest centre distance to any other agent or ghost, pixels (`None` if always alone).
    pub min_distance: Option<f64>,
    /// Seconds with someone inside personal space.
    pub personal_space_time: f64,
    /// Contact onsets with people by who closed in (`agent` is the at-fault count).
    pub contact_blame: BlameCounts,
    /// Smallest time to collision at constant velocities, seconds (`None` if never on course).
    pub min_ttc: Option<f64>,
    /// Share of running ticks with nobody inside personal space, in [0, 1].
    pub personal_space_compliance: f64,
    /// Turning beyond the net change of heading, degrees per 100 px travelled ([`path_irregularity`]).
    pub path_irregularity: f64,
    /// Mean magnitude of the jerk (third difference of position), px/s³ (`None` under 4 frames).
    pub mean_jerk: Option<f64>,
    /// Number of faults (0 or 1).
    pub faults: u32,
    /// The fault, if any.
    pub fault: Option<FaultSummary>,
}

/// A fault as reported in metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultSummary {
    /// Category.
    pub kind: FaultKind,
    /// Tick at which it happened.
    pub tick: u64,
    /// Reason.
    pub message: String,
}

/// Metrics for every live agent of a finished world, in slot order.
pub fn collect(world: &World) -> Vec<AgentMetrics> {
    world
        .live
        .iter()
        .map(|a| {
            let body = &world.bodies[a.id as usize];
            let s = &a.stats;
            let outcome = a.outcome.unwrap_or(Outcome::Timeout);
            let end = a.end_tick.unwrap_or(world.tick);
            AgentMetrics {
                agent: a.name.clone(),
                kind: a.kind.clone(),
                goal: body.goal.kind,
                outcome,
                time_to_goal: (outcome == Outcome::Success).then_some(end as f64 * DT),
                time: s.ticks as f64 * DT,
                path_length: s.path_length,
                collisions: Collisions { wall: s.wall_contacts, agent: s.agent_contacts, ghost: s.ghost_contacts },
                min_distance: s.min_distance.is_finite().then_some(s.min_distance),
                personal_space_time: s.personal_space_ticks as f64 * DT,
                contact_blame: s.blame,
                min_ttc: s.min_ttc_ticks.is_finite().then_some(s.min_ttc_ticks * DT),
                personal_space_compliance: if s.ticks == 0 {
                    1.0
                } else {
                    1.0 - s.personal_space_ticks as f64 / s.ticks as f64
                },
                path_irregularity: path_irregularity(&a.frames, s.path_length),
                mean_jerk: mean_jerk(&a.frames),
                faults: u32::from(a.fault.is_some()),
                fault: a.fault.as_ref().map(|f| FaultSummary { kind: f.kind, tick: end, message: f.message.clone() }),
            }
        })
        .collect()
}

/// Turning beyond what the net change of heading needed, in degrees per 100 px of path: the
/// summed absolute heading change minus the absolute net change (Francis et al. 2023's "path
/// irregularity", normalised by length so long and short runs compare). 0 for a straight walk.
pub fn path_irregularity(frames: &[Frame], path_length: f64) -> f64 {
    if frames.len() < 2 || path_length < 1e-9 {
        return 0.0;
    }
    let turned: f64 = frames.windows(2).map(|w| wrap_degrees(w[1].pose.theta - w[0].pose.theta).abs()).sum();
    let net = wrap_degrees(frames[frames.len() - 1].pose.theta - frames[0].pose.theta).abs();
    (turned - net).max(0.0) * 100.0 / path_length
}

/// Mean jerk magnitude over a run, px/s³: the third finite difference of the positions, one per
/// tick where four consecutive frames exist.
pub fn mean_jerk(frames: &[Frame]) -> Option<f64> {
    if frames.len() < 4 {
        return None;
    }
    let p: Vec<_> = frames.iter().map(|f| f.pose.position()).collect();
    let total: f64 = p.windows(4).map(|w| (w[3] - w[2] * 3.0 + w[1] * 3.0 - w[0]).length()).sum();
    Some(total / (p.len() - 3) as f64 / (DT * DT * DT))
}

/// Aggregates of one agent (by name) over episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentSummary {
    /// Agent name.
    pub agent: String,
    /// Agent kind.
    pub kind: String,
    /// Episodes counted.
    pub episodes: usize,
    /// Share of episodes ending in success (Wilson interval).
    pub success_rate: Estimate,
    /// Share of episodes ended by a collision.
    pub collision_end_rate: Estimate,
    /// Share of episodes with at least one contact with an agent or ghost.
    pub any_collision_rate: Estimate,
    /// Share of episodes in which the agent itself closed in on someone at least once.
    pub at_fault_rate: Estimate,
    /// At-fault contact onsets per episode.
    pub at_fault_contacts: Estimate,
    /// Share of episodes in which a contact began after the start: by anyone's move or on the
    /// agent standing, not one present from the tick one of the two appeared ([`BlameCounts::started`]).
    pub started_contact_rate: Estimate,
    /// Share of episodes that timed out.
    pub timeout_rate: Estimate,
    /// Share of episodes that faulted.
    pub fault_rate: Estimate,
    /// Seconds to goal over successful episodes.
    pub time_to_goal: Estimate,
    /// Path length, pixels.
    pub path_length: Estimate,
    /// Contact onsets with agents and ghosts per episode.
    pub collisions: Estimate,
    /// Wall contact onsets per episode.
    pub wall_contacts: Estimate,
    /// Minimum distance to others, pixels (episodes where someone was around).
    pub min_distance: Estimate,
    /// Seconds inside someone's personal space per episode.
    pub personal_space_time: Estimate,
    /// Smallest time to collision, seconds (episodes where the agent was ever on course).
    pub min_ttc: Estimate,
    /// Share of running time with nobody inside personal space.
    pub personal_space_compliance: Estimate,
    /// Path irregularity, degrees per 100 px.
    pub path_irregularity: Estimate,
    /// Mean jerk, px/s³.
    pub mean_jerk: Estimate,
}

/// Aggregates per agent name, in order of first appearance.
pub fn summarize(episodes: &[Vec<AgentMetrics>]) -> Vec<AgentSummary> {
    let mut names: Vec<(String, String)> = Vec::new();
    for m in episodes.iter().flatten() {
        if !names.iter().any(|(n, _)| *n == m.agent) {
            names.push((m.agent.clone(), m.kind.clone()));
        }
    }
    names
        .into_iter()
        .map(|(name, kind)| {
            let rows: Vec<&AgentMetrics> = episodes.iter().flatten().filter(|m| m.agent == name).collect();
            let n = rows.len();
            let rate = |f: &dyn Fn(&AgentMetrics) -> bool| proportion_ci(rows.iter().filter(|m| f(m)).count(), n);
            let mean = |f: &dyn Fn(&AgentMetrics) -> Option<f64>| {
                mean_ci(&rows.iter().filter_map(|m| f(m)).collect::<Vec<f64>>())
            };
            AgentSummary {
                agent: name,
                kind,
                episodes: n,
                success_rate: rate(&|m| m.outcome == Outcome::Success),
                collision_end_rate: rate(&|m| m.outcome == Outcome::Collision),
                any_collision_rate: rate(&|m| m.collisions.with_people() > 0),
                at_fault_rate: rate(&|m| m.contact_blame.agent > 0),
                at_fault_contacts: mean(&|m| Some(f64::from(m.contact_blame.agent))),
                started_contact_rate: rate(&|m| m.contact_blame.started() > 0),
                timeout_rate: rate(&|m| m.outcome == Outcome::Timeout),
                fault_rate: rate(&|m| m.outcome == Outcome::Fault),
                time_to_goal: mean(&|m| m.time_to_goal),
                path_length: mean(&|m| Some(m.path_length)),
                collisions: mean(&|m| Some(f64::from(m.collisions.with_people()))),
                wall_contacts: mean(&|m| Some(f64::from(m.collisions.wall))),
                min_distance: mean(&|m| m.min_distance),
                personal_space_time: mean(&|m| Some(m.personal_space_time)),
                min_ttc: mean(&|m| m.min_ttc),
                personal_space_compliance: mean(&|m| Some(m.personal_space_compliance)),
                path_irregularity: mean(&|m| Some(m.path_irregularity)),
                mean_jerk: mean(&|m| m.mean_jerk),
            }
        })
        .collect()
}
