//! Local avoidance: pick the velocity that stays closest to the preferred one while keeping
//! time-to-collision long, a sampled velocity-obstacle rule with a personal-space zone.

use crate::geom::Vec2;
use crate::route::Grid;

/// Another disc as the avoidance rule sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its centre.
    pub pos: Vec2,
    /// Its estimated velocity in px/tick.
    pub vel: Vec2,
    /// Sum of both radii: closer than this is contact.
    pub contact: f64,
    /// Gap beyond contact that this pedestrian would rather keep.
    pub comfort: f64,
    /// The side this walker committed to pass them on: +1 with them on our left, -1 on our
    /// right, 0 not yet decided. Sticking to it stops the "sidewalk dance" of two walkers
    /// who keep stepping the same way.
    pub side: f64,
}

/// Penalty for a velocity that would pass a neighbour on the other side than committed.
const SWITCH_SIDE: f64 = 0.8;

/// Which side `n` passes on if we walk at `v`, when that pass is close enough to matter.
///
/// +1 means `n` passes on our left; `None` when the two are separating or will pass wide.
pub fn passing_side(pos: Vec2, v: Vec2, n: &Neighbour, horizon: f64) -> Option<f64> {
    let rel = n.pos - pos;
    let w = v - n.vel;
    let a = w.length_sq();
    if a < 1e-9 || rel.dot(w) <= 0.0 {
        return None;
    }
    let t_star = (rel.dot(w) / a).min(horizon);
    let closest = (rel - w * t_star).length();
    (closest < n.contact + n.comfort).then(|| if w.cross(rel) >= 0.0 { 1.0 } else { -1.0 })
}

/// Tuning for one call, mostly from the persona.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidParams {
    /// Own radius.
    pub radius: f64,
    /// Top speed considered, px/tick.
    pub speed: f64,
    /// Anticipation horizon in ticks.
    pub horizon: f64,
    /// Preference for passing on the right.
    pub right_bias: f64,
    /// How far ahead (px) a candidate velocity must stay clear of walls.
    pub wall_look: f64,
    /// Extra cost of standing still; grows while the walker waits, so waiting for a
    /// crowd that will not move eventually loses to squeezing past it.
    pub impatience: f64,
}

/// Neighbours farther than this (px) are ignored; at closing speeds of 4 px/tick it is
/// still beyond the horizon.
pub const SENSE_RANGE: f64 = 260.0;

const OFFSETS: [f64; 23] = [
    0.0, 8.0, -8.0, 16.0, -16.0, 25.0, -25.0, 35.0, -35.0, 50.0, -50.0, 65.0, -65.0, 80.0, -80.0, 100.0, -100.0, 125.0,
    -125.0, 150.0, -150.0, 180.0, -180.0,
];
const SPEEDS: [f64; 3] = [1.0, 0.65, 0.35];

