//! Whole-screen snapshots through ratatui's `TestBackend`: text and style runs, at a fixed size.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::sync::Arc;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use sds_core::agent::{Controller, Key, KeyAction, KeyEvent};
use sds_core::episode::{Episode, run_episode};
use sds_core::recording::Recording;
use sds_core::testing::{Seek, Wander};
use sds_game::app::{App, Mode, Msg};
use sds_host::LogLevel;
use sds_run::agentlog::{AgentLogLine, LineKind, LogPane, LogSink};
use sds_run::catalog;

/// The native stand-in for slot `i`: the first seeks its goal, the rest wander.
fn native_one(i: usize) -> Box<dyn Controller> {
    if i == 0 { Box::new(Seek) } else { Box::new(Wander::default()) }
}

fn native(n: usize) -> Vec<Box<dyn Controller>> {
    (0..n).map(native_one).collect()
}

fn ghosts() -> Vec<Arc<Recording>> {
    let s = catalog::load("crowded").unwrap().scenario;
    let n = s.agents.len();
    let r = run_episode(Episode::new(&s, &[], 11).unwrap(), &mut native(n));
    r.recordings.into_iter().take(12).map(Arc::new).collect()
}

/// The game as `sds play` starts it: the human is the real bundled keyboard agent (WASM), so the
/// keys sent are what moves it.
fn game() -> App {
    let s = catalog::load("three_rooms").unwrap().scenario;
    let ep = Episode::new(&s, &ghosts(), 3).unwrap();
    let agents = sds_run::agents::Agents::new(None, Default::default()).unwrap();
    let controllers = ep
        .setups
        .iter()
        .enumerate()
        .map(|(i, setup)| if setup.human { agents.controller(setup).unwrap() } else { native_one(i) })
        .collect();
    App::new(Mode::Play, "sds · three_rooms · room test · 12 ghosts".into(), ep, controllers)
}

/// Where the human is.
fn human_at(app: &App) -> sds_core::dynamics::Vec2 {
    let slot = app.human.unwrap();
    app.episode.world.bodies()[app.episode.world.live()[slot].id as usize].pose.position()
}

fn frame(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    format!("{:?}", t.backend().buffer())
}

#[test]
fn start_screen() {
    insta::assert_snapshot!(frame(&game(), 100, 36));
}

#[test]
fn mid_game_with_ghosts_trails_and_rings() {
    let mut app = game();
    app.update(Msg::ToggleTrails);
    app.update(Msg::ToggleRings);
    let start = human_at(&app);
    let mut idle = game();
    for _ in 0..300 {
        app.update(Msg::AgentKey(KeyEvent { key: Key::Up, action: KeyAction::Repeat }));
        app.update(Msg::Frame);
        idle.update(Msg::Frame);
    }
    assert_eq!(app.tick(), 300);
    // Held Up walks the player off; without keys the keyboard agent stands still.
    assert!(human_at(&app).distance(start) > 100.0, "{:?} from {start:?}", human_at(&app));
    assert!(human_at(&idle).distance(start) < 1e-9);
    insta::assert_snapshot!(frame(&app, 100, 36));
}

#[test]
fn help_screen() {
    let mut app = game();
    app.update(Msg::ToggleHelp);
    insta::assert_snapshot!(frame(&app, 100, 36));
}

#[test]
fn end_screen_after_quitting() {
    let mut app = game();
    for _ in 0..120 {
        app.update(Msg::Frame);
    }
    app.update(Msg::Quit);
    assert!(app.ended.is_some());
    app.saved = Some("saved: you are now a ghost in room test (000013-you.json)".into());
    let rec = app.human_recording().unwrap();
    assert_eq!(rec.frames.len(), 121);
    insta::assert_snapshot!(frame(&app, 100, 36));
}

#[test]
fn too_small_terminal() {
    insta::assert_snapshot!(frame(&game(), 40, 12));
}

#[test]
fn paused_game_does_not_advance_and_needs_no_redraw() {
    let mut app = game();
    app.update(Msg::TogglePause);
    app.dirty = false;
    for _ in 0..10 {
        app.update(Msg::Frame);
    }
    assert_eq!(app.tick(), 0);
    assert!(!app.dirty, "a paused frame must not ask for a redraw");
}

fn log_line(agent: &str, tick: Option<u64>, kind: LineKind, message: &str) -> AgentLogLine {
    AgentLogLine { agent: agent.to_owned(), tick, kind, message: message.to_owned() }
}

