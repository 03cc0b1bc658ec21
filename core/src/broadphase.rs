//! A uniform-grid broad phase: counting-sorted cells, rebuilt every tick in O(n).
//!
//! Agents are small discs of similar size in a bounded world, the case a uniform grid serves
//! best; it also keeps iteration order a pure function of the positions, so results are deterministic.

use crate::dynamics::Vec2;

/// Bodies bucketed by cell. Reuse one grid across ticks to keep allocations out of the loop.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    cell: f64,
    cols: usize,
    rows: usize,
    /// `starts[c]..starts[c + 1]` indexes `items` for cell `c`.
    starts: Vec<u32>,
    items: Vec<u32>,
    positions: Vec<Vec2>,
    cell_of: Vec<u32>,
}

impl Grid {
    /// Rebuilds the grid over `bodies` (index, position) for a world of the given size.
    pub fn rebuild(&mut self, width: f64, height: f64, cell: f64, bodies: impl Iterator<Item = (u32, Vec2)>) {
        self.cell = cell.max(1.0);
        self.cols = ((width / self.cell).ceil() as usize).max(1);
        self.rows = ((height / self.cell).ceil() as usize).max(1);
        let n_cells = self.cols * self.rows;
        self.starts.clear();
        self.starts.resize(n_cells + 1, 0);
        self.items.clear();
        self.cell_of.clear();
        let mut ids = Vec::new();
        std::mem::swap(&mut ids, &mut self.items);
        for (id, p) in bodies {
            let c = self.cell_index(p);
            self.starts[c + 1] += 1;
            self.cell_of.push(c as u32);
            ids.push(id);
            let slot = id as usize;
            if self.positions.len() <= slot {
                self.positions.resize(slot + 1, Vec2::default());
            }
            self.positions[slot] = p;
        }
        for c in 0..n_cells {
            self.starts[c + 1] += self.starts[c];
        }
        let mut fill = self.starts.clone();
        self.items.resize(ids.len(), 0);
        for (k, &id) in ids.iter().enumerate() {
            let c = self.cell_of[k] as usize;
            self.items[fill[c] as usize] = id;
            fill[c] += 1;
        }
    }

    fn cell_coords(&self, p: Vec2) -> (usize, usize) {
        let cx = (p.x / self.cell).floor().clamp(0.0, (self.cols - 1) as f64) as usize;
        let cy = (p.y / self.cell).floor().clamp(0.0, (self.rows - 1) as f64) as usize;
        (cx, cy)
    }

    fn cell_index(&self, p: Vec2) -> usize {
        let (cx, cy) = self.cell_coords(p);
        cy * self.cols + cx
    }

