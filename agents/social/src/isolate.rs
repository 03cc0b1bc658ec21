//! Isolate: choosing the reachable spot with the most room from everyone, and when to move on.

use crate::geom::Vec2;
use crate::route::{Field, Grid};

/// How far ahead (ticks) others' current velocities are extrapolated when judging a spot.
const FORESIGHT: f64 = 60.0;
/// Every how many cells a candidate spot is considered.
const STRIDE: usize = 3;
/// A pixel of walking is worth this many pixels of clearance.
pub const TRAVEL_WEIGHT: f64 = 0.2;

/// Someone else, reduced to what spot choice needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Centre now.
    pub pos: Vec2,
    /// Velocity in px/tick.
    pub vel: Vec2,
}

/// Distance from `spot` to the nearest body, now or after `FORESIGHT` ticks of straight walking.
pub fn room_at(spot: Vec2, crowd: &[Body]) -> f64 {
    crowd
        .iter()
        .map(|b| {
            let later = b.pos + b.vel * FORESIGHT;
            spot.distance(b.pos).min(spot.distance(later))
        })
        .fold(f64::INFINITY, f64::min)
}

/// How good `spot` is: room (capped at `enough`) minus the walk to get there.
pub fn score(spot: Vec2, travel: f64, crowd: &[Body], enough: f64) -> f64 {
    room_at(spot, crowd).min(enough) - TRAVEL_WEIGHT * travel
}

/// The best spot reachable from where `from_self` was built, with its score.
///
/// `here` is always a candidate, so a walker that already has room stays put; cells closer
/// than `wall_gap` to a wall are skipped because people rarely stand against walls.
pub fn pick_spot(
    grid: &Grid,
    from_self: &Field,
    here: Vec2,
    crowd: &[Body],
    enough: f64,
    wall_gap: f64,
) -> (Vec2, f64) {
    let mut best = (here, score(here, 0.0, crowd, enough));
    for k in 0..grid.len() {
        if !on_lattice(grid, k) || grid.cell_clearance(k) < wall_gap {
            continue;
        }
        let travel = from_self.cost(k);
        if !travel.is_finite() {
            continue;
        }
        let spot = grid.center(k);
        let s = score(spot, travel, crowd, enough);
        if s > best.1 {
            best = (spot, s);
        }
    }
    best
}

fn on_lattice(grid: &Grid, k: usize) -> bool {
    let c = grid.center(k);
    let (i, j) = ((c.x / crate::route::CELL) as usize, (c.y / crate::route::CELL) as usize);
    i % STRIDE == 1 && j % STRIDE == 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::MapInfo;

    fn check_pick(here: Vec2, crowd: &[Body], expect_room: f64) -> Vec2 {
        let g = Grid::new(&MapInfo::three_rooms(), 13.0, 25.0);
        let f = g.field_to(here);
        let (spot, _) = pick_spot(&g, &f, here, crowd, 210.0, 22.0);
        assert!(room_at(spot, crowd) >= expect_room, "spot {spot:?} has only {} room", room_at(spot, crowd));
        spot
    }

    #[test]
    fn alone_stays_put() {
        let here = Vec2::new(100.0, 100.0);
        assert_eq!(check_pick(here, &[], 0.0), here);
    }

    #[test]
    fn crowded_moves_away() {
        let here = Vec2::new(150.0, 150.0);
        let crowd = [
            Body { pos: Vec2::new(170.0, 150.0), vel: Vec2::ZERO },
            Body { pos: Vec2::new(130.0, 170.0), vel: Vec2::ZERO },
        ];
        check_pick(here, &crowd, 150.0);
    }
}
