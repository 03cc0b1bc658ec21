//! Native test doubles for the walkers: configurations in the SDK's types and a small closed loop
//! of eq. 6 with no wall resolution, so a walker that would enter a wall is caught, not stopped.

use sds_sdk::{
    Config, Gem, GemColor, Goal, GoalKind, GoalRules, Kinematics, Motion, Observation, Other, Pose, Rect, Room,
    StaticMap, UnicycleAction, Vec2,
};

use crate::scene::heading_vector;
use crate::{P2, WallGuard};

fn rect(x: f64, y: f64, w: f64, h: f64) -> Rect {
    Rect { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) }
}

/// The three-rooms map with its gems and rooms.
pub fn three_rooms() -> StaticMap {
    use sds_sdk::kernel::world;
    let rect4 = |[x, y, w, h]: [f64; 4]| rect(x, y, w, h);
    StaticMap {
        width: world::WIDTH,
        height: world::HEIGHT,
        walls: world::WALLS.map(rect4).to_vec(),
        gems: world::GEMS
            .iter()
            .map(|&(c, [x, y])| Gem { color: c.into(), position: Vec2::new(x, y), radius: 8.0 })
            .collect(),
        rooms: world::ROOMS.iter().map(|&(name, r)| Room { name: name.into(), area: rect4(r) }).collect(),
    }
}

/// An empty 600 x 600 world.
pub fn open() -> StaticMap {
    StaticMap { width: 600.0, height: 600.0, walls: vec![], gems: vec![], rooms: vec![] }
}

/// The scenario defaults for goal rules.
pub fn rules() -> GoalRules {
    sds_sdk::kernel::GoalRules::default().into()
}

/// A goal of `kind`, with `target` for point goals.
pub fn goal(kind: GoalKind, target: Option<(f64, f64)>) -> Goal {
    Goal { kind, target: target.map(|(x, y)| Vec2::new(x, y)) }
}

/// A unicycle configuration of radius 10 on `map`.
pub fn config(id: u32, map: StaticMap, goal: Goal, params: &[(&str, &str)], seed: u64) -> Config {
    Config {
        id,
        name: format!("walker-{id}"),
        kinematics: Kinematics::Unicycle,
        radius: 10.0,
        goal,
        map,
        rules: rules(),
        params: params.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect(),
        seed,
        assets: vec![],
        dt: 1.0 / 60.0,
        time_limit: 3600,
    }
}

/// A body's controller in the test loop.
pub type Policy = Box<dyn FnMut(&Observation) -> (f64, f64)>;

/// One walker in the loop: its policy, goal and state.
pub struct Body {
    /// Answers an observation with `(v_p, v_r)`.
    pub policy: Policy,
    /// Its goal as the observation shows it.
    pub goal: Goal,
    /// Where it is.
    pub pose: Pose,
    /// Its last action.
    pub last: Option<(f64, f64)>,
    /// The tick it reached its target, if it did.
    pub arrived: Option<u64>,
}

/// What a closed loop measured.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Smallest centre distance between two walkers still walking.
    pub min_pair: f64,
    /// Smallest gap between a disc and a wall or bound (negative inside).
    pub min_wall_gap: f64,
    /// Every action was finite and within [-2, 2].
    pub actions_ok: bool,
    /// Ticks at which each walker reached its target (`None`: never).
    pub arrived: Vec<Option<u64>>,
}

