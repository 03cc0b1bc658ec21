//! The MPC's last steps before an action is applied: the safety filter (a first action leading
//! into contact is replaced by the safest held primitive), the wall guard, the closing guard
//! (within its gap of contact the action may not move the disc towards anyone) and the fallback
//! when the QP fails.

use super::{ACTION_LIMIT, Mpc, MpcProblem, unicycle_tick};
use crate::geometry::P2;
use crate::predict::wrap_degrees;

/// Gap beyond the radius, pixels, inside which no action may move the disc closer to a wall.
const WALL_GUARD: f64 = 1.0;

/// Ticks of a plan the safety filter checks: half a second.
const FILTER_TICKS: usize = 30;

/// Predicted gap beyond contact, pixels, under which the safety filter steps in.
const FILTER_GAP: f64 = 3.0;

/// With [`MpcConfig::filter_margins`](super::MpcConfig::filter_margins), how far (px) a plan may
/// run inside the separation's gap before the filter steps in: the SCP meets its linearised,
/// slack-penalised half-planes only to a fraction of a pixel.
const FILTER_TOLERANCE: f64 = 0.5;

/// Displacement per tick (px) below which the closing guard counts the disc as standing: well
/// under the core's own threshold for standing at a contact onset (0.05 px).
const CLOSING_STANDING: f64 = 0.01;

/// Share of its displacement by which a move must point away from a neighbour the closing guard
/// watches: a margin for the line moving with the neighbour during the tick.
const CLOSING_AWAY: f64 = 0.1;

/// Predicted speed (px/tick) from which the closing guard keeps its full gap.
const CLOSING_WALKING: f64 = 1.0;

/// Ticks over which the escaping closing guard compares held speeds: a fifth of a second.
const ESCAPE_TICKS: usize = 12;

impl Mpc {
    /// The smallest predicted gap beyond contact over the first [`FILTER_TICKS`] ticks of a plan,
    /// and whether the plan stays clear of the walls (never closer than the radius plus
    /// [`WALL_GUARD`], unless it starts closer and does not close in).
    pub(super) fn clearance(&self, p: &MpcProblem<'_>, plan: &[(f64, f64)]) -> (f64, bool) {
        let k = self.cfg.step.max(1);
        let mut s = p.state;
        let mut gap = f64::INFINITY;
        let mut wall_ok = true;
        let mut wall_now = p.map.nearest_wall(P2::new(s.x, s.y)).0;
        let others = &p.others[..p.others.len().min(self.cfg.max_agents)];
        // What the filter allows beyond its own gap: the separation's smaller gap, if any.
        let slack: Vec<f64> = others
            .iter()
            .map(|o| {
                let own = self.gap(0, self.forecast_speed(o)) - FILTER_TOLERANCE;
                if self.cfg.filter_margins { (FILTER_GAP - own).max(0.0) } else { 0.0 }
            })
            .collect();
        for j in 0..FILTER_TICKS {
            let (v, w) = plan[(j / k).min(plan.len() - 1)];
            s = unicycle_tick(s, v, w);
            let q = P2::new(s.x, s.y);
            let wall = p.map.nearest_wall(q).0;
            if wall < p.radius + WALL_GUARD && wall < wall_now - 1e-9 {
                wall_ok = false;
            }
            wall_now = wall;
            for (o, allow) in others.iter().zip(&slack) {
                if let Some(a) = Self::predicted(o, j) {
                    gap = gap.min(q.distance(a) - p.radius - o.radius + allow);
                }
            }
        }
        (gap, wall_ok)
    }

    /// The safety filter: when the plan's first half-second runs within [`FILTER_GAP`] of a
    /// predicted neighbour, the held primitive (a speed from full reverse to full ahead, turning
    /// either way or not) with the largest predicted gap, if it beats the plan's.
    pub(super) fn filter(&self, p: &MpcProblem<'_>, plan: &[(f64, f64)]) -> Option<(f64, f64)> {
        let (gap, wall_ok) = self.clearance(p, plan);
        if gap >= FILTER_GAP && wall_ok {
            return None;
        }
        let first = plan[0];
        let mut best: Option<((f64, f64), f64, f64)> = None;
        for v in [0.0, -1.0, 1.0, -2.0, 2.0] {
            for w in [0.0, -ACTION_LIMIT, ACTION_LIMIT] {
                let (g, ok) = self.clearance(p, &[(v, w)]);
                if !ok {
                    continue;
                }
                // With the escaping guard, a primitive that closes in now is no way out.
                let watched = self.cfg.closing_gap > 0.0 && self.cfg.closing_escape;
                if watched && !self.closing_ok(p, v, w) {
                    continue;
                }
                // Clearance beyond the threshold buys nothing more; then stay close to the plan.
                let score = g.min(FILTER_GAP);
                let near = (v - first.0).abs() + (w - first.1).abs();
                if best.is_none_or(|(_, bs, bn)| score > bs + 1e-9 || (score > bs - 1e-9 && near < bn)) {
                    best = Some(((v, w), score, near));
                }
            }
        }
        let ((v, w), score, _) = best?;
        (score > gap.min(FILTER_GAP) + 1e-9 || !wall_ok).then_some((v, w))
    }

