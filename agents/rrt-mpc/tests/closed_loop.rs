//! Closed-loop runs of the agent in a tiny native simulator of the unicycle with wall stops.

use sds_rrt_mpc::RrtMpc;
use sds_sdk::{Agent, Config, Goal, GoalKind, Kinematics, Motion, Observation, Other, Pose, StaticMap, Vec2};
// The walkers' test map and rules: the same three rooms, gems and goal rules as the scenarios.
use sds_walker::testing::{rules, three_rooms};

const RADIUS: f64 = 10.0;

fn config(seed: u64, goal: Goal, params: &[(&str, &str)]) -> Config {
    Config {
        id: 0,
        name: "robot".into(),
        kinematics: Kinematics::Unicycle,
        radius: RADIUS,
        goal,
        map: three_rooms(),
        rules: rules(),
        params: params.iter().map(|(k, v)| ((*k).to_owned(), (*v).to_owned())).collect(),
        seed,
        assets: vec![],
        dt: 1.0 / 60.0,
        time_limit: 1800,
    }
}

/// Distance from `p` to the nearest wall or bound.
fn wall_gap(map: &StaticMap, p: Vec2) -> f64 {
    let walls = map.walls.iter().map(|w| {
        let dx = (w.min.x - p.x).max(0.0).max(p.x - w.max.x);
        let dy = (w.min.y - p.y).max(0.0).max(p.y - w.max.y);
        dx.hypot(dy)
    });
    walls.fold(p.x.min(p.y).min(map.width - p.x).min(map.height - p.y), f64::min)
}

/// What a closed-loop run did.
#[derive(Debug)]
struct Run {
    reached_at: Option<u64>,
    touched_wall_at: Option<u64>,
    out_of_bounds_action: Option<(f64, f64)>,
    closest_wall: f64,
    end: Vec2,
    /// Ticks in the longest stretch during which the disc stood frozen: every tick of it ends a
    /// window of [`FREEZE_WINDOW`] ticks over which it moved under 3 px and turned under 10°.
    longest_freeze: u64,
}

impl Run {
    /// A run that has not begun, from `start`.
    fn from(start: Pose) -> Self {
        Run {
            reached_at: None,
            touched_wall_at: None,
            out_of_bounds_action: None,
            closest_wall: f64::INFINITY,
            end: start.position(),
            longest_freeze: 0,
        }
    }
}

/// See [`Run::longest_freeze`].
const FREEZE_WINDOW: usize = 90;

/// Runs the agent from `start` with `others` standing still, for at most `ticks` ticks. A move
/// that would bring the disc within its radius of a wall is a touch, and the disc then stops.
fn simulate(agent: &mut RrtMpc, map: &StaticMap, start: Pose, goal: Goal, others: &[Other], ticks: u64) -> Run {
    let mut pose = start;
    let mut last = None;
    let mut run = Run::from(start);
    let mut poses = vec![start];
    let mut freeze = 0;
    for tick in 0..ticks {
        let obs = Observation {
            tick,
            pose,
            last_action: last,
            goal,
            goal_progress: 0.0,
            others: others.to_vec(),
            keys: vec![],
        };
        let action = agent.act(&obs);
        let (v, w) = action.as_unicycle().expect("a unicycle action");
        if !(v.abs() <= 2.0 && w.abs() <= 2.0) {
            run.out_of_bounds_action.get_or_insert((v, w));
        }
        let (v, w) = (v.clamp(-2.0, 2.0), w.clamp(-2.0, 2.0));
        // The simulator's own eq. 6 tick, from the shared kernel.
        let ((dx, dy), theta) = sds_sdk::kernel::unicycle_step(pose.theta, v, w);
        let next = Vec2::new(pose.x + dx, pose.y + dy);
        if wall_gap(map, next) < RADIUS {
            run.touched_wall_at.get_or_insert(tick);
        } else {
            pose.x = next.x;
            pose.y = next.y;
        }
        pose.theta = theta;
        last = Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: v, v_r: w }));
        run.closest_wall = run.closest_wall.min(wall_gap(map, pose.position()));
        poses.push(pose);
        if let Some(&then) = poses.len().checked_sub(FREEZE_WINDOW + 1).map(|i| &poses[i]) {
            let turned = sds_sdk::wrap_degrees(pose.theta - then.theta);
            freeze =
                if pose.position().distance(then.position()) < 3.0 && turned.abs() < 10.0 { freeze + 1 } else { 0 };
            run.longest_freeze = run.longest_freeze.max(freeze);
        }
        if let Some(t) = goal.target
            && pose.position().distance(t) <= 15.0
        {
            run.reached_at = Some(tick + 1);
            break;
        }
    }
    run.end = pose.position();
    run
}

