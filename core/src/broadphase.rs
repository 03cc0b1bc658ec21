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
    pub fn rebuild(
        &mut self,
        width: f64,
        height: f64,
        cell: f64,
        bodies: impl Iterator<Item = (u32, Vec2)>,
    ) {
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

    /// The body nearest to `p` other than `skip`, as (id, distance), searching rings outwards.
    pub fn nearest(&self, p: Vec2, skip: u32) -> Option<(u32, f64)> {
        let (cx, cy) = self.cell_coords(p);
        let mut best: Option<(u32, f64)> = None;
        let max_ring = self.cols.max(self.rows);
        for ring in 0..=max_ring {
            let lo_x = cx.saturating_sub(ring);
            let lo_y = cy.saturating_sub(ring);
            let hi_x = (cx + ring).min(self.cols - 1);
            let hi_y = (cy + ring).min(self.rows - 1);
            for y in lo_y..=hi_y {
                for x in lo_x..=hi_x {
                    // Only the ring's border: inner cells were visited already.
                    let on_ring = x.abs_diff(cx) == ring || y.abs_diff(cy) == ring;
                    if !on_ring {
                        continue;
                    }
                    for &id in self.cell_items(x, y) {
                        if id == skip {
                            continue;
                        }
                        let d2 = self.positions[id as usize].distance_squared(p);
                        // Ties go to the lower id so the answer never depends on cell order.
                        if best.is_none_or(|(bid, bd)| d2 < bd || (d2 == bd && id < bid)) {
                            best = Some((id, d2));
                        }
                    }
                }
            }
            // Every unvisited cell lies at least `ring * cell` away from p.
            if let Some((_, d2)) = best {
                let reach = ring as f64 * self.cell;
                if d2 <= reach * reach {
                    break;
                }
            }
        }
        best.map(|(id, _)| (id, self.positions[id as usize].distance(p)))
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
        }
    }
}