    /// The last line of defence: an action whose first tick would bring the disc within
    /// [`WALL_GUARD`] of a wall, and closer than it is now, keeps its turn but does not move.
    /// The merit trades wall margin against the rest of the horizon, so without this a plan that
    /// skims the wall now and veers off later can still win; standing still never closes a gap.
    pub(super) fn wall_guard(&self, p: &MpcProblem<'_>, (v, w): (f64, f64)) -> (f64, f64) {
        let now = p.map.nearest_wall(P2::new(p.state.x, p.state.y)).0;
        let s = unicycle_tick(p.state, v, w);
        let next = p.map.nearest_wall(P2::new(s.x, s.y)).0;
        if next < p.radius + WALL_GUARD && next < now { (0.0, w) } else { (v, w) }
    }

    /// Whether moving by `v` this tick keeps clear of closing in on anyone within
    /// [`MpcConfig::closing_gap`] of contact: the tick's displacement must point away from each
    /// such neighbour (where they are predicted next tick, and where they are now), along the line
    /// from where the tick ends. At a contact onset the core blames whoever's own displacement
    /// closed in more along that line (`contact_blame`), so a disc that moves away from everyone
    /// it could touch, or stands, is never the one at fault.
    pub(super) fn closing_ok(&self, p: &MpcProblem<'_>, v: f64, w: f64) -> bool {
        let me0 = P2::new(p.state.x, p.state.y);
        let s = unicycle_tick(p.state, v, w);
        let me1 = P2::new(s.x, s.y);
        let m = me1 - me0;
        if m.length() < CLOSING_STANDING {
            return true;
        }
        for o in p.others.iter().take(self.cfg.max_agents) {
            let Some(&next) = o.positions.first() else { continue };
            // Where they are now: the forecast's first step taken back.
            let now = o.positions.get(1).map_or(next, |&after| next - (after - next));
            let speed = (next - now).length();
            let gap = self.cfg.closing_standing_gap.min(self.cfg.closing_gap);
            let gap = gap + (self.cfg.closing_gap - gap) * (speed / CLOSING_WALKING).min(1.0);
            let reach = p.radius + o.radius + gap;
            for a in [next, now] {
                let line = a - me1;
                let d = line.length();
                if d < reach && (d < 1e-9 || m.dot(line) / d > -CLOSING_AWAY * m.length()) {
                    return false;
                }
            }
        }
        true
    }

    /// The guard against closing in: an action that would move the disc towards a neighbour
    /// within [`MpcConfig::closing_gap`] of contact is slowed to half, and if that still closes
    /// in, to a stop (its turn is kept). Off when the gap is 0.
    pub(super) fn closing_guard(&self, p: &MpcProblem<'_>, (v, w): (f64, f64)) -> (f64, f64) {
        if self.cfg.closing_gap <= 0.0 || self.closing_ok(p, v, w) {
            return (v, w);
        }
        if self.closing_ok(p, 0.5 * v, w) {
            return (0.5 * v, w);
        }
        if !self.cfg.closing_escape {
            return (0.0, w);
        }
        // Standing is never at fault, but someone walking in still touches: of the held speeds
        // that move away from everyone watched (and not onto a wall), the one that keeps the
        // largest predicted gap over the next ticks, if it beats standing's.
        let gap = |v: f64| self.short_clearance(p, v, w);
        let mut best = (0.0, gap(0.0));
        for cand in [-2.0, -1.0, 1.0, 2.0] {
            if self.closing_ok(p, cand, w) && self.wall_guard(p, (cand, w)).0 == cand {
                let g = gap(cand);
                if g > best.1 + 1e-9 {
                    best = (cand, g);
                }
            }
        }
        (best.0, w)
    }

    /// The smallest predicted gap beyond contact over the next [`ESCAPE_TICKS`] ticks, holding
    /// `(v, w)`.
    pub(super) fn short_clearance(&self, p: &MpcProblem<'_>, v: f64, w: f64) -> f64 {
        let mut s = p.state;
        let mut gap = f64::INFINITY;
        for j in 0..ESCAPE_TICKS {
            s = unicycle_tick(s, v, w);
            let q = P2::new(s.x, s.y);
            for o in p.others.iter().take(self.cfg.max_agents) {
                if let Some(a) = Self::predicted(o, j) {
                    gap = gap.min(q.distance(a) - p.radius - o.radius);
                }
            }
        }
        gap
    }

