//! Global routing: a coarse clearance grid, a distance field to the target, and a lookahead point on it.
//!
//! The field is built once per target (Dijkstra over 8-connected cells, walls inflated by the
//! radius), so following it costs a handful of cell lookups per tick.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geom::Vec2;
use crate::scene::MapInfo;

/// Side of a grid cell in pixels.
pub const CELL: f64 = 10.0;

/// The static map rasterised into cells that know their clearance from walls.
#[derive(Debug, Clone)]
pub struct Grid {
    map: MapInfo,
    nx: usize,
    ny: usize,
    /// Distance from each cell centre to the nearest wall or bound.
    clearance: Vec<f64>,
    /// Cells whose centre keeps a disc of the agent's radius (plus margin) off the walls.
    free: Vec<bool>,
    /// Each cell's extra cost factor for walking through it (walls nearer than the comfort
    /// clearance feel expensive, so paths prefer the middle of passages), worked out once: a
    /// field visits every cell's eight neighbours, and working the factors and the legal moves
    /// out once per grid, with a plain loop over them, takes a quarter off a field's fuel
    /// (docs/BENCHMARKS.md, "Fuel per act").
    cost: Vec<f64>,
    /// Each cell's legal moves, as bits in [`STEPS`] order ([`Grid::neighbours`]).
    moves: Vec<u8>,
}