/// Text of a frame without styles, for asserting what a reader sees.
fn text(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    let buf = t.backend().buffer();
    (0..h).map(|y| (0..w).map(|x| buf[(x, y)].symbol()).collect::<String>() + "\n").collect()
}

/// The side panel's columns of a frame's text.
fn panel(text: &str) -> String {
    text.lines().map(|l| l.chars().skip(70).collect::<String>() + "\n").collect()
}

#[test]
fn watch_shows_the_selected_agents_log_and_tab_moves_it() {
    let s = catalog::load("crowded").unwrap().scenario;
    let n = s.agents.len();
    let ep = Episode::new(&s, &[], 5).unwrap();
    let sink = LogSink::default();
    let app = App::new(Mode::Watch, "sds watch · crowded · seed 5".into(), ep, native(n));
    let names: Vec<String> = app.episode.world.live().iter().map(|a| a.name.clone()).collect();
    assert!(names.len() >= 2, "{names:?}");
    sink.lock().unwrap().push(log_line(&names[0], None, LineKind::Log(LogLevel::Info), "planner ready: 400 samples"));
    let mut app = app.with_log(LogPane::live(Arc::clone(&sink)));
    for t in 0..90u64 {
        if t % 30 == 0 {
            sink.lock().unwrap().push(log_line(
                &names[0],
                Some(t),
                LineKind::Log(LogLevel::Warn),
                "QP infeasible; braking",
            ));
            sink.lock().unwrap().push(log_line(&names[1], Some(t), LineKind::Log(LogLevel::Debug), "second agent"));
        }
        app.update(Msg::Frame);
    }
    let first = text(&app, 110, 36);
    assert!(first.contains(&format!("log · {}", names[0])), "{first}");
    assert!(first.contains("planner ready") && first.contains("   60 warn: QP infeasible"), "{first}");
    assert!(!first.contains("second agent"), "{first}");
    insta::assert_snapshot!(frame(&app, 110, 36));
    app.update(Msg::NextAgent);
    let second = text(&app, 110, 36);
    assert!(second.contains(&format!("log · {}", names[1])) && second.contains("second agent"), "{second}");
    assert!(!second.contains("QP infeasible"), "{second}");
    app.update(Msg::PrevAgent);
    app.update(Msg::PrevAgent);
    assert!(text(&app, 110, 36).contains(&format!("log · {}", names[n - 1])));
    app.update(Msg::ToggleLog);
    assert!(!text(&app, 110, 36).contains(&format!("log · {}", names[n - 1])));
}

#[test]
fn replay_shows_a_log_up_to_the_current_tick_starting_on_the_agent_that_faulted() {
    let ghosts = ghosts();
    let base = catalog::load("three_rooms").unwrap().scenario;
    let end = ghosts.iter().map(|r| r.end_tick()).max().unwrap();
    let scenario = sds_core::scenario::Scenario { agents: Vec::new(), time_limit: end + 1, ..base };
    let ep = Episode::new(&scenario, &ghosts, 0).unwrap();
    let faulty = ghosts[3].agent.name.clone();
    let lines = vec![
        log_line(&ghosts[0].agent.name, Some(1), LineKind::Log(LogLevel::Info), "first agent"),
        log_line(&faulty, None, LineKind::Log(LogLevel::Info), "hostile mode panic from tick 50"),
        log_line(&faulty, Some(20), LineKind::Log(LogLevel::Info), "tick twenty"),
        log_line(
            &faulty,
            None,
            LineKind::Log(LogLevel::Stderr),
            "thread '<unnamed>' panicked at agents/hostile/src/lib.rs:201:28: hostile agent panics at tick 50",
        ),
        log_line(&faulty, Some(50), LineKind::Fault, "trap: agent sds_hostile trapped during act at tick 50"),
    ];
    let mut app = App::new(Mode::Replay, "sds replay · test".into(), ep, Vec::new()).with_log(LogPane::fixed(lines));
    assert_eq!(app.selected_name(), Some(faulty.as_str()));
    for _ in 0..30 {
        app.update(Msg::Frame);
    }
    let early = text(&app, 110, 36);
    assert!(
        early.contains("tick twenty") && !early.contains("panicked") && !early.contains("trap"),
        "{}",
        panel(&early)
    );
    for _ in 0..30 {
        app.update(Msg::Frame);
    }
    assert!(app.tick() >= 50);
    insta::assert_snapshot!(frame(&app, 110, 36));
    let late = text(&app, 110, 36);
    assert!(late.contains("fault: trap: agent sds_hostile") && late.contains("panicked"), "{}", panel(&late));
}
