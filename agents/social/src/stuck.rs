//! The stuck detector: notices a walker that wants to move but has not, and runs a
//! back-up-and-sidestep manoeuvre, with random lengths so two stuck walkers do not mirror.

use crate::geom::Vec2;
use crate::rng::Rng;

/// Ticks between position samples.
const SAMPLE_EVERY: u32 = 10;
/// Samples in the window; the window spans `SAMPLE_EVERY * WINDOW` ticks.
const WINDOW: usize = 12;
/// Moving less than this (px) over the whole window while trying to move counts as stuck.
const STILL: f64 = 8.0;

/// What the recovery wants this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Recovery {
    /// Walking normally.
    None,
    /// Reversing slowly while turning at this rate (deg/tick).
    Back {
        /// Turn rate while reversing.
        turn: f64,
    },
    /// Walking with the preferred direction rotated by this many degrees.
    Side {
        /// Rotation of the preferred direction.
        angle: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Watch,
    Back { left: u32, turn: f64, then: u32, side: f64 },
    Side { left: u32, angle: f64 },
}

/// Tracks recent progress and owns the recovery manoeuvre.
#[derive(Debug, Clone)]
pub struct Stuck {
    samples: [Vec2; WINDOW],
    count: usize,
    clock: u32,
    phase: Phase,
    /// How many recoveries happened; each one swings wider.
    episodes: u32,
}

impl Default for Stuck {
    fn default() -> Self {
        Self { samples: [Vec2::ZERO; WINDOW], count: 0, clock: 0, phase: Phase::Watch, episodes: 0 }
    }
}

impl Stuck {
    /// Forgets the progress history, for example when the goal changes or the walker rests.
    pub fn reset_window(&mut self) {
        self.count = 0;
        self.clock = 0;
    }

    /// How many recoveries have been started.
    pub fn episodes(&self) -> u32 {
        self.episodes
    }

    /// Advances one tick. `wants_to_move` is false while the walker holds still on purpose;
    /// `room_behind` says whether reversing is safe; `left_clear` and `right_clear` are the
    /// wall clearances on either side, used to choose the sidestep.
    pub fn update(
        &mut self,
        pos: Vec2,
        wants_to_move: bool,
        room_behind: bool,
        left_clear: f64,
        right_clear: f64,
        rng: &mut Rng,
    ) -> Recovery {
        match self.phase {
            Phase::Back { left, turn, then, side } => {
                self.phase = if left > 1 && room_behind {
                    Phase::Back { left: left - 1, turn, then, side }
                } else {
                    Phase::Side { left: then, angle: side }
                };
                return Recovery::Back { turn };
            }
            Phase::Side { left, angle } => {
                self.phase = if left > 1 {
                    Phase::Side { left: left - 1, angle }
                } else {
                    self.reset_window();
                    Phase::Watch
                };
                return Recovery::Side { angle };
            }
            Phase::Watch => {}
        }
        if !wants_to_move {
            self.reset_window();
            return Recovery::None;
        }
        self.clock += 1;
        if self.clock < SAMPLE_EVERY {
            return Recovery::None;
        }
        self.clock = 0;
        self.samples[self.count % WINDOW] = pos;
        self.count += 1;
        if self.count < WINDOW || self.samples.iter().any(|s| s.distance(pos) > STILL) {
            return Recovery::None;
        }
        self.episodes += 1;
        // Sidestep toward the roomier side, unless it is a close call, where a coin decides.
        let margin = left_clear - right_clear;
        let left_side = if margin.abs() < 8.0 { rng.coin() } else { margin > 0.0 };
        let sign = if left_side { 1.0 } else { -1.0 };
        let swing = (50.0 + 15.0 * self.episodes.min(4) as f64 + rng.range(0.0, 20.0)).min(120.0);
        let back = rng.range(20.0, 45.0) as u32;
        let side = rng.range(40.0, 80.0) as u32;
        // Reversing while turning away from the sidestep points the nose toward it.
        let turn = -sign * rng.range(1.0, 2.0);
        self.reset_window();
        self.phase = Phase::Back { left: back, turn, then: side, side: sign * swing };
        Recovery::Back { turn }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standing_still_while_trying_triggers_recovery() {
        let mut s = Stuck::default();
        let mut rng = Rng::new(3);
        let p = Vec2::new(100.0, 100.0);
        let first = (0..400).position(|_| s.update(p, true, true, 30.0, 30.0, &mut rng) != Recovery::None).unwrap();
        assert!(first < 200, "took {first} ticks");
    }

    #[test]
    fn resting_on_purpose_never_triggers() {
        let mut s = Stuck::default();
        let mut rng = Rng::new(3);
        let p = Vec2::new(100.0, 100.0);
        assert!((0..1000).all(|_| s.update(p, false, true, 30.0, 30.0, &mut rng) == Recovery::None));
    }

    #[test]
    fn walking_never_triggers() {
        let mut s = Stuck::default();
        let mut rng = Rng::new(3);
        assert!((0..1000).all(|t| {
            let p = Vec2::new(t as f64 * 0.5, 0.0);
            s.update(p, true, true, 30.0, 30.0, &mut rng) == Recovery::None
        }));
    }
}