/// The eight moves between cells, in the order fields relax them.
const STEPS: [(isize, isize); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// The length of each of [`STEPS`] in pixels.
const STEP_LENGTHS: [f64; 8] = [
    CELL,
    CELL,
    CELL,
    CELL,
    std::f64::consts::SQRT_2 * CELL,
    std::f64::consts::SQRT_2 * CELL,
    std::f64::consts::SQRT_2 * CELL,
    std::f64::consts::SQRT_2 * CELL,
];

impl Grid {
    /// Rasterises `map` for a disc that must keep `inflate` pixels between its centre and walls.
    pub fn new(map: &MapInfo, inflate: f64, comfort: f64) -> Self {
        let nx = ((map.width / CELL).ceil() as usize).max(1);
        let ny = ((map.height / CELL).ceil() as usize).max(1);
        let mut clearance = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                clearance.push(map.clearance(Self::center_of(i, j)));
            }
        }
        let free = clearance.iter().map(|&c| c >= inflate).collect();
        let mut grid = Self { map: map.clone(), nx, ny, clearance, free, cost: Vec::new(), moves: Vec::new() };
        grid.cost = grid
            .clearance
            .iter()
            .map(|&c| if c >= comfort { 1.0 } else { 1.0 + 2.0 * (comfort - c) / comfort })
            .collect();
        grid.moves = (0..grid.len())
            .map(|k| (0..8).filter(|&m| grid.legal(k, STEPS[m]).is_some()).fold(0u8, |bits, m| bits | 1 << m))
            .collect();
        grid
    }

    /// The cell one move `(di, dj)` from `k`, when a disc can make that move without cutting a
    /// wall corner.
    fn legal(&self, k: usize, (di, dj): (isize, isize)) -> Option<usize> {
        let (i, j) = ((k % self.nx) as isize, (k / self.nx) as isize);
        let (a, b) = (i + di, j + dj);
        if a < 0 || b < 0 || a >= self.nx as isize || b >= self.ny as isize {
            return None;
        }
        let n = b as usize * self.nx + a as usize;
        if !self.free[n] {
            return None;
        }
        if di != 0 && dj != 0 {
            let side_a = j as usize * self.nx + a as usize;
            let side_b = b as usize * self.nx + i as usize;
            if !self.free[side_a] || !self.free[side_b] {
                return None;
            }
        }
        Some(n)
    }

    /// The map this grid was built from.
    pub fn map(&self) -> &MapInfo {
        &self.map
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True when the grid has no cells (never, since a map has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn center_of(i: usize, j: usize) -> Vec2 {
        Vec2::new((i as f64 + 0.5) * CELL, (j as f64 + 0.5) * CELL)
    }

    /// Centre of cell `k`.
    pub fn center(&self, k: usize) -> Vec2 {
        Self::center_of(k % self.nx, k / self.nx)
    }

    /// The cell containing `p`, clamped into the grid.
    pub fn cell_at(&self, p: Vec2) -> usize {
        let fx = if p.x.is_finite() { p.x / CELL } else { 0.0 };
        let fy = if p.y.is_finite() { p.y / CELL } else { 0.0 };
        let i = (fx.max(0.0) as usize).min(self.nx - 1);
        let j = (fy.max(0.0) as usize).min(self.ny - 1);
        j * self.nx + i
    }

    /// True when a disc centred on cell `k` keeps its margin from walls.
    pub fn is_free(&self, k: usize) -> bool {
        self.free[k]
    }

    /// Clearance of cell `k`'s centre.
    pub fn cell_clearance(&self, k: usize) -> f64 {
        self.clearance[k]
    }

    /// Exact clearance of `p` from walls and bounds.
    pub fn clearance(&self, p: Vec2) -> f64 {
        self.map.clearance(p)
    }

    /// True when a disc of radius `r` swept from `a` to `b` touches no wall.
    pub fn segment_clear(&self, a: Vec2, b: Vec2, r: f64) -> bool {
        let len = a.distance(b);
        let steps = (len / 4.0).ceil().max(1.0) as usize;
        (0..=steps).all(|s| {
            let t = s as f64 / steps as f64;
            self.clearance(a + (b - a) * t) >= r
        })
    }

    /// The 8 neighbours of `k` that a disc can move to without cutting a wall corner.
    fn neighbours(&self, k: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (moves, nx) = (self.moves[k], self.nx as isize);
        STEPS
            .iter()
            .enumerate()
            .filter(move |&(m, _)| moves & (1 << m) != 0)
            .map(move |(m, &(di, dj))| ((k as isize + dj * nx + di) as usize, STEP_LENGTHS[m]))
    }

    /// The free cell nearest `p` within a few cells, preferring the one holding `p`.
    pub fn nearest_free(&self, p: Vec2) -> Option<usize> {
        let k = self.cell_at(p);
        if self.free[k] {
            return Some(k);
        }
        let (ci, cj) = ((k % self.nx) as isize, (k / self.nx) as isize);
        let mut best: Option<(f64, usize)> = None;
        for r in 1..=6isize {
            for dj in -r..=r {
                for di in -r..=r {
                    if di.abs() != r && dj.abs() != r {
                        continue;
                    }
                    let (a, b) = (ci + di, cj + dj);
                    if a < 0 || b < 0 || a >= self.nx as isize || b >= self.ny as isize {
                        continue;
                    }
                    let n = b as usize * self.nx + a as usize;
                    if self.free[n] {
                        let d = self.center(n).distance(p);
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, n));
                        }
                    }
                }
            }
            if best.is_some() {
                break;
            }
        }
        best.map(|(_, n)| n)
    }

    /// Builds the distance field to `target` (Dijkstra from the target outwards).
    pub fn field_to(&self, target: Vec2) -> Field {
        self.field_within(target, f64::INFINITY)
    }

    /// [`Grid::field_to`], exact for every cell whose cost is at most `reach`; the search stops
    /// there, and costlier cells keep a cost above `reach` (an upper estimate, or infinity).
    pub fn field_within(&self, target: Vec2, reach: f64) -> Field {
        let mut dist = vec![f64::INFINITY; self.len()];
        let mut heap = BinaryHeap::new();
        if let Some(k) = self.nearest_free(target) {
            dist[k] = self.center(k).distance(target);
            heap.push(Entry { d: dist[k], k });
        }
        while let Some(Entry { d, k }) = heap.pop() {
            // Entries come out cheapest first: past `reach` every cell left is costlier still.
            if d > reach {
                break;
            }
            if d > dist[k] {
                continue;
            }
            let (moves, here) = (self.moves[k], self.cost[k]);
            for (m, &(di, dj)) in STEPS.iter().enumerate() {
                if moves & (1 << m) == 0 {
                    continue;
                }
                let n = (k as isize + dj * self.nx as isize + di) as usize;
                let nd = d + STEP_LENGTHS[m] * 0.5 * (here + self.cost[n]);
                if nd < dist[n] {
                    dist[n] = nd;
                    heap.push(Entry { d: nd, k: n });
                }
            }
        }
        Field { target, dist }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    d: f64,
    k: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // Reversed for a min-heap; the cell index breaks ties so the order is total and stable.
        o.d.total_cmp(&self.d).then_with(|| o.k.cmp(&self.k))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Cost-to-go from every cell to one target.
#[derive(Debug, Clone)]
pub struct Field {
    target: Vec2,
    dist: Vec<f64>,
}

impl Field {
    /// The target the field leads to.
    pub fn target(&self) -> Vec2 {
        self.target
    }

    /// Cost-to-go from cell `k` (infinite when unreachable).
    pub fn cost(&self, k: usize) -> f64 {
        self.dist[k]
    }

    /// Cost-to-go from `p`, through the nearest free cell.
    pub fn cost_at(&self, grid: &Grid, p: Vec2) -> f64 {
        match grid.nearest_free(p) {
            Some(k) => self.dist[k] + grid.center(k).distance(p),
            None => f64::INFINITY,
        }
    }

    /// The downhill neighbour of `k`, or `None` at the bottom of the field.
    fn next(&self, grid: &Grid, k: usize) -> Option<usize> {
        let mut best = (self.dist[k], None);
        for (n, _) in grid.neighbours(k) {
            if self.dist[n] < best.0 {
                best = (self.dist[n], Some(n));
            }
        }
        best.1
    }

    /// The point to head for from `pos`: the farthest route point within `lookahead` that a disc
    /// of radius `r` sees in a straight line (pure pursuit on the field's descent).
    ///
    /// Writes the route ahead into `path` (for the debug overlay) and returns `None` when the
    /// target cannot be reached from here.
    pub fn steer_point(&self, grid: &Grid, pos: Vec2, r: f64, lookahead: f64, path: &mut Vec<Vec2>) -> Option<Vec2> {
        path.clear();
        path.push(pos);
        let start = self.start_cell(grid, pos)?;
        if pos.distance(self.target) <= lookahead && grid.segment_clear(pos, self.target, r) {
            path.push(self.target);
            return Some(self.target);
        }
        let mut k = start;
        let mut aim = grid.center(start);
        let mut seen_far = false;
        // Walk the descent far enough for the overlay, but only aim within the lookahead.
        for _ in 0..64 {
            let c = grid.center(k);
            path.push(c);
            if !seen_far {
                if c.distance(pos) <= lookahead && grid.segment_clear(pos, c, r) {
                    aim = c;
                } else if c.distance(pos) > lookahead {
                    seen_far = true;
                }
            }
            match self.next(grid, k) {
                Some(n) => k = n,
                None => break,
            }
        }
        path.push(self.target);
        if !seen_far && grid.segment_clear(pos, self.target, r) {
            aim = self.target;
        }
        Some(aim)
    }

    /// The reachable free cell to start descending from: the holding cell, or a near neighbour
    /// when the agent is pressed against a wall.
    fn start_cell(&self, grid: &Grid, pos: Vec2) -> Option<usize> {
        let k = grid.cell_at(pos);
        if grid.is_free(k) && self.dist[k].is_finite() {
            return Some(k);
        }
        let (ci, cj) = ((k % grid.nx) as isize, (k / grid.nx) as isize);
        let mut best: Option<(f64, usize)> = None;
        for dj in -3..=3isize {
            for di in -3..=3isize {
                let (a, b) = (ci + di, cj + dj);
                if a < 0 || b < 0 || a >= grid.nx as isize || b >= grid.ny as isize {
                    continue;
                }
                let n = b as usize * grid.nx + a as usize;
                if grid.is_free(n) && self.dist[n].is_finite() {
                    let score = self.dist[n] + 3.0 * grid.center(n).distance(pos);
                    if best.is_none_or(|(s, _)| score < s) {
                        best = Some((score, n));
                    }
                }
            }
        }
        best.map(|(_, n)| n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::new(&MapInfo::three_rooms(), 13.0, 25.0)
    }

    proptest::proptest! {
        /// A field cut at `reach` has the full field's cost in every cell that costs at most
        /// `reach`, and a cost above `reach` in every other.
        #[test]
        fn a_field_within_reach_is_the_field_up_to_it(x in 0.0..600.0f64, y in 0.0..600.0f64, reach in 0.0..1200.0f64) {
            let g = grid();
            let (full, cut) = (g.field_to(Vec2::new(x, y)), g.field_within(Vec2::new(x, y), reach));
            for k in 0..g.len() {
                if full.cost(k) <= reach {
                    proptest::prop_assert_eq!(cut.cost(k).to_bits(), full.cost(k).to_bits());
                } else {
                    proptest::prop_assert!(cut.cost(k) > reach, "cell {} costs {} cut, {} full", k, cut.cost(k), full.cost(k));
                }
            }
        }
    }

    fn check_reachable(from: Vec2, to: Vec2) {
        let g = grid();
        let f = g.field_to(to);
        let c = f.cost_at(&g, from);
        assert!(c.is_finite(), "{from:?} -> {to:?} unreachable");
        assert!(c >= from.distance(to) - CELL, "cost {c} shorter than the crow flies");
    }

    #[test]
    fn west_to_east_goes_through_both_passages() {
        let (from, to) = (Vec2::new(100.0, 100.0), Vec2::new(500.0, 100.0));
        check_reachable(from, to);
        let g = grid();
        let cost = g.field_to(to).cost_at(&g, from);
        // Straight over the dividing wall is 400; the detour via y = 300 is much longer.
        assert!(cost > 550.0, "cost {cost}");
    }

    #[test]
    fn every_room_reaches_every_gem() {
        let map = MapInfo::three_rooms();
        for from in [Vec2::new(100.0, 100.0), Vec2::new(450.0, 150.0), Vec2::new(300.0, 450.0)] {
            for gem in &map.gems {
                check_reachable(from, gem.position);
            }
        }
    }

    #[test]
    fn passages_are_open_only_in_their_middle() {
        let g = grid();
        assert!(g.is_free(g.cell_at(Vec2::new(265.0, 300.0))));
        assert!(!g.is_free(g.cell_at(Vec2::new(245.0, 300.0))));
        assert!(!g.is_free(g.cell_at(Vec2::new(300.0, 200.0))));
    }

    #[test]
    fn steer_point_is_visible_and_ahead() {
        let g = grid();
        let to = Vec2::new(150.0, 500.0);
        let f = g.field_to(to);
        let pos = Vec2::new(100.0, 100.0);
        let mut path = Vec::new();
        let aim = f.steer_point(&g, pos, 11.0, 70.0, &mut path).unwrap();
        assert!(g.segment_clear(pos, aim, 11.0));
        assert!(f.cost_at(&g, aim) < f.cost_at(&g, pos));
        assert!(path.len() > 5);
    }
}
