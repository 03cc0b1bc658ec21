//! Driving a unicycle at a wanted holonomic velocity: turn towards it at up to 2 deg/tick, move
//! at its component along the heading (slowing, stopping or backing), never into a wall.
//!
//! Eq. 6 moves along the *old* heading, then turns, so this tick's displacement is `v_p` along
//! the heading the agent has now. Among the velocities it can take this tick (`t · heading`,
//! `t` in [-2, 2]), the projection of the wanted velocity is the closest, which is why `v_p` is
//! that projection; the turn then lines the heading up for the following ticks.

use sds_planning::{Obstacles, P2, Rect};
use sds_sdk::{ACTION_LIMIT, StaticMap, wrap_degrees};

use crate::scene::{Neighbour, heading_vector};

/// Gap in pixels the guard keeps between the disc and any wall.
pub const WALL_GAP: f64 = 0.5;

/// Gap in pixels [`keep_clear`] keeps between the disc and where anyone else will be.
pub const PEOPLE_GAP: f64 = 0.5;

/// The steps a guard tries, as fractions of the wanted `v_p`: the first that passes is taken.
const FRACTIONS: [f64; 4] = [1.0, 0.5, 0.25, 0.0];

/// `v_p`, or the largest fraction of it (down to standing still) whose step does not end closer
/// than [`PEOPLE_GAP`] to anyone in `others` where they will be a tick later at their estimated
/// velocity, unless standing still would leave them closer still.
///
/// Neither model keeps this by itself on a unicycle: ORCA's collision-free velocity is holonomic,
/// and the tracker realises only its projection on the heading, which may cut into the velocity
/// obstacle; ORCA also leaves half of the avoidance to the other, who may be standing or may not
/// run ORCA. Social force is a force, so a strong pull to the goal overcomes the push from
/// someone standing in the way. People do not walk into each other, and a walker that did would
/// make the robot's contacts (the figure the crowds exist to measure) partly the crowd's fault
/// in a way no person is. Someone walking into a walker that stands is not stopped by this.
pub fn keep_clear(pos: P2, theta: f64, radius: f64, v_p: f64, others: &[Neighbour]) -> f64 {
    let dir = heading_vector(theta);
    let ok = |v: f64| {
        others.iter().all(|o| {
            let there = o.pos + o.vel;
            let reach = radius + o.radius;
            let after = (pos + dir * v).distance(there) - reach;
            after >= PEOPLE_GAP || after >= pos.distance(there) - reach
        })
    };
    FRACTIONS.into_iter().map(|k| v_p * k).find(|&v| ok(v)).unwrap_or(0.0)
}

/// How a walker turns a wanted velocity into `(v_p, v_r)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracker {
    /// Largest backwards speed in px/tick: people step back, they do not reverse across a room.
    pub max_back: f64,
    /// Wanted speeds below this (px/tick) mean "stand still": the heading is then kept, so a
    /// walker waiting in a queue does not spin on noise.
    pub dead_band: f64,
}

impl Default for Tracker {
    fn default() -> Self {
        Self { max_back: 0.5, dead_band: 0.02 }
    }
}

impl Tracker {
    /// The action that best realises velocity `want` (px/tick) from position `pos` and heading
    /// `theta` (degrees), finite and within the action bounds, checked by `guard`.
    pub fn track(&self, pos: P2, theta: f64, want: P2, guard: &WallGuard) -> (f64, f64) {
        if !(want.is_finite() && pos.is_finite() && theta.is_finite()) {
            return (0.0, 0.0);
        }
        let speed = want.length().min(ACTION_LIMIT);
        if speed < self.dead_band {
            return (0.0, 0.0);
        }
        let bearing = libm::atan2(want.y, want.x).to_degrees();
        let error = wrap_degrees(bearing - theta);
        let v_r = error.clamp(-ACTION_LIMIT, ACTION_LIMIT);
        let along = speed * libm::cos(error.to_radians());
        let v_p = along.clamp(-self.max_back.min(ACTION_LIMIT), ACTION_LIMIT);
        (guard.limit(pos, theta, v_p), v_r)
    }
}

