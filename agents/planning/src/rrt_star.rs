//! RRT* over the inflated static map: grid nearest neighbours, the RRT* rewiring radius, goal
//! bias, informed sampling and shortcutting into a few waypoints.
//!
//! Runs are prefix-stable: nothing in an iteration depends on the total iteration count, so the
//! first `n` iterations of a longer run are bit-identical to a run of `n` iterations with the
//! same seed. The kept path only ever gets shorter, hence more iterations never give a longer
//! path.

use crate::geometry::{Obstacles, P2, Rect, path_length};
use crate::rng::Rng;

/// RRT* settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RrtConfig {
    /// Iterations (samples drawn); the paper uses 2,000.
    pub iterations: usize,
    /// Longest tree edge in pixels (the RRT* steering distance, η).
    pub max_step: f64,
    /// Probability of sampling the goal.
    pub goal_bias: f64,
    /// Sample the informed ellipse once a path is known.
    pub informed: bool,
    /// Seed of the sampler.
    pub seed: u64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self { iterations: 2000, max_step: 60.0, goal_bias: 0.05, informed: true, seed: 0 }
    }
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct RrtPath {
    /// Shortcut waypoints from the start to the goal.
    pub waypoints: Vec<P2>,
    /// Length of `waypoints` in pixels.
    pub length: f64,
    /// The tree path the waypoints were shortcut from, for drawing.
    pub tree_path: Vec<P2>,
    /// Iteration at which the goal was first connected.
    pub found_at: usize,
    /// Nodes in the tree at the end.
    pub nodes: usize,
}

/// Uniform bucket grid over the world, the nearest-neighbour structure of the tree.
#[derive(Debug, Clone)]
struct Grid {
    cell: f64,
    cols: usize,
    rows: usize,
    buckets: Vec<Vec<u32>>,
}

impl Grid {
    fn new(width: f64, height: f64, cell: f64) -> Self {
        let cols = (width / cell).ceil().max(1.0) as usize;
        let rows = (height / cell).ceil().max(1.0) as usize;
        Self { cell, cols, rows, buckets: vec![Vec::new(); cols * rows] }
    }

    fn cell_of(&self, p: P2) -> (usize, usize) {
        let c = ((p.x / self.cell).floor().max(0.0) as usize).min(self.cols - 1);
        let r = ((p.y / self.cell).floor().max(0.0) as usize).min(self.rows - 1);
        (c, r)
    }

    fn insert(&mut self, p: P2, id: u32) {
        let (c, r) = self.cell_of(p);
        self.buckets[r * self.cols + c].push(id);
    }

    fn nearest(&self, p: P2, pos: &[P2]) -> u32 {
        let (c0, r0) = self.cell_of(p);
        let (c0, r0) = (c0 as isize, r0 as isize);
        let mut best = (f64::INFINITY, 0u32);
        let max_ring = self.cols.max(self.rows) as isize;
        for k in 0..=max_ring {
            // Points in ring k+1 or further are at least k cells away.
            if best.0.is_finite() && best.0.sqrt() <= k as f64 * self.cell - self.cell {
                break;
            }
            for r in (r0 - k)..=(r0 + k) {
                for c in (c0 - k)..=(c0 + k) {
                    let on_ring = (r - r0).abs() == k || (c - c0).abs() == k;
                    if !on_ring || r < 0 || c < 0 || r >= self.rows as isize || c >= self.cols as isize {
                        continue;
                    }
                    for &id in &self.buckets[r as usize * self.cols + c as usize] {
                        let d = (pos[id as usize] - p).length_sq();
                        if d < best.0 || (d == best.0 && id < best.1) {
                            best = (d, id);
                        }
                    }
                }
            }
        }
        best.1
    }