fn green() -> Goal {
    Goal { kind: GoalKind::GreenGem, target: Some(Vec2::new(150.0, 500.0)) }
}

fn check_reaches(seed: u64, start: Pose, goal: Goal, others: &[Other]) -> Run {
    let mut agent = RrtMpc::init(config(seed, goal, &[])).expect("init");
    let run = simulate(&mut agent, &three_rooms(), start, goal, others, 1800);
    assert!(run.reached_at.is_some(), "seed {seed}: did not reach the goal: {run:?}");
    assert!(run.touched_wall_at.is_none(), "seed {seed}: touched a wall: {run:?}");
    assert!(run.out_of_bounds_action.is_none(), "seed {seed}: action out of bounds: {run:?}");
    run
}

#[test]
fn paper_fig3_reaches_the_green_gem_for_50_seeds_without_touching_a_wall() {
    let start = Pose { x: 100.0, y: 150.0, theta: 90.0 };
    let mut times = Vec::new();
    for seed in 0..50 {
        times.push(check_reaches(seed, start, green(), &[]).reached_at.unwrap_or(0));
    }
    times.sort_unstable();
    // Shortest path 444 px at 2 px/tick is 222 ticks; a tracking planner should be within 1.6x.
    assert!(times[25] < 360, "median time to goal {} ticks: {times:?}", times[25]);
}

#[test]
fn the_route_forecast_reaches_the_green_gem_without_touching_a_wall() {
    let start = Pose { x: 100.0, y: 150.0, theta: 90.0 };
    // Someone heading for the green gem stands by the west passage: routed, but standing.
    let by_the_door = Other { goal: Some(GoalKind::GreenGem), ..standing(1, 200.0, 200.0) };
    for hedge in ["false", "true"] {
        for seed in 0..8 {
            let params = [("predictor", "route"), ("route_hedge", hedge)];
            let mut agent = RrtMpc::init(config(seed, green(), &params)).expect("init");
            let run = simulate(&mut agent, &three_rooms(), start, green(), &[by_the_door], 1800);
            assert!(run.reached_at.is_some(), "hedge {hedge}, seed {seed}: did not reach the goal: {run:?}");
            assert!(run.touched_wall_at.is_none(), "hedge {hedge}, seed {seed}: touched a wall: {run:?}");
        }
    }
}