/// The real walls and bounds, and the rule that no tick ends a disc inside them.
#[derive(Debug, Clone)]
pub struct WallGuard {
    walls: Obstacles,
    radius: f64,
}

impl WallGuard {
    /// The guard for a disc of `radius` on `map`.
    pub fn new(map: &StaticMap, radius: f64) -> Self {
        let walls =
            map.walls.iter().map(|w| Rect { min: P2::new(w.min.x, w.min.y), max: P2::new(w.max.x, w.max.y) }).collect();
        Self { walls: Obstacles::new(map.width, map.height, walls, 0.0), radius }
    }

    /// Distance from `p` to the nearest real wall or bound (0 inside a wall).
    pub fn wall_distance(&self, p: P2) -> f64 {
        self.walls.nearest_wall(p).0
    }

    /// Every wall and bound within `reach` of `p`, as (distance, nearest point).
    pub fn walls_near(&self, p: P2, reach: f64, out: &mut Vec<(f64, P2)>) {
        self.walls.walls_near(p, reach, out);
    }

    /// The real walls.
    pub fn walls(&self) -> &[Rect] {
        &self.walls.walls
    }

    /// The map's size.
    pub fn size(&self) -> (f64, f64) {
        (self.walls.width, self.walls.height)
    }

    /// `v_p`, or the largest fraction of it (down to standing still) that does not end the tick
    /// closer than [`WALL_GAP`] to a wall unless the disc is already closer and does not close in.
    pub fn limit(&self, pos: P2, theta: f64, v_p: f64) -> f64 {
        let dir = heading_vector(theta);
        let now = self.wall_distance(pos) - self.radius;
        let ok = |v: f64| {
            let after = self.wall_distance(pos + dir * v) - self.radius;
            after >= WALL_GAP || after >= now
        };
        // Checking the end point suffices: a tick moves at most 2 px, less than any wall is thick
        // in the bundled maps, and the simulator's swept test stops a disc at the wall anyway.
        FRACTIONS.into_iter().map(|k| v_p * k).find(|&v| ok(v)).unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn guard() -> WallGuard {
        WallGuard::new(&crate::route::tests_map(), 10.0)
    }

    fn check_track(theta: f64, want: (f64, f64), expected: (f64, f64)) {
        let got = Tracker::default().track(P2::new(100.0, 100.0), theta, P2::new(want.0, want.1), &guard());
        assert!((got.0 - expected.0).abs() < 1e-9 && (got.1 - expected.1).abs() < 1e-9, "{got:?} != {expected:?}");
    }

    #[test]
    fn ahead_walks_aside_turns_behind_backs_slowly() {
        check_track(0.0, (1.5, 0.0), (1.5, 0.0));
        check_track(0.0, (0.0, 1.5), (0.0, 2.0));
        check_track(0.0, (-1.5, 0.0), (-0.5, -2.0));
        check_track(90.0, (0.01, 0.0), (0.0, 0.0));
        check_track(0.0, (1.0, 1.0), (1.0, 2.0));
    }

    #[test]
    fn the_guard_stops_short_of_a_wall() {
        let g = guard();
        // Facing the vertical wall at x = 290 from 1 px away (centre at 279).
        // 1 px from the wall at x = 290: a quarter of the step leaves exactly the 0.5 px gap.
        assert_eq!(g.limit(P2::new(279.0, 100.0), 0.0, 2.0), 0.5);
        assert_eq!(g.limit(P2::new(279.4, 100.0), 0.0, 2.0), 0.0);
        assert_eq!(g.limit(P2::new(279.0, 100.0), 180.0, 2.0), 2.0);
        assert_eq!(g.limit(P2::new(200.0, 100.0), 0.0, 2.0), 2.0);
    }

    fn someone(x: f64, y: f64, vx: f64, vy: f64) -> Neighbour {
        Neighbour { id: 1, pos: P2::new(x, y), vel: P2::new(vx, vy), radius: 10.0, ghost: false }
    }

    #[test]
    fn keeping_clear_shortens_only_steps_into_someone() {
        let at = P2::new(100.0, 100.0);
        let check = |others: &[Neighbour], theta: f64, v_p: f64, expected: f64| {
            assert_eq!(keep_clear(at, theta, 10.0, v_p, others), expected, "{others:?} theta {theta} v_p {v_p}");
        };
        // Standing 22 px ahead: a 2 px step would end 0 px from them, half of it leaves 1 px.
        check(&[someone(122.0, 100.0, 0.0, 0.0)], 0.0, 2.0, 1.0);
        // 21 px ahead: only a quarter step keeps the 0.5 px gap.
        check(&[someone(121.0, 100.0, 0.0, 0.0)], 0.0, 2.0, 0.5);
        // Walking away at the walker's speed: the gap stays, the full step is taken.
        check(&[someone(121.0, 100.0, 2.0, 0.0)], 0.0, 2.0, 2.0);
        // Coming at it to within 20 px: any step forward is worse than standing, so it stands.
        check(&[someone(122.0, 100.0, -2.0, 0.0)], 0.0, 1.0, 0.0);
        // Behind, beside and far away hold nobody back; neither does backing away.
        check(&[someone(80.0, 100.0, 0.0, 0.0)], 0.0, 2.0, 2.0);
        check(&[someone(100.0, 121.0, 0.0, 0.0)], 0.0, 2.0, 2.0);
        check(&[someone(400.0, 100.0, -2.0, 0.0)], 0.0, 2.0, 2.0);
        check(&[someone(121.0, 100.0, 0.0, 0.0)], 0.0, -0.5, -0.5);
        // Already touching: a step that opens the gap is taken, one that closes it is not.
        check(&[someone(115.0, 100.0, 0.0, 0.0)], 180.0, 1.0, 1.0);
        check(&[someone(115.0, 100.0, 0.0, 0.0)], 0.0, 1.0, 0.0);
        // The nearest constraint decides among several.
        check(
            &[someone(80.0, 100.0, 0.0, 0.0), someone(121.0, 100.0, 0.0, 0.0), someone(122.0, 100.0, 0.0, 0.0)],
            0.0,
            2.0,
            0.5,
        );
    }

    proptest! {
        #[test]
        fn a_step_kept_clear_never_ends_in_someone_it_could_have_kept_off(
            theta in -180.0..180.0f64, v_p in -0.5..2.0f64,
            x in 70.0..130.0f64, y in 70.0..130.0f64, vx in -2.0..2.0f64, vy in -2.0..2.0f64,
        ) {
            let at = P2::new(100.0, 100.0);
            let o = someone(x, y, vx, vy);
            let v = keep_clear(at, theta, 10.0, v_p, &[o]);
            prop_assert!(v.abs() <= v_p.abs() && v * v_p >= 0.0);
            let there = o.pos + o.vel;
            let after = (at + heading_vector(theta) * v).distance(there) - 20.0;
            prop_assert!(after >= PEOPLE_GAP || after >= at.distance(there) - 20.0 - 1e-12, "gap {after}");
        }

        #[test]
        fn actions_are_finite_in_bounds_and_keep_out_of_walls(
            x in 11.0..589.0f64, y in 11.0..589.0f64, theta in -180.0..180.0f64,
            wx in -50.0..50.0f64, wy in -50.0..50.0f64,
        ) {
            let g = guard();
            let pos = P2::new(x, y);
            prop_assume!(g.wall_distance(pos) >= 10.0 + WALL_GAP);
            let (v_p, v_r) = Tracker::default().track(pos, theta, P2::new(wx, wy), &g);
            prop_assert!(v_p.is_finite() && v_r.is_finite());
            prop_assert!(v_p.abs() <= ACTION_LIMIT && v_r.abs() <= ACTION_LIMIT);
            let after = pos + heading_vector(theta) * v_p;
            prop_assert!(g.wall_distance(after) >= 10.0 + WALL_GAP - 1e-9);
        }
    }
}
