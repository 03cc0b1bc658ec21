//! The static world: bounds, rectangular walls, gems and named rooms, with the wall queries (parry2d).

use parry2d_f64::math::{Pose as PPose, Vector};
use parry2d_f64::query::{self, ShapeCastOptions};
use parry2d_f64::shape::{Ball, Cuboid};
use serde::{Deserialize, Serialize};

use crate::dynamics::Vec2;

/// An axis-aligned rectangle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Rect {
    /// Builds a rectangle from its corner and size.
    pub fn from_xywh(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) }
    }

    /// Width.
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    /// Height.
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    /// Centre point.
    pub fn center(&self) -> Vec2 {
        Vec2::new((self.min.x + self.max.x) * 0.5, (self.min.y + self.max.y) * 0.5)
    }

    /// True when `p` lies inside or on the border.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Distance from `p` to the rectangle (0 inside).
    pub fn distance_to(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        libm::hypot(dx, dy)
    }

    /// The rectangle grown by `r` on every side.
    pub fn inflated(&self, r: f64) -> Rect {
        Rect { min: Vec2::new(self.min.x - r, self.min.y - r), max: Vec2::new(self.max.x + r, self.max.y + r) }
    }

    /// True when the two rectangles overlap (touching counts).
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.min.x <= o.max.x && o.min.x <= self.max.x && self.min.y <= o.max.y && o.min.y <= self.max.y
    }
}

pub use sds_kernel::GemColor;

/// A gem on the map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gem {
    /// Which gem.
    pub color: GemColor,
    /// Where it lies.
    pub position: Vec2,
    /// Drawn size in pixels (gems do not block).
    pub radius: f64,
}

/// A named region used for spawning and for reporting where agents are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// Name used in scenario files, e.g. "west".
    pub name: String,
    /// Its area.
    pub area: Rect,
}

/// Gap kept between an agent and a wall after a blocked move, so the next cast starts outside.
const SKIN: f64 = 1e-6;

/// Thickness of the invisible walls that close the world's bounds.
const BOUND_THICKNESS: f64 = 1000.0;

/// The static map: a bounded world with walls, gems and rooms.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// World width in pixels (the paper's 600).
    pub width: f64,
    /// World height in pixels.
    pub height: f64,
    /// Interior walls; the bounds are implicit.
    pub walls: Vec<Rect>,
    /// Gems.
    pub gems: Vec<Gem>,
    /// Named rooms.
    pub rooms: Vec<Room>,
    /// Interior walls followed by the four bound slabs, the set every query runs over.
    solids: Vec<Rect>,
}

/// The result of moving a disc through the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Where the disc ends up.
    pub end: Vec2,
    /// True when a wall (or the bound) stopped part of the motion.
    pub blocked: bool,
}

impl Map {
    /// Builds a map; the world bounds become four solid slabs around `[0, width] x [0, height]`.
    pub fn new(width: f64, height: f64, walls: Vec<Rect>, gems: Vec<Gem>, rooms: Vec<Room>) -> Self {
        let t = BOUND_THICKNESS;
        let mut solids = walls.clone();
        solids.extend([
            Rect::from_xywh(-t, -t, width + 2.0 * t, t),
            Rect::from_xywh(-t, height, width + 2.0 * t, t),
            Rect::from_xywh(-t, 0.0, t, height),
            Rect::from_xywh(width, 0.0, t, height),
        ]);
        Self { width, height, walls, gems, rooms, solids }
    }

    /// The world's bounds as a rectangle.
    pub fn bounds(&self) -> Rect {
        Rect::from_xywh(0.0, 0.0, self.width, self.height)
    }

    /// Looks a gem up by colour.
    pub fn gem(&self, color: GemColor) -> Option<&Gem> {
        self.gems.iter().find(|g| g.color == color)
    }

    /// Looks a room up by name.
    pub fn room(&self, name: &str) -> Option<&Room> {
        self.rooms.iter().find(|r| r.name == name)
    }

    /// The first room containing `p`, if any.
    pub fn room_at(&self, p: Vec2) -> Option<&Room> {
        self.rooms.iter().find(|r| r.area.contains(p))
    }

    /// Distance from `p` to the nearest wall or bound.
    pub fn wall_distance(&self, p: Vec2) -> f64 {
        self.solids.iter().map(|w| w.distance_to(p)).fold(f64::INFINITY, f64::min)
    }

    /// True when a disc of radius `r` at `p` overlaps no wall and lies inside the bounds.
    pub fn disc_is_free(&self, p: Vec2, r: f64) -> bool {
        // The bound slabs are finite, so a point far outside them would pass the wall test alone.
        p.is_finite() && self.bounds().contains(p) && self.solids.iter().all(|w| w.distance_to(p) >= r - 1e-9)
    }

    /// Moves a disc by `delta`, stopping at walls and sliding along them; never tunnels.
    ///
    /// The disc is assumed to start free; if rounding ever left it overlapping a wall at the
    /// end, the motion is cancelled instead, so no agent ends a tick inside a wall.
    pub fn move_disc(&self, start: Vec2, r: f64, delta: Vec2) -> Motion {
        let mut pos = start;
        let mut rest = delta;
        let mut blocked = false;
        // Two slides handle a corner: one per wall face met.
        for _ in 0..3 {
            if rest.x == 0.0 && rest.y == 0.0 {
                break;
            }
            match self.first_hit(pos, r, rest) {
                None => {
                    pos = pos + rest;
                    break;
                }
                Some((toi, normal)) => {
                    blocked = true;
                    pos = pos + rest * toi;
                    let left = rest * (1.0 - toi);
                    let into = left.dot(normal);
                    rest = if into > 0.0 { left - normal * into } else { left };
                }
            }
        }
        if self.disc_is_free(pos, r) { Motion { end: pos, blocked } } else { Motion { end: start, blocked: true } }
    }

