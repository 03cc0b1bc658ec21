//! The unicycle controller: turns a desired velocity into smooth (v_p, v_r) commands.

use crate::geom::{Vec2, wrap_deg};
use crate::persona::Persona;
use crate::scene::Command;

/// Bound on both parts of a unicycle command.
pub const LIMIT: f64 = 2.0;

/// How fast a walker may brake, px/tick²; braking is always sharper than speeding up.
const BRAKE: f64 = 0.15;

/// Steers toward `desired` (px/tick) from `last`, the previous command, and the current heading.
///
/// When `desired` is (almost) zero the walker stops and, if `face` is given, turns on the spot
/// to face that heading.
pub fn track(last: Command, heading: f64, desired: Vec2, face: Option<f64>, p: &Persona) -> Command {
    let speed = desired.length().min(LIMIT);
    let goal_heading = if speed > 0.05 { Some(desired.heading()) } else { face };
    let err = goal_heading.map_or(0.0, |h| wrap_deg(h - heading));
    // A bang-bang bound keeps the heading from overshooting under the turn-acceleration cap.
    let mag = (p.turn_gain * err.abs()).min(libm::sqrt(2.0 * p.turn_accel * err.abs())).min(LIMIT);
    let want_r = mag.copysign(err);
    let v_r = last.v_r + (want_r - last.v_r).clamp(-p.turn_accel, p.turn_accel);
    // People slow down for sharp turns and turn on the spot when facing away.
    let align = libm::cos(err.to_radians()).max(0.0);
    let want_p = if speed > 0.05 { speed * align * align } else { 0.0 };
    let v_p = last.v_p + (want_p - last.v_p).clamp(-BRAKE, p.accel);
    finite(Command { v_p, v_r })
}

/// Clamps a command into the action bounds, replacing anything non-finite with zero.
pub fn finite(c: Command) -> Command {
    let f = |x: f64| if x.is_finite() { x.clamp(-LIMIT, LIMIT) } else { 0.0 };
    Command { v_p: f(c.v_p), v_r: f(c.v_r) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn persona() -> Persona {
        Persona::draw(&mut Rng::new(1))
    }

    #[test]
    fn turns_toward_the_left_target() {
        let c = track(Command::default(), 0.0, Vec2::new(0.0, 1.0), None, &persona());
        assert!(c.v_r > 0.0);
    }

    #[test]
    fn heading_settles_without_large_overshoot() {
        let p = persona();
        let (mut theta, mut c) = (0.0, Command::default());
        let mut max_theta: f64 = 0.0;
        for _ in 0..300 {
            c = track(c, theta, Vec2::from_heading(90.0) * 1.5, None, &p);
            theta = wrap_deg(theta + c.v_r);
            max_theta = max_theta.max(theta);
        }
        assert!((theta - 90.0).abs() < 1.0, "theta {theta}");
        assert!(max_theta < 95.0, "overshoot to {max_theta}");
    }

    #[test]
    fn non_finite_becomes_zero() {
        let c = finite(Command { v_p: f64::NAN, v_r: f64::INFINITY });
        assert_eq!(c, Command { v_p: 0.0, v_r: 0.0 });
    }
}
