//! A space-time search over the next seconds: where the disc should be at each coarse step so
//! that nobody's forecast walks into it, with the way still left to the goal as the terminal
//! cost. The MPC sees one second; a walker who will pass through where the disc waits two
//! seconds from now is no conflict to it until stepping aside takes longer than it has.
//!
//! The search is A* over (cell, step) on a square grid of the free space (walls grown by the
//! disc's radius), moves of at most the top speed per step, standing included. A cell at step
//! `k` within contact plus a gap (growing with `k`) of a forecast neighbour costs
//! [`SpaceTimeConfig::contact_cost`] steps, graded by how deep it lies. A plan ends at the goal
//! or at the last step, where it pays the remaining geodesic distance at top speed. That
//! distance is admissible as the heuristic, so the first complete plan popped is the cheapest.
//! The first steps keep to the disc's heading line (forwards or back), because a unicycle
//! turning 2° a tick cannot step sideways at once.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::{Obstacles, P2};
use crate::mpc::State;
use crate::predict::Prediction;

/// The search's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceTimeConfig {
    /// Ticks per search step.
    pub step: usize,
    /// Search steps: the plan covers `step × steps` ticks.
    pub steps: usize,
    /// Top speed, px/tick.
    pub speed: f64,
    /// Grid spacing, px.
    pub cell: f64,
    /// Gap beyond contact (px) a plan keeps from a forecast neighbour at the first step.
    pub gap: f64,
    /// Gap added per second of look-ahead (px), for forecasts that grow less sure.
    pub growth: f64,
    /// What a step inside someone's gap costs, in steps (doubled at the centre of contact). Above
    /// `steps`, so that standing for the whole plan is cheaper than one step inside a gap.
    pub contact_cost: f64,
    /// Turn rate, degrees per tick: the first steps stay within this much turning of the
    /// heading line, plus [`SpaceTimeConfig::heading_slack`].
    pub turn_rate: f64,
    /// Degrees off the heading line a first step may lie in any case.
    pub heading_slack: f64,
    /// Nodes the search may expand in one plan; beyond it the best plan found so far stands.
    pub max_expansions: usize,
}

impl Default for SpaceTimeConfig {
    fn default() -> Self {
        Self {
            step: 9,
            steps: 20,
            speed: 2.0,
            cell: 8.0,
            gap: 3.0,
            growth: 2.0,
            contact_cost: 50.0,
            turn_rate: 2.0,
            heading_slack: 20.0,
            max_expansions: 3000,
        }
    }
}

impl SpaceTimeConfig {
    /// Ticks the plan covers, and so how far ahead the forecasts must reach.
    pub fn ticks(&self) -> usize {
        self.step * self.steps
    }

    /// Pixels one step may move at most.
    fn reach(&self) -> f64 {
        self.speed * self.step as f64
    }
}

/// A plan: where the disc is at each step, from where it stands now (`positions[0]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceTimePlan {
    /// Positions at ticks `0, step, 2 step, …`; shorter than `steps + 1` when the goal is reached.
    pub positions: Vec<P2>,
    /// The plan's cost in steps: time, contacts, and the way left at the end.
    pub cost: f64,
    /// Whether the plan keeps every gap at every step.
    pub clear: bool,
    /// Whether the search finished (else the plan is the best of the nodes it expanded).
    pub complete: bool,
}

impl SpaceTimePlan {
    /// The planned position `tick` ticks from now, linear between the steps, standing at the end.
    pub fn at(&self, tick: f64, step: usize) -> P2 {
        let s = tick / step as f64;
        let k = s.floor().max(0.0) as usize;
        match (self.positions.get(k), self.positions.get(k + 1)) {
            (Some(&a), Some(&b)) => a + (b - a) * (s - k as f64),
            (Some(&a), None) => a,
            _ => self.positions.last().copied().unwrap_or(P2::new(f64::NAN, f64::NAN)),
        }
    }
}

/// The free cells of a map and the geodesic distance from each to a target.
#[derive(Debug, Clone)]
pub struct SpaceTimeGrid {
    nx: usize,
    ny: usize,
    cell: f64,
    free: Vec<bool>,
    /// Geodesic px to the target through free cells; infinite where it cannot be reached.
    field: Vec<f64>,
    target: Option<P2>,
    // The search's scratch, kept between plans: best cost per (step, cell), stamped by plan.
    best: Vec<(u32, f64)>,
    stamp: u32,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    f: f64,
    g: f64,
    k: usize,
    cell: usize,
    parent: usize,
    terminal: bool,
}

