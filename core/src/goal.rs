//! Social goals: reach a gem, isolate, socialize, or reach a point, and the rules that decide success.

use serde::{Deserialize, Serialize};

use crate::dynamics::Vec2;

pub use sds_kernel::{GoalKind, GoalRules};

/// A goal with its target position, where it has one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// What the agent wants.
    pub kind: GoalKind,
    /// Gem or point position; `None` for isolate and socialize.
    pub target: Option<Vec2>,
}

/// Per-agent progress state for goal evaluation; plain data so snapshots capture it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GoalTracker {
    /// Consecutive ticks the hold condition has been met (isolate and socialize).
    pub held: u32,
    /// Distance to the target at spawn, for progress reporting.
    pub start_distance: f64,
}

/// What an agent's surroundings look like at the end of a tick, for goal evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surroundings {
    /// Distance from the agent's centre to the nearest other agent's centre (infinite if alone).
    pub nearest: f64,
    /// True when the agent touches another agent this tick.
    pub in_contact: bool,
}

impl GoalTracker {
    /// Starts tracking a goal for an agent at `position`.
    pub fn new(goal: &Goal, position: Vec2) -> Self {
        let start_distance = goal.target.map_or(0.0, |t| t.distance(position));
        Self { held: 0, start_distance }
    }

    /// Updates the tracker after a tick and reports whether the goal is now reached.
    pub fn update(&mut self, goal: &Goal, rules: &GoalRules, position: Vec2, around: Surroundings) -> bool {
        match goal.kind {
            GoalKind::Isolate => {
                self.held = if around.nearest >= rules.isolate_distance { self.held + 1 } else { 0 };
                self.held >= rules.isolate_hold
            }
            GoalKind::Socialize => {
                let close = around.nearest <= rules.socialize_distance && !around.in_contact;
                self.held = if close { self.held + 1 } else { 0 };
                self.held >= rules.socialize_hold
            }
            _ => goal.target.is_some_and(|t| t.distance(position) <= rules.reach_distance),
        }
    }

    /// Progress in [0, 1]: share of the hold filled, or of the start distance covered.
    pub fn progress(&self, goal: &Goal, rules: &GoalRules, position: Vec2) -> f64 {
        let p = match goal.kind {
            GoalKind::Isolate => f64::from(self.held) / f64::from(rules.isolate_hold.max(1)),
            GoalKind::Socialize => f64::from(self.held) / f64::from(rules.socialize_hold.max(1)),
            _ => match goal.target {
                Some(t) if self.start_distance > rules.reach_distance => {
                    let left = (t.distance(position) - rules.reach_distance).max(0.0);
                    1.0 - left / (self.start_distance - rules.reach_distance)
                }
                _ => 1.0,
            },
        };
        p.clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_hold(kind: GoalKind, frames: &[(f64, bool)], expect: &[bool]) {
        let rules = GoalRules { isolate_hold: 3, socialize_hold: 3, ..GoalRules::default() };
        let goal = Goal { kind, target: None };
        let mut t = GoalTracker::new(&goal, Vec2::default());
        let got: Vec<bool> = frames
            .iter()
            .map(|&(nearest, in_contact)| {
                t.update(&goal, &rules, Vec2::default(), Surroundings { nearest, in_contact })
            })
            .collect();
        assert_eq!(got, expect, "{kind} over {frames:?}");
    }

    #[test]
    fn isolate_needs_an_unbroken_hold() {
        check_hold(
            GoalKind::Isolate,
            &[(200.0, false), (200.0, false), (100.0, false), (200.0, false), (200.0, false), (f64::INFINITY, false)],
            &[false, false, false, false, false, true],
        );
    }

    #[test]
    fn socialize_resets_on_contact() {
        check_hold(
            GoalKind::Socialize,
            &[(30.0, false), (30.0, false), (18.0, true), (30.0, false), (30.0, false), (40.0, false)],
            &[false, false, false, false, false, true],
        );
    }

    #[test]
    fn socialize_alone_never_succeeds() {
        check_hold(GoalKind::Socialize, &[(f64::INFINITY, false); 5], &[false; 5]);
    }

    #[test]
    fn gem_reached_within_reach_distance() {
        let rules = GoalRules::default();
        let goal = Goal { kind: GoalKind::RedGem, target: Some(Vec2::new(100.0, 100.0)) };
        let mut t = GoalTracker::new(&goal, Vec2::new(0.0, 100.0));
        let alone = Surroundings { nearest: f64::INFINITY, in_contact: false };
        assert!(!t.update(&goal, &rules, Vec2::new(80.0, 100.0), alone));
        assert!(t.update(&goal, &rules, Vec2::new(86.0, 100.0), alone));
        assert!((t.progress(&goal, &rules, Vec2::new(42.5, 100.0)) - 0.5).abs() < 1e-12);
    }
}