    fn cell_items(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cy * self.cols + cx;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Calls `f` with every body whose position lies within `r` of `p` (cells visited in a fixed order).
    pub fn for_each_within(&self, p: Vec2, r: f64, mut f: impl FnMut(u32, Vec2)) {
        let (x0, y0) = self.cell_coords(Vec2::new(p.x - r, p.y - r));
        let (x1, y1) = self.cell_coords(Vec2::new(p.x + r, p.y + r));
        let r2 = r * r;
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                for &id in self.cell_items(cx, cy) {
                    let q = self.positions[id as usize];
                    if q.distance_squared(p) <= r2 {
                        f(id, q);
                    }
                }
            }
        }
    }

    /// Visits the cells on the border of the square ring at Chebyshev distance `ring` from (cx, cy).
    fn for_ring(&self, cx: usize, cy: usize, ring: usize, mut f: impl FnMut(&[u32])) {
        let (cx, cy, r) = (cx as isize, cy as isize, ring as isize);
        let (cols, rows) = (self.cols as isize, self.rows as isize);
        let mut visit = |x: isize, y: isize| {
            if (0..cols).contains(&x) && (0..rows).contains(&y) {
                f(self.cell_items(x as usize, y as usize));
            }
        };
        if r == 0 {
            visit(cx, cy);
            return;
        }
        for x in cx - r..=cx + r {
            visit(x, cy - r);
            visit(x, cy + r);
        }
        for y in cy - r + 1..cy + r {
            visit(cx - r, y);
            visit(cx + r, y);
        }
    }

    /// The body nearest to `p` other than `skip`, as (id, distance), searching rings outwards.
    pub fn nearest(&self, p: Vec2, skip: u32) -> Option<(u32, f64)> {
        let (cx, cy) = self.cell_coords(p);
        let mut best: Option<(u32, f64)> = None;
        let total = self.items.len();
        let mut seen = 0;
        let consider = |items: &[u32], best: &mut Option<(u32, f64)>| {
            for &id in items.iter().filter(|&&id| id != skip) {
                let d2 = self.positions[id as usize].distance_squared(p);
                // Ties go to the lower id so the answer never depends on cell order.
                if best.is_none_or(|(bid, bd)| d2 < bd || (d2 == bd && id < bid)) {
                    *best = Some((id, d2));
                }
            }
        };
        if total <= 64 {
            // Few bodies: scanning them all beats walking empty rings.
            consider(&self.items, &mut best);
            seen = total;
        }
        for ring in 0..=self.cols.max(self.rows) {
            if seen >= total {
                break;
            }
            self.for_ring(cx, cy, ring, |items| {
                seen += items.len();
                consider(items, &mut best);
            });
            if seen >= total {
                break;
            }
            // Every unvisited cell lies at least `ring * cell` away from p.
            let reach = ring as f64 * self.cell;
            if best.is_some_and(|(_, d2)| d2 <= reach * reach) {
                break;
            }
        }
        best.map(|(id, _)| (id, self.positions[id as usize].distance(p)))
    }

    /// Up to `k` bodies nearest to `p` other than `skip`, nearest first, ties broken by id.
    pub fn k_nearest(&self, p: Vec2, k: usize, skip: u32, out: &mut Vec<(u32, f64)>) {
        out.clear();
        if k == 0 {
            return;
        }
        let (cx, cy) = self.cell_coords(p);
        let total = self.items.len();
        let mut seen = 0;
        if total <= 4 * k {
            // Few bodies: scanning them all beats walking empty rings.
            out.extend(
                self.items.iter().filter(|&&id| id != skip).map(|&id| (id, self.positions[id as usize].distance(p))),
            );
            seen = total;
        }
        for ring in 0..=self.cols.max(self.rows) {
            if seen >= total {
                break;
            }
            self.for_ring(cx, cy, ring, |items| {
                seen += items.len();
                out.extend(
                    items.iter().filter(|&&id| id != skip).map(|&id| (id, self.positions[id as usize].distance(p))),
                );
            });
            if seen >= total {
                break;
            }
            // Bodies within `ring * cell` are all found once that many rings are done.
            let reach = ring as f64 * self.cell;
            if out.len() >= k && out.iter().filter(|(_, d)| *d <= reach).count() >= k {
                break;
            }
        }
        let order = |a: &(u32, f64), b: &(u32, f64)| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0));
        if out.len() > k {
            out.select_nth_unstable_by(k - 1, order);
            out.truncate(k);
        }
        out.sort_unstable_by(order);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn grid_matches_brute_force(
            pts in prop::collection::vec((0f64..600.0, 0f64..600.0), 1..80),
            qx in 0f64..600.0, qy in 0f64..600.0, r in 0f64..200.0,
        ) {
            let mut g = Grid::default();
            g.rebuild(600.0, 600.0, 32.0, pts.iter().enumerate().map(|(i, &(x, y))| (i as u32, Vec2::new(x, y))));
            let q = Vec2::new(qx, qy);
            let mut got = Vec::new();
            g.for_each_within(q, r, |id, _| got.push(id));
            got.sort_unstable();
            let want: Vec<u32> = pts.iter().enumerate()
                .filter(|(_, p)| Vec2::new(p.0, p.1).distance_squared(q) <= r * r)
                .map(|(i, _)| i as u32).collect();
            prop_assert_eq!(got, want);

            let brute = pts.iter().enumerate().skip(1)
                .map(|(i, &(x, y))| (i as u32, Vec2::new(x, y).distance(q)))
                .fold(None, |b: Option<(u32, f64)>, (i, d)| if b.is_none_or(|(_, bd)| d < bd) { Some((i, d)) } else { b });
            let near = g.nearest(q, 0);
            prop_assert_eq!(near.map(|n| n.1), brute.map(|b| b.1));

            let mut all: Vec<(u32, f64)> = pts.iter().enumerate().skip(1)
                .map(|(i, &(x, y))| (i as u32, Vec2::new(x, y).distance(q))).collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            all.truncate(5);
            let mut got = Vec::new();
            g.k_nearest(q, 5, 0, &mut got);
            prop_assert_eq!(got, all);
        }
    }
}
