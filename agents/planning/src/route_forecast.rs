//! A goal-aware forecast that sees the walls: whoever is seen heading for a gem walks on at
//! their current speed and steers, as a unicycle, along the shortest route to it round the
//! walls; everyone else keeps their last action, as under constant velocity.
//!
//! Constant velocity forecasts someone walking at the wall beside a door straight through it,
//! and someone who has just come through a door on into the wall ahead; the GRU sees no walls
//! either. People heading for a gem go where the route goes, and the route turns into the door.
//! The steering is pure pursuit of a point [`LOOKAHEAD`] px along the route, with the turn rate
//! changed by at most [`TURN_ACCEL`] a tick from the last observed one, so the forecast starts as
//! constant velocity and bends onto the route over a second. The three constants were chosen on
//! the validation rooms' recordings by forecast error alone (docs/DESIGN.md, "Predictors").

use crate::geometry::{Obstacles, P2, Rect};
use crate::mpc::unicycle_tick;
use crate::predict::{ConstantVelocity, GoalKind, History, Prediction, Predictor, Seen, wrap_degrees};
use crate::visibility::{GoalField, VisibilityGraph};

/// Walls are grown by a walker's radius and this much, the margin the social walkers and `orca`
/// keep from walls when they route.
pub const ROUTE_MARGIN: f64 = 3.0;
/// The pursued point lies this far along the route ahead of the walker (px).
pub const LOOKAHEAD: f64 = 40.0;
/// The turn rate wanted is this many degrees a tick per degree of heading error.
pub const TURN_GAIN: f64 = 0.05;
/// The turn rate changes by at most this much a tick (degrees per tick²).
pub const TURN_ACCEL: f64 = 0.05;
/// The simulator's bound on both parts of an action.
const LIMIT: f64 = 2.0;

/// One body radius's routing: its grown walls' graph and each gem's field.
#[derive(Debug, Clone)]
struct Routing {
    radius: f64,
    graph: VisibilityGraph,
    fields: Vec<(GoalKind, Option<GoalField>)>,
}

/// The goal-aware forecast along routes (`predictor = "route"`).
#[derive(Debug, Clone)]
pub struct RouteForecast {
    width: f64,
    height: f64,
    walls: Vec<Rect>,
    gems: Vec<(GoalKind, P2)>,
    /// Prepared per distinct radius on first sight: crowds have one or two.
    routings: Vec<Routing>,
    /// Also forecast constant velocity for every ghost the route bends away from it.
    hedge: bool,
}

impl RouteForecast {
    /// A forecast on a `width` x `height` map of `walls`, where the goal kinds in `gems` lead to
    /// the points given (a gem goal whose gem is not on the map is forecast as constant velocity).
    pub fn new(width: f64, height: f64, walls: Vec<Rect>, gems: Vec<(GoalKind, P2)>) -> Self {
        Self { width, height, walls, gems, routings: Vec::new(), hedge: false }
    }

    /// Forecasts a ghost whose route bends away from constant velocity both ways: the planner
    /// then keeps clear of either future. Only ghosts: they never saw the robot and will not make
    /// room for it, where a live walker who is forecast wrong still reacts.
    pub fn hedged(mut self, hedge: bool) -> Self {
        self.hedge = hedge;
        self
    }

    /// The route from `from` to the gem of `goal` for a disc of `radius`, when there is one.
    fn route(&mut self, radius: f64, goal: GoalKind, from: P2) -> Option<Vec<P2>> {
        if !self.gems.iter().any(|(g, _)| *g == goal) {
            return None;
        }
        let k = match self.routings.iter().position(|r| r.radius == radius) {
            Some(k) => k,
            None => {
                let map = Obstacles::new(self.width, self.height, self.walls.clone(), radius + ROUTE_MARGIN);
                let graph = VisibilityGraph::new(&map);
                let fields = self.gems.iter().map(|&(g, at)| (g, graph.field_to(at))).collect();
                self.routings.push(Routing { radius, graph, fields });
                self.routings.len() - 1
            }
        };
        let routing = &self.routings[k];
        let field = routing.fields.iter().find(|(g, _)| *g == goal)?.1.as_ref()?;
        routing.graph.route_to(field, from)
    }

