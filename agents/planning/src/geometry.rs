//! Small planar geometry: points, rectangles and the inflated static map with parry2d edge checks.

use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::math::Vector;
use parry2d_f64::query::{Ray, RayCast};

/// A point or vector in world pixels: the kernel's plane vector, under the name the planners use
/// beside the interface's own `Vec2`.
pub use sds_kernel::Vec2 as P2;

/// An axis-aligned rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: P2,
    /// Upper-right corner.
    pub max: P2,
}

impl Rect {
    /// Builds a rectangle from its lower-left corner and size.
    pub fn from_xywh(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { min: P2::new(x, y), max: P2::new(x + w, y + h) }
    }

    /// The rectangle grown by `r` on every side.
    pub fn inflated(&self, r: f64) -> Rect {
        Rect { min: P2::new(self.min.x - r, self.min.y - r), max: P2::new(self.max.x + r, self.max.y + r) }
    }

    /// The point of the rectangle nearest to `p` (`p` itself inside).
    pub fn closest(&self, p: P2) -> P2 {
        P2::new(p.x.clamp(self.min.x, self.max.x), p.y.clamp(self.min.y, self.max.y))
    }

    /// Distance from `p` to the rectangle (0 inside).
    pub fn distance_to(&self, p: P2) -> f64 {
        self.closest(p).distance(p)
    }

    /// True when `p` lies inside or on the border.
    pub fn contains(&self, p: P2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    fn aabb(&self) -> Aabb {
        Aabb::new(Vector::new(self.min.x, self.min.y), Vector::new(self.max.x, self.max.y))
    }
}

/// The three-rooms map of the paper as `(width, height, walls)`, for tests and benchmarks.
pub fn three_rooms() -> (f64, f64, Vec<Rect>) {
    use sds_kernel::world;
    (world::WIDTH, world::HEIGHT, world::WALLS.iter().map(|&[x, y, w, h]| Rect::from_xywh(x, y, w, h)).collect())
}

/// A segment from `a` to `b` prepared for testing against many walls.
#[derive(Debug, Clone, Copy)]
pub struct SegmentRay {
    ray: Ray,
    lo: P2,
    hi: P2,
}

impl SegmentRay {
    /// The segment from `a` to `b`.
    pub fn new(a: P2, b: P2) -> Self {
        Self {
            ray: Ray::new(Vector::new(a.x, a.y), Vector::new(b.x - a.x, b.y - a.y)),
            lo: P2::new(a.x.min(b.x), a.y.min(b.y)),
            hi: P2::new(a.x.max(b.x), a.y.max(b.y)),
        }
    }
}

/// The static map as the planner sees it: walls grown by a clearance, and bounds shrunk by it.
///
/// Growing a rectangle by `c` (square corners) contains its Minkowski sum with a disc of radius `c`,
/// so a centre path that avoids the grown walls keeps the disc clear of the real ones; the square
/// corners cost a few pixels of optimality and make the free space a polygon, which is what the
/// visibility graph needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacles {
    /// World width in pixels.
    pub width: f64,
    /// World height in pixels.
    pub height: f64,
    /// The walls as given.
    pub walls: Vec<Rect>,
    /// Clearance the walls are grown by (the agent radius plus a margin).
    pub clearance: f64,
    /// The grown walls.
    pub inflated: Vec<Rect>,
    aabbs: Vec<Aabb>,
}

impl Obstacles {
    /// Builds the planning map.
    pub fn new(width: f64, height: f64, walls: Vec<Rect>, clearance: f64) -> Self {
        let inflated: Vec<Rect> = walls.iter().map(|w| w.inflated(clearance)).collect();
        let aabbs = inflated.iter().map(Rect::aabb).collect();
        Self { width, height, walls, clearance, inflated, aabbs }
    }

    /// The rectangle the centre must stay in: the bounds shrunk by the clearance.
    pub fn free_bounds(&self) -> Rect {
        let c = self.clearance;
        Rect { min: P2::new(c, c), max: P2::new(self.width - c, self.height - c) }
    }

    /// True when a centre at `p` keeps the clearance from every wall and bound.
    pub fn point_free(&self, p: P2) -> bool {
        p.is_finite() && self.free_bounds().contains(p) && !self.inflated.iter().any(|w| w.contains(p))
    }

    /// True when the straight centre path from `a` to `b` keeps the clearance everywhere.
    ///
    /// The free bounds are convex, so the segment stays inside them when its ends do; each grown
    /// wall is tested by parry2d's ray-versus-box slab test after a cheap box overlap reject.
    pub fn segment_free(&self, a: P2, b: P2) -> bool {
        if !self.point_free(a) || !self.point_free(b) {
            return false;
        }
        let ray = SegmentRay::new(a, b);
        (0..self.inflated.len()).all(|i| !self.wall_blocks(i, &ray))
    }

    /// True when grown wall `i` cuts the segment of `ray`: the test [`Obstacles::segment_free`]
    /// makes of every wall, so a broad phase that asks it of fewer walls gets the same answer.
    pub fn wall_blocks(&self, i: usize, ray: &SegmentRay) -> bool {
        let (w, aabb) = (&self.inflated[i], &self.aabbs[i]);
        let apart = ray.hi.x < w.min.x || ray.lo.x > w.max.x || ray.hi.y < w.min.y || ray.lo.y > w.max.y;
        !apart && aabb.intersects_local_ray(&ray.ray, 1.0)
    }

