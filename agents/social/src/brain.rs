//! The social pedestrian's decision loop: goal modes feed routing, avoidance and steering.

use crate::avoid::{self, AvoidParams, Neighbour};
use crate::geom::Vec2;
use crate::isolate::{self, Body};
use crate::persona::Persona;
use crate::rng::Rng;
use crate::route::{CELL, Field, Grid};
use crate::scene::{Command, GemColor, Goal, GoalKind, LastMotion, Other, Rules, Setup, View};
use crate::socialize::{self, Candidate};
use crate::steer;
use crate::stuck::{Recovery, Stuck};

/// Walls are inflated by the radius plus this much when planning, so routes keep a gap.
const PLAN_MARGIN: f64 = 3.0;
/// Ticks between reviews of an isolate spot or a socialize partner.
const REVIEW_EVERY: u64 = 30;
/// Score a new `isolate` spot must beat the current one by before the walker moves on.
const KEEP_BONUS: f64 = 20.0;
/// A moving target must drift this far (px) before its field is rebuilt.
const MOVING_TARGET_SLACK: f64 = 2.5 * CELL;
/// A moving target's field is rebuilt at most this often (ticks).
const MOVING_TARGET_PERIOD: u64 = 15;
/// Within this distance (px) and sight of the partner, socialize walks straight to them.
const CHAT_APPROACH: f64 = 140.0;
/// Impatience stops growing here: enough to leave any crowd, never enough to ram someone.
const MAX_IMPATIENCE: f64 = 3.0;
/// Others' estimated speeds are capped here (px/tick); anything faster is a teleport.
const MAX_OTHER_SPEED: f64 = 4.0;