    fn near(&self, p: P2, radius: f64, pos: &[P2], out: &mut Vec<u32>) {
        out.clear();
        let (c0, r0) = self.cell_of(P2::new(p.x - radius, p.y - radius));
        let (c1, r1) = self.cell_of(P2::new(p.x + radius, p.y + radius));
        let r2 = radius * radius;
        for r in r0..=r1 {
            for c in c0..=c1 {
                out.extend(
                    self.buckets[r * self.cols + c].iter().filter(|&&id| (pos[id as usize] - p).length_sq() <= r2),
                );
            }
        }
        // Bucket order depends on geometry only, but sort so ties never depend on it.
        out.sort_unstable();
    }
}

/// The RRT* tree with its search state, stepped one iteration at a time.
#[derive(Debug, Clone)]
pub struct RrtStar {
    map: Obstacles,
    cfg: RrtConfig,
    start: P2,
    goal: P2,
    rng: Rng,
    pos: Vec<P2>,
    parent: Vec<u32>,
    cost: Vec<f64>,
    children: Vec<Vec<u32>>,
    grid: Grid,
    goal_node: Option<u32>,
    free_area: f64,
    gamma_factor: f64,
    iteration: usize,
    found_at: usize,
    best: Option<(Vec<P2>, Vec<P2>)>,
    best_length: f64,
    shortcut_at_cost: f64,
    scratch: Vec<u32>,
}

impl RrtStar {
    /// Starts a tree at `start` aiming for `goal`; `None` when either is not free.
    ///
    /// The tree keeps its own copy of the map (a handful of rectangles), so an agent can keep a
    /// search alive across ticks and spread its iterations over them.
    pub fn new(map: &Obstacles, start: P2, goal: P2, cfg: RrtConfig) -> Option<Self> {
        if !map.point_free(start) || !map.point_free(goal) {
            return None;
        }
        let b = map.free_bounds();
        let area = (b.max.x - b.min.x) * (b.max.y - b.min.y)
            - map.inflated.iter().map(|w| intersection_area(w, &b)).sum::<f64>();
        // RRT* rule for d = 2: γ > 2 (1 + 1/d)^(1/d) (μ(X_free) / ζ_d)^(1/d), with 10 % to spare.
        let gamma_factor = 1.1 * 2.0 * 1.5f64.sqrt() / std::f64::consts::PI.sqrt();
        let mut grid = Grid::new(map.width, map.height, (cfg.max_step * 0.5).max(5.0));
        grid.insert(start, 0);
        let rng = Rng::new(cfg.seed);
        Some(Self {
            map: map.clone(),
            cfg,
            start,
            goal,
            rng,
            pos: vec![start],
            parent: vec![0],
            cost: vec![0.0],
            children: vec![Vec::new()],
            grid,
            goal_node: None,
            free_area: area.max(1.0),
            gamma_factor,
            iteration: 0,
            found_at: 0,
            best: None,
            best_length: f64::INFINITY,
            shortcut_at_cost: f64::INFINITY,
            scratch: Vec::new(),
        })
    }

    /// The goal the tree grows towards.
    pub fn goal(&self) -> P2 {
        self.goal
    }

    /// Iterations run so far.
    pub fn iterations(&self) -> usize {
        self.iteration
    }

    /// Cost of the tree's path to the goal, if connected.
    pub fn tree_cost(&self) -> Option<f64> {
        self.goal_node.map(|g| self.cost[g as usize])
    }

    /// Length of the best shortcut path kept so far.
    pub fn best_length(&self) -> Option<f64> {
        self.best.as_ref().map(|_| self.best_length)
    }

    /// Runs `n` more iterations.
    pub fn run(&mut self, n: usize) {
        for _ in 0..n {
            self.iterate();
        }
    }

    /// The best path found so far.
    pub fn path(&self) -> Option<RrtPath> {
        let (waypoints, tree_path) = self.best.clone()?;
        Some(RrtPath {
            length: path_length(&waypoints),
            waypoints,
            tree_path,
            found_at: self.found_at,
            nodes: self.pos.len(),
        })
    }