    /// The free point nearest to `p` (approximately: pushed out through the nearest faces), if any
    /// lies within 100 px.
    pub fn nearest_free(&self, p: P2) -> Option<P2> {
        let b = self.free_bounds();
        let mut q = b.closest(p);
        for _ in 0..4 {
            if self.point_free(q) {
                return Some(q);
            }
            let inside: Vec<Rect> = self.inflated.iter().filter(|w| w.contains(q)).copied().collect();
            for w in &inside {
                let exits = [
                    (q.x - w.min.x, P2::new(w.min.x - 1e-3, q.y)),
                    (w.max.x - q.x, P2::new(w.max.x + 1e-3, q.y)),
                    (q.y - w.min.y, P2::new(q.x, w.min.y - 1e-3)),
                    (w.max.y - q.y, P2::new(q.x, w.max.y + 1e-3)),
                ];
                let inside: Vec<_> = exits.into_iter().filter(|(_, e)| b.contains(*e)).collect();
                if let Some(&(_, e)) = inside.iter().min_by(|a, c| a.0.total_cmp(&c.0)) {
                    q = e;
                }
            }
        }
        // Corners between walls: search rings instead.
        (1..=100).flat_map(|r| (0..32).map(move |k| (r, k))).find_map(|(r, k)| {
            let a = f64::from(k) * std::f64::consts::TAU / 32.0;
            let c = p + P2::new(a.cos(), a.sin()) * f64::from(r);
            self.point_free(c).then_some(c)
        })
    }

    /// Distance from `p` to the nearest real wall or bound, with that wall's nearest point.
    pub fn nearest_wall(&self, p: P2) -> (f64, P2) {
        let mut best = (f64::INFINITY, p);
        for w in &self.walls {
            let q = w.closest(p);
            let d = q.distance(p);
            if d < best.0 {
                best = (d, q);
            }
        }
        for q in [P2::new(0.0, p.y), P2::new(self.width, p.y), P2::new(p.x, 0.0), P2::new(p.x, self.height)] {
            let d = q.distance(p);
            if d < best.0 {
                best = (d, q);
            }
        }
        best
    }

    /// `p` moved out of every real wall a disc of radius `r` there would overlap (along the
    /// normal from the wall's nearest point, or through the nearest face that opens into the
    /// world when the centre is inside it) and into the bounds; two passes, so a corner's second
    /// wall is met too.
    pub fn push_out(&self, mut p: P2, r: f64) -> P2 {
        let fits = self.width > 2.0 * r && self.height > 2.0 * r;
        let inside = |q: P2| !fits || (q.x >= r && q.x <= self.width - r && q.y >= r && q.y <= self.height - r);
        for _ in 0..2 {
            for w in &self.walls {
                let q = w.closest(p);
                let d = q.distance(p);
                if d >= r {
                    continue;
                }
                p = if d > 1e-9 {
                    q + (p - q) * (r / d)
                } else {
                    let faces = [
                        (p.x - w.min.x, P2::new(w.min.x - r, p.y)),
                        (w.max.x - p.x, P2::new(w.max.x + r, p.y)),
                        (p.y - w.min.y, P2::new(p.x, w.min.y - r)),
                        (w.max.y - p.y, P2::new(p.x, w.max.y + r)),
                    ];
                    // A face against the world's bound leads nowhere.
                    let open = faces.iter().filter(|f| inside(f.1)).min_by(|a, b| a.0.total_cmp(&b.0));
                    open.or_else(|| faces.iter().min_by(|a, b| a.0.total_cmp(&b.0))).map_or(p, |f| f.1)
                };
            }
            if fits {
                p = P2::new(p.x.clamp(r, self.width - r), p.y.clamp(r, self.height - r));
            }
        }
        p
    }

    /// Every real wall and bound within `reach` of `p`, as (distance, nearest point).
    pub fn walls_near(&self, p: P2, reach: f64, out: &mut Vec<(f64, P2)>) {
        out.clear();
        for w in &self.walls {
            let q = w.closest(p);
            let d = q.distance(p);
            if d < reach {
                out.push((d, q));
            }
        }
        for q in [P2::new(0.0, p.y), P2::new(self.width, p.y), P2::new(p.x, 0.0), P2::new(p.x, self.height)] {
            let d = q.distance(p);
            if d < reach {
                out.push((d, q));
            }
        }
    }
}

/// Length of a polyline.
pub fn path_length(path: &[P2]) -> f64 {
    path.windows(2).map(|w| w[0].distance(w[1])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> Obstacles {
        let (w, h, walls) = three_rooms();
        Obstacles::new(w, h, walls, 10.0)
    }

    #[test]
    fn segment_through_wall_is_blocked() {
        assert!(!map().segment_free(P2::new(100.0, 150.0), P2::new(150.0, 500.0)));
    }

    #[test]
    fn segment_through_passage_is_free() {
        assert!(map().segment_free(P2::new(265.0, 200.0), P2::new(265.0, 400.0)));
    }

    #[test]
    fn grazing_the_grown_wall_counts_as_blocked() {
        // The grown west wall ends at x = 250; a vertical segment on that line touches it.
        assert!(!map().segment_free(P2::new(250.0, 200.0), P2::new(250.0, 400.0)));
    }

    #[test]
    fn bounds_shrink_by_the_clearance() {
        assert!(!map().point_free(P2::new(5.0, 100.0)));
        assert!(map().point_free(P2::new(10.0, 100.0)));
    }
}
