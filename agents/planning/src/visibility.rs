//! The true shortest centre path around the inflated walls, by a visibility graph over their corners.
//!
//! Among polygonal obstacles a shortest path bends only at obstacle corners, so Dijkstra over
//! start, goal and the grown-wall corners, joined where they see each other, is exact. It is the
//! yardstick for RRT*'s path length.

use crate::geometry::{Obstacles, P2};

/// Corners are pushed this far out of their wall so that a path hugging a corner counts as free.
const NUDGE: f64 = 1e-6;

/// The shortest collision-free path from `start` to `goal`, or `None` when none exists.
pub fn shortest_path(map: &Obstacles, start: P2, goal: P2) -> Option<Vec<P2>> {
    // Visibility must allow grazing a wall, while RRT* counts grazing as a collision, so this
    // graph checks against walls shrunk by a hair; its optimum is then a lower bound for RRT*.
    let shrunk = Obstacles::new(map.width, map.height, map.walls.clone(), map.clearance - NUDGE * 0.5);
    let mut nodes = vec![start, goal];
    for w in &map.inflated {
        for (x, sx) in [(w.min.x, -1.0), (w.max.x, 1.0)] {
            for (y, sy) in [(w.min.y, -1.0), (w.max.y, 1.0)] {
                let p = P2::new(x + sx * NUDGE, y + sy * NUDGE);
                if shrunk.point_free(p) {
                    nodes.push(p);
                }
            }
        }
    }
    if !shrunk.point_free(start) || !shrunk.point_free(goal) {
        return None;
    }
    let n = nodes.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut done = vec![false; n];
    dist[0] = 0.0;
    // n is tens of nodes: an O(n²) Dijkstra without a heap is simplest and fast enough.
    while let Some(u) = (0..n).filter(|&i| !done[i] && dist[i].is_finite()).min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{path_length, three_rooms};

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
}