    /// Earliest wall contact along `delta` as (fraction of delta, unit normal pointing into the wall).
    fn first_hit(&self, pos: Vec2, r: f64, delta: Vec2) -> Option<(f64, Vec2)> {
        let end = pos + delta;
        let swept = Rect {
            min: Vec2::new(pos.x.min(end.x) - r, pos.y.min(end.y) - r),
            max: Vec2::new(pos.x.max(end.x) + r, pos.y.max(end.y) + r),
        };
        let ball = Ball::new(r);
        let ball_pose = PPose::translation(pos.x, pos.y);
        let vel = Vector::new(delta.x, delta.y);
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            target_distance: SKIN,
            stop_at_penetration: false,
            compute_impact_geometry_on_penetration: true,
        };
        let mut best: Option<(f64, Vec2)> = None;
        for wall in &self.solids {
            if !wall.inflated(SKIN).overlaps(&swept) {
                continue;
            }
            let c = wall.center();
            let cuboid = Cuboid::new(Vector::new(wall.width() * 0.5, wall.height() * 0.5));
            let wall_pose = PPose::translation(c.x, c.y);
            let Ok(Some(hit)) =
                query::cast_shapes(&ball_pose, vel, &ball, &wall_pose, Vector::new(0.0, 0.0), &cuboid, options)
            else {
                continue;
            };
            // normal1 is the ball's outward normal at impact, in the ball's (translated) frame.
            let n = Vec2::new(hit.normal1.x, hit.normal1.y);
            let n = if n.length() > 0.0 { n * (1.0 / n.length()) } else { self.push_normal(wall, pos) };
            if n.dot(delta) <= 0.0 {
                // Already touching but moving away: this wall does not block.
                continue;
            }
            let toi = hit.time_of_impact.clamp(0.0, 1.0);
            if best.is_none_or(|(t, _)| toi < t) {
                best = Some((toi, n));
            }
        }
        best
    }

    /// Direction from `pos` towards the nearest point of `wall`, for degenerate contacts.
    fn push_normal(&self, wall: &Rect, pos: Vec2) -> Vec2 {
        let q = Vec2::new(pos.x.clamp(wall.min.x, wall.max.x), pos.y.clamp(wall.min.y, wall.max.y));
        let d = q - pos;
        if d.length() > 0.0 { d * (1.0 / d.length()) } else { Vec2::new(0.0, 0.0) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn map_with(walls: Vec<Rect>) -> Map {
        Map::new(600.0, 600.0, walls, vec![], vec![])
    }

    #[test]
    fn wall_stops_and_slides() {
        let m = map_with(vec![Rect::from_xywh(100.0, 0.0, 20.0, 600.0)]);
        let moved = m.move_disc(Vec2::new(85.0, 300.0), 10.0, Vec2::new(10.0, 10.0));
        assert!(moved.blocked);
        assert!((moved.end.x - 90.0).abs() < 1e-3, "{moved:?}");
        assert!((moved.end.y - 310.0).abs() < 1e-3, "slides along the wall: {moved:?}");
    }

    #[test]
    fn bounds_block() {
        let m = map_with(vec![]);
        let moved = m.move_disc(Vec2::new(11.0, 300.0), 10.0, Vec2::new(-5.0, 0.0));
        assert!(moved.blocked && (moved.end.x - 10.0).abs() < 1e-3, "{moved:?}");
    }

    #[test]
    fn touching_wall_can_leave() {
        let m = map_with(vec![Rect::from_xywh(100.0, 0.0, 20.0, 600.0)]);
        let moved = m.move_disc(Vec2::new(90.0, 300.0), 10.0, Vec2::new(-2.0, 0.0));
        assert!(!moved.blocked && (moved.end.x - 88.0).abs() < 1e-9, "{moved:?}");
    }

    #[test]
    fn no_tunnelling_through_thin_wall_at_high_speed() {
        let m = map_with(vec![Rect::from_xywh(300.0, 0.0, 1.0, 600.0)]);
        let moved = m.move_disc(Vec2::new(100.0, 300.0), 5.0, Vec2::new(400.0, 0.0));
        assert!(moved.end.x < 300.0, "{moved:?}");
    }

    proptest! {
        #[test]
        fn never_ends_inside_a_wall(
            walls in prop::collection::vec((0f64..580.0, 0f64..580.0, 1f64..120.0, 1f64..120.0), 0..6),
            sx in 0f64..600.0, sy in 0f64..600.0, r in 2f64..15.0,
            moves in prop::collection::vec((-30f64..30.0, -30f64..30.0), 1..20),
        ) {
            let m = map_with(walls.into_iter().map(|(x, y, w, h)| Rect::from_xywh(x, y, w, h)).collect());
            let start = Vec2::new(sx, sy);
            prop_assume!(m.disc_is_free(start, r));
            let mut p = start;
            for (dx, dy) in moves {
                let d = Vec2::new(dx, dy);
                let moved = m.move_disc(p, r, d);
                prop_assert!(m.disc_is_free(moved.end, r), "inside a wall at {:?}", moved.end);
                prop_assert!(moved.end.distance(p) <= d.length() + 1e-9, "moved further than asked");
                // No tunnelling: an unblocked move is free of walls all along its segment.
                for k in (0..=20).filter(|_| !moved.blocked) {
                    let q = p + (moved.end - p) * (f64::from(k) / 20.0);
                    prop_assert!(m.walls.iter().all(|w| w.distance_to(q) >= r - 1e-6), "tunnelled at {q:?}");
                }
                p = moved.end;
            }
        }
    }
}
