//! Grid moves as macro actions: a move of `step` px is walked at 2 px per tick over
//! `ceil(step / 2)` ticks, walls resolved on every tick, with one decision per move, and the
//! recording replays bit for bit.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;
use sds_core::agent::{ActOutput, AgentConfig, AgentFault, AgentInfo, Controller, KeyAction, KeyEvent, Observation};
use sds_core::dynamics::{Action, GRID_SPEED, GridMove, Pose, Vec2, grid_move_ticks};
use sds_core::episode::Episode;
use sds_core::recording::{RECORDING_VERSION, Recording};
use sds_core::scenario::{Scenario, parse_scenario};

/// Plays `moves` in turn (then `Up`), counting how often it is asked and the keys it is shown.
struct Mover {
    moves: Vec<GridMove>,
    asked: Arc<AtomicUsize>,
    keys: Arc<AtomicUsize>,
}

impl Controller for Mover {
    fn init(&mut self, _: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        Ok(AgentInfo { name: "mover".into(), version: "test".into(), description: "plays grid moves".into() })
    }
    fn act(&mut self, obs: &Observation) -> Result<ActOutput, AgentFault> {
        let n = self.asked.fetch_add(1, Ordering::SeqCst);
        self.keys.fetch_add(obs.keys.len(), Ordering::SeqCst);
        Ok(ActOutput::action(Action::Grid(self.moves.get(n).copied().unwrap_or(GridMove::Up))))
    }
}

/// One human grid agent of `step` px at `start` on a 600 px map with `walls` (TOML rectangles).
fn scenario(step: f64, start: (f64, f64), walls: &str) -> Scenario {
    try_scenario(step, start, walls).expect("the test scenario parses")
}

/// [`scenario`], or `None` when the start is inside a wall.
fn try_scenario(step: f64, start: (f64, f64), walls: &str) -> Option<Scenario> {
    let text = format!(
        r#"
name = "grid_moves"
time_limit = 100.0
[map]
name = "m"
width = 600
height = 600
walls = [{walls}]
[[agents]]
name = "g"
kind = "mover"
human = true
goal = "point"
target = [595, 595]
kinematics = "grid"
grid_step = {step:?}
spawn = {{ at = [{:?}, {:?}] }}
"#,
        start.0, start.1
    );
    parse_scenario(&text, "grid_moves.toml", &|_| None).ok()
}

/// What a run of `ticks` ticks did: every pose, the decisions asked for and the keys delivered.
struct Run {
    poses: Vec<Pose>,
    asked: usize,
    keys: usize,
    recording: Recording,
    wall_contacts: u32,
}

/// Runs `ticks` ticks of `moves` with one key pressed every tick.
fn check_run(s: &Scenario, moves: &[GridMove], ticks: usize) -> Run {
    let (asked, keys) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let mover = Mover { moves: moves.to_vec(), asked: Arc::clone(&asked), keys: Arc::clone(&keys) };
    let mut controllers: Vec<Box<dyn Controller>> = vec![Box::new(mover)];
    let mut ep = Episode::new(s, &[], 1).expect("the agent spawns");
    ep.init(&mut controllers);
    let mut poses = vec![ep.world.bodies()[0].pose];
    let press = KeyEvent { key: sds_core::agent::Key::Up, action: KeyAction::Press };
    for _ in 0..ticks {
        if ep.is_done() {
            break;
        }
        ep.tick(&mut controllers, &mut |_| vec![press]);
        poses.push(ep.world.bodies()[0].pose);
    }
    let wall_contacts = ep.world.live()[0].stats.wall_contacts;
    let recording = ep.result().recordings.remove(0);
    Run { poses, asked: asked.load(Ordering::SeqCst), keys: keys.load(Ordering::SeqCst), recording, wall_contacts }
}

fn check_replays(run: &Run, s: &Scenario) {
    let back = Recording::from_json(&run.recording.to_json(), "mem.json").expect("the recording reads back");
    assert_eq!(back, run.recording);
    assert_eq!(back.verify_replay(&s.map), Ok(()));
}

#[test]
fn a_ten_pixel_move_takes_five_ticks_of_two_pixels_and_one_decision() {
    let s = scenario(10.0, (300.0, 100.0), "");
    let run = check_run(&s, &[GridMove::Up, GridMove::Right], 10);
    let ys: Vec<f64> = run.poses.iter().map(|p| p.y).collect();
    assert_eq!(ys, [100.0, 102.0, 104.0, 106.0, 108.0, 110.0, 110.0, 110.0, 110.0, 110.0, 110.0]);
    assert_eq!(run.poses[10].x, 310.0);
    assert_eq!(run.poses[1].theta, 90.0, "the move faces its direction from its first tick");
    assert_eq!(run.asked, 2);
    // One key per tick: the first decision sees tick 0's, the second ticks 1-5's.
    assert_eq!(run.keys, 6);
    assert_eq!(run.recording.version, RECORDING_VERSION);
    assert_eq!(run.recording.decisions(), 2);
    check_replays(&run, &s);
}