/// Runs `bodies` on `map` for at most `ticks` ticks; a walker within `reach` of its target leaves.
pub fn run(map: &StaticMap, bodies: &mut [Body], ticks: u64, reach: f64) -> Report {
    let guard = WallGuard::new(map, 0.0);
    let mut report = Report { min_pair: f64::INFINITY, min_wall_gap: f64::INFINITY, actions_ok: true, arrived: vec![] };
    for tick in 0..ticks {
        let live: Vec<usize> = (0..bodies.len()).filter(|&i| bodies[i].arrived.is_none()).collect();
        if live.is_empty() {
            break;
        }
        let mut actions = Vec::with_capacity(live.len());
        for &i in &live {
            let me = bodies[i].pose;
            let mut others: Vec<Other> = live
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| Other {
                    id: j as u32,
                    pose: bodies[j].pose,
                    last_action: bodies[j].last.map(|(v_p, v_r)| Motion::Unicycle(UnicycleAction { v_p, v_r })),
                    radius: 10.0,
                    ghost: false,
                    goal: None,
                })
                .collect();
            let d = |o: &Other| (o.pose.x - me.x).hypot(o.pose.y - me.y);
            others.sort_by(|a, b| d(a).total_cmp(&d(b)).then(a.id.cmp(&b.id)));
            let obs = Observation {
                tick,
                pose: me,
                last_action: bodies[i].last.map(|(v_p, v_r)| Motion::Unicycle(UnicycleAction { v_p, v_r })),
                goal: bodies[i].goal,
                goal_progress: 0.0,
                others,
                keys: vec![],
            };
            actions.push((bodies[i].policy)(&obs));
        }
        for (&i, &(v_p, v_r)) in live.iter().zip(&actions) {
            let ok = v_p.is_finite() && v_r.is_finite() && v_p.abs() <= 2.0 && v_r.abs() <= 2.0;
            report.actions_ok &= ok;
            let (v_p, v_r) = if ok { (v_p, v_r) } else { (0.0, 0.0) };
            let b = &mut bodies[i];
            let p = P2::new(b.pose.x, b.pose.y) + heading_vector(b.pose.theta) * v_p;
            b.pose = Pose { x: p.x, y: p.y, theta: sds_sdk::wrap_degrees(b.pose.theta + v_r) };
            b.last = Some((v_p, v_r));
            report.min_wall_gap = report.min_wall_gap.min(guard.wall_distance(p) - 10.0);
        }
        for (n, &i) in live.iter().enumerate() {
            for &j in &live[n + 1..] {
                let d = (bodies[i].pose.x - bodies[j].pose.x).hypot(bodies[i].pose.y - bodies[j].pose.y);
                report.min_pair = report.min_pair.min(d);
            }
        }
        for &i in &live {
            let b = &mut bodies[i];
            if let Some(t) = b.goal.target
                && (b.pose.x - t.x).hypot(b.pose.y - t.y) <= reach
            {
                b.arrived = Some(tick + 1);
            }
        }
    }
    report.arrived = bodies.iter().map(|b| b.arrived).collect();
    report
}

/// A walker of type `A` built from `config`, standing at `pose`.
///
/// # Panics
/// When `A` refuses the configuration: a test double has no one to report to.
pub fn body<A: sds_sdk::Agent>(config: Config, pose: Pose) -> Body {
    let goal = match config.goal.kind {
        GoalKind::BlueGem | GoalKind::GreenGem | GoalKind::RedGem => {
            let color = sds_sdk::kernel::GoalKind::from(config.goal.kind).gem().map(GemColor::from);
            let gem = config.map.gems.iter().find(|g| Some(g.color) == color).map(|g| g.position);
            Goal { kind: config.goal.kind, target: gem }
        }
        _ => config.goal,
    };
    let name = config.name.clone();
    let mut agent = A::init(config).unwrap_or_else(|e| panic!("{name} refused: {e}"));
    let policy = move |obs: &Observation| agent.act(obs).as_unicycle().unwrap_or((f64::NAN, f64::NAN));
    Body { policy: Box::new(policy), goal, pose, last: None, arrived: None }
}

/// The checks every walker model passes, shared by their test suites so that each model is held
/// to the same scenes: call them with the model's type.
pub mod checks {
    use sds_sdk::{Agent, GoalKind, Pose, Rect, StaticMap, Vec2};

    use super::{Body, Report, body, config, goal, open, run, three_rooms};

