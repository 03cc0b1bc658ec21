//! Giving way at doors: a walker about to enter a gap too narrow for two to pass waits for whoever
//! is coming through it the other way, as people do at a single-file door.
//!
//! Neither model has this by itself. The circular social forces of two people face to face in a
//! 50 px passage balance a few pixels apart and hold both there, and ORCA's reciprocal halves
//! freeze in a gap with no room to share; in `reactive_crowd` the robot's timeouts were such jams,
//! and a `social-force` walker crossing two passages reached its goal in 18% of runs with no
//! robot at all (docs/RESULTS.md, eighth round).
//!
//! A **door** is read off the map alone, so every walker finds the same ones: the gap between two
//! walls (or a wall and a bound) that face each other across fewer than [`NARROW_RADII`] radii with
//! nothing in between, crossed along the axis perpendicular to the gap.
//!
//! The rule, each tick, for a walker whose route enters a door within [`LOOK`] px of route and who
//! stands within [`REACH`] px of it, outside it:
//! - someone inside the door moving towards this walker's side has the door: wait;
//! - someone on the far side heading into the door (their velocity carries them into it within
//!   [`HEADING_TICKS`]) has it if they are nearer to it than this walker (the lower id on a tie):
//!   wait;
//! - otherwise go. A walker in the door never waits, so whoever is inside finishes crossing.
//!
//! Both sides measure the same distances to the same rectangle, so two walkers agree on who goes.
//! Someone standing in the door (a ghost who stopped there) does not hold anyone: the walker goes
//! and its model squeezes past, as before. Waiting means backing off along the axis until the
//! walker's edge is [`HOLD_BEYOND_RADIUS`] px from the door's face, and standing there, which
//! leaves the mouth free for whoever comes out.

use std::collections::BTreeMap;

use sds_planning::{P2, Rect};
use sds_sdk::StaticMap;

use crate::Neighbour;

/// A gap is a door when it is narrower than this many radii: two bodies side by side need four,
/// and the walkers' margins from walls and from each other take the rest.
pub const NARROW_RADII: f64 = 6.0;
/// How far along its route (px) a walker looks for the next door.
pub const LOOK: f64 = 150.0;
/// A walker farther than this (px) from the door does not take part yet.
pub const REACH: f64 = 80.0;
/// Someone on the far side counts as heading in when their velocity reaches the door within this
/// many ticks (1.5 s).
pub const HEADING_TICKS: f64 = 90.0;
/// Speeds (px/tick) below this along the door's axis are standing, not coming through.
pub const MOVING: f64 = 0.1;
/// Clearance beyond the radius, px, that a waiting walker keeps from the door's face.
pub const HOLD_BEYOND_RADIUS: f64 = 25.0;

/// A door: the free rectangle between two facing walls, crossed along `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Door {
    /// The gap itself.
    pub rect: Rect,
    /// The crossing direction: `true` when the door is crossed along y (the walls lie left and
    /// right of it), `false` along x.
    pub along_y: bool,
}

impl Door {
    /// (axial, lateral) coordinates of `p`.
    fn split(&self, p: P2) -> (f64, f64) {
        if self.along_y { (p.y, p.x) } else { (p.x, p.y) }
    }

    /// The axial range and the lateral range of the gap.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (r, a) = (self.rect, self.along_y);
        if a { ((r.min.y, r.max.y), (r.min.x, r.max.x)) } else { ((r.min.x, r.max.x), (r.min.y, r.max.y)) }
    }

    /// The unit axis vector.
    fn axis(&self) -> P2 {
        if self.along_y { P2::new(0.0, 1.0) } else { P2::new(1.0, 0.0) }
    }

    /// The gap's width: the free distance between the two walls.
    pub fn width(&self) -> f64 {
        let (_, (l0, l1)) = self.ranges();
        l1 - l0
    }

    /// True when a disc of radius `r` centred at `p` is in the door: within its axial span, and
    /// laterally overlapping it.
    pub fn holds(&self, p: P2, r: f64) -> bool {
        let ((a0, a1), (l0, l1)) = self.ranges();
        let (pa, pl) = self.split(p);
        pa >= a0 && pa <= a1 && pl >= l0 - r && pl <= l1 + r
    }
}

/// Every door of a map, for walkers of one radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Doors {
    doors: Vec<Door>,
    radius: f64,
}