    /// Measure of the set being sampled: the free space, or the informed ellipse once it is smaller.
    ///
    /// Informed sampling packs the nodes into the ellipse, so the RRT* radius computed from the
    /// whole free space would grow the neighbour sets without bound; using the sampled set's
    /// measure keeps the expected neighbour count at the RRT* rate.
    fn sampled_area(&self) -> f64 {
        let c_min = self.start.distance(self.goal);
        if !self.cfg.informed || !self.best_length.is_finite() || self.best_length <= c_min {
            return self.free_area;
        }
        let a = self.best_length * 0.5;
        let b = (self.best_length * self.best_length - c_min * c_min).sqrt() * 0.5;
        (std::f64::consts::PI * a * b).min(self.free_area)
    }

    fn sample(&mut self) -> P2 {
        if self.rng.unit() < self.cfg.goal_bias {
            return self.goal;
        }
        let b = self.map.free_bounds();
        let c_min = self.start.distance(self.goal);
        if self.cfg.informed && self.best_length.is_finite() && self.best_length > c_min + 1e-9 {
            let a = self.best_length * 0.5;
            let bb = (self.best_length * self.best_length - c_min * c_min).sqrt() * 0.5;
            let centre = (self.start + self.goal) * 0.5;
            let axis = if c_min > 0.0 { (self.goal - self.start) * (1.0 / c_min) } else { P2::new(1.0, 0.0) };
            for _ in 0..32 {
                let (u, v) = (self.rng.range(-1.0, 1.0), self.rng.range(-1.0, 1.0));
                if u * u + v * v > 1.0 {
                    continue;
                }
                let (ex, ey) = (u * a, v * bb);
                let p = centre + P2::new(axis.x * ex - axis.y * ey, axis.y * ex + axis.x * ey);
                if b.contains(p) {
                    return p;
                }
            }
        }
        P2::new(self.rng.range(b.min.x, b.max.x), self.rng.range(b.min.y, b.max.y))
    }

    fn iterate(&mut self) {
        self.iteration += 1;
        let target = self.sample();
        let nearest = self.grid.nearest(target, &self.pos);
        let from = self.pos[nearest as usize];
        let d = from.distance(target);
        if d < 1e-9 {
            return;
        }
        let new = if d > self.cfg.max_step { from + (target - from) * (self.cfg.max_step / d) } else { target };
        if !self.map.point_free(new) {
            return;
        }
        let n = self.pos.len() as f64 + 1.0;
        let radius = (self.gamma_factor * self.sampled_area().sqrt() * (n.ln() / n).sqrt()).min(self.cfg.max_step);
        let mut near = std::mem::take(&mut self.scratch);
        self.grid.near(new, radius, &self.pos, &mut near);
        if !near.contains(&nearest) {
            near.push(nearest);
        }
        // Choose the parent lazily: cheapest first, collision-check until one is free.
        let mut order: Vec<(f64, u32)> =
            near.iter().map(|&j| (self.cost[j as usize] + self.pos[j as usize].distance(new), j)).collect();
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let Some(&(new_cost, parent)) = order.iter().find(|(_, j)| self.map.segment_free(self.pos[*j as usize], new))
        else {
            self.scratch = near;
            return;
        };
        let id = self.pos.len() as u32;
        let is_goal = new == self.goal && self.goal_node.is_none();
        self.pos.push(new);
        self.parent.push(parent);
        self.cost.push(new_cost);
        self.children.push(Vec::new());
        self.children[parent as usize].push(id);
        self.grid.insert(new, id);
        if is_goal {
            self.goal_node = Some(id);
            self.found_at = self.iteration;
        }
        for &j in &near {
            if j == parent || j == 0 {
                continue;
            }
            let c = new_cost + new.distance(self.pos[j as usize]);
            if c < self.cost[j as usize] - 1e-9 && self.map.segment_free(new, self.pos[j as usize]) {
                self.reparent(j, id, c);
            }
        }
        self.scratch = near;
        if self.goal_node.is_none()
            && new.distance(self.goal) <= self.cfg.max_step
            && self.map.segment_free(new, self.goal)
        {
            let g = self.pos.len() as u32;
            self.pos.push(self.goal);
            self.parent.push(id);
            self.cost.push(new_cost + new.distance(self.goal));
            self.children.push(Vec::new());
            self.children[id as usize].push(g);
            self.grid.insert(self.goal, g);
            self.goal_node = Some(g);
            self.found_at = self.iteration;
        }
        self.refresh_best();
    }

