//! The reward of eq. 22, with the paper's third case read as "not visited".

/// Which case of eq. 22 a move falls in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardCase {
    /// The agent reached the goal: `M`.
    Goal,
    /// The agent is on an obstacle (touching another agent or a ghost, or blocked by a wall or
    /// the bounds): `−0.25`.
    Obstacle,
    /// The agent moved onto a cell it visited before in this episode: `−0.4`.
    Visited,
    /// Any other move: `−0.04 − 0.1 · d(p, g)`.
    Step,
}

impl RewardCase {
    /// The case for a move; the goal wins over an obstacle (the game counts the run a success),
    /// an obstacle over a revisit.
    #[must_use]
    pub fn classify(at_goal: bool, obstacle: bool, visited: bool) -> Self {
        if at_goal {
            RewardCase::Goal
        } else if obstacle {
            RewardCase::Obstacle
        } else if visited {
            RewardCase::Visited
        } else {
            RewardCase::Step
        }
    }
}

/// The constants of eq. 22 and how `d` is scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardConfig {
    /// `M`, the goal reward. The paper sets it to the step budget.
    pub goal: f32,
    /// Obstacle penalty (`−0.25`).
    pub obstacle: f32,
    /// Revisit penalty (`−0.4`).
    pub visited: f32,
    /// Constant step penalty (`−0.04`).
    pub step: f32,
    /// Distance coefficient (`0.1`).
    pub distance: f32,
    /// `d(p, g)` is the Euclidean distance in px divided by this (the world width, 600), so the
    /// distance term lies in `[0, 0.14]`.
    pub distance_scale: f32,
    /// Every reward is multiplied by this (reward scaling; 1 in the paper).
    pub scale: f32,
    /// Added on a move that starts a contact with another agent or a ghost (not in eq. 22: 0 in
    /// the paper). A contact costs eq. 22's obstacle penalty per move in contact, which is less
    /// than a revisit; this makes touching someone cost more than any detour.
    pub contact_onset: f32,
}

impl RewardConfig {
    /// Eq. 22 with `M = goal` and the world width `width`.
    #[must_use]
    pub fn paper(goal: f32, width: f32) -> Self {
        Self {
            goal,
            obstacle: -0.25,
            visited: -0.4,
            step: -0.04,
            distance: 0.1,
            distance_scale: width,
            scale: 1.0,
            contact_onset: 0.0,
        }
    }
}

/// The reward for a move of case `case`, ending `distance` px from the goal.
#[must_use]
pub fn reward(cfg: &RewardConfig, case: RewardCase, distance: f64) -> f32 {
    #[expect(clippy::cast_possible_truncation, reason = "rewards are f32")]
    let d = distance as f32 / cfg.distance_scale;
    let r = match case {
        RewardCase::Goal => cfg.goal,
        RewardCase::Obstacle => cfg.obstacle,
        RewardCase::Visited => cfg.visited,
        RewardCase::Step => cfg.step - cfg.distance * d,
    };
    r * cfg.scale
}

/// The reward for a move: [`reward`] plus [`RewardConfig::contact_onset`] (scaled) if the move
/// started a contact with another agent or a ghost.
#[must_use]
pub fn move_reward(cfg: &RewardConfig, case: RewardCase, distance: f64, contact_onset: bool) -> f32 {
    let onset = if contact_onset { cfg.contact_onset * cfg.scale } else { 0.0 };
    reward(cfg, case, distance) + onset
}
