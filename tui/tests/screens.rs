//! Whole-screen snapshots through ratatui's `TestBackend`: text and style runs, at a fixed size.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::sync::Arc;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use sds::app::{App, Mode, Msg};
use sds::catalog;
use sds_core::agent::{Controller, Key, KeyAction, KeyEvent};
use sds_core::episode::{Episode, run_episode};
use sds_core::recording::Recording;
use sds_core::testing::{Seek, Wander};

fn native(n: usize) -> Vec<Box<dyn Controller>> {
    (0..n).map(|i| if i == 0 { Box::new(Seek) as Box<dyn Controller> } else { Box::new(Wander::default()) }).collect()
}

fn ghosts() -> Vec<Arc<Recording>> {
    let s = catalog::load("crowded").unwrap().scenario;
    let n = s.agents.len();
    let r = run_episode(Episode::new(&s, &[], 11).unwrap(), &mut native(n));
    r.recordings.into_iter().take(12).map(Arc::new).collect()
}

fn game() -> App {
    let s = catalog::load("three_rooms").unwrap().scenario;
    let n = s.agents.len();
    let ep = Episode::new(&s, &ghosts(), 3).unwrap();
    App::new(Mode::Play, "sds · three_rooms · room test · 12 ghosts".into(), ep, native(n))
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
    for _ in 0..300 {
        app.update(Msg::AgentKey(KeyEvent { key: Key::Up, action: KeyAction::Repeat }));
        app.update(Msg::Frame);
    }
    assert_eq!(app.tick(), 300);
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