/// Runs the agent from `start` to the green gem among `walkers` who really keep their action
/// (the test simulator moves them, through walls), so a constant-velocity forecast of them is
/// exact: when it reached the goal, its closest approach to any of them (centre to centre), and
/// on how many ticks its debug output showed a space-time plan.
fn among_walkers(agent: &mut RrtMpc, start: Pose, walkers: &[(Pose, f64)], ticks: u64) -> (Run, f64, usize) {
    let map = three_rooms();
    let mut others: Vec<(Pose, f64)> = walkers.to_vec();
    let (mut pose, mut last) = (start, None);
    let (mut closest, mut planned) = (f64::INFINITY, 0);
    let mut run = Run::from(start);
    for tick in 0..ticks {
        let seen = others
            .iter()
            .enumerate()
            .map(|(i, &(p, v))| Other {
                pose: p,
                last_action: Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: v, v_r: 0.0 })),
                ..standing(i as u32 + 1, 0.0, 0.0)
            })
            .collect();
        let obs = Observation {
            tick,
            pose,
            last_action: last,
            goal: green(),
            goal_progress: 0.0,
            others: seen,
            keys: vec![],
        };
        let action = agent.act(&obs);
        planned += usize::from(action.debug.iter().any(|d| d.label == "space-time"));
        let (v, w) = action.as_unicycle().expect("a unicycle action");
        if !(v.abs() <= 2.0 && w.abs() <= 2.0) {
            run.out_of_bounds_action.get_or_insert((v, w));
        }
        let ((dx, dy), theta) = sds_sdk::kernel::unicycle_step(pose.theta, v.clamp(-2.0, 2.0), w.clamp(-2.0, 2.0));
        let next = Vec2::new(pose.x + dx, pose.y + dy);
        if wall_gap(&map, next) < RADIUS {
            run.touched_wall_at.get_or_insert(tick);
        } else {
            (pose.x, pose.y) = (next.x, next.y);
        }
        pose.theta = theta;
        last = Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: v, v_r: w }));
        for (p, v) in &mut others {
            let ((dx, dy), _) = sds_sdk::kernel::unicycle_step(p.theta, *v, 0.0);
            (p.x, p.y) = (p.x + dx, p.y + dy);
            closest = closest.min(p.position().distance(pose.position()));
        }
        if pose.position().distance(Vec2::new(150.0, 500.0)) <= 15.0 {
            run.reached_at = Some(tick + 1);
            break;
        }
    }
    run.end = pose.position();
    (run, closest, planned)
}

#[test]
fn the_space_time_search_lets_walkers_cross_and_reaches_the_green_gem_without_touching_anyone() {
    let start = Pose { x: 100.0, y: 150.0, theta: 90.0 };
    // Two people cross the way to the west passage, one of them later along the route the
    // robot takes, so walking the path at top speed would meet them.
    let walkers = [(Pose { x: 300.0, y: 230.0, theta: 180.0 }, 1.2), (Pose { x: 170.0, y: 420.0, theta: -60.0 }, 1.0)];
    for seed in 0..6 {
        let mut agent = RrtMpc::init(config(seed, green(), &[("space_time", "180")])).expect("init");
        let (run, closest, planned) = among_walkers(&mut agent, start, &walkers, 1800);
        assert!(run.reached_at.is_some(), "seed {seed}: did not reach the goal: {run:?}");
        assert!(run.touched_wall_at.is_none() && run.out_of_bounds_action.is_none(), "seed {seed}: {run:?}");
        assert!(closest >= 2.0 * RADIUS, "seed {seed}: a contact, {closest:.2} px centre to centre");
        assert!(planned > 0, "seed {seed}: the search never led");
    }
    // Off, nothing shows a space-time plan.
    let mut agent = RrtMpc::init(config(0, green(), &[])).expect("init");
    assert_eq!(among_walkers(&mut agent, start, &walkers, 1800).2, 0);
}

#[test]
fn east_room_start_goes_through_the_other_passage() {
    check_reaches(7, Pose { x: 400.0, y: 100.0, theta: 0.0 }, green(), &[]);
}

/// Starts spread over the west room, with headings all round, from a fixed linear congruential
/// sequence.
fn west_room_starts(n: usize) -> Vec<Pose> {
    let mut state = 12345u64;
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| Pose { x: 15.0 + 260.0 * next(), y: 15.0 + 260.0 * next(), theta: -180.0 + 360.0 * next() })
        .collect()
}

/// In an empty world nothing is a reason to stand. RRT* plans over several ticks from where the
/// disc stood when it began, and a path that led back there first froze one crossing in ten for
/// about 3 s (until the stuck check replanned), in the middle of the room as often as at the
/// passage: the MPC found "turn a little, wait a step, then go" again every tick.
#[test]
fn never_freezes_on_the_way_through_an_empty_world() {
    let map = three_rooms();
    for (seed, start) in west_room_starts(40).into_iter().enumerate() {
        let seed = seed as u64;
        let mut agent = RrtMpc::init(config(seed, green(), &[])).expect("init");
        let run = simulate(&mut agent, &map, start, green(), &[], 1800);
        assert!(run.reached_at.is_some(), "seed {seed} from {start:?}: did not reach the goal: {run:?}");
        assert!(run.longest_freeze == 0, "seed {seed} from {start:?}: stood frozen: {run:?}");
    }
}