    /// The forecast of one track: pursuit along `route` when given, else the last action held.
    fn forecast(track: &[Seen], route: Option<Vec<P2>>, horizon: usize) -> (Vec<(f64, f64)>, Vec<P2>) {
        let last = track[track.len() - 1];
        let (v, mut w) = ConstantVelocity::last_action(track);
        let Some(route) = route.filter(|_| v > 0.0) else {
            let actions = vec![(v, w); horizon];
            let positions = crate::predict::rollout(last.state, &actions);
            return (actions, positions);
        };
        let mut line = Polyline::new(P2::new(last.state.x, last.state.y), route);
        let mut s = last.state;
        let mut actions = Vec::with_capacity(horizon);
        let mut positions = Vec::with_capacity(horizon);
        for _ in 0..horizon {
            let here = P2::new(s.x, s.y);
            let along = line.project(here);
            let v_now = if along >= line.length() { 0.0 } else { v };
            let aim = line.at(along + LOOKAHEAD);
            let want = if aim.distance(here) > 1e-9 {
                let heading = (aim.y - s.y).atan2(aim.x - s.x).to_degrees();
                (TURN_GAIN * wrap_degrees(heading - s.theta)).clamp(-LIMIT, LIMIT)
            } else {
                0.0
            };
            w = (w + (want - w).clamp(-TURN_ACCEL, TURN_ACCEL)).clamp(-LIMIT, LIMIT);
            s = unicycle_tick(s, v_now, w);
            actions.push((v_now, w));
            positions.push(P2::new(s.x, s.y));
        }
        (actions, positions)
    }
}

impl Predictor for RouteForecast {
    fn name(&self) -> &'static str {
        "route"
    }

    fn predict(&mut self, history: &History, horizon: usize) -> Vec<Prediction> {
        let mut out = Vec::new();
        for (id, track) in history.current() {
            let last = track[track.len() - 1];
            let from = P2::new(last.state.x, last.state.y);
            // Someone standing or backing away is not walking a route: no route to look up.
            let forwards = ConstantVelocity::last_action(track).0 > 0.0;
            let route =
                last.goal.filter(|g| forwards && g.gem().is_some()).and_then(|g| self.route(last.radius, g, from));
            let routed = route.is_some();
            let (actions, positions) = Self::forecast(track, route, horizon);
            out.push(Prediction { id, radius: last.radius, actions, positions });
            if self.hedge && routed && last.ghost {
                let (actions, positions) = Self::forecast(track, None, horizon);
                let apart = positions.iter().zip(&out[out.len() - 1].positions).any(|(a, b)| a.distance(*b) > 1.0);
                if apart {
                    out.push(Prediction { id, radius: last.radius, actions, positions });
                }
            }
        }
        out
    }
}

/// A route as a polyline from the walker's first forecast position, with arc lengths, and the
/// segment the walker was last projected onto (the projection only moves forward, so a route
/// that doubles back near itself is not cut short).
#[derive(Debug, Clone)]
struct Polyline {
    points: Vec<P2>,
    lengths: Vec<f64>,
    segment: usize,
}

impl Polyline {
    fn new(start: P2, route: Vec<P2>) -> Self {
        let mut points = Vec::with_capacity(route.len() + 1);
        points.push(start);
        points.extend(route);
        let mut lengths = vec![0.0];
        for w in points.windows(2) {
            lengths.push(lengths[lengths.len() - 1] + w[0].distance(w[1]));
        }
        Self { points, lengths, segment: 0 }
    }

    fn length(&self) -> f64 {
        self.lengths[self.lengths.len() - 1]
    }

    /// The arc length of the nearest point to `p` on the route from the last segment on.
    fn project(&mut self, p: P2) -> f64 {
        let mut best = (f64::INFINITY, self.lengths[self.segment], self.segment);
        for i in self.segment..self.points.len() - 1 {
            let (a, b) = (self.points[i], self.points[i + 1]);
            let d = b - a;
            let l2 = d.x * d.x + d.y * d.y;
            let t = if l2 > 0.0 { (((p.x - a.x) * d.x + (p.y - a.y) * d.y) / l2).clamp(0.0, 1.0) } else { 0.0 };
            let c = P2::new(a.x + d.x * t, a.y + d.y * t);
            let dist = c.distance(p);
            if dist < best.0 {
                best = (dist, self.lengths[i] + t * l2.sqrt(), i);
            }
        }
        self.segment = best.2;
        best.1
    }

