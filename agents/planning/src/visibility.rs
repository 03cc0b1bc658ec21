//! The true shortest centre path around the inflated walls, by a visibility graph over their corners.
//!
//! Among polygonal obstacles a shortest path bends only at obstacle corners, so Dijkstra over
//! start, goal and the grown-wall corners, joined where they see each other, is exact. It is the
//! yardstick for RRT*'s path length, and the walkers' router.
//!
//! A map of many walls must not cost many walls per test: [`VisibilityGraph`] keeps the grown
//! walls in a grid of cells and asks a segment only about the walls of the cells it crosses; it
//! joins two corners only where the line between them is tangent to both corners' walls (a
//! shortest path bends round a corner, so it never leaves one into its own wall: the reduced
//! visibility graph); and it learns the corner-to-corner sight lines once, when it is built. A
//! walker that replans every tick then pays for the start's and the goal's sight lines and the
//! search, not for the whole graph. The paths are as short as the plain O(n²·walls) search's; on
//! degenerate ties (collinear corners) the corners named may differ.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::{Obstacles, P2, SegmentRay};

/// Corners are pushed this far out of their wall so that a path hugging a corner counts as free.
const NUDGE: f64 = 1e-6;

/// A wall is filed in every cell within this distance of it, so that a segment that touches it
/// on a cell border, or through rounding in the cell walk, still finds it.
const FILE_SLACK: f64 = 1e-6;

/// At most this many cells a side, which bounds the grid's memory and the cell walk on a map of
/// many small walls (its cells then hold a few walls each).
const MAX_CELLS: usize = 256;

/// The shortest collision-free path from `start` to `goal`, or `None` when none exists.
pub fn shortest_path(map: &Obstacles, start: P2, goal: P2) -> Option<Vec<P2>> {
    VisibilityGraph::new(map).shortest_path(start, goal)
}

/// The corners of `map`'s grown walls, each nudged out of its wall, that `free` accepts, in wall
/// order, with the product of their outward signs along x and y (see [`VisibilityGraph`]).
fn corners(map: &Obstacles, free: impl Fn(P2) -> bool) -> Vec<(P2, f64)> {
    let mut out = Vec::new();
    for w in &map.inflated {
        for (x, sx) in [(w.min.x, -1.0), (w.max.x, 1.0)] {
            for (y, sy) in [(w.min.y, -1.0), (w.max.y, 1.0)] {
                let p = P2::new(x + sx * NUDGE, y + sy * NUDGE);
                if free(p) {
                    out.push((p, sx * sy));
                }
            }
        }
    }
    out
}