    fn walker<A: Agent + 'static>(id: u32, kind: GoalKind, at: (f64, f64, f64)) -> Body {
        let cfg = config(id, three_rooms(), goal(kind, None), &[], u64::from(id) + 1);
        body::<A>(cfg, Pose { x: at.0, y: at.1, theta: at.2 })
    }

    /// From each room, every gem is reached through the passages without touching a wall.
    ///
    /// # Panics
    /// When a walker does not arrive within 30 s or touches a wall.
    pub fn every_room_reaches_every_gem<A: Agent + 'static>() {
        for (i, at) in [(100.0, 150.0, 0.0), (450.0, 100.0, 90.0), (300.0, 450.0, -90.0)].into_iter().enumerate() {
            for kind in [GoalKind::GreenGem, GoalKind::BlueGem, GoalKind::RedGem] {
                let mut bodies = vec![walker::<A>(i as u32, kind, at)];
                let r = run(&three_rooms(), &mut bodies, 1800, 15.0);
                assert!(r.arrived[0].is_some(), "{at:?} -> {kind:?} never arrived");
                assert!(r.min_wall_gap >= 0.0, "{at:?} -> {kind:?}: wall gap {}", r.min_wall_gap);
            }
        }
    }

    fn check_init_error<A: Agent>(
        map: StaticMap,
        kind: GoalKind,
        target: Option<(f64, f64)>,
        params: &[(&str, &str)],
        want: &str,
    ) {
        let got = A::init(config(0, map, goal(kind, target), params, 1)).err();
        assert_eq!(got.as_deref(), Some(want));
    }

    /// Goals outside the world, inside a wall or unreachable, parameters out of range, unknown or
    /// not a flag where a flag is read, and a gem the map lacks are `init` errors naming the
    /// field; `known` lists the model's parameters as its unknown-parameter error does.
    ///
    /// # Panics
    /// When an error differs from the expected text.
    pub fn bad_goals_and_params_are_init_errors<A: Agent>(known: &str) {
        check_init_error::<A>(
            open(),
            GoalKind::Point,
            Some((700.0, 10.0)),
            &[],
            "goal.target: [700, 10] is outside the 600 x 600 world",
        );
        check_init_error::<A>(
            three_rooms(),
            GoalKind::Point,
            Some((300.0, 100.0)),
            &[],
            "goal point: [300, 100] is inside a wall: no spot within reach_distance 15 px is free for radius 10",
        );
        // The blue gem walled in on every side: no point of any room routes to it.
        let mut sealed = three_rooms();
        for (x, y, w, h) in
            [(40.0, 180.0, 60.0, 10.0), (40.0, 250.0, 60.0, 10.0), (40.0, 190.0, 10.0, 60.0), (90.0, 190.0, 10.0, 60.0)]
        {
            sealed.walls.push(Rect { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) });
        }
        check_init_error::<A>(
            sealed,
            GoalKind::BlueGem,
            None,
            &[],
            "goal blue-gem: [70, 220] is unreachable from room `west`",
        );
        check_init_error::<A>(open(), GoalKind::Isolate, None, &[("speed", "3")], "params.speed: 3 is outside [0, 2]");
        for manner in ["give_way", "keep_clear"] {
            check_init_error::<A>(
                open(),
                GoalKind::Isolate,
                None,
                &[(manner, "yes")],
                &format!("params.{manner}: \"yes\" is not true or false"),
            );
        }
        check_init_error::<A>(
            open(),
            GoalKind::Isolate,
            None,
            &[("sped", "1")],
            &format!("params.sped: unknown parameter (known: {known})"),
        );
        check_init_error::<A>(open(), GoalKind::GreenGem, None, &[], "goal: the map has no green-gem");
        // A room whose centre is walled in (a closed ring round it) still routes to a target from
        // the rest of the room: the walker may spawn anywhere in it.
        let ring = |x: f64, y: f64, w: f64, h: f64| Rect { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) };
        let mut walled = open();
        walled.walls = vec![
            ring(250.0, 250.0, 100.0, 10.0),
            ring(250.0, 340.0, 100.0, 10.0),
            ring(250.0, 260.0, 10.0, 80.0),
            ring(340.0, 260.0, 10.0, 80.0),
        ];
        walled.rooms = vec![sds_sdk::Room { name: "all".into(), area: ring(0.0, 0.0, 600.0, 600.0) }];
        let got = A::init(config(0, walled, goal(GoalKind::Point, Some((100.0, 100.0))), &[], 1)).err();
        assert_eq!(got, None, "a walled-in room centre refused a reachable target");
    }

    /// Two walkers of type `A` at `speed` px/tick, `gap` px apart and `offset` px off one line,
    /// walking at each other in open space for at most `ticks`.
    pub fn head_on<A: Agent + 'static>(offset: f64, speed: f64, gap: f64, ticks: u64) -> Report {
        let speed = speed.to_string();
        let params = [("speed", speed.as_str())];
        let (a, b) = (300.0 - gap / 2.0, 300.0 + gap / 2.0);
        let mut bodies = vec![
            body::<A>(
                config(0, open(), goal(GoalKind::Point, Some((b + 60.0, 300.0))), &params, 1),
                Pose { x: a, y: 300.0, theta: 0.0 },
            ),
            body::<A>(
                config(1, open(), goal(GoalKind::Point, Some((a - 60.0, 300.0 + offset))), &params, 2),
                Pose { x: b, y: 300.0 + offset, theta: -180.0 },
            ),
        ];
        run(&open(), &mut bodies, ticks, 15.0)
    }

    /// `n` walkers of type `A` with goals and headings drawn from `seed`, in the three rooms for
    /// 10 s, with parameters `params`.
    pub fn crowd<A: Agent + 'static>(seed: u64, n: usize, params: &[(&str, &str)]) -> Report {
        let map = three_rooms();
        let starts = [
            (60.0, 60.0),
            (200.0, 240.0),
            (400.0, 60.0),
            (560.0, 250.0),
            (80.0, 560.0),
            (300.0, 400.0),
            (520.0, 520.0),
        ];
        let kinds = [GoalKind::GreenGem, GoalKind::BlueGem, GoalKind::RedGem, GoalKind::Isolate, GoalKind::Socialize];
        let mut bodies: Vec<Body> = (0..n)
            .map(|i| {
                let s = starts[(i + seed as usize) % starts.len()];
                let kind = kinds[(i * 7 + seed as usize) % kinds.len()];
                let theta = ((seed * 37 + i as u64 * 101) % 360) as f64 - 180.0;
                body::<A>(
                    config(i as u32, map.clone(), goal(kind, None), params, seed + i as u64),
                    Pose { x: s.0, y: s.1, theta },
                )
            })
            .collect();
        run(&map, &mut bodies, 600, 15.0)
    }

    /// Counterflow through the west passage of the three rooms: `per_side` walkers of type `A`
    /// below it walk to the north room and `per_side` above it walk to the west room, from
    /// spots and headings drawn from `seed`, with parameters `params` (such as `give_way`), for
    /// at most `ticks`.
    pub fn door_counterflow<A: Agent + 'static>(
        seed: u64,
        per_side: usize,
        params: &[(&str, &str)],
        ticks: u64,
    ) -> Report {
        let mut bodies = door_walkers::<A>(&mut sds_sdk::kernel::SplitMix64::new(seed), seed, per_side, params);
        run(&three_rooms(), &mut bodies, ticks, 15.0)
    }

    fn door_walkers<A: Agent + 'static>(
        rng: &mut sds_sdk::kernel::SplitMix64,
        seed: u64,
        per_side: usize,
        params: &[(&str, &str)],
    ) -> Vec<Body> {
        let map = three_rooms();
        let mut bodies = Vec::new();
        for i in 0..2 * per_side {
            let north = i % 2 == 1;
            let k = (i / 2) as f64;
            // Spread along the wall, 60-200 px from the passage's mouth on each side.
            let x = 150.0 + 110.0 * (rng.signed() + 1.0) / 2.0;
            let depth = 60.0 + 40.0 * k + 20.0 * (rng.signed() + 1.0) / 2.0;
            let (y, target, theta) = if north {
                (310.0 + depth, (60.0 + 60.0 * k, 120.0), -90.0)
            } else {
                (290.0 - depth, (100.0 + 80.0 * k, 500.0), 90.0)
            };
            let cfg = config(i as u32, map.clone(), goal(GoalKind::Point, Some(target)), params, seed * 31 + i as u64);
            bodies.push(body::<A>(cfg, Pose { x, y, theta: theta + 40.0 * rng.signed() }));
        }
        bodies
    }

    /// [`door_counterflow`] with someone standing beside the passage's north mouth, as a robot
    /// waits by a door: a body that never acts, at a spot drawn from `seed` 0-25 px beyond either
    /// side of the mouth and 12-35 px from the wall (so it narrows the way in without closing it).
    pub fn door_past_someone_standing<A: Agent + 'static>(
        seed: u64,
        per_side: usize,
        params: &[(&str, &str)],
        ticks: u64,
    ) -> Report {
        let mut rng = sds_sdk::kernel::SplitMix64::new(seed);
        let mut bodies = door_walkers::<A>(&mut rng, seed, per_side, params);
        let beside = 12.5 * (rng.signed() + 1.0);
        let x = if rng.signed() < 0.0 { 240.0 - beside } else { 290.0 + beside };
        let y = 310.0 + 10.0 + 12.0 + 11.5 * (rng.signed() + 1.0);
        let still: super::Policy = Box::new(|_| (0.0, 0.0));
        let pose = Pose { x, y, theta: 180.0 * rng.signed() };
        bodies.push(Body { policy: still, goal: goal(GoalKind::Isolate, None), pose, last: None, arrived: None });
        run(&three_rooms(), &mut bodies, ticks, 15.0)
    }

    /// [`door_past_someone_standing`] with one to three walkers a side, 20 draws each: keeping
    /// clear, nobody ever touches, and as many walkers arrive within 30 s as without it. Returns in
    /// how many of the 60 draws someone touches when the walkers do not keep clear.
    ///
    /// # Panics
    /// When a draw keeping clear has a contact, or fewer walkers arrive keeping clear.
    pub fn never_walks_into_someone_standing_by_a_door<A: Agent + 'static>() -> usize {
        let (mut touched, mut arrived, mut arrived_without) = (0, 0, 0);
        for per_side in 1..=3 {
            for seed in 0..20 {
                let r = door_past_someone_standing::<A>(seed, per_side, &[], 1800);
                assert!(r.min_pair >= 20.0, "{per_side} a side, seed {seed}: closest approach {}", r.min_pair);
                let without = door_past_someone_standing::<A>(seed, per_side, &[("keep_clear", "false")], 1800);
                touched += usize::from(without.min_pair < 20.0);
                arrived += r.arrived.iter().filter(|a| a.is_some()).count();
                arrived_without += without.arrived.iter().filter(|a| a.is_some()).count();
            }
        }
        assert!(arrived >= arrived_without, "{arrived} arrived keeping clear, {arrived_without} without");
        touched
    }

    /// [`door_counterflow`] with giving way, one to three walkers a side, 20 draws each: everyone
    /// arrives within `ticks` and keeps off the walls, and when `no_contact` nobody touches.
    ///
    /// # Panics
    /// When a draw breaks one of those, naming it.
    pub fn counterflow_through_a_door_never_jams<A: Agent + 'static>(ticks: u64, no_contact: bool) {
        for per_side in 1..=3 {
            for seed in 0..20 {
                let r = door_counterflow::<A>(seed, per_side, &[("give_way", "true")], ticks);
                assert!(r.arrived.iter().all(Option::is_some), "{per_side} a side, seed {seed}: {:?}", r.arrived);
                assert!(r.min_wall_gap >= 0.0, "{per_side} a side, seed {seed}: wall gap {}", r.min_wall_gap);
                assert!(
                    !no_contact || r.min_pair >= 20.0,
                    "{per_side} a side, seed {seed}: closest approach {}",
                    r.min_pair
                );
            }
        }
    }

    /// A map that is not the three rooms and has many walls: a forest of 11 x 11 pillars, 10 px
    /// square with 40 px between them, filling the world but for a 35 px border.
    pub fn forest() -> StaticMap {
        let walls = (0..121)
            .map(|k| {
                let (x, y) = (45.0 + (k % 11) as f64 * 50.0, 45.0 + (k / 11) as f64 * 50.0);
                Rect { min: Vec2::new(x, y), max: Vec2::new(x + 10.0, y + 10.0) }
            })
            .collect();
        StaticMap { width: 600.0, height: 600.0, walls, gems: vec![], rooms: vec![] }
    }

    /// Across [`forest`] from corner to corner, four walkers of type `A` at once (two along each
    /// diagonal, from opposite ends), for at most `ticks`.
    pub fn across_a_forest<A: Agent + 'static>(ticks: u64) -> Report {
        let map = forest();
        let trips = [
            ((20.0, 20.0), (580.0, 580.0)),
            ((580.0, 580.0), (20.0, 20.0)),
            ((580.0, 20.0), (20.0, 580.0)),
            ((20.0, 580.0), (580.0, 20.0)),
        ];
        let mut bodies: Vec<Body> = trips
            .iter()
            .enumerate()
            .map(|(i, &(from, to))| {
                let cfg = config(i as u32, map.clone(), goal(GoalKind::Point, Some(to)), &[], i as u64 + 1);
                let theta = (to.1 - from.1).atan2(to.0 - from.0).to_degrees();
                body::<A>(cfg, Pose { x: from.0, y: from.1, theta })
            })
            .collect();
        run(&map, &mut bodies, ticks, 15.0)
    }

    /// [`across_a_forest`]: everyone arrives within a minute, never touching a pillar or each
    /// other, with every action in bounds.
    ///
    /// # Panics
    /// When one of those fails, naming it.
    pub fn walkers_cross_a_forest<A: Agent + 'static>() {
        let r = across_a_forest::<A>(3600);
        assert!(r.actions_ok);
        assert!(r.arrived.iter().all(Option::is_some), "{:?}", r.arrived);
        assert!(r.min_wall_gap >= 0.0, "wall gap {}", r.min_wall_gap);
        assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
    }

    /// Two walkers of type `A` meeting in a corridor `width` px wide and `length` px long between
    /// two open rooms (a map that is not the three rooms), one from each end, `seed` drawing
    /// their spots; with `give_way` as given, for at most `ticks`.
    pub fn corridor_counterflow<A: Agent + 'static>(
        seed: u64,
        length: f64,
        width: f64,
        give_way: bool,
        ticks: u64,
    ) -> Report {
        let (x0, x1) = (300.0 - length / 2.0, 300.0 + length / 2.0);
        let (y0, y1) = (300.0 - width / 2.0, 300.0 + width / 2.0);
        let map = StaticMap {
            width: 600.0,
            height: 600.0,
            walls: vec![
                Rect { min: Vec2::new(x0, 0.0), max: Vec2::new(x1, y0) },
                Rect { min: Vec2::new(x0, y1), max: Vec2::new(x1, 600.0) },
            ],
            gems: vec![],
            rooms: vec![],
        };
        let flag = give_way.to_string();
        let params = [("give_way", flag.as_str())];
        let mut rng = sds_sdk::kernel::SplitMix64::new(seed);
        let mut spot = |x: f64| (x + 20.0 * rng.signed(), 300.0 + 60.0 * rng.signed());
        let (a, b) = (spot(x0 / 2.0), spot((x1 + 600.0) / 2.0));
        let mut bodies = vec![
            body::<A>(
                config(0, map.clone(), goal(GoalKind::Point, Some((560.0, 300.0))), &params, seed * 2 + 1),
                Pose { x: a.0, y: a.1, theta: 0.0 },
            ),
            body::<A>(
                config(1, map.clone(), goal(GoalKind::Point, Some((40.0, 300.0))), &params, seed * 2 + 2),
                Pose { x: b.0, y: b.1, theta: 180.0 },
            ),
        ];
        run(&map, &mut bodies, ticks, 15.0)
    }

    /// [`corridor_counterflow`] with giving way through corridors of 200 x 40, 300 x 45 and
    /// 100 x 55 px, 10 draws each: both walkers arrive within 40 s, and when `no_contact` they
    /// never touch. Returns how many of 10 draws through `without` (length, width) leave someone
    /// short of their goal when the walkers do not give way.
    ///
    /// # Panics
    /// When a draw with giving way breaks one of those, naming it.
    pub fn corridors_never_jam<A: Agent + 'static>(no_contact: bool, without: (f64, f64)) -> usize {
        for (length, width) in [(200.0, 40.0), (300.0, 45.0), (100.0, 55.0)] {
            for seed in 0..10 {
                let r = corridor_counterflow::<A>(seed, length, width, true, 2400);
                assert!(r.arrived.iter().all(Option::is_some), "{length} x {width}, seed {seed}: {:?}", r.arrived);
                assert!(
                    !no_contact || r.min_pair >= 20.0,
                    "{length} x {width}, seed {seed}: closest approach {}",
                    r.min_pair
                );
            }
        }
        (0..10)
            .filter(|&seed| {
                corridor_counterflow::<A>(seed, without.0, without.1, false, 2400).arrived.iter().any(Option::is_none)
            })
            .count()
    }
}