/// With no path to follow, the disc can only stand while RRT* grows its tree: grown in batches
/// like a replan's (the default), it stands for six ticks; with `quick_start` the first tree grows
/// in the first tick and the disc is under way (driving or turning) from it.
#[test]
fn quick_start_plans_its_first_path_on_the_first_tick() {
    // West of x = 200 the straight line to the gem runs into the wall, so each start needs RRT*.
    let starts = west_room_starts(30).into_iter().filter(|s| s.x < 200.0).take(10);
    for (seed, start) in starts.enumerate() {
        for (params, moves_at) in [(&[("quick_start", "true")][..], 0), (&[][..], 6)] {
            let mut agent = RrtMpc::init(config(seed as u64, green(), params)).expect("init");
            let first = (0..20u64)
                .find(|&tick| {
                    let obs = Observation {
                        tick,
                        pose: start,
                        last_action: None,
                        goal: green(),
                        goal_progress: 0.0,
                        others: vec![],
                        keys: vec![],
                    };
                    agent.act(&obs).as_unicycle().is_some_and(|(v, w)| v != 0.0 || w != 0.0)
                })
                .expect("under way within 20 ticks");
            assert_eq!(first, moves_at, "seed {seed} from {start:?} with {params:?}");
        }
    }
}

/// Someone standing still at `(x, y)`, as a ghost whose goal is hidden.
fn standing(id: u32, x: f64, y: f64) -> Other {
    Other {
        id,
        pose: Pose { x, y, theta: 0.0 },
        last_action: Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: 0.0, v_r: 0.0 })),
        radius: RADIUS,
        ghost: true,
        goal: None,
    }
}

/// Drives the agent from `start` towards the point `to` among `others` (who stand still) for at
/// most `ticks`: whether it got within 15 px, the closest centre distance to any of them, its
/// closest gap to a wall, and where it ended.
fn drive_among(agent: &mut RrtMpc, start: Pose, to: Vec2, others: &[Other], ticks: u64) -> (bool, f64, f64, Pose) {
    let goal = Goal { kind: GoalKind::Point, target: Some(to) };
    let map = three_rooms();
    let mut pose = start;
    let (mut closest, mut wall) = (f64::INFINITY, f64::INFINITY);
    for tick in 0..ticks {
        let obs = Observation {
            tick,
            pose,
            last_action: None,
            goal,
            goal_progress: 0.0,
            others: others.to_vec(),
            keys: vec![],
        };
        let (v, w) = agent.act(&obs).as_unicycle().expect("unicycle");
        let ((dx, dy), theta) = sds_sdk::kernel::unicycle_step(pose.theta, v, w);
        pose = Pose { x: pose.x + dx, y: pose.y + dy, theta };
        for o in others {
            closest = closest.min(pose.position().distance(o.pose.position()));
        }
        wall = wall.min(wall_gap(&map, pose.position()) - RADIUS);
        if pose.position().distance(to) <= 15.0 {
            return (true, closest, wall, pose);
        }
    }
    (false, closest, wall, pose)
}

#[test]
fn walks_round_a_standing_agent_on_the_straight_line() {
    let to = Vec2::new(200.0, 150.0);
    let goal = Goal { kind: GoalKind::Point, target: Some(to) };
    let mut agent = RrtMpc::init(config(3, goal, &[])).expect("init");
    let start = Pose { x: 80.0, y: 150.0, theta: 0.0 };
    let (reached, closest, _, end) = drive_among(&mut agent, start, to, &[standing(9, 150.0, 150.0)], 900);
    assert!(reached, "did not get past the standing agent, ended at {end:?}");
    assert!(closest >= 2.0 * RADIUS, "touched the standing agent: closest centre distance {closest}");
}

#[test]
fn an_unknown_parameter_refuses_to_play_naming_it() {
    let err = RrtMpc::init(config(0, green(), &[("wall_strid", "3")])).err().unwrap_or_default();
    assert!(
        err.starts_with(
            "params.wall_strid: unknown parameter (known: blind_ghosts, causal_ghosts, clearance, closing_escape,"
        ),
        "{err}"
    );
}

