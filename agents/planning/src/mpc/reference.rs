//! The MPC's reference: points along the global path ahead of the disc, one per step.

use crate::geometry::P2;

/// Pixels within which a later path segment counts as close as the nearest one.
const PROJECTION_TIE: f64 = 2.0;

/// Reference points for the MPC steps: from the point of `path` nearest `from` (searching from
/// segment `*cursor` on, so progress never runs backwards), points `spacing` apart along the path,
/// stopping at its end.
pub fn reference_along(path: &[P2], from: P2, cursor: &mut usize, spacing: f64, count: usize) -> Vec<P2> {
    if path.len() < 2 {
        return vec![path.first().copied().unwrap_or(from); count];
    }
    // Project onto segments cursor.. (a short window, so a path that doubles back stays ordered).
    let projections: Vec<(f64, usize, f64)> = ((*cursor).min(path.len() - 2)..(path.len() - 1).min(*cursor + 3))
        .map(|s| {
            let (a, b) = (path[s], path[s + 1]);
            let ab = b - a;
            let t = if ab.length_sq() > 0.0 { ((from - a).dot(ab) / ab.length_sq()).clamp(0.0, 1.0) } else { 0.0 };
            ((a + ab * t).distance(from), s, t)
        })
        .collect();
    let nearest = projections.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    // Of the segments (nearly) as close as the nearest, the latest: at a waypoint where the path
    // turns back, the first segment's projection would put the first reference where the agent
    // already stands, and a plan that waits there one step is found again every tick.
    let best =
        projections.iter().rev().find(|p| p.0 <= nearest + PROJECTION_TIE).copied().unwrap_or((nearest, *cursor, 0.0));
    *cursor = best.1;
    let (mut seg, mut t) = (best.1, best.2);
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let mut left = spacing;
        loop {
            let (a, b) = (path[seg], path[seg + 1]);
            let len = a.distance(b);
            let rest = len * (1.0 - t);
            if left <= rest || seg + 2 >= path.len() {
                t = if len > 0.0 { (t + left / len).min(1.0) } else { 1.0 };
                break;
            }
            left -= rest;
            seg += 1;
            t = 0.0;
        }
        out.push(path[seg] + (path[seg + 1] - path[seg]) * t);
    }
    out
}
