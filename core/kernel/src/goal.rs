//! The goal vocabulary: the paper's five social goals, a bare target point, gem colours, and
//! the rules that make the goals measurable.
//!
//! One enum for the simulator, the scripted players and the planners; the WIT interface's own
//! generated enums convert into these in the guest SDK.

/// Gem colours, the paper's three resources.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum GemColor {
    /// Blue gem.
    Blue,
    /// Green gem.
    Green,
    /// Red gem.
    Red,
}

impl GemColor {
    /// Every colour, in the paper's order.
    pub const ALL: [GemColor; 3] = [GemColor::Blue, GemColor::Green, GemColor::Red];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            GemColor::Blue => "blue",
            GemColor::Green => "green",
            GemColor::Red => "red",
        }
    }
}

/// The five goals of the paper, plus a bare target point for research scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum GoalKind {
    /// Reach the blue gem.
    BlueGem,
    /// Reach the green gem.
    GreenGem,
    /// Reach the red gem.
    RedGem,
    /// Hold a spot far from everyone for a while.
    Isolate,
    /// Stay close to someone, without touching, for a while.
    Socialize,
    /// Reach a point given in the scenario.
    Point,
}

impl GoalKind {
    /// The goals a player can be handed at random, as in the paper's game; also the one-hot
    /// order of the goal-conditioned predictor's input.
    pub const SOCIAL: [GoalKind; 5] =
        [GoalKind::BlueGem, GoalKind::GreenGem, GoalKind::RedGem, GoalKind::Isolate, GoalKind::Socialize];

    /// Kebab-case name, as in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            GoalKind::BlueGem => "blue-gem",
            GoalKind::GreenGem => "green-gem",
            GoalKind::RedGem => "red-gem",
            GoalKind::Isolate => "isolate",
            GoalKind::Socialize => "socialize",
            GoalKind::Point => "point",
        }
    }

    /// Parses a kebab-case goal name.
    pub fn from_name(name: &str) -> Option<GoalKind> {
        GoalKind::SOCIAL.into_iter().chain([GoalKind::Point]).find(|g| g.name() == name)
    }

    /// Position in [`GoalKind::SOCIAL`]; `None` for [`GoalKind::Point`], which no player is
    /// handed and no predictor is trained on.
    pub fn social_index(self) -> Option<usize> {
        GoalKind::SOCIAL.iter().position(|&g| g == self)
    }

    /// The gem colour this goal is about, if it is a gem goal.
    pub fn gem(self) -> Option<GemColor> {
        match self {
            GoalKind::BlueGem => Some(GemColor::Blue),
            GoalKind::GreenGem => Some(GemColor::Green),
            GoalKind::RedGem => Some(GemColor::Red),
            _ => None,
        }
    }

    /// The goal of reaching a gem of `color`.
    pub fn reach(color: GemColor) -> GoalKind {
        match color {
            GemColor::Blue => GoalKind::BlueGem,
            GemColor::Green => GoalKind::GreenGem,
            GemColor::Red => GoalKind::RedGem,
        }
    }
}

/// The numbers that make isolate and socialize measurable, and what "reached" means.
///
/// Distances are centre to centre, in pixels; holds are in ticks. The defaults are the
/// scenario files' (docs/DESIGN.md, "Goals").
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct GoalRules {
    /// A target counts as reached when the agent's centre is this close to it.
    pub reach_distance: f64,
    /// Isolate: the nearest other agent must be at least this far away...
    pub isolate_distance: f64,
    /// ...for this many consecutive ticks.
    pub isolate_hold: u32,
    /// Socialize: some other agent must be at most this far away, with no contact...
    pub socialize_distance: f64,
    /// ...for this many consecutive ticks.
    pub socialize_hold: u32,
    /// Social-distancing threshold for the personal-space metric.
    pub personal_space: f64,
}

impl Default for GoalRules {
    fn default() -> Self {
        Self {
            reach_distance: 15.0,
            isolate_distance: 150.0,
            isolate_hold: 180,
            socialize_distance: 50.0,
            socialize_hold: 180,
            personal_space: 40.0,
        }
    }
}

impl core::fmt::Display for GoalKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_follow_the_one_hot_order() {
        for g in GoalKind::SOCIAL.into_iter().chain([GoalKind::Point]) {
            assert_eq!(GoalKind::from_name(g.name()), Some(g));
        }
        assert_eq!(GoalKind::from_name("blue"), None);
        let idx: Vec<_> = GoalKind::SOCIAL.iter().map(|g| g.social_index()).collect();
        assert_eq!(idx, [Some(0), Some(1), Some(2), Some(3), Some(4)]);
        assert_eq!(GoalKind::Point.social_index(), None);
        for c in GemColor::ALL {
            assert_eq!(GoalKind::reach(c).gem(), Some(c));
        }
        assert_eq!(GoalKind::Isolate.gem(), None);
    }
}