/// The list of known parameters is the list the code reads: every `"name"` passed to the
/// parameter readers in the source, no more and no fewer.
#[test]
fn the_known_parameters_are_exactly_those_the_code_reads() {
    let source = include_str!("../src/lib.rs");
    let mut read: Vec<&str> = Vec::new();
    for pattern in ["(config, \"", "(&config, \"", "config.param(\""] {
        for (i, _) in source.match_indices(pattern) {
            let rest = &source[i + pattern.len()..];
            read.push(&rest[..rest.find('"').unwrap_or(0)]);
        }
    }
    read.sort_unstable();
    read.dedup();
    let mut known = sds_rrt_mpc::PARAMETERS.to_vec();
    known.sort_unstable();
    assert_eq!(read, known);
}

#[test]
fn unknown_predictor_refuses_to_play() {
    let err = RrtMpc::init(config(0, green(), &[("predictor", "crystal-ball")])).err();
    assert_eq!(
        err.as_deref(),
        Some("parameter `predictor`: unknown predictor `crystal-ball`; known: cv, route, rnn, oracle")
    );
}

#[test]
fn bad_numbers_refuse_to_play_naming_the_parameter() {
    for (key, value, says) in [
        ("preset", "lazy", "parameter `preset`: unknown preset `lazy`; known: social, faithful"),
        ("q_c", "-1", "parameter `q_c`: -1 must be a finite number at least 0"),
        ("w_track", "nan", "parameter `w_track`: NaN must be a finite number at least 0"),
        ("kappa", "0", "parameter `kappa`: 0 must be a finite number above 0"),
        ("horizon", "0", "parameter `horizon`: 0 must be at least 1"),
        (
            "horizon",
            "60",
            "parameter `horizon`: 60 steps × 6 ticks = 360 ticks is longer than the `cv` forecast of 300 ticks",
        ),
        ("margin", "-2", "parameter `margin`: -2 must be a finite number at least 0"),
        ("slow_margin", "-1", "parameter `slow_margin`: -1 must be a finite number at least 0"),
        ("slow_growth", "inf", "parameter `slow_growth`: inf must be a finite number at least 0"),
        ("wall_stride", "0", "parameter `wall_stride`: 0 must be at least 1"),
        ("qp_tolerance", "0", "parameter `qp_tolerance`: 0 must be a finite number above 0"),
        ("qp_tolerance", "0.5", "parameter `qp_tolerance`: 0.5 must be at most 0.01"),
        ("warm_shift", "yes", "parameter `warm_shift`: cannot parse `yes`"),
        ("blind_ghosts", "maybe", "parameter `blind_ghosts`: cannot parse `maybe`"),
        ("route_hedge", "1", "parameter `route_hedge`: cannot parse `1`"),
        ("space_time", "-9", "parameter `space_time`: cannot parse `-9`"),
        ("space_time", "100", "parameter `space_time`: 100 ticks must be a multiple of the search's step, 9"),
        ("space_time", "306", "parameter `space_time`: 306 ticks must be at most 300 (5 s, the longest forecast)"),
        ("space_time_gap", "-1", "parameter `space_time_gap`: -1 must be a finite number at least 0"),
        ("space_time_growth", "nan", "parameter `space_time_growth`: NaN must be a finite number at least 0"),
        (
            "hold_standing",
            "601",
            "parameter `hold_standing`: 601 ticks must be at most 600 (10 s of history per neighbour)",
        ),
    ] {
        let err = RrtMpc::init(config(0, green(), &[(key, value)])).err();
        assert_eq!(err.as_deref(), Some(says), "{key} = {value}");
    }
    assert!(RrtMpc::init(config(0, green(), &[("preset", "faithful"), ("horizon", "5")])).is_ok());
}