/// Earliest time at which two discs `gap` apart (centres) would touch, moving at relative
/// velocity `w` from relative position `p` (other minus self); `None` if never.
fn time_to_reach(p: Vec2, w: Vec2, gap: f64) -> Option<f64> {
    let a = w.length_sq();
    let b = p.dot(w);
    let c = p.length_sq() - gap * gap;
    if c <= 0.0 {
        return Some(0.0);
    }
    if b <= 0.0 || a < 1e-12 {
        return None;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    Some((b - libm::sqrt(disc)) / a)
}

/// Danger of moving at `v` given one neighbour; 0 when harmless.
fn danger(pos: Vec2, v: Vec2, n: &Neighbour, p: &AvoidParams) -> f64 {
    let rel = n.pos - pos;
    let w = v - n.vel;
    let dist = rel.length();
    let dir = if dist > 1e-9 { rel * (1.0 / dist) } else { Vec2::new(1.0, 0.0) };
    let closing = w.dot(dir).max(0.0) / p.speed;
    let hard = n.contact + 1.5;
    let soft = n.contact + n.comfort;
    let mut d = 0.0;
    if dist < hard {
        // Already touching: anything but moving apart is very bad.
        d += 6.0 + 12.0 * closing;
    } else if let Some(t) = time_to_reach(rel, w, hard)
        && t < p.horizon
    {
        d += (1.0 - t / p.horizon) * 3.0 * p.horizon / (t + 10.0);
    }
    // Personal space: charge only the intrusion this velocity adds beyond today's, so a walker
    // already too close is free to leave or slip through a gap, but not to press in further.
    let a = w.length_sq();
    let t_star = if a > 1e-12 { (rel.dot(w) / a).clamp(0.0, p.horizon) } else { 0.0 };
    let closest = (rel - w * t_star).length();
    let extra = (soft - closest).max(0.0) - (soft - dist).max(0.0);
    if extra > 0.0 {
        d += 2.0 * (extra / n.comfort.max(1.0)) * (1.0 - 0.5 * t_star / p.horizon);
    }
    if n.side != 0.0 && a > 1e-9 && rel.dot(w) > 0.0 && closest < soft {
        let side = if w.cross(rel) >= 0.0 { 1.0 } else { -1.0 };
        if side != n.side {
            d += SWITCH_SIDE;
        }
    }
    d
}

/// Ticks within which a collision counts as imminent: too soon for the heading to swing.
const IMMINENT: f64 = 20.0;

/// Danger of the next few ticks, judged on the velocity actually achievable from the current
/// heading, so a swerve the unicycle cannot make in time is not trusted.
fn imminent(pos: Vec2, now: Vec2, n: &Neighbour) -> f64 {
    let rel = n.pos - pos;
    match time_to_reach(rel, now - n.vel, n.contact + 1.5) {
        Some(t) if t < IMMINENT => 4.0 * (1.0 - t / IMMINENT),
        _ => 0.0,
    }
}

/// Penalty for a velocity that runs into a wall within `wall_look` pixels.
fn wall_penalty(grid: &Grid, pos: Vec2, v: Vec2, p: &AvoidParams) -> f64 {
    let s = v.length();
    if s < 1e-6 {
        return 0.0;
    }
    let dir = v * (1.0 / s);
    let reach = (s * 20.0).min(p.wall_look).max(s * 4.0);
    let need = p.radius + 2.0;
    let mut pen: f64 = 0.0;
    for f in [0.5, 1.0] {
        let c = grid.clearance(pos + dir * (reach * f));
        if c < need {
            pen = pen.max(4.0 * (need - c) / need);
        }
    }
    pen
}

/// How far (degrees) the heading can swing in the next few ticks, about 10 at full turn rate.
const TURN_REACH: f64 = 20.0;

/// The velocity a unicycle at `heading` actually walks at over the next few ticks when it
/// asks for `v`: the heading lags, and the controller slows down for sharp turns. Judging
/// danger on this, not on `v`, stops the walker from trusting a swerve it cannot make yet.
fn achievable(v: Vec2, heading: f64) -> Vec2 {
    let s = v.length();
    if s < 1e-9 {
        return v;
    }
    let err = crate::geom::wrap_deg(v.heading() - heading);
    let align = libm::cos(err.to_radians()).max(0.0);
    Vec2::from_heading(heading + err.clamp(-TURN_REACH, TURN_REACH)) * (s * align * align)
}

/// Chooses the velocity (px/tick) to walk at this tick.
///
/// `heading` is the current heading in degrees and `previous` last tick's choice; both make
/// the choice sticky, so the walker does not dither between two equally good gaps.
pub fn choose_velocity(
    pos: Vec2,
    heading: f64,
    previous: Vec2,
    preferred: Vec2,
    neighbours: &[Neighbour],
    grid: &Grid,
    p: &AvoidParams,
) -> Vec2 {
    let relevant = neighbours.iter().any(|n| n.pos.distance(pos) < SENSE_RANGE);
    if !relevant {
        return preferred;
    }
    let scorer = Scorer { pos, heading, previous, preferred, neighbours, grid, p };
    let pref_speed = preferred.length();
    let base = if pref_speed > 1e-6 { preferred.heading() } else { heading };
    // A standing walker still considers stepping aside at a moderate pace.
    let scale = if pref_speed > 0.3 * p.speed { pref_speed } else { 0.6 * p.speed };
    // The straight-ahead candidate comes first: it is usually best, so it bounds the rest tightly.
    let mut best = (f64::INFINITY, Vec2::ZERO);
    for off in OFFSETS {
        let dir = Vec2::from_heading(base + off);
        let bias = p.right_bias * (off / 90.0).max(0.0);
        for s in SPEEDS {
            let v = dir * (s * scale);
            let c = scorer.cost(v, bias, best.0);
            if c < best.0 {
                best = (c, v);
            }
        }
    }
    let still = scorer.cost(Vec2::ZERO, 0.0, best.0);
    if still < best.0 { Vec2::ZERO } else { best.1 }
}

/// Everything one call's candidates are scored against.
struct Scorer<'a> {
    pos: Vec2,
    heading: f64,
    previous: Vec2,
    preferred: Vec2,
    neighbours: &'a [Neighbour],
    grid: &'a Grid,
    p: &'a AvoidParams,
}