    /// The point at arc length `s`, the route's end beyond it.
    fn at(&self, s: f64) -> P2 {
        for i in 0..self.points.len() - 1 {
            if self.lengths[i + 1] >= s {
                let l = self.lengths[i + 1] - self.lengths[i];
                let t = if l > 0.0 { ((s - self.lengths[i]) / l).clamp(0.0, 1.0) } else { 0.0 };
                let (a, b) = (self.points[i], self.points[i + 1]);
                return P2::new(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t);
            }
        }
        self.points[self.points.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::three_rooms;
    use crate::mpc::State;
    use crate::predict::GoalKind;
    use proptest::prelude::*;

    fn forecast() -> RouteForecast {
        let (w, h, walls) = three_rooms();
        let gems = vec![
            (GoalKind::GreenGem, P2::new(150.0, 500.0)),
            (GoalKind::BlueGem, P2::new(70.0, 220.0)),
            (GoalKind::RedGem, P2::new(520.0, 80.0)),
        ];
        RouteForecast::new(w, h, walls, gems)
    }

    fn history(x: f64, y: f64, theta: f64, action: (f64, f64), goal: Option<GoalKind>) -> History {
        let mut h = History::new(8);
        let seen =
            Seen { tick: 5, state: State { x, y, theta }, last_action: Some(action), radius: 10.0, goal, ghost: true };
        h.observe(5, [(3, seen)]);
        h
    }

    #[test]
    fn a_walker_for_the_green_gem_beside_the_west_passage_is_forecast_into_it() {
        // Walking east under the wall, 40 px short of the passage's western face (x = 240).
        let h = history(200.0, 270.0, 0.0, (1.5, 0.0), Some(GoalKind::GreenGem));
        let route = &forecast().predict(&h, 60)[0];
        let cv = &ConstantVelocity.predict(&h, 60)[0];
        let (r, c) = (route.positions[59], cv.positions[59]);
        // Constant velocity walks on east under the wall; the route turns north into the passage.
        assert!(c.y < 271.0 && c.x > 285.0, "{c:?}");
        assert!(r.y > 285.0 && (240.0..290.0).contains(&r.x), "{r:?}");
        assert!(route.actions.iter().all(|&(v, w)| v == 1.5 && w.abs() <= LIMIT));
    }

    #[test]
    fn walkers_without_a_gem_goal_are_forecast_as_constant_velocity() {
        for goal in [None, Some(GoalKind::Isolate), Some(GoalKind::Socialize), Some(GoalKind::Point)] {
            let h = history(200.0, 270.0, 30.0, (1.2, 0.7), goal);
            assert_eq!(forecast().predict(&h, 40), ConstantVelocity.predict(&h, 40), "{goal:?}");
        }
    }

    #[test]
    fn a_walker_already_on_a_straight_route_walks_it_as_constant_velocity_would() {
        // From (150, 400) straight up to the green gem at (150, 500), 100 px at 1 px a tick.
        let h = history(150.0, 400.0, 90.0, (1.0, 0.0), Some(GoalKind::GreenGem));
        let route = &forecast().predict(&h, 120)[0];
        for (k, p) in route.positions.iter().enumerate().take(99) {
            assert!((p.x - 150.0).abs() < 1e-9 && (p.y - (401.0 + k as f64)).abs() < 1e-9, "{k}: {p:?}");
        }
        // At the gem the forecast stands.
        assert!(route.positions[119].distance(P2::new(150.0, 500.0)) <= 1.0, "{:?}", route.positions[119]);
    }

    #[test]
    fn hedged_a_ghost_whose_route_bends_is_forecast_both_ways_and_one_on_a_straight_route_or_live_once() {
        let bends = history(200.0, 270.0, 0.0, (1.5, 0.0), Some(GoalKind::GreenGem));
        let both = forecast().hedged(true).predict(&bends, 60);
        assert_eq!(both.len(), 2);
        assert_eq!(both[0], forecast().predict(&bends, 60)[0]);
        assert_eq!(both[1], ConstantVelocity.predict(&bends, 60)[0]);
        let straight = history(150.0, 400.0, 90.0, (1.0, 0.0), Some(GoalKind::GreenGem));
        assert_eq!(forecast().hedged(true).predict(&straight, 60), forecast().predict(&straight, 60));
        // A live walker reacts to the robot: one forecast, the route's.
        let mut live = History::new(8);
        let mut seen = bends.current().next().map(|(_, t)| t[0]).expect("a track");
        seen.ghost = false;
        live.observe(5, [(3, seen)]);
        assert_eq!(forecast().hedged(true).predict(&live, 60), forecast().predict(&live, 60));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn forecasts_are_finite_within_the_action_bounds_and_keep_the_speed(
            x in 0.0..600.0f64, y in 0.0..600.0f64, theta in -180.0..180.0f64,
            v in -2.0..2.0f64, w in -2.0..2.0f64, goal in 0..5usize,
        ) {
            let goal = GoalKind::SOCIAL[goal];
            let h = history(x, y, theta, (v, w), Some(goal));
            let p = &forecast().predict(&h, 90)[0];
            prop_assert_eq!(p.positions.len(), 90);
            prop_assert!(p.positions.iter().all(|q| q.is_finite()));
            prop_assert!(p.actions.iter().all(|&(a, b)| (a == v || a == 0.0) && b.abs() <= LIMIT));
            // The forecast turns no faster than the turn-rate change allows.
            for (k, pair) in p.actions.windows(2).enumerate() {
                prop_assert!((pair[1].1 - pair[0].1).abs() <= TURN_ACCEL + 1e-12 || goal.gem().is_none(), "{}", k);
            }
        }
    }
}