#[test]
fn a_wall_blocks_the_move_on_the_tick_it_is_met() {
    // The wall's lower face is at y = 115, so the disc (radius 10) stops at 105 on the third
    // tick, and the rest of the move presses on for one wall contact.
    let s = scenario(10.0, (300.0, 100.0), "{ x = 250, y = 115, w = 100, h = 20 }");
    let run = check_run(&s, &[GridMove::Up, GridMove::Up], 10);
    let ys: Vec<f64> = run.poses.iter().map(|p| p.y).collect();
    assert_eq!(&ys[..3], [100.0, 102.0, 104.0]);
    // It stops a hair (10⁻⁶ px) before the wall and stays there, pressing on.
    assert!(ys[3..].iter().all(|&y| y > 104.999 && y < 105.0), "{ys:?}");
    assert_eq!((run.asked, run.wall_contacts), (2, 1));
    check_replays(&run, &s);
}

#[test]
fn a_run_that_ends_mid_move_replays() {
    // The goal is reached on the third tick of the move, which then stops with the run.
    let mut s = scenario(10.0, (300.0, 100.0), "");
    s.agents[0].goal =
        sds_core::scenario::GoalSpec::Fixed(sds_core::goal::GoalKind::Point, Some(Vec2::new(300.0, 120.0)));
    let run = check_run(&s, &[GridMove::Up; 4], 30);
    assert_eq!(run.recording.outcome, sds_core::agent::Outcome::Success);
    assert_eq!(run.recording.frames.last().map(|f| f.pose.y), Some(106.0));
    assert_eq!(run.asked, 1);
    check_replays(&run, &s);
}

#[test]
fn a_recording_whose_move_changes_mid_move_is_refused() {
    let s = scenario(10.0, (300.0, 100.0), "");
    let mut rec = check_run(&s, &[GridMove::Up], 5).recording;
    rec.frames[2].action = Some(Action::Grid(GridMove::Left));
    let err = Recording::from_json(&rec.to_json(), "bad.json").expect_err("a move cannot change within its ticks");
    assert!(err.to_string().contains("frame 2: a grid move lasts 5 frames"), "{err}");
}

#[test]
fn a_version_1_recording_still_replays_a_whole_move_per_frame() {
    // Written by the build before moves spanned ticks: 10 px per frame.
    let s = scenario(10.0, (300.0, 100.0), "");
    let text = r#"{"format":"sds-recording","version":1,"scenario":"grid_moves","seed":1,
        "agent":{"name":"g","kind":"mover","human":true,"goal":{"kind":"point","target":{"x":595.0,"y":595.0}},
        "radius":10.0,"kinematics":{"type":"grid","step":10.0}},"start_tick":0,"outcome":"timeout",
        "frames":[[300.0,100.0,0.0,0.0],[300.0,110.0,90.0,3.0],[310.0,110.0,0.0]],"fuel":[7,8]}"#;
    let rec = Recording::from_json(text, "v1.json").expect("version 1 reads");
    assert_eq!((rec.version, rec.decisions()), (1, 2));
    assert_eq!(rec.verify_replay(&s.map), Ok(()));
    let v3 = text.replace("\"version\":1", "\"version\":3");
    let err = Recording::from_json(&v3, "v3.json").expect_err("a future version is refused");
    assert!(err.to_string().contains("reads versions 1 to 2"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn grid_moves_keep_the_speed_limit_stay_out_of_walls_and_replay(
        step in prop::sample::select(vec![1.0, 2.0, 3.0, 5.0, 10.0, 11.0, 24.0]),
        walls in prop::collection::vec((0f64..560.0, 0f64..560.0, 2f64..150.0, 2f64..150.0), 0..5),
        start in (15f64..585.0, 15f64..585.0),
        moves in prop::collection::vec(0usize..4, 1..40),
    ) {
        let walls: Vec<String> =
            walls.iter().map(|(x, y, w, h)| format!("{{ x = {x:?}, y = {y:?}, w = {w:?}, h = {h:?} }}")).collect();
        let s = try_scenario(step, start, &walls.join(", "));
        prop_assume!(s.is_some(), "the start is inside a wall");
        let Some(s) = s else { unreachable!() };
        let moves: Vec<GridMove> = moves.iter().map(|&m| GridMove::ALL[m]).collect();
        let n = grid_move_ticks(step) as usize;
        let run = check_run(&s, &moves, moves.len() * n);
        for pair in run.poses.windows(2) {
            let d = pair[1].position().distance(pair[0].position());
            prop_assert!(d <= GRID_SPEED + 1e-9, "moved {d} px in a tick");
            prop_assert!(s.map.disc_is_free(pair[1].position(), 10.0), "inside a wall at {:?}", pair[1]);
        }
        prop_assert_eq!(run.asked, moves.len().min(run.poses.len().saturating_sub(1).div_ceil(n)));
        let back = Recording::from_json(&run.recording.to_json(), "mem.json").expect("reads back");
        prop_assert_eq!(back.verify_replay(&s.map), Ok(()));
        // Without walls on the way a move covers exactly its step: check the first one.
        if s.map.walls.is_empty() && run.poses.len() > n && !run.recording.frames.is_empty() {
            let moved = run.poses[n].position().distance(run.poses[0].position());
            let blocked_by_bounds = run.wall_contacts > 0;
            prop_assert!(blocked_by_bounds || (moved - step).abs() < 1e-9, "moved {moved} of {step}");
        }
    }
}