impl Scorer<'_> {
    /// Cost of walking at `v`; every term is non-negative, so scoring stops once it reaches
    /// `bound` (the best so far) and returns a value at least that large.
    fn cost(&self, v: Vec2, bias: f64, bound: f64) -> f64 {
        let p = self.p;
        let mut c = bias + (v - self.preferred).length() / p.speed + 0.3 * (v - self.previous).length() / p.speed;
        if self.preferred.length() > 1e-6 {
            c += p.impatience * (1.0 - v.length() / p.speed).max(0.0);
        }
        if v.length() > 0.05 {
            let turn = crate::geom::wrap_deg(v.heading() - self.heading).abs() / 180.0;
            c += 0.25 * turn;
        }
        c += wall_penalty(self.grid, self.pos, v, p);
        let now = achievable(v, self.heading);
        for n in self.neighbours {
            if c >= bound {
                return c;
            }
            if n.pos.distance(self.pos) < SENSE_RANGE {
                c += danger(self.pos, v, n, p) + imminent(self.pos, now, n);
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::MapInfo;

    fn params() -> AvoidParams {
        AvoidParams { radius: 10.0, speed: 1.6, horizon: 90.0, right_bias: 0.1, wall_look: 35.0, impatience: 0.0 }
    }

    fn open() -> Grid {
        Grid::new(&MapInfo { width: 600.0, height: 600.0, walls: vec![], gems: vec![] }, 13.0, 25.0)
    }

    #[test]
    fn time_to_reach_head_on() {
        let t = time_to_reach(Vec2::new(100.0, 0.0), Vec2::new(2.0, 0.0), 20.0).unwrap();
        assert!((t - 40.0).abs() < 1e-9);
        assert!(time_to_reach(Vec2::new(100.0, 0.0), Vec2::new(-2.0, 0.0), 20.0).is_none());
        assert!(time_to_reach(Vec2::new(100.0, 0.0), Vec2::new(0.0, 2.0), 20.0).is_none());
    }

    #[test]
    fn free_space_keeps_preferred() {
        let v = Vec2::new(1.5, 0.0);
        let got = choose_velocity(Vec2::new(300.0, 300.0), 0.0, v, v, &[], &open(), &params());
        assert_eq!(got, v);
    }

    #[test]
    fn head_on_veers_right() {
        let v = Vec2::new(1.5, 0.0);
        let n = Neighbour {
            pos: Vec2::new(380.0, 300.0),
            vel: Vec2::new(-1.5, 0.0),
            contact: 20.0,
            comfort: 15.0,
            side: 0.0,
        };
        let got = choose_velocity(Vec2::new(300.0, 300.0), 0.0, v, v, &[n], &open(), &params());
        assert!(got.y < 0.0, "expected a step to the right (south), got {got:?}");
    }
}