/// True when the segment from `a` to `b` meets the rectangle (Liang-Barsky clipping).
pub fn segment_meets(a: P2, b: P2, r: &Rect) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-d.x, a.x - r.min.x), (d.x, r.max.x - a.x), (-d.y, a.y - r.min.y), (d.y, r.max.y - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// True when the open rectangles `a` and `b` overlap with positive area.
fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.min.x < b.max.x && b.min.x < a.max.x && a.min.y < b.max.y && b.min.y < a.max.y
}

impl Doors {
    /// Finds the doors of `map` for walkers of `radius`: gaps between two walls, or a wall and a
    /// bound, wider than a body and narrower than [`NARROW_RADII`] radii, with no wall inside.
    pub fn new(map: &StaticMap, radius: f64) -> Self {
        let (w, h) = (map.width, map.height);
        let mut solids: Vec<Rect> =
            map.walls.iter().map(|r| Rect { min: P2::new(r.min.x, r.min.y), max: P2::new(r.max.x, r.max.y) }).collect();
        let walls = solids.len();
        // The bounds as slabs just outside the world, so a wall near a bound makes a door too.
        solids.extend([
            Rect { min: P2::new(-1.0, 0.0), max: P2::new(0.0, h) },
            Rect { min: P2::new(w, 0.0), max: P2::new(w + 1.0, h) },
            Rect { min: P2::new(0.0, -1.0), max: P2::new(w, 0.0) },
            Rect { min: P2::new(0.0, h), max: P2::new(w, h + 1.0) },
        ]);
        let narrow = NARROW_RADII * radius;
        // Only solids within `narrow` of each other can bound a door, and only those can lie in
        // it: a grid of `narrow`-sized cells finds them, so a map of thousands of walls costs
        // thousands of local checks, not millions of pairs.
        let cell = narrow.max(1.0);
        let span = |lo: f64, hi: f64| ((lo / cell).floor() as i64)..=((hi / cell).floor() as i64);
        let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for (k, r) in solids.iter().enumerate() {
            for cx in span(r.min.x, r.max.x) {
                for cy in span(r.min.y, r.max.y) {
                    grid.entry((cx, cy)).or_default().push(k);
                }
            }
        }
        let near = |r: &Rect| {
            let mut out: Vec<usize> = Vec::new();
            for cx in span(r.min.x - narrow, r.max.x + narrow) {
                for cy in span(r.min.y - narrow, r.max.y + narrow) {
                    out.extend(grid.get(&(cx, cy)).into_iter().flatten());
                }
            }
            out.sort_unstable();
            out.dedup();
            out
        };
        let mut doors = Vec::new();
        for i in 0..walls {
            let close = near(&solids[i]);
            for &j in &close {
                if i == j || (j < walls && j < i) {
                    continue;
                }
                let (a, b) = (&solids[i], &solids[j]);
                let candidates = [
                    // Side by side in x: the gap is crossed along y.
                    (a.max.x.min(b.max.x), a.min.x.max(b.min.x), a.min.y.max(b.min.y), a.max.y.min(b.max.y), true),
                    // One above the other: crossed along x.
                    (a.max.y.min(b.max.y), a.min.y.max(b.min.y), a.min.x.max(b.min.x), a.max.x.min(b.max.x), false),
                ];
                for (gap_lo, gap_hi, span_lo, span_hi, along_y) in candidates {
                    let gap = gap_hi - gap_lo;
                    if !(gap > 2.0 * radius && gap < narrow && span_hi > span_lo) {
                        continue;
                    }
                    let rect = if along_y {
                        Rect { min: P2::new(gap_lo, span_lo), max: P2::new(gap_hi, span_hi) }
                    } else {
                        Rect { min: P2::new(span_lo, gap_lo), max: P2::new(span_hi, gap_hi) }
                    };
                    // Whatever overlaps the gap is within `narrow` of wall i, so among `close`.
                    if close.iter().any(|&k| overlaps(&solids[k], &rect)) {
                        continue;
                    }
                    doors.push(Door { rect, along_y });
                }
            }
        }
        let order = |d: &Door| [d.rect.min.x, d.rect.min.y, d.rect.max.x, d.rect.max.y, f64::from(u8::from(d.along_y))];
        doors.sort_by(|a, b| {
            order(a)
                .iter()
                .zip(order(b).iter())
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        doors.dedup();
        Self { doors, radius }
    }

    /// The doors found.
    pub fn doors(&self) -> &[Door] {
        &self.doors
    }

    /// The first door `route` (starting where the walker stands) enters within [`LOOK`] px.
    pub fn next_on(&self, route: &[P2]) -> Option<&Door> {
        let mut walked = 0.0;
        for seg in route.windows(2) {
            let (a, b) = (seg[0], seg[1]);
            let len = a.distance(b);
            let hit = self
                .doors
                .iter()
                .filter(|d| d.rect.distance_to(a) <= len && segment_meets(a, b, &d.rect))
                .min_by(|x, y| x.rect.distance_to(a).total_cmp(&y.rect.distance_to(a)));
            if hit.is_some() {
                return hit;
            }
            walked += len;
            if walked > LOOK {
                break;
            }
        }
        None
    }

    /// Whether a walker at `pos` (with id `id`, for ties) whose `route` starts where it stands
    /// must wait before the door it enters next, and where: `None` to go on.
    fn wait(&self, id: u32, pos: P2, route: &[P2], others: &[Neighbour]) -> Option<Wait> {
        let door = *self.next_on(route)?;
        if door.holds(pos, self.radius) {
            return None;
        }
        let mine = door.rect.distance_to(pos);
        if mine > REACH {
            return None;
        }
        let ((a0, a1), _) = door.ranges();
        let (pa, _) = door.split(pos);
        // +1 when crossing towards larger axial coordinates.
        let s = if pa < (a0 + a1) / 2.0 { 1.0 } else { -1.0 };
        let far = |qa: f64| if s > 0.0 { qa > a1 } else { qa < a0 };
        let axis = door.axis() * s;
        let blocked = others.iter().any(|o| {
            let towards_me = o.vel.dot(axis) < -MOVING;
            if !towards_me {
                return false;
            }
            if door.holds(o.pos, o.radius) {
                return true;
            }
            let (qa, _) = door.split(o.pos);
            if !far(qa) {
                return false;
            }
            let theirs = door.rect.distance_to(o.pos);
            let heading_in = segment_meets(o.pos, o.pos + o.vel * HEADING_TICKS, &door.rect);
            heading_in && theirs <= REACH && (theirs < mine || (theirs == mine && o.id < id))
        });
        if !blocked {
            return None;
        }
        let face = if s > 0.0 { a0 } else { a1 };
        Some(Wait { axis, gap: (face - pa) * s, hold: self.radius + HOLD_BEYOND_RADIUS })
    }

    /// The velocity (px/tick) to take instead of the route's while giving way, or `None` to go
    /// on. `id` is the walker's own, for ties; `route` starts where it stands.
    pub fn give_way(&self, id: u32, pos: P2, route: &[P2], others: &[Neighbour], speed: f64) -> Option<P2> {
        let w = self.wait(id, pos, route, others)?;
        // Back off along the axis while nearer than the hold distance, then stand.
        if w.gap < w.hold {
            Some(w.axis * (-0.5 * speed * ((w.hold - w.gap) / 10.0).min(1.0)))
        } else {
            Some(P2::default())
        }
    }
}

/// Giving way at a door: which way it is crossed, and how far from it to wait.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Wait {
    /// Unit vector of the crossing direction (into the door from the waiting side).
    axis: P2,
    /// Distance (px, along the axis) from the centre to the door's near face.
    gap: f64,
    /// Distance from the face (px, along the axis) at which to wait: the radius plus
    /// [`HOLD_BEYOND_RADIUS`].
    hold: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::tests_map;

    fn other(id: u32, pos: (f64, f64), vel: (f64, f64)) -> Neighbour {
        Neighbour { id, pos: P2::new(pos.0, pos.1), vel: P2::new(vel.0, vel.1), radius: 10.0, ghost: false }
    }

    #[test]
    fn three_rooms_has_its_two_passages_as_doors() {
        let doors = Doors::new(&tests_map(), 10.0);
        let rects: Vec<[f64; 4]> =
            doors.doors().iter().map(|d| [d.rect.min.x, d.rect.min.y, d.rect.max.x, d.rect.max.y]).collect();
        assert_eq!(rects, vec![[240.0, 290.0, 290.0, 310.0], [310.0, 290.0, 360.0, 310.0]]);
        assert!(doors.doors().iter().all(|d| d.along_y && d.width() == 50.0));
        // A bigger body fits neither passage as a door of its own (a 30 px disc needs 60 px).
        assert!(Doors::new(&tests_map(), 30.0).doors().is_empty());
        // Small bodies pass two abreast: 50 px is wider than six 5 px radii.
        assert!(Doors::new(&tests_map(), 5.0).doors().is_empty());
    }

    #[test]
    fn a_gap_against_a_bound_and_a_crossed_wall_count() {
        let mut map = tests_map();
        // A wall ending 40 px short of the east bound: the gap between them is crossed along y.
        map.walls.push(sds_sdk::Rect { min: sds_sdk::Vec2::new(400.0, 100.0), max: sds_sdk::Vec2::new(560.0, 120.0) });
        let doors = Doors::new(&map, 10.0);
        assert!(doors.doors().iter().any(|d| d.rect.min.x == 560.0 && d.rect.max.x == 600.0 && d.along_y));
    }

    #[test]
    fn a_lattice_of_thousands_of_pillars_has_a_door_between_each_neighbouring_pair() {
        // 60 x 60 pillars, 10 px square, 30 px apart: every horizontal or vertical neighbour pair
        // leaves a gap a body fits through alone, diagonal pairs none, and the bounds are too far.
        let rect = |x: f64, y: f64| sds_sdk::Rect {
            min: sds_sdk::Vec2::new(x, y),
            max: sds_sdk::Vec2::new(x + 10.0, y + 10.0),
        };
        let walls = (0..60)
            .flat_map(|i| (0..60).map(move |j| rect(100.0 + 40.0 * i as f64, 100.0 + 40.0 * j as f64)))
            .collect();
        let map = StaticMap { width: 2570.0, height: 2570.0, walls, gems: vec![], rooms: vec![] };
        let doors = Doors::new(&map, 10.0);
        assert_eq!(doors.doors().len(), 2 * 60 * 59);
        assert_eq!(doors.doors().iter().filter(|d| d.along_y).count(), 60 * 59);
    }

    /// A walker in the west room heading north through the west passage (door x 240..290).
    fn route() -> Vec<P2> {
        vec![P2::new(258.0, 250.0), P2::new(258.0, 272.0), P2::new(258.0, 328.0), P2::new(150.0, 500.0)]
    }

    fn check(pos: (f64, f64), others: &[Neighbour], expected: Option<(f64, f64)>) {
        let doors = Doors::new(&tests_map(), 10.0);
        let mut r = route();
        r[0] = P2::new(pos.0, pos.1);
        let got = doors.give_way(5, r[0], &r, others, 1.0).map(|v| (v.x, v.y));
        assert_eq!(got, expected, "at {pos:?} among {others:?}");
    }

    #[test]
    fn who_waits_at_a_door() {
        let through = other(1, (262.0, 300.0), (0.0, -1.0));
        // Someone in the door coming south: wait, backing off from 40 px to the hold of 35 px.
        check((258.0, 250.0), &[through], Some((0.0, 0.0)));
        check((258.0, 270.0), &[through], Some((0.0, -0.5)));
        // The same person going north (ahead of us) or standing: go.
        check((258.0, 250.0), &[other(1, (262.0, 300.0), (0.0, 1.0))], None);
        check((258.0, 250.0), &[other(1, (262.0, 300.0), (0.0, 0.0))], None);
        // On the far side heading in: the nearer one goes, the lower id on a tie.
        check((258.0, 270.0), &[other(1, (262.0, 340.0), (0.0, -1.0))], None);
        check((258.0, 250.0), &[other(1, (262.0, 320.0), (0.0, -1.0))], Some((0.0, 0.0)));
        check((258.0, 270.0), &[other(1, (262.0, 330.0), (0.0, -1.0))], Some((0.0, -0.5)));
        check((258.0, 270.0), &[other(9, (262.0, 330.0), (0.0, -1.0))], None);
        // On the far side but walking past the door, or beyond reach: go.
        check((258.0, 250.0), &[other(1, (262.0, 320.0), (1.0, 0.0))], None);
        check((258.0, 200.0), &[through], None);
        // Already in the door: never wait.
        check((258.0, 292.0), &[other(1, (262.0, 330.0), (0.0, -1.0))], None);
    }
}