impl PartialEq for Node {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    /// Max-heap order: lowest f first; of equal f the deepest (so open space dives straight
    /// along the geodesic), then the lowest cell, so the search is deterministic.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.k.cmp(&other.k))
            .then(self.terminal.cmp(&other.terminal))
            .then(other.cell.cmp(&self.cell))
            .then(other.parent.cmp(&self.parent))
    }
}

impl SpaceTimeGrid {
    /// The grid of `map`'s free space for a disc of `radius` (walls grown by it, half a pixel
    /// more, so a cell centre that is free keeps the disc off the wall).
    pub fn new(map: &Obstacles, radius: f64, cell: f64) -> Self {
        let nx = (map.width / cell).ceil().max(1.0) as usize;
        let ny = (map.height / cell).ceil().max(1.0) as usize;
        let grown = Obstacles::new(map.width, map.height, map.walls.clone(), radius + 0.5);
        let free = (0..nx * ny)
            .map(|i| grown.point_free(P2::new(((i % nx) as f64 + 0.5) * cell, ((i / nx) as f64 + 0.5) * cell)))
            .collect();
        Self { nx, ny, cell, free, field: vec![f64::INFINITY; nx * ny], target: None, best: Vec::new(), stamp: 0 }
    }

    fn centre(&self, i: usize) -> P2 {
        P2::new(((i % self.nx) as f64 + 0.5) * self.cell, ((i / self.nx) as f64 + 0.5) * self.cell)
    }

    fn index(&self, p: P2) -> Option<usize> {
        let (x, y) = ((p.x / self.cell).floor(), (p.y / self.cell).floor());
        (x >= 0.0 && y >= 0.0 && (x as usize) < self.nx && (y as usize) < self.ny)
            .then(|| y as usize * self.nx + x as usize)
    }

    /// The free cell nearest `p` within a few cells, if any.
    fn nearest_free(&self, p: P2) -> Option<usize> {
        let (cx, cy) = ((p.x / self.cell).floor() as i64, (p.y / self.cell).floor() as i64);
        let mut best: Option<(f64, usize)> = None;
        for dy in -3..=3 {
            for dx in -3..=3 {
                let (x, y) = (cx + dx, cy + dy);
                if x < 0 || y < 0 || x as usize >= self.nx || y as usize >= self.ny {
                    continue;
                }
                let i = y as usize * self.nx + x as usize;
                let d = self.centre(i).distance(p);
                if self.free[i] && best.is_none_or(|(b, j)| d < b || (d == b && i < j)) {
                    best = Some((d, i));
                }
            }
        }
        best.map(|(_, i)| i)
    }

    /// The target the distances lead to.
    pub fn target(&self) -> Option<P2> {
        self.target
    }

    /// Geodesic distance (px) from `p`'s cell to the target; infinite off the grid or unreached.
    pub fn distance_to_target(&self, p: P2) -> f64 {
        self.index(p).map_or(f64::INFINITY, |i| self.field[i])
    }

