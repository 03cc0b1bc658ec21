//! Socialize: choosing whom to join, and where to stand next to them.

use crate::geom::Vec2;

/// Someone the walker might join.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Their id.
    pub id: u32,
    /// Their centre.
    pub pos: Vec2,
    /// Their velocity in px/tick.
    pub vel: Vec2,
    /// True for a replay, which will not respond to us.
    pub ghost: bool,
}

/// How much farther (px) a ghost may be before a live agent at the same distance wins.
const GHOST_PENALTY: f64 = 80.0;
/// Extra px of apparent distance per px/tick of the candidate's speed: fast walkers are hard to keep up with.
const SPEED_PENALTY: f64 = 60.0;
/// A current partner keeps being chosen unless someone is this much better.
const LOYALTY: f64 = 40.0;

/// Index of the candidate to join, given the current partner's id.
pub fn pick_partner(pos: Vec2, candidates: &[Candidate], current: Option<u32>) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut s = c.pos.distance(pos) + SPEED_PENALTY * c.vel.length();
            if c.ghost {
                s += GHOST_PENALTY;
            }
            if Some(c.id) == current {
                s -= LOYALTY;
            }
            (s, i)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i)
}

/// Where to stand to chat with someone at `partner`: `gap` from their centre, on our side.
pub fn hold_point(pos: Vec2, partner: Vec2, gap: f64) -> Vec2 {
    let away = (pos - partner).normalized();
    let away = if away == Vec2::ZERO { Vec2::new(1.0, 0.0) } else { away };
    partner + away * gap
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(id: u32, x: f64, speed: f64, ghost: bool) -> Candidate {
        Candidate { id, pos: Vec2::new(x, 0.0), vel: Vec2::new(speed, 0.0), ghost }
    }

    #[test]
    fn prefers_live_over_equally_near_ghost() {
        let c = [cand(1, 100.0, 0.0, true), cand(2, 110.0, 0.0, false)];
        assert_eq!(pick_partner(Vec2::ZERO, &c, None), Some(1));
    }

    #[test]
    fn prefers_slow_ghost_over_fast_one() {
        let c = [cand(1, 100.0, 2.0, true), cand(2, 150.0, 0.0, true)];
        assert_eq!(pick_partner(Vec2::ZERO, &c, None), Some(1));
    }

    #[test]
    fn hold_point_is_on_our_side() {
        let p = hold_point(Vec2::new(0.0, 0.0), Vec2::new(100.0, 0.0), 35.0);
        assert_eq!(p, Vec2::new(65.0, 0.0));
    }
}