    /// Brake and turn away from the nearest wall or agent.
    pub fn fallback(&self, p: &MpcProblem<'_>) -> (f64, f64) {
        let me = P2::new(p.state.x, p.state.y);
        let (mut d, mut away_from) = p.map.nearest_wall(me);
        for o in p.others {
            if let Some(&a) = o.positions.first() {
                let gap = me.distance(a) - o.radius;
                if gap < d {
                    d = gap;
                    away_from = a;
                }
            }
        }
        let away = me - away_from;
        if away.length() < 1e-9 {
            return (0.0, ACTION_LIMIT);
        }
        let turn = wrap_degrees(away.y.atan2(away.x).to_degrees() - p.state.theta);
        // Backing off is safe only when the threat is ahead; otherwise just stop.
        let v = if turn.abs() > 90.0 && d < p.radius + self.cfg.wall_margin + 2.0 { -0.5 } else { 0.0 };
        (v, turn.clamp(-ACTION_LIMIT, ACTION_LIMIT))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacles;
    use crate::mpc::{MpcConfig, State};
    use crate::predict::Prediction;

    /// Neighbours who stand where they are for the whole horizon.
    fn standing(at: &[P2], ticks: usize) -> Vec<Prediction> {
        at.iter()
            .enumerate()
            .map(|(i, &a)| Prediction {
                id: i as u32,
                radius: 10.0,
                actions: vec![(0.0, 0.0); ticks],
                positions: vec![a; ticks],
            })
            .collect()
    }

    fn guarded(gap: f64, escape: bool, at: &[P2], action: (f64, f64)) -> (f64, f64) {
        let cfg =
            MpcConfig { closing_gap: gap, closing_standing_gap: 2.0, closing_escape: escape, ..MpcConfig::social() };
        let mpc = Mpc::new(cfg);
        let map = Obstacles::new(1000.0, 1000.0, Vec::new(), 15.0);
        let others = standing(at, mpc.cfg.horizon_ticks());
        let reference = [P2::new(600.0, 500.0)];
        let p = MpcProblem {
            state: State { x: 500.0, y: 500.0, theta: 0.0 },
            last_action: (0.0, 0.0),
            radius: 10.0,
            reference: &reference,
            map: &map,
            others: &others,
        };
        mpc.closing_guard(&p, action)
    }

    #[test]
    fn the_closing_guard_stops_a_disc_driving_at_someone_within_its_gap() {
        let ahead = [P2::new(521.5, 500.0)];
        assert_eq!(guarded(2.0, false, &ahead, (2.0, 1.0)), (0.0, 1.0));
        // Off, or with the neighbour beyond the gap, the action stands.
        assert_eq!(guarded(0.0, false, &ahead, (2.0, 1.0)), (2.0, 1.0));
        assert_eq!(guarded(2.0, false, &[P2::new(530.0, 500.0)], (2.0, 1.0)), (2.0, 1.0));
        // Moving away from someone close behind is no closing in.
        assert_eq!(guarded(2.0, false, &[P2::new(478.5, 500.0)], (2.0, 1.0)), (2.0, 1.0));
    }

    #[test]
    fn someone_standing_may_be_passed_closer_than_someone_walking() {
        let ahead = [P2::new(521.5, 500.0)];
        // Half a pixel per tick towards them ends 21 px from their centre: inside the 2 px gap,
        // outside a standing gap of 0.5 px.
        assert_eq!(guarded(2.0, false, &ahead, (0.5, 0.0)), (0.0, 0.0));
        let mpc = Mpc::new(MpcConfig {
            closing_gap: 2.0,
            closing_standing_gap: 0.5,
            closing_escape: false,
            ..MpcConfig::social()
        });
        let map = Obstacles::new(1000.0, 1000.0, Vec::new(), 15.0);
        let reference = [P2::new(600.0, 500.0)];
        let still = standing(&ahead, mpc.cfg.horizon_ticks());
        // The same neighbour walking at 1 px/tick across the robot's heading keeps the full gap.
        let walking: Vec<Prediction> = still
            .iter()
            .map(|o| Prediction {
                positions: (1..=60).map(|j| P2::new(521.5, 500.0 + j as f64)).collect(),
                ..o.clone()
            })
            .collect();
        for (others, want) in [(&still, (0.5, 0.0)), (&walking, (0.0, 0.0))] {
            let p = MpcProblem {
                state: State { x: 500.0, y: 500.0, theta: 0.0 },
                last_action: (0.0, 0.0),
                radius: 10.0,
                reference: &reference,
                map: &map,
                others,
            };
            assert_eq!(mpc.closing_guard(&p, (0.5, 0.0)), want);
        }
    }

    #[test]
    fn the_escaping_guard_backs_away_unless_someone_is_behind_too() {
        let (v, _) = guarded(2.0, true, &[P2::new(521.5, 500.0)], (2.0, 0.0));
        assert!(v < 0.0, "backs away, not {v}");
        let both = [P2::new(521.5, 500.0), P2::new(478.5, 500.0)];
        assert_eq!(guarded(2.0, true, &both, (2.0, 0.0)), (0.0, 0.0));
    }
}
