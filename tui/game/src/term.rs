//! The local terminal driver: raw mode and the alternate screen, a fixed 60 Hz clock, and drawing.
//!
//! The terminal is restored on every exit path: normal return, error, and panic (through a hook).

use std::io::{self, Stdout};
use std::time::{Duration, Instant};

use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::event::{
    self, Event, KeyboardEnhancementFlags, PopKeyboardEnhancementFlags, PushKeyboardEnhancementFlags,
};
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::{EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode};
use sds_run::Result;

use crate::app::{App, Exit};
use crate::input;

/// One frame at the paper's 60 ticks per second.
pub const FRAME: Duration = Duration::from_nanos(16_666_667);

struct Guard {
    enhanced: bool,
}

fn restore(enhanced: bool) {
    let mut out = io::stdout();
    if enhanced {
        let _ = execute!(out, PopKeyboardEnhancementFlags);
    }
    let _ = execute!(out, LeaveAlternateScreen, ratatui::crossterm::cursor::Show);
    let _ = disable_raw_mode();
}

impl Drop for Guard {
    fn drop(&mut self) {
        restore(self.enhanced);
    }
}

fn setup() -> Result<(Terminal<CrosstermBackend<Stdout>>, Guard)> {
    enable_raw_mode()?;
    let mut out = io::stdout();
    execute!(out, EnterAlternateScreen, ratatui::crossterm::cursor::Hide)?;
    // Key release events, where the terminal offers them, make the keyboard agent feel right.
    let enhanced = ratatui::crossterm::terminal::supports_keyboard_enhancement().unwrap_or(false);
    if enhanced {
        execute!(out, PushKeyboardEnhancementFlags(KeyboardEnhancementFlags::REPORT_EVENT_TYPES))?;
    }
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore(enhanced);
        hook(info);
    }));
    Ok((Terminal::new(CrosstermBackend::new(out))?, Guard { enhanced }))
}

/// Runs `app` in the terminal until the user quits or asks to play again.
///
/// `on_end` is called once when the run ends (to save it); its text is shown on the end screen.
pub fn run(app: &mut App, on_end: &mut dyn FnMut(&App) -> Option<String>) -> Result<Exit> {
    let (mut terminal, _guard) = setup()?;
    let mut next = Instant::now() + FRAME;
    let mut reported = false;
    loop {
        if app.ended.is_some() && !reported {
            // Save before the end screen is drawn, so it can say where the run went.
            reported = true;
            app.saved = on_end(app);
            app.dirty = true;
        }
        if app.dirty {
            terminal.draw(|f| f.render_widget(&*app, f.area()))?;
            app.dirty = false;
        }
        if app.exit != Exit::Running {
            return Ok(app.exit);
        }
        // Idle or paused: wait for a key without waking up sixty times a second.
        let timeout =
            if app.is_animating() { next.saturating_duration_since(Instant::now()) } else { Duration::from_secs(1) };
        if event::poll(timeout)? {
            let ev = event::read()?;
            if let Event::Resize(..) = ev {
                app.dirty = true;
            }
            if let Some(msg) = input::map_event(&ev, app) {
                app.update(msg);
            }
            continue;
        }
        if app.is_animating() {
            let now = Instant::now();
            if now >= next {
                app.update(crate::app::Msg::Frame);
                next += FRAME;
                // After a stall, skip ahead rather than racing to catch up.
                if now > next + FRAME * 5 {
                    next = now + FRAME;
                }
            }
        } else {
            next = Instant::now() + FRAME;
        }
    }
}
