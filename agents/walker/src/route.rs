//! Routing through the passages on `sds-planning`'s visibility graph: the shortest centre path
//! around walls grown by the radius plus a margin, replanned from wherever the walker stands.
//!
//! Replanning every tick means a walker pushed aside by its avoidance model never follows a stale
//! path. It costs a few dozen segment tests on a three-wall map; on a map of hundreds of walls the
//! prepared graph (`sds_planning::visibility::VisibilityGraph`) keeps it to the start's and the
//! goal's sight lines, each against the walls of the cells it crosses.

use sds_planning::geometry::path_length;
use sds_planning::visibility::VisibilityGraph;
use sds_planning::{Obstacles, P2, Rect};
use sds_sdk::StaticMap;

/// Shortest paths for one disc size on one map.
#[derive(Debug, Clone)]
pub struct Router {
    obstacles: Obstacles,
    graph: VisibilityGraph,
}

impl Router {
    /// A router keeping the centre `clearance` pixels from every wall and bound.
    pub fn new(map: &StaticMap, clearance: f64) -> Self {
        let walls =
            map.walls.iter().map(|w| Rect { min: P2::new(w.min.x, w.min.y), max: P2::new(w.max.x, w.max.y) }).collect();
        let obstacles = Obstacles::new(map.width, map.height, walls, clearance);
        let graph = VisibilityGraph::new(&obstacles);
        Self { obstacles, graph }
    }

    /// The grown map the routes avoid.
    pub fn obstacles(&self) -> &Obstacles {
        &self.obstacles
    }

    /// The free point a route can end at for `target`: the target itself, or the nearest free
    /// point when the target hugs a wall.
    pub fn endpoint(&self, target: P2) -> Option<P2> {
        if self.obstacles.point_free(target) { Some(target) } else { self.obstacles.nearest_free(target) }
    }

    /// The shortest route from `from` to `target`, starting at `from` itself (which may stand
    /// inside the margin: the route then first steps out to the nearest free point).
    pub fn path(&self, from: P2, target: P2) -> Option<Vec<P2>> {
        let start = self.endpoint(from)?;
        let goal = self.endpoint(target)?;
        let mut path = self.graph.shortest_path(start, goal)?;
        if start != from {
            path.insert(0, from);
        }
        Some(path)
    }

    /// The point to head for now on the way from `pos` to `target`, and the route's length left;
    /// `None` when no route exists.
    pub fn next_waypoint(&self, pos: P2, target: P2) -> Option<(P2, f64)> {
        let path = self.path(pos, target)?;
        Some(waypoint_on(&path, pos))
    }
}

/// The point to head for on `path` (which starts at `pos`), and the path's length.
pub fn waypoint_on(path: &[P2], pos: P2) -> (P2, f64) {
    let remaining = path_length(path);
    // A corner already reached (within a pixel) hands over to the next one.
    let aim = path.iter().skip(1).find(|p| p.distance(pos) > 1.0).copied().unwrap_or(path[path.len() - 1]);
    (aim, remaining)
}

/// The three-rooms map in the SDK's types, for tests.
#[cfg(test)]
pub(crate) fn tests_map() -> StaticMap {
    tests::three_rooms()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sds_sdk::Vec2;

    pub(super) fn three_rooms() -> StaticMap {
        use sds_sdk::kernel::world;
        let rect = |[x, y, w, h]: [f64; 4]| sds_sdk::Rect { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) };
        StaticMap {
            width: world::WIDTH,
            height: world::HEIGHT,
            walls: world::WALLS.map(rect).to_vec(),
            gems: vec![],
            rooms: vec![],
        }
    }

    fn check_route(from: (f64, f64), to: (f64, f64), through: Option<(f64, f64)>) {
        let router = Router::new(&three_rooms(), 13.0);
        let path = router.path(P2::new(from.0, from.1), P2::new(to.0, to.1));
        match through {
            None => assert!(path.is_none(), "{path:?}"),
            Some((lo, hi)) => {
                let path = path.expect("a route");
                let in_gap = |p: &P2| p.x >= lo && p.x <= hi && (276.0..=324.0).contains(&p.y);
                assert!(path.iter().any(in_gap), "{path:?} avoids the passage x in [{lo}, {hi}]");
            }
        }
    }

    #[test]
    fn west_to_north_uses_the_west_passage() {
        check_route((100.0, 150.0), (150.0, 500.0), Some((240.0, 290.0)));
    }

    #[test]
    fn east_to_north_uses_the_east_passage() {
        check_route((450.0, 100.0), (150.0, 500.0), Some((310.0, 360.0)));
    }

    #[test]
    fn west_to_east_goes_through_both() {
        check_route((100.0, 150.0), (500.0, 100.0), Some((240.0, 290.0)));
        check_route((100.0, 150.0), (500.0, 100.0), Some((310.0, 360.0)));
    }

    #[test]
    fn a_sealed_room_has_no_route() {
        let mut map = three_rooms();
        map.walls.push(sds_sdk::Rect { min: Vec2::new(240.0, 290.0), max: Vec2::new(360.0, 310.0) });
        let router = Router::new(&map, 13.0);
        assert!(router.path(P2::new(100.0, 150.0), P2::new(150.0, 500.0)).is_none());
    }

    #[test]
    fn the_waypoint_is_the_first_corner() {
        let router = Router::new(&three_rooms(), 13.0);
        let (aim, remaining) = router.next_waypoint(P2::new(100.0, 150.0), P2::new(150.0, 500.0)).unwrap();
        assert!((aim.x - 253.0).abs() < 1e-3 && (aim.y - 277.0).abs() < 1e-3, "{aim:?}");
        assert!(remaining > 350.0);
    }
}