    /// Sets the target and fills the distances by Dijkstra over the free cells (8 neighbours,
    /// a diagonal only where both cells beside it are free).
    pub fn set_target(&mut self, target: P2) {
        self.target = Some(target);
        self.field.iter_mut().for_each(|d| *d = f64::INFINITY);
        let Some(start) = self.nearest_free(target) else { return };
        let mut heap = BinaryHeap::new();
        self.field[start] = self.centre(start).distance(target);
        // Distances are finite and not negative, so their bit patterns order as they do.
        heap.push((std::cmp::Reverse(self.field[start].to_bits()), start));
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        while let Some((std::cmp::Reverse(bits), i)) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > self.field[i] {
                continue;
            }
            let (x, y) = ((i % self.nx) as i64, (i / self.nx) as i64);
            for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
                let (u, v) = (x + dx, y + dy);
                if u < 0 || v < 0 || u >= nx || v >= ny {
                    continue;
                }
                let j = (v * nx + u) as usize;
                if !self.free[j] {
                    continue;
                }
                if dx != 0 && dy != 0 && !(self.free[(y * nx + u) as usize] && self.free[(v * nx + x) as usize]) {
                    continue;
                }
                let nd = d + self.cell * if dx != 0 && dy != 0 { std::f64::consts::SQRT_2 } else { 1.0 };
                if nd < self.field[j] {
                    self.field[j] = nd;
                    heap.push((std::cmp::Reverse(nd.to_bits()), j));
                }
            }
        }
    }

    /// What standing at `p` at step `k` costs among the forecasts (0 when every gap is kept).
    fn contact(&self, cfg: &SpaceTimeConfig, p: P2, tick: usize, radius: f64, others: &[Prediction]) -> f64 {
        let gap = cfg.gap + cfg.growth * tick as f64 / 60.0;
        let mut cost = 0.0;
        for o in others {
            let Some(&a) = o.positions.get(tick.saturating_sub(1)).or(o.positions.last()) else { continue };
            let need = radius + o.radius + gap;
            let d = a.distance(p);
            if d < need {
                cost += cfg.contact_cost * (1.0 + (need - d) / need);
            }
        }
        cost
    }

    /// The cheapest plan from `start` to the target among `others`' forecasts (positions per
    /// tick, as [`Prediction`]s hold them), or `None` without a target or a free cell in reach.
    /// `arrive` is the distance (px) from the target at which the goal counts as reached.
    pub fn plan(
        &mut self,
        cfg: &SpaceTimeConfig,
        start: State,
        radius: f64,
        arrive: f64,
        others: &[Prediction],
    ) -> Option<SpaceTimePlan> {
        self.target?;
        let here = P2::new(start.x, start.y);
        if !here.is_finite() || cfg.steps == 0 || cfg.step == 0 {
            return None;
        }
        let layers = cfg.steps + 1;
        let cells = self.nx * self.ny;
        if self.best.len() != layers * cells {
            self.best = vec![(0, f64::INFINITY); layers * cells];
            self.stamp = 0;
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.best.iter_mut().for_each(|b| *b = (0, f64::INFINITY));
            self.stamp = 1;
        }
        let reach = cfg.reach();
        let (hs, hc) = start.theta.to_radians().sin_cos();
        let heading = P2::new(hc, hs);
        let span = (reach / self.cell).ceil() as i64;
        // Node 0 is the start itself (not a cell); every other node is kept for its parent chain.
        let mut nodes: Vec<(P2, usize, usize)> = vec![(here, usize::MAX, 0)];
        let mut heap = BinaryHeap::new();
        let h0 = self.distance_from(here);
        if !h0.is_finite() {
            return None;
        }
        heap.push(Node { f: h0 / reach, g: 0.0, k: 0, cell: usize::MAX, parent: 0, terminal: false });
        // For a search stopped short: the deepest node expanded, of those the cheapest by estimate.
        let mut fallback: Option<(f64, usize, usize)> = None;
        let mut expansions = 0;
        let mut done: Option<(Node, usize)> = None;
        while let Some(n) = heap.pop() {
            let id = if n.k == 0 { 0 } else { n.parent };
            if n.terminal {
                done = Some((n, id));
                break;
            }
            if n.k > 0 {
                let slot = &mut self.best[n.k * cells + n.cell];
                if slot.0 == self.stamp && slot.1 <= n.g {
                    continue;
                }
                *slot = (self.stamp, n.g);
            }
            let id = if n.k == 0 {
                0
            } else {
                nodes.push((self.centre(n.cell), n.cell, n.parent));
                nodes.len() - 1
            };
            expansions += 1;
            if fallback.is_none_or(|(f, k, _)| n.k > k || (n.k == k && n.f < f)) {
                fallback = Some((n.f, n.k, id));
            }
            if expansions > cfg.max_expansions {
                break;
            }
            let p = nodes[id].0;
            let k = n.k + 1;
            let tick = k * cfg.step;
            // How far off the heading line (either way) the disc can be by this step.
            let cone = (cfg.heading_slack + cfg.turn_rate * tick as f64).to_radians();
            let Some(c0) = self.index(p).or_else(|| self.nearest_free(p)) else { continue };
            let (x0, y0) = ((c0 % self.nx) as i64, (c0 / self.nx) as i64);
            for dy in -span..=span {
                for dx in -span..=span {
                    let (u, v) = (x0 + dx, y0 + dy);
                    if u < 0 || v < 0 || u as usize >= self.nx || v as usize >= self.ny {
                        continue;
                    }
                    let j = v as usize * self.nx + u as usize;
                    if !self.free[j] || !self.field[j].is_finite() {
                        continue;
                    }
                    let q = self.centre(j);
                    let step_len = q.distance(p);
                    if step_len > reach + 1e-9 {
                        continue;
                    }
                    // The cell halfway must be free too, so a step does not cut a wall's corner.
                    if self.index((p + q) * 0.5).is_none_or(|m| !self.free[m]) {
                        continue;
                    }
                    let off = q - here;
                    let len = off.length();
                    if len > self.cell && cone < std::f64::consts::FRAC_PI_2 {
                        let cos = (off.dot(heading) / len).abs();
                        if cos < cone.cos() {
                            continue;
                        }
                    }
                    let mid = (p + q) * 0.5;
                    let contact = self.contact(cfg, q, tick, radius, others)
                        + 0.5 * self.contact(cfg, mid, tick - cfg.step / 2, radius, others);
                    let g = n.g + 1.0 + contact;
                    let slot = self.best[k * cells + j];
                    if slot.0 == self.stamp && slot.1 <= g {
                        continue;
                    }
                    let left = self.field[j];
                    let arrived = left <= arrive;
                    if arrived || k == cfg.steps {
                        // A complete plan: at the goal, or out of steps with the way left to pay.
                        let f = if arrived { g } else { g + left / reach };
                        nodes.push((q, j, id));
                        let leaf = nodes.len() - 1;
                        heap.push(Node { f, g, k, cell: j, parent: leaf, terminal: true });
                    } else {
                        heap.push(Node { f: g + left / reach, g, k, cell: j, parent: id, terminal: false });
                    }
                }
            }
        }
        let (leaf, cost, complete) = match done {
            Some((n, leaf)) => (leaf, n.f, true),
            None => {
                let (f, _, id) = fallback?;
                (id, f, false)
            }
        };
        let mut chain = Vec::new();
        let mut at = leaf;
        while at != 0 {
            chain.push(nodes[at].0);
            at = nodes[at].2;
        }
        chain.push(here);
        chain.reverse();
        let clear = self.route_clear(cfg, &chain, radius, others);
        Some(SpaceTimePlan { positions: chain, cost, clear, complete })
    }

    /// Geodesic distance from a point that may lie between cells or just off the free grid.
    fn distance_from(&self, p: P2) -> f64 {
        match self.index(p).filter(|&i| self.free[i] && self.field[i].is_finite()) {
            Some(i) => self.field[i],
            None => self.nearest_free(p).map_or(f64::INFINITY, |i| self.field[i] + p.distance(self.centre(i))),
        }
    }

    /// Whether walking `route` (positions per step from now, as [`SpaceTimePlan::positions`])
    /// keeps every gap from `others`' forecasts.
    pub fn route_clear(&self, cfg: &SpaceTimeConfig, route: &[P2], radius: f64, others: &[Prediction]) -> bool {
        route.iter().enumerate().skip(1).all(|(k, &p)| self.contact(cfg, p, k * cfg.step, radius, others) == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::three_rooms;
    use proptest::prelude::*;

    fn map() -> Obstacles {
        let (w, h, walls) = three_rooms();
        Obstacles::new(w, h, walls, 10.0)
    }

    /// Someone who walks at `v` px/tick from `at`, for `ticks` ticks.
    fn walker(id: u32, at: P2, v: P2, ticks: usize) -> Prediction {
        let positions = (1..=ticks).map(|t| at + v * t as f64).collect();
        Prediction { id, radius: 10.0, actions: vec![(v.length(), 0.0); ticks], positions }
    }

    fn state(x: f64, y: f64, theta: f64) -> State {
        State { x, y, theta }
    }

    fn steps_within_reach(cfg: &SpaceTimeConfig, plan: &SpaceTimePlan) -> bool {
        plan.positions.windows(2).all(|w| w[0].distance(w[1]) <= cfg.reach() + 1e-9)
    }

    #[test]
    fn with_nobody_about_the_plan_walks_straight_to_the_target_at_top_speed() {
        let cfg = SpaceTimeConfig::default();
        let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
        grid.set_target(P2::new(260.0, 100.0));
        let plan = grid.plan(&cfg, state(100.0, 100.0, 0.0), 10.0, 10.0, &[]).unwrap();
        assert!(plan.complete && plan.clear, "{plan:?}");
        assert!(steps_within_reach(&cfg, &plan));
        // 160 px at 18 px a step: at least 15 px gained in every step but the last.
        let end = plan.positions.last().unwrap();
        assert!(end.distance(P2::new(260.0, 100.0)) <= 10.0 + 1e-9, "{plan:?}");
        assert!(plan.positions.len() <= 11, "{} steps", plan.positions.len() - 1);
        assert!(plan.positions.iter().all(|p| (p.y - 100.0).abs() <= 8.0), "{plan:?}");
    }

    #[test]
    fn the_distances_go_round_the_walls_through_a_passage() {
        let cfg = SpaceTimeConfig::default();
        let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
        grid.set_target(P2::new(150.0, 500.0));
        // From the west room the way leads through the west passage (x 240..290), not through
        // the wall above: 406 px by the corner, against the straight 350 px (the 8-neighbour
        // grid adds a few per cent).
        let d = grid.distance_to_target(P2::new(150.0, 150.0));
        assert!(d > 400.0 && d < 500.0, "{d}");
        assert!(grid.distance_to_target(P2::new(235.0, 300.0)).is_infinite(), "inside the wall");
    }

    #[test]
    fn a_walker_coming_head_on_is_let_by_where_walking_on_would_meet_them() {
        let cfg = SpaceTimeConfig::default();
        let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
        grid.set_target(P2::new(560.0, 450.0));
        // In the north room, someone walks west along the disc's own line, 200 px ahead.
        let others = [walker(1, P2::new(300.0, 452.0), P2::new(-1.5, 0.0), cfg.ticks())];
        let walk: Vec<P2> = (0..=cfg.steps).map(|k| P2::new(100.0 + 18.0 * k as f64, 452.0)).collect();
        assert!(!grid.route_clear(&cfg, &walk, 10.0, &others));
        let plan = grid.plan(&cfg, state(100.0, 452.0, 0.0), 10.0, 10.0, &others).unwrap();
        assert!(plan.complete && plan.clear, "{plan:?}");
        assert!(steps_within_reach(&cfg, &plan));
        // It still gets on: the plan ends well east of the start.
        assert!(plan.positions.last().unwrap().x > 250.0, "{plan:?}");
    }

    #[test]
    fn the_first_steps_keep_to_the_heading_line() {
        let cfg = SpaceTimeConfig::default();
        let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
        // The target is straight to the disc's left; facing east it may only go on or back at first.
        grid.set_target(P2::new(100.0, 250.0));
        let plan = grid.plan(&cfg, state(100.0, 100.0, 0.0), 10.0, 10.0, &[]).unwrap();
        let first = plan.positions[1] - plan.positions[0];
        assert!(
            first.length() <= cfg.cell || first.y.abs() <= first.length() * 38f64.to_radians().sin() + 1e-9,
            "{plan:?}"
        );
        // Facing north it goes straight.
        let plan = grid.plan(&cfg, state(100.0, 100.0, 90.0), 10.0, 10.0, &[]).unwrap();
        assert!(plan.positions[1].y - 100.0 >= 14.0, "{plan:?}");
    }

    #[test]
    fn a_plan_is_found_from_a_start_between_cells_beside_a_wall() {
        let cfg = SpaceTimeConfig::default();
        let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
        grid.set_target(P2::new(150.0, 500.0));
        let plan = grid.plan(&cfg, state(265.0, 279.5, 90.0), 10.0, 10.0, &[]).unwrap();
        assert!(plan.complete && plan.clear);
        assert!(plan.positions.last().unwrap().y > 320.0, "through the passage: {plan:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Plans stay on free cells, move no faster than the top speed, and keep every gap
        /// whenever standing still would: a contact costs more than the whole plan's time.
        #[test]
        fn plans_keep_to_free_space_and_the_speed_and_keep_clear_when_standing_would(
            sx in 4usize..30, sy in 4usize..30, heading in 0.0f64..360.0,
            walkers in proptest::collection::vec((20.0f64..280.0, 20.0f64..280.0, -2.0f64..2.0, -2.0f64..2.0), 0..6),
        ) {
            let cfg = SpaceTimeConfig { max_expansions: 20_000, ..SpaceTimeConfig::default() };
            let mut grid = SpaceTimeGrid::new(&map(), 10.0, cfg.cell);
            grid.set_target(P2::new(150.0, 500.0));
            let start = P2::new((sx as f64 + 0.5) * cfg.cell, (sy as f64 + 0.5) * cfg.cell);
            prop_assume!(grid.free[grid.index(start).unwrap()]);
            let others: Vec<Prediction> = walkers
                .iter()
                .enumerate()
                .map(|(i, &(x, y, vx, vy))| walker(i as u32, P2::new(x, y), P2::new(vx, vy), cfg.ticks()))
                .collect();
            let plan = grid.plan(&cfg, state(start.x, start.y, heading), 10.0, 10.0, &others).unwrap();
            prop_assert!(steps_within_reach(&cfg, &plan));
            for p in plan.positions.iter().skip(1) {
                prop_assert!(grid.free[grid.index(*p).unwrap()], "{p:?} is not free");
            }
            let stand = vec![start; cfg.steps + 1];
            if plan.complete && grid.route_clear(&cfg, &stand, 10.0, &others) {
                prop_assert!(plan.clear, "{plan:?}");
            }
        }
    }
}
