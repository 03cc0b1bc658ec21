//! Keys to messages: crossterm events decoded into `Msg`, independent of how they arrived.

use ratatui::crossterm::event::{Event, KeyCode, KeyEvent as CtKey, KeyEventKind, KeyModifiers};
use sds_core::agent::{Key, KeyAction, KeyEvent};

use crate::app::{App, Mode, Msg};

/// The agent key for a key code, if it steers the keyboard agent.
fn agent_key(code: KeyCode) -> Option<Key> {
    Some(match code {
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::Char(c @ ('w' | 'a' | 's' | 'd' | 'W' | 'A' | 'S' | 'D')) => Key::Char(c.to_ascii_lowercase()),
        _ => return None,
    })
}

/// Decodes one key press (or repeat / release, where the terminal reports them).
pub fn map_key(key: CtKey, app: &App) -> Option<Msg> {
    let action = match key.kind {
        KeyEventKind::Press => KeyAction::Press,
        KeyEventKind::Repeat => KeyAction::Repeat,
        KeyEventKind::Release => KeyAction::Release,
    };
    if key.modifiers.contains(KeyModifiers::CONTROL) && matches!(key.code, KeyCode::Char('c' | 'd')) {
        return Some(Msg::ForceQuit);
    }
    if app.mode == Mode::Play
        && app.ended.is_none()
        && let Some(k) = agent_key(key.code)
    {
        return Some(Msg::AgentKey(KeyEvent { key: k, action }));
    }
    if action == KeyAction::Release {
        return None;
    }
    Some(match key.code {
        KeyCode::Char('q') | KeyCode::Esc => Msg::Quit,
        KeyCode::Char('?') | KeyCode::Char('h') | KeyCode::F(1) => Msg::ToggleHelp,
        KeyCode::Char(' ') => Msg::TogglePause,
        KeyCode::Char('t') => Msg::ToggleTrails,
        KeyCode::Char('o') => Msg::ToggleOverlay,
        KeyCode::Char('p') => Msg::ToggleRings,
        KeyCode::Char('l') => Msg::ToggleLog,
        KeyCode::Tab => Msg::NextAgent,
        KeyCode::BackTab => Msg::PrevAgent,
        KeyCode::Char('+') | KeyCode::Char('=') => Msg::Faster,
        KeyCode::Char('-') | KeyCode::Char('_') => Msg::Slower,
        KeyCode::Char('.') => Msg::StepOnce,
        KeyCode::Char('[') | KeyCode::Left => Msg::Seek(-5.0),
        KeyCode::Char(']') | KeyCode::Right => Msg::Seek(5.0),
        KeyCode::Char('r') | KeyCode::Enter => Msg::Again,
        _ => return None,
    })
}

/// Decodes a terminal event; resizes only ask for a redraw.
pub fn map_event(event: &Event, app: &App) -> Option<Msg> {
    match event {
        Event::Key(k) => map_key(*k, app),
        _ => None,
    }
}