/// How the walker wants to move this tick, before avoidance.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Plan {
    /// Stand still, turning to `face` if given.
    Hold { face: Option<f64> },
    /// Walk the route to `target`, slowing within `slow_from` px; `moving` targets are replanned lazily.
    Route { target: Vec2, slow_from: f64, moving: bool },
    /// Walk straight toward `point`, adding `carry` to keep pace with a moving partner.
    Direct { point: Vec2, carry: Vec2 },
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct IsolateState {
    spot: Option<Vec2>,
    review_at: u64,
    holding: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct SocialState {
    partner: Option<u32>,
    review_at: u64,
    holding: bool,
}

/// One social pedestrian: feed it a [`View`] per tick, get a [`Command`] back.
///
/// Everything it does is a function of its [`Setup`] (including the seed) and the views it
/// was given, so the same inputs give the same commands on every platform.
#[derive(Debug, Clone)]
pub struct Brain {
    radius: f64,
    rules: Rules,
    grid: Grid,
    persona: Persona,
    rng: Rng,
    goal: Goal,
    field: Option<Field>,
    field_tick: u64,
    path: Vec<Vec2>,
    last: Command,
    chosen: Vec2,
    wobble: f64,
    stuck: Stuck,
    seen: Vec<(u32, Vec2)>,
    vels: Vec<Vec2>,
    neighbours: Vec<Neighbour>,
    bodies: Vec<Body>,
    candidates: Vec<Candidate>,
    isolate: IsolateState,
    social: SocialState,
    /// Grows while the walker wants to move but avoidance keeps it waiting.
    impatience: f64,
    /// Passing sides committed to, by neighbour id (sorted).
    sides: Vec<(u32, f64)>,
    neighbour_ids: Vec<u32>,
}

impl Brain {
    /// Builds a walker; the route to a fixed target is planned here, not on the first tick.
    pub fn new(setup: &Setup) -> Self {
        let mut rng = Rng::new(setup.seed ^ 0x05EE_D50C_1A1A_6E17);
        let persona = Persona::draw(&mut rng);
        let radius = if setup.radius.is_finite() && setup.radius > 0.0 { setup.radius } else { 10.0 };
        let grid = Grid::new(&setup.map, radius + PLAN_MARGIN, radius + persona.comfort.max(15.0));
        let mut brain = Self {
            radius,
            rules: setup.rules,
            grid,
            persona,
            rng,
            goal: setup.goal,
            field: None,
            field_tick: 0,
            path: Vec::new(),
            last: Command::default(),
            chosen: Vec2::ZERO,
            wobble: 0.0,
            stuck: Stuck::default(),
            seen: Vec::new(),
            vels: Vec::new(),
            neighbours: Vec::new(),
            bodies: Vec::new(),
            candidates: Vec::new(),
            isolate: IsolateState::default(),
            social: SocialState::default(),
            impatience: 0.0,
            sides: Vec::new(),
            neighbour_ids: Vec::new(),
        };
        if let Some(t) = brain.fixed_target() {
            brain.field = Some(brain.grid.field_to(t));
        }
        brain
    }

    /// This walker's drawn temperament.
    pub fn persona(&self) -> &Persona {
        &self.persona
    }

    /// The route ahead as last planned, starting at the walker (for a debug overlay).
    pub fn path(&self) -> &[Vec2] {
        &self.path
    }

    /// The velocity (px/tick) avoidance chose last tick, before the unicycle's lag.
    pub fn desired_velocity(&self) -> Vec2 {
        self.chosen
    }

    /// How many times the stuck detector has fired.
    pub fn recoveries(&self) -> u32 {
        self.stuck.episodes()
    }

    /// The target of a reach goal: its own point, or the gem of its colour.
    fn fixed_target(&self) -> Option<Vec2> {
        let gem = |c| self.grid.map().gem(c);
        match self.goal.kind {
            GoalKind::Point => self.goal.target,
            GoalKind::BlueGem => self.goal.target.or_else(|| gem(GemColor::Blue)),
            GoalKind::GreenGem => self.goal.target.or_else(|| gem(GemColor::Green)),
            GoalKind::RedGem => self.goal.target.or_else(|| gem(GemColor::Red)),
            GoalKind::Isolate | GoalKind::Socialize => None,
        }
        .filter(|t| t.is_finite())
    }

    /// Decides this tick's command.
    pub fn act(&mut self, view: &View) -> Command {
        let pose = view.pose;
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            self.last = Command::default();
            return self.last;
        }
        let pos = pose.position();
        if view.goal != self.goal {
            self.goal = view.goal;
            self.field = self.fixed_target().map(|t| self.grid.field_to(t));
            self.isolate = IsolateState::default();
            self.social = SocialState::default();
            self.stuck.reset_window();
        }
        self.observe(view);
        let plan = match self.goal.kind {
            GoalKind::Isolate => self.plan_isolate(view.tick, pos, view.others),
            GoalKind::Socialize => self.plan_socialize(view.tick, pos, view.others),
            _ => match self.fixed_target() {
                Some(target) if pos.distance(target) > 0.5 * self.rules.reach_distance => {
                    Plan::Route { target, slow_from: 45.0, moving: false }
                }
                _ => Plan::Hold { face: None },
            },
        };
        let (mut preferred, face) = self.preferred(plan, view.tick, pos);
        let moving = preferred.length() > 0.2;
        if moving {
            // A slow random walk of the heading: people never walk on rails.
            self.wobble = 0.97 * self.wobble + self.persona.wobble * 0.25 * self.rng.signed();
            preferred = rotate(preferred, self.wobble);
        }
        let heading = Vec2::from_heading(pose.theta);
        let side = heading.perp();
        let behind = pos - heading * (self.radius + 6.0);
        let room_behind = self.grid.clearance(behind) > self.radius + 1.0
            && view.others.iter().all(|o| o.pose.position().distance(behind) > self.radius + o.radius + 3.0);
        let recovery = self.stuck.update(
            pos,
            moving,
            room_behind,
            self.grid.clearance(pos + side * 25.0),
            self.grid.clearance(pos - side * 25.0),
            &mut self.rng,
        );
        match recovery {
            Recovery::Back { turn } => {
                let cmd = steer::finite(Command { v_p: (self.last.v_p - 0.15).max(-0.8), v_r: turn });
                self.last = cmd;
                self.chosen = heading * cmd.v_p;
                return cmd;
            }
            Recovery::Side { angle } => preferred = rotate(preferred, angle),
            Recovery::None => {}
        }
        self.fill_neighbours(pos, view.others);
        let params = AvoidParams {
            radius: self.radius,
            speed: self.persona.speed,
            horizon: self.persona.horizon,
            right_bias: self.persona.right_bias,
            wall_look: 35.0_f64.min(self.path_ahead(pos)),
            impatience: self.impatience,
        };
        let v = avoid::choose_velocity(pos, pose.theta, self.chosen, preferred, &self.neighbours, &self.grid, &params);
        self.chosen = v;
        self.commit_sides(pos, v);
        if moving && v.length() < 0.3 * preferred.length() {
            self.impatience = (self.impatience + self.persona.impatience).min(MAX_IMPATIENCE);
        } else {
            self.impatience = (self.impatience - 0.05).max(0.0);
        }
        let cmd = steer::track(self.last, pose.theta, v, face, &self.persona);
        self.last = cmd;
        cmd
    }

    /// Estimates everyone's velocity from their last action, or from how far they moved.
    fn observe(&mut self, view: &View) {
        self.vels.clear();
        for o in view.others {
            let v = match o.last {
                Some(LastMotion::Unicycle { v_p, .. }) => Vec2::from_heading(o.pose.theta) * v_p,
                Some(LastMotion::Grid(d)) => d,
                None => self
                    .seen
                    .binary_search_by_key(&o.id, |s| s.0)
                    .map_or(Vec2::ZERO, |i| o.pose.position() - self.seen[i].1),
            };
            let v = if v.is_finite() { v.clamp_length(MAX_OTHER_SPEED) } else { Vec2::ZERO };
            self.vels.push(v);
        }
        self.seen.clear();
        self.seen.extend(view.others.iter().map(|o| (o.id, o.pose.position())));
        self.seen.sort_by_key(|s| s.0);
    }

    fn fill_neighbours(&mut self, pos: Vec2, others: &[Other]) {
        self.neighbours.clear();
        self.neighbour_ids.clear();
        for (o, &vel) in others.iter().zip(&self.vels) {
            let at = o.pose.position();
            if !at.is_finite() || at.distance(pos) > avoid::SENSE_RANGE {
                continue;
            }
            let mut comfort = self.persona.comfort;
            if o.ghost {
                // Replays never yield, so give them a wider berth.
                comfort += 5.0;
            }
            match self.goal.kind {
                GoalKind::Socialize if self.social.partner == Some(o.id) => comfort = 3.0,
                GoalKind::Isolate => comfort *= 1.5,
                _ => {}
            }
            let r = if o.radius.is_finite() && o.radius > 0.0 { o.radius } else { self.radius };
            let side = self.sides.binary_search_by_key(&o.id, |s| s.0).map_or(0.0, |i| self.sides[i].1);
            self.neighbours.push(Neighbour { pos: at, vel, contact: self.radius + r, comfort, side });
            self.neighbour_ids.push(o.id);
        }
    }

    /// Remembers which side each close neighbour is being passed on; forgets passed ones.
    fn commit_sides(&mut self, pos: Vec2, v: Vec2) {
        self.sides.clear();
        for (n, &id) in self.neighbours.iter().zip(&self.neighbour_ids) {
            let side = match avoid::passing_side(pos, v, n, self.persona.horizon) {
                Some(s) if n.side == 0.0 => s,
                Some(_) => n.side,
                None => continue,
            };
            self.sides.push((id, side));
        }
        self.sides.sort_by_key(|s| s.0);
    }

    /// How far the planned route runs straight ahead, so wall checks do not look past a corner.
    fn path_ahead(&self, pos: Vec2) -> f64 {
        self.path.get(1).map_or(f64::INFINITY, |p| p.distance(pos).max(15.0))
    }

    /// Turns a plan into a preferred velocity and an optional heading to face when still.
    fn preferred(&mut self, plan: Plan, tick: u64, pos: Vec2) -> (Vec2, Option<f64>) {
        let speed = self.persona.speed;
        match plan {
            Plan::Hold { face } => {
                self.path.clear();
                self.path.push(pos);
                (Vec2::ZERO, face)
            }
            Plan::Direct { point, carry } => {
                self.path.clear();
                self.path.extend([pos, point]);
                let v = ((point - pos) * 0.06 + carry).clamp_length(speed);
                (v, None)
            }
            Plan::Route { target, slow_from, moving } => {
                self.ensure_field(target, tick, moving);
                let aim = self.field.as_ref().and_then(|f| {
                    f.steer_point(&self.grid, pos, self.radius + 1.0, self.persona.lookahead, &mut self.path)
                });
                let aim = aim.unwrap_or_else(|| {
                    self.path.clear();
                    self.path.extend([pos, target]);
                    target
                });
                let d = pos.distance(target);
                let slow = (d / slow_from).clamp(0.25, 1.0);
                ((aim - pos).normalized() * (speed * slow), None)
            }
        }
    }

    fn ensure_field(&mut self, target: Vec2, tick: u64, moving: bool) {
        let stale = self.field.as_ref().is_none_or(|f| {
            let slack = if moving { MOVING_TARGET_SLACK } else { 0.5 };
            f.target().distance(target) > slack
        });
        let allowed = self.field.is_none() || !moving || tick >= self.field_tick + MOVING_TARGET_PERIOD;
        if stale && allowed {
            self.field = Some(self.grid.field_to(target));
            self.field_tick = tick;
        }
    }

    fn plan_isolate(&mut self, tick: u64, pos: Vec2, others: &[Other]) -> Plan {
        self.bodies.clear();
        self.bodies.extend(
            others
                .iter()
                .zip(&self.vels)
                .filter(|(o, _)| o.pose.position().is_finite())
                .map(|(o, &vel)| Body { pos: o.pose.position(), vel }),
        );
        let enough = self.rules.isolate_distance + 60.0;
        let nearest = self.bodies.iter().map(|b| b.pos.distance(pos)).fold(f64::INFINITY, f64::min);
        let crowded = self.isolate.holding && nearest < self.rules.isolate_distance + 5.0;
        if self.isolate.spot.is_none() || tick >= self.isolate.review_at || crowded {
            // No spot farther than this can win or be kept: its score is at most `enough` less
            // the travel, below the score of standing here (at least 0) by more than the bonus
            // for keeping the current spot. So the field from here stops there, with the same
            // choice, and a world of 900 x 900 px fits the act budget.
            let reach = (enough + KEEP_BONUS) / isolate::TRAVEL_WEIGHT;
            let from_self = self.grid.field_within(pos, reach);
            let wall_gap = self.radius + 12.0;
            let (best, best_score) = isolate::pick_spot(&self.grid, &from_self, pos, &self.bodies, enough, wall_gap);
            let keep = self.isolate.spot.is_some_and(|s| {
                let travel = from_self.cost_at(&self.grid, s);
                isolate::score(s, travel, &self.bodies, enough) + KEEP_BONUS >= best_score
            });
            if !keep {
                self.isolate.spot = Some(best);
                self.isolate.holding = false;
            }
            // Crowding forces a look every ten ticks, not every tick.
            self.isolate.review_at = tick + if crowded { 10 } else { REVIEW_EVERY };
        }
        let Some(spot) = self.isolate.spot else {
            return Plan::Hold { face: None };
        };
        let d = pos.distance(spot);
        if d < 8.0 || (self.isolate.holding && d < 16.0) {
            self.isolate.holding = true;
            return Plan::Hold { face: None };
        }
        self.isolate.holding = false;
        Plan::Route { target: spot, slow_from: 30.0, moving: false }
    }

    fn plan_socialize(&mut self, tick: u64, pos: Vec2, others: &[Other]) -> Plan {
        self.candidates.clear();
        self.candidates.extend(
            others.iter().zip(&self.vels).filter(|(o, _)| o.pose.position().is_finite()).map(|(o, &vel)| Candidate {
                id: o.id,
                pos: o.pose.position(),
                vel,
                ghost: o.ghost,
            }),
        );
        let present = self.social.partner.is_some_and(|id| self.candidates.iter().any(|c| c.id == id));
        if !present || tick >= self.social.review_at {
            let pick = socialize::pick_partner(pos, &self.candidates, self.social.partner);
            let id = pick.map(|i| self.candidates[i].id);
            if id != self.social.partner {
                self.social.holding = false;
            }
            self.social.partner = id;
            self.social.review_at = tick + REVIEW_EVERY;
        }
        let Some(partner) = self.social.partner.and_then(|id| self.candidates.iter().find(|c| c.id == id).copied())
        else {
            return Plan::Hold { face: None };
        };
        let d = pos.distance(partner.pos);
        let in_sight = self.grid.segment_clear(pos, partner.pos, self.radius);
        if d > CHAT_APPROACH || !in_sight {
            self.social.holding = false;
            return Plan::Route { target: partner.pos, slow_from: 1.0, moving: true };
        }
        let gap = self.persona.chat_distance;
        let point = socialize::hold_point(pos, partner.pos, gap);
        let err = pos.distance(point);
        let still = partner.vel.length() < 0.3;
        let face = Some((partner.pos - pos).heading());
        if still && (err < 4.0 || (self.social.holding && err < 10.0)) {
            self.social.holding = true;
            return Plan::Hold { face };
        }
        self.social.holding = false;
        Plan::Direct { point, carry: partner.vel }
    }
}