#[test]
fn rnn_without_weights_or_with_bad_weights_refuses_to_play() {
    let err = RrtMpc::init(config(0, green(), &[("predictor", "rnn")])).err().unwrap_or_default();
    assert!(err.contains("needs model weights"), "{err}");
    let mut c = config(0, green(), &[("predictor", "rnn")]);
    c.assets.push(sds_sdk::Asset { name: "model".into(), data: b"not a model".to_vec() });
    let err = RrtMpc::init(c).err().unwrap_or_default();
    assert!(err.starts_with("asset `model`: "), "{err}");
}

/// The separation's `(margin, growth)` that an agent with `params` (and the shipped GRU when
/// `with_model`) plans with.
fn hard_gap(params: &[(&str, &str)], with_model: bool) -> (f64, f64) {
    let mut c = config(0, green(), params);
    if with_model {
        with_the_shipped_model(&mut c);
    }
    let agent = RrtMpc::init(c).expect("init");
    let s = agent.mpc_config().separation.as_ref().expect("the social preset separates");
    (s.margin, s.growth)
}

/// Gives the agent's config the shipped goal-conditioned GRU as its model asset.
fn with_the_shipped_model(c: &mut Config) {
    let model = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/weights/predictor/conditioned.safetensors"
    ))
    .expect("the shipped conditioned model");
    c.assets.push(sds_sdk::Asset { name: "model".into(), data: model });
}

/// The GRU forecasts 60 ticks; a search of 90 reads its forecast on, each neighbour holding
/// its last predicted action, and leads the robot across the walkers to the gem.
#[test]
fn a_space_time_search_past_the_learned_forecast_reads_it_on_and_leads() {
    let start = Pose { x: 100.0, y: 150.0, theta: 90.0 };
    let walkers = [(Pose { x: 300.0, y: 230.0, theta: 180.0 }, 1.2), (Pose { x: 170.0, y: 420.0, theta: -60.0 }, 1.0)];
    for seed in 0..3 {
        let mut c = config(seed, green(), &[("predictor", "rnn"), ("space_time", "90")]);
        with_the_shipped_model(&mut c);
        let mut agent = RrtMpc::init(c).expect("a 90-tick search with the 60-tick GRU plays");
        let (run, closest, planned) = among_walkers(&mut agent, start, &walkers, 1800);
        assert!(run.reached_at.is_some(), "seed {seed}: did not reach the goal: {run:?}");
        assert!(run.touched_wall_at.is_none() && run.out_of_bounds_action.is_none(), "seed {seed}: {run:?}");
        assert!(closest >= 2.0 * RADIUS, "seed {seed}: a contact, {closest:.2} px centre to centre");
        assert!(planned > 0, "seed {seed}: the search never led");
    }
    let mut c = config(0, green(), &[("predictor", "rnn"), ("space_time", "306")]);
    with_the_shipped_model(&mut c);
    assert_eq!(
        RrtMpc::init(c).err().as_deref(),
        Some("parameter `space_time`: 306 ticks must be at most 300 (5 s, the longest forecast)")
    );
}

#[test]
fn a_learned_forecast_keeps_the_wider_hard_gap_unless_the_scenario_sets_it() {
    assert_eq!(hard_gap(&[], false), (3.0, 1.0), "constant velocity");
    assert_eq!(hard_gap(&[("predictor", "rnn")], true), (6.0, 4.0), "the GRU");
    assert_eq!(hard_gap(&[("predictor", "rnn"), ("margin", "3"), ("growth", "1")], true), (3.0, 1.0));
    assert_eq!(hard_gap(&[("margin", "6"), ("growth", "4")], false), (6.0, 4.0));
    assert!(RrtMpc::init(config(0, green(), &[("preset", "faithful")])).unwrap().mpc_config().separation.is_none());
}

