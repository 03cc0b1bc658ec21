//! Closed-loop runs of the agent in a tiny native simulator of the unicycle with wall stops.

use sds_rrt_mpc::RrtMpc;
use sds_sdk::{
    Agent, Config, Gem, GemColor, Goal, GoalKind, GoalRules, Kinematics, Motion, Observation, Other, Pose, Rect,
    StaticMap, Vec2,
};

const RADIUS: f64 = 10.0;

fn rect(x: f64, y: f64, w: f64, h: f64) -> Rect {
    Rect { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) }
}

fn three_rooms() -> StaticMap {
    StaticMap {
        width: 600.0,
        height: 600.0,
        walls: vec![rect(0.0, 290.0, 240.0, 20.0), rect(360.0, 290.0, 240.0, 20.0), rect(290.0, 0.0, 20.0, 310.0)],
        gems: vec![
            Gem { color: GemColor::Green, position: Vec2::new(150.0, 500.0), radius: 8.0 },
            Gem { color: GemColor::Blue, position: Vec2::new(70.0, 220.0), radius: 8.0 },
            Gem { color: GemColor::Red, position: Vec2::new(520.0, 80.0), radius: 8.0 },
        ],
        rooms: vec![],
    }
}

fn rules() -> GoalRules {
    GoalRules {
        reach_distance: 15.0,
        isolate_distance: 150.0,
        isolate_hold: 180,
        socialize_distance: 50.0,
        socialize_hold: 180,
        personal_space: 40.0,
    }
}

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
}

/// Runs the agent from `start` with `others` standing still, for at most `ticks` ticks. A move
/// that would bring the disc within its radius of a wall is a touch, and the disc then stops.
fn simulate(agent: &mut RrtMpc, map: &StaticMap, start: Pose, goal: Goal, others: &[Other], ticks: u64) -> Run {
    let mut pose = start;
    let mut last = None;
    let mut run = Run {
        reached_at: None,
        touched_wall_at: None,
        out_of_bounds_action: None,
        closest_wall: f64::INFINITY,
        end: start.position(),
    };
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
        let (s, c) = pose.theta.to_radians().sin_cos();
        let next = Vec2::new(pose.x + v * c, pose.y + v * s);
        if wall_gap(map, next) < RADIUS {
            run.touched_wall_at.get_or_insert(tick);
        } else {
            pose.x = next.x;
            pose.y = next.y;
        }
        pose.theta = sds_sdk::wrap_degrees(pose.theta + w);
        last = Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: v, v_r: w }));
        run.closest_wall = run.closest_wall.min(wall_gap(map, pose.position()));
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
fn east_room_start_goes_through_the_other_passage() {
    check_reaches(7, Pose { x: 400.0, y: 100.0, theta: 0.0 }, green(), &[]);
}

#[test]
fn walks_round_a_standing_agent_on_the_straight_line() {
    let goal = Goal { kind: GoalKind::Point, target: Some(Vec2::new(200.0, 150.0)) };
    let blocker = Other {
        id: 9,
        pose: Pose { x: 150.0, y: 150.0, theta: 0.0 },
        last_action: Some(Motion::Unicycle(sds_sdk::UnicycleAction { v_p: 0.0, v_r: 0.0 })),
        radius: RADIUS,
        ghost: true,
        goal: None,
    };
    let mut agent = RrtMpc::init(config(3, goal, &[])).expect("init");
    let start = Pose { x: 80.0, y: 150.0, theta: 0.0 };
    let mut pose = start;
    let mut closest = f64::INFINITY;
    let mut reached = false;
    for tick in 0..900 {
        let obs = Observation {
            tick,
            pose,
            last_action: None,
            goal,
            goal_progress: 0.0,
            others: vec![blocker],
            keys: vec![],
        };
        let (v, w) = agent.act(&obs).as_unicycle().expect("unicycle");
        let (s, c) = pose.theta.to_radians().sin_cos();
        pose = Pose { x: pose.x + v * c, y: pose.y + v * s, theta: sds_sdk::wrap_degrees(pose.theta + w) };
        closest = closest.min(pose.position().distance(blocker.pose.position()));
        if pose.position().distance(Vec2::new(200.0, 150.0)) <= 15.0 {
            reached = true;
            break;
        }
    }
    assert!(reached, "did not get past the standing agent, ended at {pose:?}");
    assert!(closest >= 2.0 * RADIUS, "touched the standing agent: closest centre distance {closest}");
}

#[test]
fn unknown_predictor_refuses_to_play() {
    let err = RrtMpc::init(config(0, green(), &[("predictor", "crystal-ball")])).err();
    assert_eq!(err.as_deref(), Some("unknown predictor `crystal-ball`; known: cv, rnn"));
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
