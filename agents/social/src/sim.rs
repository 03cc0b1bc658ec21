//! A minimal test world: unicycle update, disc-vs-rectangle stop, contact and goal bookkeeping.

use crate::brain::Brain;
use crate::geom::{Vec2, wrap_deg};
use crate::scene::{Command, Goal, GoalKind, LastMotion, MapInfo, Other, Pose, Rules, Setup, View};

/// What drives one body in the test world.
pub enum Driver {
    /// The agent under test.
    Social(Box<Brain>),
    /// A replay-like body walking a fixed command forever.
    Fixed(Command),
}

/// One body in the test world.
pub struct Body {
    pub driver: Driver,
    pub pose: Pose,
    pub radius: f64,
    pub goal: Goal,
    pub ghost: bool,
    pub last: Option<Command>,
    /// Ticks the hold condition has held (isolate, socialize).
    pub held: u32,
    /// Tick at which the goal was first met.
    pub done_at: Option<u64>,
    /// Ticks this body spent touching someone.
    pub contacts: u32,
}

impl Body {
    /// Finished agents leave the world, as in the real simulator; scripted bodies stay.
    pub fn present(&self) -> bool {
        self.done_at.is_none() || matches!(self.driver, Driver::Fixed(_))
    }
}

/// The test world.
pub struct Sim {
    pub map: MapInfo,
    pub rules: Rules,
    pub bodies: Vec<Body>,
    pub tick: u64,
}

impl Sim {
    pub fn new(map: MapInfo) -> Self {
        Self { map, rules: Rules::default(), bodies: Vec::new(), tick: 0 }
    }

    /// Adds a social agent and returns its index.
    pub fn social(&mut self, pose: Pose, goal: Goal, seed: u64) -> usize {
        let setup = Setup { radius: 10.0, goal, map: self.map.clone(), rules: self.rules, seed };
        self.push(Driver::Social(Box::new(Brain::new(&setup))), pose, goal, false)
    }

    /// Adds a ghost that keeps doing `cmd`.
    pub fn ghost(&mut self, pose: Pose, cmd: Command) -> usize {
        let goal = Goal { kind: GoalKind::Point, target: None };
        self.push(Driver::Fixed(cmd), pose, goal, true)
    }

    fn push(&mut self, driver: Driver, pose: Pose, goal: Goal, ghost: bool) -> usize {
        self.bodies.push(Body {
            driver,
            pose,
            radius: 10.0,
            goal,
            ghost,
            last: None,
            held: 0,
            done_at: None,
            contacts: 0,
        });
        self.bodies.len() - 1
    }

    /// One tick: everyone decides on the same snapshot, then everyone moves in order.
    pub fn step(&mut self) {
        let snapshot: Vec<Other> = self
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.present())
            .map(|(i, b)| Other {
                id: i as u32,
                pose: b.pose,
                last: b.last.map(|c| LastMotion::Unicycle { v_p: c.v_p, v_r: c.v_r }),
                radius: b.radius,
                ghost: b.ghost,
            })
            .collect();
        let mut commands = Vec::with_capacity(self.bodies.len());
        for (i, b) in self.bodies.iter_mut().enumerate() {
            if !b.present() {
                commands.push(Command::default());
                continue;
            }
            let cmd = match &mut b.driver {
                Driver::Fixed(c) => *c,
                Driver::Social(brain) => {
                    let others: Vec<Other> = snapshot.iter().filter(|o| o.id != i as u32).copied().collect();
                    brain.act(&View { tick: self.tick, pose: b.pose, goal: b.goal, others: &others })
                }
            };
            assert!(cmd.v_p.is_finite() && cmd.v_r.is_finite(), "non-finite {cmd:?}");
            assert!(cmd.v_p.abs() <= 2.0 && cmd.v_r.abs() <= 2.0, "out of range {cmd:?}");
            commands.push(cmd);
        }
        for (i, &cmd) in commands.iter().enumerate() {
            if !self.bodies[i].present() {
                continue;
            }
            let p = self.bodies[i].pose;
            let step = Vec2::from_heading(p.theta) * cmd.v_p;
            let from = p.position();
            let r = self.bodies[i].radius;
            // Stop at walls but slide along them, trying the full step and then each axis.
            let mut to = from;
            for cand in [from + step, from + Vec2::new(step.x, 0.0), from + Vec2::new(0.0, step.y)] {
                if self.map.clearance(cand) >= r {
                    to = cand;
                    break;
                }
            }
            let blocked_by_body = self
                .bodies
                .iter()
                .enumerate()
                .any(|(j, o)| j != i && o.present() && o.pose.position().distance(to) < r + o.radius);
            if blocked_by_body {
                to = from;
            }
            let b = &mut self.bodies[i];
            b.pose = Pose::new(to.x, to.y, wrap_deg(p.theta + cmd.v_r));
            b.last = Some(cmd);
        }
        self.tick += 1;
        self.score();
    }

    fn score(&mut self) {
        let positions: Vec<Option<(Vec2, f64)>> =
            self.bodies.iter().map(|b| b.present().then_some((b.pose.position(), b.radius))).collect();
        for (i, b) in self.bodies.iter_mut().enumerate() {
            if !b.present() {
                continue;
            }
            let me = b.pose.position();
            let mut nearest = f64::INFINITY;
            let mut touching = false;
            for (j, &(p, r)) in positions.iter().enumerate().filter_map(|(j, x)| Some((j, x.as_ref()?))) {
                if j == i {
                    continue;
                }
                let d = me.distance(p);
                nearest = nearest.min(d);
                // The world stops bodies just short of overlap, so within half a pixel is contact.
                touching |= d < b.radius + r + 0.5;
            }
            if touching {
                b.contacts += 1;
            }
            let rules = &self.rules;
            let met = match b.goal.kind {
                GoalKind::Isolate => {
                    b.held = if nearest >= rules.isolate_distance { b.held + 1 } else { 0 };
                    b.held >= rules.isolate_hold
                }
                GoalKind::Socialize => {
                    let ok = nearest <= rules.socialize_distance && !touching;
                    b.held = if ok { b.held + 1 } else { 0 };
                    b.held >= rules.socialize_hold
                }
                _ => b.goal.target.is_some_and(|t| me.distance(t) <= rules.reach_distance),
            };
            if met && b.done_at.is_none() {
                b.done_at = Some(self.tick);
            }
        }
    }

    /// Runs until body `i` meets its goal or `limit` ticks pass; returns the tick it was met.
    pub fn run_until_done(&mut self, i: usize, limit: u64) -> Option<u64> {
        while self.tick < limit {
            self.step();
            if self.bodies[i].done_at.is_some() {
                break;
            }
        }
        self.bodies[i].done_at
    }
}