    fn reparent(&mut self, j: u32, new_parent: u32, new_cost: f64) {
        let old = self.parent[j as usize] as usize;
        self.children[old].retain(|&c| c != j);
        self.parent[j as usize] = new_parent;
        self.children[new_parent as usize].push(j);
        let delta = self.cost[j as usize] - new_cost;
        let mut stack = vec![j];
        while let Some(k) = stack.pop() {
            self.cost[k as usize] -= delta;
            stack.extend_from_slice(&self.children[k as usize]);
        }
    }

    /// Re-shortcuts when the tree path improved by more than 0.2 % since the last shortcut; the
    /// threshold bounds the work, and keeping only improvements makes the result monotone.
    fn refresh_best(&mut self) {
        let Some(g) = self.goal_node else { return };
        let cost = self.cost[g as usize];
        if cost >= self.shortcut_at_cost * 0.998 {
            return;
        }
        self.shortcut_at_cost = cost;
        let mut tree_path = vec![self.goal];
        let mut k = g as usize;
        while k != 0 {
            k = self.parent[k] as usize;
            tree_path.push(self.pos[k]);
        }
        tree_path.reverse();
        let waypoints = shortcut(&self.map, &tree_path);
        let length = path_length(&waypoints);
        if length < self.best_length {
            self.best_length = length;
            self.best = Some((waypoints, tree_path));
        }
    }
}

fn intersection_area(a: &Rect, b: &Rect) -> f64 {
    let w = (a.max.x.min(b.max.x) - a.min.x.max(b.min.x)).max(0.0);
    let h = (a.max.y.min(b.max.y) - a.min.y.max(b.min.y)).max(0.0);
    w * h
}

/// Shortcuts a collision-free path into few waypoints: a greedy pass, then two rounds of
/// densifying to 4 px and shortcutting again, which slides the waypoints onto the corners.
///
/// Every output segment is collision-free, and the output is never longer than the input.
pub fn shortcut(map: &Obstacles, path: &[P2]) -> Vec<P2> {
    let mut out = greedy(map, path);
    for _ in 0..2 {
        let dense = densify(&out, 4.0);
        let next = greedy(map, &dense);
        if path_length(&next) < path_length(&out) {
            out = next;
        }
    }
    out
}

/// From each kept point, keeps extending to the next point while the straight segment stays free.
fn greedy(map: &Obstacles, path: &[P2]) -> Vec<P2> {
    let Some(&first) = path.first() else { return Vec::new() };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < path.len() {
        let mut j = i + 1;
        while j + 1 < path.len() && map.segment_free(path[i], path[j + 1]) {
            j += 1;
        }
        out.push(path[j]);
        i = j;
    }
    out
}

fn densify(path: &[P2], spacing: f64) -> Vec<P2> {
    let mut out = Vec::new();
    for w in path.windows(2) {
        let n = (w[0].distance(w[1]) / spacing).ceil().max(1.0) as usize;
        out.extend((0..n).map(|k| w[0] + (w[1] - w[0]) * (k as f64 / n as f64)));
    }
    out.extend(path.last());
    out
}

/// Plans from `start` to `goal` with `cfg.iterations` iterations; `None` when no path was found.
pub fn plan(map: &Obstacles, start: P2, goal: P2, cfg: &RrtConfig) -> Option<RrtPath> {
    let mut tree = RrtStar::new(map, start, goal, cfg.clone())?;
    if map.segment_free(start, goal) {
        let waypoints = vec![start, goal];
        return Some(RrtPath {
            length: start.distance(goal),
            tree_path: waypoints.clone(),
            waypoints,
            found_at: 0,
            nodes: 1,
        });
    }
    tree.run(cfg.iterations);
    tree.path()
}