#[test]
fn debug_shows_the_plan_and_one_prediction_per_neighbour() {
    let mut agent = RrtMpc::init(config(1, green(), &[])).expect("init");
    let other = |id, x| Other {
        id,
        pose: Pose { x, y: 100.0, theta: 0.0 },
        last_action: None,
        radius: RADIUS,
        ghost: true,
        goal: None,
    };
    let mut obs = Observation {
        tick: 0,
        pose: Pose { x: 100.0, y: 150.0, theta: 90.0 },
        last_action: None,
        goal: green(),
        goal_progress: 0.0,
        others: vec![other(1, 50.0), other(2, 200.0)],
        keys: vec![],
    };
    let mut action = agent.act(&obs);
    while action.debug.is_empty() && obs.tick < 20 {
        obs.tick += 1;
        action = agent.act(&obs);
    }
    let labels: Vec<&str> = action.debug.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, vec!["plan", "prediction", "prediction", "mpc"]);
    let plan = &action.debug[0].points;
    assert!(plan.len() >= 3, "the plan bends through the passage: {plan:?}");
    assert!(plan.last().is_some_and(|p| p.distance(Vec2::new(150.0, 500.0)) < 1e-6));
}

#[test]
fn isolate_walks_away_from_a_crowd() {
    let goal = Goal { kind: GoalKind::Isolate, target: None };
    let crowd: Vec<Other> = (0..4)
        .map(|i| Other {
            id: i,
            pose: Pose { x: 120.0 + 15.0 * f64::from(i), y: 450.0, theta: 0.0 },
            last_action: None,
            radius: RADIUS,
            ghost: true,
            goal: None,
        })
        .collect();
    let mut agent = RrtMpc::init(config(5, goal, &[])).expect("init");
    let run = simulate(&mut agent, &three_rooms(), Pose { x: 150.0, y: 400.0, theta: 0.0 }, goal, &crowd, 900);
    let clearance = crowd.iter().map(|o| o.pose.position().distance(run.end)).fold(f64::INFINITY, f64::min);
    assert!(clearance >= 150.0, "still only {clearance} px from the crowd at {:?}", run.end);
    assert!(run.touched_wall_at.is_none(), "{run:?}");
}

#[test]
fn socialize_stops_near_someone_without_touching() {
    let goal = Goal { kind: GoalKind::Socialize, target: None };
    let friend = Other {
        id: 4,
        pose: Pose { x: 450.0, y: 450.0, theta: 0.0 },
        last_action: None,
        radius: RADIUS,
        ghost: true,
        goal: None,
    };
    let mut agent = RrtMpc::init(config(6, goal, &[])).expect("init");
    let run = simulate(&mut agent, &three_rooms(), Pose { x: 150.0, y: 400.0, theta: 0.0 }, goal, &[friend], 900);
    let d = friend.pose.position().distance(run.end);
    assert!(d < 50.0 && d > 2.0 * RADIUS, "ended {d} px from the friend at {:?}", run.end);
}

/// Two people standing shoulder to shoulder across the straight line, 10 px apart (too narrow
/// to pass between), with the given `standing_speed`: whether the agent got round them, how close
/// it came to either, and where it ended.
fn round_a_standing_pair(standing_speed: &str) -> (bool, f64, f64, Pose) {
    let to = Vec2::new(240.0, 150.0);
    let goal = Goal { kind: GoalKind::Point, target: Some(to) };
    let mut agent = RrtMpc::init(config(5, goal, &[("standing_speed", standing_speed)])).expect("init");
    let start = Pose { x: 60.0, y: 150.0, theta: 0.0 };
    drive_among(&mut agent, start, to, &[standing(8, 160.0, 135.0), standing(9, 160.0, 165.0)], 1200)
}

// With `standing_speed = 0` (no routing round people) the MPC alone queues behind the pair at
// x = 132 for the whole 20 s: the horizon of one second sees no way round a 50 px barrier.
#[test]
fn replans_round_people_standing_across_the_path() {
    let (reached, closest, _, end) = round_a_standing_pair("0.2");
    assert!(reached, "did not get round the standing pair, ended at {end:?}");
    assert!(closest >= 2.0 * RADIUS, "touched a standing person: closest centre distance {closest}");
}

