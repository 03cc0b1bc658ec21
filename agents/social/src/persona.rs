//! Personal variation: the traits that make one pedestrian differ from another, drawn from its seed.

use crate::rng::Rng;

/// One pedestrian's temperament; every field is a pure function of the seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Persona {
    /// Cruising speed in px/tick (the action limit is 2).
    pub speed: f64,
    /// Extra gap, beyond touching, this person likes to keep from others, in pixels.
    pub comfort: f64,
    /// Proportional gain from heading error (deg) to turn rate (deg/tick).
    pub turn_gain: f64,
    /// Largest change of turn rate per tick; smaller means smoother, lazier turns.
    pub turn_accel: f64,
    /// Largest speed gain per tick, in px/tick².
    pub accel: f64,
    /// Standard size of the heading wobble, in degrees.
    pub wobble: f64,
    /// How strongly this person prefers passing others on their right.
    pub right_bias: f64,
    /// Centre distance this person holds from a conversation partner, in pixels.
    pub chat_distance: f64,
    /// How far ahead along the route this person looks, in pixels.
    pub lookahead: f64,
    /// Seconds-ish of anticipation: the avoidance horizon in ticks.
    pub horizon: f64,
    /// How fast waiting wears on this person, in cost units per tick.
    pub impatience: f64,
}

impl Persona {
    /// Draws a persona from `rng`.
    pub fn draw(rng: &mut Rng) -> Self {
        Self {
            speed: rng.range(1.35, 1.95),
            comfort: rng.range(10.0, 22.0),
            turn_gain: rng.range(0.07, 0.12),
            turn_accel: rng.range(0.25, 0.45),
            accel: rng.range(0.04, 0.07),
            wobble: rng.range(0.5, 2.5),
            right_bias: rng.range(0.05, 0.15),
            chat_distance: rng.range(31.0, 39.0),
            lookahead: rng.range(50.0, 80.0),
            horizon: rng.range(70.0, 110.0),
            impatience: rng.range(1.0 / 90.0, 1.0 / 40.0),
        }
    }
}