/// The grown walls filed by cell.
#[derive(Debug, Clone)]
struct WallGrid {
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl WallGrid {
    fn new(map: &Obstacles) -> Self {
        let n = map.inflated.len().max(1) as f64;
        let side = (map.width * map.height / n).sqrt().max(1.0);
        let cell = side.max(map.width / MAX_CELLS as f64).max(map.height / MAX_CELLS as f64).max(1e-3);
        let nx = ((map.width / cell).ceil() as usize).clamp(1, MAX_CELLS + 1);
        let ny = ((map.height / cell).ceil() as usize).clamp(1, MAX_CELLS + 1);
        let mut cells = vec![Vec::new(); nx * ny];
        for (k, w) in map.inflated.iter().enumerate() {
            let (i0, j0) = Self::index(cell, nx, ny, P2::new(w.min.x - FILE_SLACK, w.min.y - FILE_SLACK));
            let (i1, j1) = Self::index(cell, nx, ny, P2::new(w.max.x + FILE_SLACK, w.max.y + FILE_SLACK));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    cells[j * nx + i].push(k as u32);
                }
            }
        }
        Self { cell, nx, ny, cells }
    }

    fn index(cell: f64, nx: usize, ny: usize, p: P2) -> (usize, usize) {
        let f = |v: f64, n: usize| {
            let c = (v / cell).floor();
            if c.is_nan() || c < 0.0 { 0 } else { (c as usize).min(n - 1) }
        };
        (f(p.x, nx), f(p.y, ny))
    }

    fn cell_of(&self, p: P2) -> (usize, usize) {
        Self::index(self.cell, self.nx, self.ny, p)
    }

    /// Calls `visit` with the walls of every cell the segment from `a` to `b` crosses (a wall may
    /// come more than once), stopping as soon as `visit` returns `true`; returns whether it did.
    fn any_on(&self, a: P2, b: P2, mut visit: impl FnMut(usize) -> bool) -> bool {
        let (mut i, mut j) = self.cell_of(a);
        let (bi, bj) = self.cell_of(b);
        let d = b - a;
        let axis = |start: f64, delta: f64, at: usize| -> (isize, f64, f64) {
            if delta > 0.0 {
                (1, ((at + 1) as f64 * self.cell - start) / delta, self.cell / delta)
            } else if delta < 0.0 {
                (-1, (at as f64 * self.cell - start) / delta, -self.cell / delta)
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (si, mut ti, di) = axis(a.x, d.x, i);
        let (sj, mut tj, dj) = axis(a.y, d.y, j);
        // Each step enters a neighbouring cell; the walk cannot take more steps than there are
        // cell borders between the two ends, plus a few for rounding.
        let limit = self.nx + self.ny + 4;
        for _ in 0..limit {
            if self.cells[j * self.nx + i].iter().any(|&k| visit(k as usize)) {
                return true;
            }
            if (i, j) == (bi, bj) {
                return false;
            }
            // Rounding in `t` may step past the end cell along one axis: an axis stops at the
            // grid's edge, and the walk past the segment's end, where the end cell has been or
            // will never be met.
            if ti > 1.0 + 1e-9 && tj > 1.0 + 1e-9 {
                break;
            }
            if ti <= tj {
                match i.checked_add_signed(si).filter(|&n| n < self.nx) {
                    Some(next) => {
                        i = next;
                        ti += di;
                    }
                    None => ti = f64::INFINITY,
                }
            } else {
                match j.checked_add_signed(sj).filter(|&n| n < self.ny) {
                    Some(next) => {
                        j = next;
                        tj += dj;
                    }
                    None => tj = f64::INFINITY,
                }
            }
        }
        // The walk ended without reaching the end cell (rounding at a cell corner): visit the end
        // cell too, so that nothing near the segment's end is missed.
        self.cells[bj * self.nx + bi].iter().any(|&k| visit(k as usize))
    }
}

/// The visibility graph of one grown map, for many shortest-path queries.
#[derive(Debug, Clone)]
pub struct VisibilityGraph {
    /// The walls shrunk by a hair: visibility must allow grazing a wall, while RRT* counts grazing
    /// as a collision, so the graph's optimum is a lower bound for RRT*.
    shrunk: Obstacles,
    grid: WallGrid,
    /// The grown walls' corners that are free, nudged out of their wall.
    corners: Vec<P2>,
    /// For each corner, the product of its outward signs along x and y: a line through the
    /// corner is tangent to its wall when `d.x * d.y * turn <= 0` for its direction `d`.
    turn: Vec<f64>,
    /// For each corner, the corners it joins (seen along a line tangent at both), with distance.
    sight: Vec<Vec<(u32, f64)>>,
}

impl VisibilityGraph {
    /// Prepares the graph of `map` (walls grown by its clearance).
    pub fn new(map: &Obstacles) -> Self {
        let shrunk = Obstacles::new(map.width, map.height, map.walls.clone(), map.clearance - NUDGE * 0.5);
        let grid = WallGrid::new(&shrunk);
        let mut graph = Self { shrunk, grid, corners: Vec::new(), turn: Vec::new(), sight: Vec::new() };
        (graph.corners, graph.turn) = corners(map, |p| graph.point_free(p)).into_iter().unzip();
        graph.sight = (0..graph.corners.len())
            .map(|c| {
                let from = graph.corners[c];
                (0..graph.corners.len())
                    .filter(|&v| {
                        let to = graph.corners[v];
                        v != c
                            && graph.tangent(c, to - from)
                            && graph.tangent(v, to - from)
                            && graph.segment_free(from, to)
                    })
                    .map(|v| (v as u32, from.distance(graph.corners[v])))
                    .collect()
            })
            .collect();
        graph
    }

    /// True when the line through corner `c` along `d` keeps its wall on one side.
    fn tangent(&self, c: usize, d: P2) -> bool {
        d.x * d.y * self.turn[c] <= 0.0
    }

    /// The grown walls' free corners, the graph's nodes besides a query's start and goal.
    pub fn corners(&self) -> &[P2] {
        &self.corners
    }

    /// [`Obstacles::point_free`] of the shrunk map, through the grid.
    fn point_free(&self, p: P2) -> bool {
        if !(p.is_finite() && self.shrunk.free_bounds().contains(p)) {
            return false;
        }
        let (i, j) = self.grid.cell_of(p);
        !self.grid.cells[j * self.grid.nx + i].iter().any(|&k| self.shrunk.inflated[k as usize].contains(p))
    }

    /// [`Obstacles::segment_free`] of the shrunk map, through the grid.
    pub fn segment_free(&self, a: P2, b: P2) -> bool {
        if !self.point_free(a) || !self.point_free(b) {
            return false;
        }
        let ray = SegmentRay::new(a, b);
        !self.grid.any_on(a, b, |k| self.shrunk.wall_blocks(k, &ray))
    }

    /// The shortest collision-free path from `start` to `goal`, or `None` when none exists.
    pub fn shortest_path(&self, start: P2, goal: P2) -> Option<Vec<P2>> {
        if !self.point_free(start) || !self.point_free(goal) {
            return None;
        }
        // Nodes: 0 the start, 1 the goal, 2.. the corners, as the plain search numbers them;
        // ties in distance go to the lower number, as there.
        let n = self.corners.len() + 2;
        let node = |i: usize| match i {
            0 => start,
            1 => goal,
            _ => self.corners[i - 2],
        };
        let mut dist = vec![f64::INFINITY; n];
        let mut prev = vec![usize::MAX; n];
        let mut done = vec![false; n];
        let mut heap = BinaryHeap::new();
        dist[0] = 0.0;
        heap.push(Entry { dist: 0.0, node: 0 });
        while let Some(Entry { dist: d_u, node: u }) = heap.pop() {
            if done[u] || d_u != dist[u] {
                continue;
            }
            done[u] = true;
            if u == 1 {
                break;
            }
            let mut relax = |v: usize, length: f64| {
                let d = dist[u] + length;
                if d < dist[v] {
                    dist[v] = d;
                    prev[v] = u;
                    heap.push(Entry { dist: d, node: v });
                }
            };
            let here = node(u);
            if !done[1] && (u == 0 || self.tangent(u - 2, goal - here)) && self.segment_free(here, goal) {
                relax(1, here.distance(goal));
            }
            if u == 0 {
                for (c, &corner) in self.corners.iter().enumerate() {
                    if !done[c + 2] && self.tangent(c, corner - start) && self.segment_free(start, corner) {
                        relax(c + 2, start.distance(corner));
                    }
                }
            } else {
                for &(c, length) in &self.sight[u - 2] {
                    let v = c as usize + 2;
                    if !done[v] {
                        relax(v, length);
                    }
                }
            }
        }
        if !dist[1].is_finite() {
            return None;
        }
        let mut path = vec![goal];
        let mut k = 1;
        while k != 0 {
            k = prev[k];
            path.push(node(k));
        }
        path.reverse();
        Some(path)
    }
}

/// Every corner's shortest distance to one goal, so that many starts are routed to it for the
/// price of their own sight lines ([`VisibilityGraph::route_to`]).
#[derive(Debug, Clone)]
pub struct GoalField {
    goal: P2,
    /// Shortest distance from each corner to the goal; infinite where it has no route.
    dist: Vec<f64>,
    /// The next corner on each corner's route, `u32::MAX` where it sees the goal.
    next: Vec<u32>,
}

impl GoalField {
    /// The goal the field leads to.
    pub fn goal(&self) -> P2 {
        self.goal
    }
}

impl VisibilityGraph {
    /// The distance field of `goal` over the corners, or `None` when the goal is not free.
    pub fn field_to(&self, goal: P2) -> Option<GoalField> {
        if !self.point_free(goal) {
            return None;
        }
        let n = self.corners.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut next = vec![u32::MAX; n];
        let mut done = vec![false; n];
        let mut heap = BinaryHeap::new();
        for (c, &corner) in self.corners.iter().enumerate() {
            if self.tangent(c, goal - corner) && self.segment_free(corner, goal) {
                dist[c] = corner.distance(goal);
                heap.push(Entry { dist: dist[c], node: c });
            }
        }
        while let Some(Entry { dist: d_u, node: u }) = heap.pop() {
            if done[u] || d_u != dist[u] {
                continue;
            }
            done[u] = true;
            // Sight lines are symmetric: a corner that sees `u` along a line tangent at both
            // reaches the goal through it.
            for &(v, length) in &self.sight[u] {
                let v = v as usize;
                let d = d_u + length;
                if !done[v] && d < dist[v] {
                    dist[v] = d;
                    next[v] = u as u32;
                    heap.push(Entry { dist: d, node: v });
                }
            }
        }
        Some(GoalField { goal, dist, next })
    }

    /// The shortest route from `start` to the field's goal, without `start` and ending at the
    /// goal, or `None` when `start` is not free or has no route. As short as
    /// [`VisibilityGraph::shortest_path`]'s.
    pub fn route_to(&self, field: &GoalField, start: P2) -> Option<Vec<P2>> {
        if !self.point_free(start) {
            return None;
        }
        if self.segment_free(start, field.goal) {
            return Some(vec![field.goal]);
        }
        // The nearest corner by distance through it that the start sees is the route's first:
        // sorting first means a map of many corners pays for few sight lines, not one per corner.
        let mut via: Vec<(f64, usize)> = (0..self.corners.len())
            .map(|c| (start.distance(self.corners[c]) + field.dist[c], c))
            .filter(|(d, _)| d.is_finite())
            .collect();
        via.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut c = via
            .into_iter()
            .map(|(_, c)| c)
            .find(|&c| self.tangent(c, self.corners[c] - start) && self.segment_free(start, self.corners[c]))?;
        let mut route = Vec::new();
        loop {
            route.push(self.corners[c]);
            match field.next[c] {
                u32::MAX => break,
                n => c = n as usize,
            }
        }
        route.push(field.goal);
        Some(route)
    }
}

/// A heap entry: the nearest first, then the lowest node.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    dist: f64,
    node: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.dist.total_cmp(&self.dist).then(other.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Rect, path_length, three_rooms};
    use proptest::prelude::*;

    /// The search as it was before the grid and the heap: every node against every node, every
    /// wall, the lowest-numbered nearest node first. The reference the prepared graph must match.
    fn plain_shortest_path(map: &Obstacles, start: P2, goal: P2) -> Option<Vec<P2>> {
        let shrunk = Obstacles::new(map.width, map.height, map.walls.clone(), map.clearance - NUDGE * 0.5);
        let mut nodes = vec![start, goal];
        nodes.extend(corners(map, |p| shrunk.point_free(p)).into_iter().map(|(p, _)| p));
        if !shrunk.point_free(start) || !shrunk.point_free(goal) {
            return None;
        }
        let n = nodes.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut prev = vec![usize::MAX; n];
        let mut done = vec![false; n];
        dist[0] = 0.0;
        while let Some(u) =
            (0..n).filter(|&i| !done[i] && dist[i].is_finite()).min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
        {
            done[u] = true;
            if u == 1 {
                break;
            }
            for v in 0..n {
                if done[v] || !shrunk.segment_free(nodes[u], nodes[v]) {
                    continue;
                }
                let d = dist[u] + nodes[u].distance(nodes[v]);
                if d < dist[v] {
                    dist[v] = d;
                    prev[v] = u;
                }
            }
        }
        if !dist[1].is_finite() {
            return None;
        }
        let mut path = vec![nodes[1]];
        let mut k = 1;
        while k != 0 {
            k = prev[k];
            path.push(nodes[k]);
        }
        path.reverse();
        Some(path)
    }

    fn check_length(start: P2, goal: P2, expected: f64) {
        let (w, h, walls) = three_rooms();
        let map = Obstacles::new(w, h, walls, 10.0);
        let path = shortest_path(&map, start, goal).expect("a path exists");
        assert!((path_length(&path) - expected).abs() < 1e-3, "{path:?}: {}", path_length(&path));
    }

    #[test]
    fn straight_line_when_visible() {
        check_length(P2::new(50.0, 50.0), P2::new(200.0, 250.0), 250.0);
    }

    #[test]
    fn west_room_to_green_gem_bends_round_the_passage_corners() {
        // (100,150) -> (250,280) -> (250,320) -> (150,500).
        let expected = 150f64.hypot(130.0) + 40.0 + 100f64.hypot(180.0);
        check_length(P2::new(100.0, 150.0), P2::new(150.0, 500.0), expected);
    }

    /// A lattice of `n` x `n` square pillars of `size` px at `pitch` px, from (40, 40).
    fn lattice(n: usize, size: f64, pitch: f64) -> Vec<Rect> {
        (0..n * n)
            .map(|k| Rect::from_xywh(40.0 + (k % n) as f64 * pitch, 40.0 + (k / n) as f64 * pitch, size, size))
            .collect()
    }

    /// `got` is a route exactly when `want` is, as short, from the same start to the same goal,
    /// through free segments.
    fn check_same_route(graph: &VisibilityGraph, got: Option<Vec<P2>>, want: Option<Vec<P2>>) {
        match (got, want) {
            (None, None) => {}
            (Some(got), Some(want)) => {
                assert_eq!((got[0], got[got.len() - 1]), (want[0], want[want.len() - 1]));
                let (a, b) = (path_length(&got), path_length(&want));
                assert!((a - b).abs() <= 1e-9 * b.max(1.0), "{a} against {b}: {got:?} / {want:?}");
                assert!(got.windows(2).all(|s| graph.segment_free(s[0], s[1])), "{got:?}");
            }
            (got, want) => panic!("{got:?} against {want:?}"),
        }
    }

    #[test]
    fn a_forest_of_pillars_is_routed_as_the_plain_search_routes_it() {
        let map = Obstacles::new(600.0, 600.0, lattice(11, 10.0, 50.0), 13.0);
        let graph = VisibilityGraph::new(&map);
        assert_eq!(graph.corners().len(), 4 * 121);
        for (start, goal) in
            [((20.0, 20.0), (580.0, 580.0)), ((300.0, 20.0), (30.0, 570.0)), ((70.0, 70.0), (520.0, 320.0))]
        {
            let (start, goal) = (P2::new(start.0, start.1), P2::new(goal.0, goal.1));
            let want = plain_shortest_path(&map, start, goal).expect("a route");
            check_same_route(&graph, graph.shortest_path(start, goal), Some(want));
        }
    }

    fn walls() -> impl Strategy<Value = Vec<Rect>> {
        prop::collection::vec((0.0..560.0f64, 0.0..560.0f64, 2.0..120.0f64, 2.0..120.0f64), 0..40)
            .prop_map(|ws| ws.into_iter().map(|(x, y, w, h)| Rect::from_xywh(x, y, w, h)).collect())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn segments_see_what_every_wall_says(
            walls in walls(), clearance in 0.0..15.0f64,
            pts in prop::collection::vec((0.0..600.0f64, 0.0..600.0f64), 2..40),
        ) {
            let map = Obstacles::new(600.0, 600.0, walls, clearance);
            let graph = VisibilityGraph::new(&map);
            // Segments between free points, and between the corners the routes are made of,
            // including axis-aligned ones that run along a wall's face.
            let mut ends: Vec<P2> = pts.iter().map(|&(x, y)| P2::new(x, y)).collect();
            ends.extend(graph.corners().iter().take(40).copied());
            for a in &ends {
                for b in &ends {
                    prop_assert_eq!(graph.segment_free(*a, *b), graph.shrunk.segment_free(*a, *b), "{:?} -> {:?}", a, b);
                }
            }
        }

        #[test]
        fn routes_through_a_goal_field_are_shortest_paths(
            walls in walls(), clearance in 0.0..15.0f64, goal in (0.0..600.0f64, 0.0..600.0f64),
            starts in prop::collection::vec((0.0..600.0f64, 0.0..600.0f64), 1..8),
        ) {
            let map = Obstacles::new(600.0, 600.0, walls, clearance);
            let graph = VisibilityGraph::new(&map);
            let goal = P2::new(goal.0, goal.1);
            let Some(field) = graph.field_to(goal) else {
                prop_assert!(graph.shortest_path(goal, goal).is_none());
                return Ok(());
            };
            for (sx, sy) in starts {
                let start = P2::new(sx, sy);
                let got = graph.route_to(&field, start).map(|r| [vec![start], r].concat());
                check_same_route(&graph, got, graph.shortest_path(start, goal));
            }
        }

        #[test]
        fn paths_are_the_plain_search_paths(
            walls in walls(), clearance in 0.0..15.0f64,
            queries in prop::collection::vec(((0.0..600.0f64, 0.0..600.0f64), (0.0..600.0f64, 0.0..600.0f64)), 1..6),
        ) {
            let map = Obstacles::new(600.0, 600.0, walls, clearance);
            let graph = VisibilityGraph::new(&map);
            // Queries share one graph, as a walker's ticks do.
            for ((sx, sy), (gx, gy)) in queries {
                let (start, goal) = (P2::new(sx, sy), P2::new(gx, gy));
                check_same_route(&graph, graph.shortest_path(start, goal), plain_shortest_path(&map, start, goal));
            }
        }
    }
}