fn rotate(v: Vec2, deg: f64) -> Vec2 {
    let (s, c) = (libm::sin(deg.to_radians()), libm::cos(deg.to_radians()));
    Vec2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Rect;
    use crate::scene::{MapInfo, Pose};
    use crate::sim::Sim;
    use proptest::prelude::*;

    const ROOM_STARTS: [(f64, f64, f64); 3] = [(100.0, 100.0, 0.0), (450.0, 150.0, 90.0), (300.0, 450.0, -90.0)];

    fn gem_goal(map: &MapInfo, color: GemColor) -> Goal {
        Goal { kind: GoalKind::reach(color), target: map.gem(color) }
    }

    fn goal(kind: GoalKind) -> Goal {
        Goal { kind, target: None }
    }

    /// Runs one social agent alone on `map` and returns the tick its goal was met.
    fn check_alone(map: MapInfo, start: Pose, goal: Goal, seed: u64, limit: u64) -> u64 {
        let mut sim = Sim::new(map);
        let me = sim.social(start, goal, seed);
        let done = sim.run_until_done(me, limit);
        let at = sim.bodies[me].pose;
        done.unwrap_or_else(|| {
            panic!("{goal:?} from {start:?} (seed {seed}) not met in {limit} ticks; ended at {at:?}")
        })
    }

    #[test]
    fn every_room_reaches_every_gem() {
        let map = MapInfo::three_rooms();
        let mut worst = 0;
        for seed in 0..4 {
            for &(x, y, th) in &ROOM_STARTS {
                for color in [GemColor::Blue, GemColor::Green, GemColor::Red] {
                    let g = gem_goal(&map, color);
                    let t = check_alone(map.clone(), Pose::new(x, y, th), g, seed, 1200);
                    worst = worst.max(t);
                }
            }
        }
        eprintln!("slowest gem run: {worst} ticks");
    }

    #[test]
    fn gem_goal_without_target_uses_the_map() {
        let map = MapInfo::three_rooms();
        let setup =
            Setup { radius: 10.0, goal: goal(GoalKind::RedGem), map: map.clone(), rules: Rules::default(), seed: 9 };
        let brain = Brain::new(&setup);
        assert_eq!(brain.fixed_target(), map.gem(GemColor::Red));
    }

    #[test]
    fn starting_face_first_in_a_corner_still_arrives() {
        let map = MapInfo::three_rooms();
        let g = gem_goal(&map, GemColor::Red);
        check_alone(map, Pose::new(11.0, 11.0, -135.0), g, 5, 1500);
    }

    #[test]
    fn point_goal_in_the_north_room() {
        let target = Vec2::new(500.0, 520.0);
        let g = Goal { kind: GoalKind::Point, target: Some(target) };
        check_alone(MapInfo::three_rooms(), Pose::new(60.0, 60.0, 0.0), g, 2, 1200);
    }

    fn corridor(width: f64) -> MapInfo {
        let lo = 300.0 - width / 2.0;
        MapInfo {
            width: 600.0,
            height: 600.0,
            walls: vec![
                Rect::from_xywh(0.0, 0.0, 600.0, lo),
                Rect::from_xywh(0.0, lo + width, 600.0, 600.0 - lo - width),
            ],
            gems: vec![],
        }
    }

    /// Two social agents swap ends of a corridor; returns (ticks for both, contact ticks).
    fn check_head_on(width: f64, seeds: (u64, u64)) -> (u64, u32) {
        let mut sim = Sim::new(corridor(width));
        let to = |x| Goal { kind: GoalKind::Point, target: Some(Vec2::new(x, 300.0)) };
        let a = sim.social(Pose::new(60.0, 300.0, 0.0), to(540.0), seeds.0);
        let b = sim.social(Pose::new(540.0, 300.0, -180.0), to(60.0), seeds.1);
        while sim.tick < 1500 && (sim.bodies[a].done_at.is_none() || sim.bodies[b].done_at.is_none()) {
            sim.step();
        }
        let contacts = sim.bodies[a].contacts + sim.bodies[b].contacts;
        assert!(
            sim.bodies[a].done_at.is_some() && sim.bodies[b].done_at.is_some(),
            "width {width} seeds {seeds:?}: not both arrived by tick {}",
            sim.tick
        );
        assert_eq!(contacts, 0, "width {width} seeds {seeds:?}: touched");
        (sim.tick, contacts)
    }

    #[test]
    fn head_on_in_a_corridor_passes_without_touching() {
        for seeds in [(1, 2), (3, 4), (5, 6), (7, 7)] {
            check_head_on(100.0, seeds);
            check_head_on(70.0, seeds);
        }
    }

    #[test]
    fn isolate_alone_holds_at_once() {
        let t = check_alone(MapInfo::three_rooms(), Pose::new(150.0, 150.0, 0.0), goal(GoalKind::Isolate), 1, 400);
        assert!(t <= 200, "took {t}");
    }

    #[test]
    fn isolate_walks_away_from_a_crowd() {
        let mut sim = Sim::new(MapInfo::three_rooms());
        let me = sim.social(Pose::new(150.0, 450.0, 0.0), goal(GoalKind::Isolate), 4);
        for (x, y) in [(190.0, 450.0), (150.0, 500.0), (110.0, 420.0)] {
            sim.ghost(Pose::new(x, y, 0.0), Command::default());
        }
        let t = sim.run_until_done(me, 1800).expect("never isolated");
        assert_eq!(sim.bodies[me].contacts, 0);
        eprintln!("isolated from a crowd after {t} ticks");
    }

    #[test]
    fn isolate_moves_on_when_someone_comes_close() {
        let mut sim = Sim::new(MapInfo::three_rooms());
        let me = sim.social(Pose::new(150.0, 450.0, 0.0), goal(GoalKind::Isolate), 6);
        sim.ghost(Pose::new(400.0, 450.0, -180.0), Command { v_p: 1.5, v_r: 0.0 });
        sim.ghost(Pose::new(450.0, 150.0, 0.0), Command::default());
        let t = sim.run_until_done(me, 1800).expect("never isolated");
        assert_eq!(sim.bodies[me].contacts, 0);
        eprintln!("isolated despite an approaching ghost after {t} ticks");
    }

    fn check_socialize(start: Pose, partner: Pose, seed: u64, limit: u64) -> u64 {
        let mut sim = Sim::new(MapInfo::three_rooms());
        let me = sim.social(start, goal(GoalKind::Socialize), seed);
        sim.ghost(partner, Command::default());
        let t = sim.run_until_done(me, limit).unwrap_or_else(|| {
            panic!("socialize from {start:?} to {partner:?} not met; ended at {:?}", sim.bodies[me].pose)
        });
        assert_eq!(sim.bodies[me].contacts, 0, "touched the partner");
        t
    }

    #[test]
    fn socialize_with_a_still_partner_holds_without_contact() {
        for seed in 0..4 {
            check_socialize(Pose::new(100.0, 450.0, 0.0), Pose::new(300.0, 500.0, 90.0), seed, 900);
            check_socialize(Pose::new(100.0, 100.0, 90.0), Pose::new(450.0, 150.0, 0.0), seed, 1500);
        }
    }

    #[test]
    fn socialize_follows_a_slow_walker() {
        let mut sim = Sim::new(MapInfo::three_rooms());
        let me = sim.social(Pose::new(100.0, 400.0, 0.0), goal(GoalKind::Socialize), 3);
        sim.ghost(Pose::new(150.0, 500.0, 0.0), Command { v_p: 0.5, v_r: 0.0 });
        sim.run_until_done(me, 900).expect("never joined the walker");
        assert_eq!(sim.bodies[me].contacts, 0);
    }

    #[test]
    fn same_seed_same_commands() {
        let run = |seed| {
            let mut sim = Sim::new(MapInfo::three_rooms());
            let map = sim.map.clone();
            sim.social(Pose::new(100.0, 100.0, 0.0), gem_goal(&map, GemColor::Green), seed);
            sim.social(Pose::new(150.0, 450.0, -90.0), gem_goal(&map, GemColor::Blue), seed + 1);
            (0..300)
                .map(|_| {
                    sim.step();
                    sim.bodies[0].last.map(|c| (c.v_p.to_bits(), c.v_r.to_bits()))
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    /// Two walkers cross the same passage in opposite directions; returns (ticks, contact ticks).
    fn check_doorway(seeds: (u64, u64), offset: f64) -> (u64, u32) {
        let mut sim = Sim::new(MapInfo::three_rooms());
        let to = |x, y| Goal { kind: GoalKind::Point, target: Some(Vec2::new(x, y)) };
        let a = sim.social(Pose::new(200.0 + offset, 200.0, 60.0), to(250.0, 420.0), seeds.0);
        let b = sim.social(Pose::new(250.0, 420.0 - offset, -90.0), to(200.0, 200.0), seeds.1);
        while sim.tick < 2000 && (sim.bodies[a].done_at.is_none() || sim.bodies[b].done_at.is_none()) {
            sim.step();
        }
        assert!(
            sim.bodies[a].done_at.is_some() && sim.bodies[b].done_at.is_some(),
            "doorway standoff, seeds {seeds:?}: {:?} {:?}",
            sim.bodies[a].pose,
            sim.bodies[b].pose
        );
        (sim.tick, sim.bodies[a].contacts + sim.bodies[b].contacts)
    }

    #[test]
    fn opposite_walkers_share_a_passage() {
        let mut touching = 0;
        let mut worst = 0;
        for s in 0..8 {
            let (t, c) = check_doorway((s, s + 100), (s as f64) * 5.0);
            worst = worst.max(t);
            touching += u32::from(c > 0);
        }
        eprintln!("doorway: slowest {worst} ticks, {touching}/8 runs with contact");
        assert!(touching <= 1, "{touching} of 8 doorway crossings touched");
    }

    #[test]
    fn a_busy_room_mostly_succeeds_without_contact() {
        let map = MapInfo::three_rooms();
        let (mut met, mut total, mut contact_runs) = (0, 0, 0);
        for seed in 0..6u64 {
            let mut sim = Sim::new(map.clone());
            let kinds = [
                gem_goal(&map, GemColor::Blue),
                gem_goal(&map, GemColor::Red),
                gem_goal(&map, GemColor::Green),
                goal(GoalKind::Isolate),
                gem_goal(&map, GemColor::Blue),
                gem_goal(&map, GemColor::Red),
            ];
            for (i, g) in kinds.iter().enumerate() {
                let x = 80.0 + 85.0 * i as f64;
                let y = 380.0 + 60.0 * ((i + seed as usize) % 3) as f64;
                sim.social(Pose::new(x, y, -90.0), *g, seed * 10 + i as u64);
            }
            for _ in 0..1800 {
                sim.step();
            }
            for b in &sim.bodies {
                total += 1;
                met += u32::from(b.done_at.is_some());
                if b.done_at.is_none() {
                    eprintln!("unmet {:?} at {:?}", b.goal.kind, b.pose);
                }
                contact_runs += u32::from(b.contacts > 0);
                if b.contacts > 0 {
                    eprintln!("seed {seed}: {:?} touched for {} ticks", b.goal.kind, b.contacts);
                }
            }
        }
        eprintln!("busy room: {met}/{total} goals met, {contact_runs}/{total} agents touched someone");
        assert!(met + 1 >= total, "only {met}/{total} met");
        assert!(contact_runs * 10 <= total, "{contact_runs}/{total} touched");
    }

    #[test]
    fn a_crowd_of_ten_with_mixed_goals() {
        let map = MapInfo::three_rooms();
        let kinds = [
            gem_goal(&map, GemColor::Blue),
            gem_goal(&map, GemColor::Green),
            gem_goal(&map, GemColor::Red),
            goal(GoalKind::Isolate),
            goal(GoalKind::Socialize),
        ];
        let (mut met, mut total, mut touched, mut ticks) = (0, 0, 0, Vec::new());
        for seed in 0..8u64 {
            let mut sim = Sim::new(map.clone());
            for (i, start) in random_starts(&map, 10, 1000 + seed).into_iter().enumerate() {
                sim.social(start, kinds[i % kinds.len()], seed * 100 + i as u64);
            }
            for _ in 0..2400 {
                sim.step();
            }
            for b in &sim.bodies {
                total += 1;
                met += u32::from(b.done_at.is_some());
                touched += u32::from(b.contacts > 0);
                ticks.extend(b.done_at);
            }
        }
        ticks.sort_unstable();
        eprintln!(
            "crowd of 10: {met}/{total} goals met (median {} ticks), {touched}/{total} touched someone",
            ticks[ticks.len() / 2]
        );
        assert!(met * 10 >= total * 9, "only {met}/{total} met");
        assert!(touched * 10 <= total, "{touched}/{total} touched");
    }

    #[test]
    fn a_ghost_walking_head_on_is_dodged() {
        for seed in 0..6 {
            let mut sim = Sim::new(corridor(100.0));
            let g = Goal { kind: GoalKind::Point, target: Some(Vec2::new(540.0, 300.0)) };
            let me = sim.social(Pose::new(60.0, 300.0, 0.0), g, seed);
            sim.ghost(Pose::new(560.0, 300.0, -180.0), Command { v_p: 1.5, v_r: 0.0 });
            sim.run_until_done(me, 1200).expect("never arrived");
            assert_eq!(sim.bodies[me].contacts, 0, "seed {seed}: touched the ghost");
        }
    }

    /// Free start poses spread over the three rooms, drawn from a seed.
    fn random_starts(map: &MapInfo, n: usize, seed: u64) -> Vec<Pose> {
        let mut rng = crate::rng::Rng::new(seed);
        let mut out = Vec::new();
        while out.len() < n {
            let p = Vec2::new(rng.range(15.0, 585.0), rng.range(15.0, 585.0));
            if map.clearance(p) >= 12.0 {
                out.push(Pose::new(p.x, p.y, rng.range(-180.0, 180.0)));
            }
        }
        out
    }

    #[test]
    fn gems_from_random_starts() {
        let map = MapInfo::three_rooms();
        let colors = [GemColor::Blue, GemColor::Green, GemColor::Red];
        let mut times = Vec::new();
        for (i, start) in random_starts(&map, 60, 11).into_iter().enumerate() {
            let g = gem_goal(&map, colors[i % 3]);
            times.push(check_alone(map.clone(), start, g, i as u64, 1500));
        }
        times.sort_unstable();
        eprintln!(
            "gems from 60 random starts: median {} ticks, worst {}",
            times[times.len() / 2],
            times[times.len() - 1]
        );
    }

    fn any_goal() -> impl Strategy<Value = Goal> {
        (0usize..6, 0.0f64..600.0, 0.0f64..600.0).prop_map(|(k, x, y)| {
            let kind = [
                GoalKind::BlueGem,
                GoalKind::GreenGem,
                GoalKind::RedGem,
                GoalKind::Isolate,
                GoalKind::Socialize,
                GoalKind::Point,
            ][k];
            Goal { kind, target: (kind == GoalKind::Point).then_some(Vec2::new(x, y)) }
        })
    }

    fn any_other() -> impl Strategy<Value = Other> {
        (0u32..50, -50.0f64..650.0, -50.0f64..650.0, -180.0f64..180.0, -2.0f64..2.0, any::<bool>()).prop_map(
            |(id, x, y, th, v, ghost)| Other {
                id,
                pose: Pose::new(x, y, th),
                last: Some(LastMotion::Unicycle { v_p: v, v_r: 0.0 }),
                radius: 10.0,
                ghost,
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn commands_are_finite_and_bounded(
            seed in any::<u64>(),
            goal in any_goal(),
            x in -20.0f64..620.0,
            y in -20.0f64..620.0,
            th in -180.0f64..180.0,
            others in proptest::collection::vec(any_other(), 0..12),
        ) {
            let setup = Setup { radius: 10.0, goal, map: MapInfo::three_rooms(), rules: Rules::default(), seed };
            let mut brain = Brain::new(&setup);
            let mut pose = Pose::new(x, y, th);
            for tick in 0..40 {
                let c = brain.act(&View { tick, pose, goal, others: &others });
                prop_assert!(c.v_p.is_finite() && c.v_r.is_finite());
                prop_assert!(c.v_p.abs() <= 2.0 && c.v_r.abs() <= 2.0);
                let p = pose.position() + Vec2::from_heading(pose.theta) * c.v_p;
                pose = Pose::new(p.x, p.y, crate::geom::wrap_deg(pose.theta + c.v_r));
            }
        }

        #[test]
        fn social_agents_in_a_room_never_leave_the_map(seed in any::<u64>(), n in 2usize..6) {
            let mut sim = Sim::new(MapInfo::three_rooms());
            let map = sim.map.clone();
            for i in 0..n {
                let x = 60.0 + 90.0 * i as f64;
                let g = gem_goal(&map, [GemColor::Blue, GemColor::Green, GemColor::Red][i % 3]);
                sim.social(Pose::new(x, 450.0, 0.0), g, seed.wrapping_add(i as u64));
            }
            for _ in 0..200 {
                sim.step();
            }
            for b in &sim.bodies {
                prop_assert!(map.clearance(b.pose.position()) >= 10.0 - 1e-9);
            }
        }
    }
}