/// From the west room through the west passage into the north room, with someone standing in
/// the passage's west half at `person`, under the given parameters: whether the agent got
/// through, its closest centre distance to them, its closest gap to a wall, and where it ended.
fn through_a_half_blocked_passage(person: Vec2, params: &[(&str, &str)]) -> (bool, f64, f64, Pose) {
    let to = Vec2::new(265.0, 420.0);
    let goal = Goal { kind: GoalKind::Point, target: Some(to) };
    let mut agent = RrtMpc::init(config(11, goal, params)).expect("init");
    let start = Pose { x: 262.0, y: 200.0, theta: 90.0 };
    drive_among(&mut agent, start, to, &[standing(4, person.x, person.y)], 1200)
}

// Someone standing in the west passage (x 240..290), 4-12 px from its west end, leaves 28-36 px
// between them and the east wall: room for the disc with the separation's 2 px from someone
// standing, but the safety filter stepped in at 3 px from anyone, so the agent stood before the
// passage for as long as they did (20 s here). With the filter at the separation's own gap it
// gets through from 13 of these 15 spots (the two left: 8 px from the end, where it still waits)
// without touching them or a wall (docs/RESULTS.md, "Seventh round").
#[test]
fn gets_past_someone_standing_in_a_passage() {
    let spots: Vec<Vec2> = [244.0, 246.0, 248.0, 250.0, 252.0]
        .iter()
        .flat_map(|&x| [295.0, 300.0, 305.0].map(|y| Vec2::new(x, y)))
        .collect();
    let mut through = 0;
    for &person in &spots {
        let (reached, closest, wall, _) = through_a_half_blocked_passage(person, &[]);
        through += usize::from(reached);
        assert!(closest >= 2.0 * RADIUS, "person at {person:?}: touched them, closest centre distance {closest}");
        assert!(wall >= 0.0, "person at {person:?}: touched a wall, gap {wall}");
    }
    assert!(through >= 13, "through from {through} of {} spots", spots.len());
    let off = [("filter_margins", "false")];
    let before = spots.iter().step_by(3).filter(|&&p| through_a_half_blocked_passage(p, &off).0).count();
    assert_eq!(before, 0, "the filter at 3 px got through from {before} spots: the scene shows nothing");
}

/// The planner's forecast of `other` after it has been observed standing for `ticks` ticks with
/// a visible goal, through the goal-conditioned GRU.
fn forecast_of_someone_standing(ticks: u64, hold: &str) -> Vec<Vec2> {
    let mut c = config(2, green(), &[("predictor", "rnn"), ("hold_standing", hold)]);
    with_the_shipped_model(&mut c);
    let mut agent = RrtMpc::init(c).expect("init");
    let mut other = standing(3, 120.0, 400.0);
    other.ghost = false;
    other.goal = Some(GoalKind::Socialize);
    let mut last = Vec::new();
    for tick in 0..ticks {
        let obs = Observation {
            tick,
            pose: Pose { x: 100.0, y: 150.0, theta: 90.0 },
            last_action: None,
            goal: green(),
            goal_progress: 0.0,
            others: vec![other],
            keys: vec![],
        };
        let action = agent.act(&obs);
        if let Some(p) = action.debug.iter().find(|p| p.label == "prediction") {
            last = p.points.clone();
        }
    }
    last
}

// A learned forecast of someone who has stood for a second is constant velocity (standing on)
// with `hold_standing`; without it the GRU has them drift, and the planner then keeps a
// walker's margins from someone who will not move.
#[test]
fn a_learned_forecast_of_someone_standing_holds_them_still() {
    let at = Vec2::new(120.0, 400.0);
    let held = forecast_of_someone_standing(90, "60");
    assert!(!held.is_empty(), "no forecast of them");
    assert!(held.iter().all(|p| p.distance(at) < 1e-6), "held forecast moves: {held:?}");
    // A window longer than the GRU's own history (61 ticks) still holds: the planner keeps as much
    // history as the hold looks back.
    let long = forecast_of_someone_standing(400, "300");
    assert!(!long.is_empty() && long.iter().all(|p| p.distance(at) < 1e-6), "a 300-tick hold never held: {long:?}");
    let learned = forecast_of_someone_standing(90, "0");
    let drift = learned.iter().map(|p| p.distance(at)).fold(0.0, f64::max);
    assert!(drift > 1.0, "the GRU alone holds them still too (drift {drift} px), so this test shows nothing");
}
