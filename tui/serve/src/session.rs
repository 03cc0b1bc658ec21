//! One SSH session with a PTY: its own thread, the same `App` the local game uses, drawn into the
//! channel through a ratatui terminal with a fixed viewport of the client's size.
//!
//! The thread owns everything about its player: the byte parser, the lobby, a solo game (built
//! by `play::play_session`, exactly as `sds play` does) or a view of the live room. It ticks a solo
//! game at 60 Hz, draws at most `fps` frames per second, and skips a frame whenever the bytes
//! already handed to the client's SSH window exceed `max_pending_output`: frames are dropped,
//! never queued, so a slow client only slows its own screen.

use std::collections::VecDeque;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use ratatui::backend::CrosstermBackend;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{KeyCode, KeyEvent as CtKey, KeyModifiers};
use ratatui::layout::Rect;
use ratatui::style::{Style, Stylize};
use ratatui::text::Line;
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};
use ratatui::{Terminal, TerminalOptions, Viewport};

use super::Shared;
use super::config::Bucket;
use super::input::{ESC_TIMEOUT, Parser};
use super::live::{FromRoom, Leave, Snapshot, ToRoom};
use super::saver::{Saved, keep_unfinished, run_seconds, saved_message};
use sds_game::app::{App, Exit, Mode, Msg};
use sds_game::term::FRAME;

/// What the connection sends the session thread.
#[derive(Debug)]
pub enum Event {
    /// Bytes the client typed.
    Data(Vec<u8>),
    /// The window changed; the new size is in the shared size cell.
    Resize,
}

/// Largest viewport served; bigger windows get this much (it bounds each session's buffers).
pub const MAX_COLS: u16 = 300;
/// Largest viewport height served.
pub const MAX_ROWS: u16 = 100;

/// Packs a PTY size into the shared cell, clamped to what the server draws.
pub fn pack_size(cols: u32, rows: u32) -> u32 {
    let c = cols.clamp(1, u32::from(MAX_COLS));
    let r = rows.clamp(1, u32::from(MAX_ROWS));
    (c << 16) | r
}

fn unpack_size(v: u32) -> Rect {
    Rect::new(0, 0, (v >> 16) as u16, (v & 0xffff) as u16)
}

/// The session's end of the output path: a `Write` whose `flush` hands one frame to the channel.
pub struct Output {
    tx: tokio::sync::mpsc::UnboundedSender<Vec<u8>>,
    buf: Vec<u8>,
    in_flight: Arc<AtomicUsize>,
    sent: Arc<AtomicU64>,
}

impl Output {
    /// An output feeding `tx`; `in_flight` counts bytes not yet taken by the SSH window.
    pub fn new(
        tx: tokio::sync::mpsc::UnboundedSender<Vec<u8>>,
        in_flight: Arc<AtomicUsize>,
        sent: Arc<AtomicU64>,
    ) -> Self {
        Self { tx, buf: Vec::new(), in_flight, sent }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let bytes = std::mem::take(&mut self.buf);
        let n = bytes.len();
        self.in_flight.fetch_add(n, Ordering::Relaxed);
        self.sent.fetch_add(n as u64, Ordering::Relaxed);
        self.tx.send(bytes).map_err(|_| {
            self.in_flight.fetch_sub(n, Ordering::Relaxed);
            std::io::Error::new(std::io::ErrorKind::BrokenPipe, "the client is gone")
        })
    }
}

/// Who the session is for.
pub struct Spec {
    /// Session id, unique in the server's life.
    pub id: u64,
    /// Display name (sanitised SSH user name).
    pub name: String,
    /// `solo` or `live` given as the SSH command: start there, and leave instead of the lobby.
    pub command: Option<String>,
    /// The client's window size, packed by [`pack_size`].
    pub size: Arc<AtomicU32>,
}

/// Why a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum End {
    /// The player chose to leave.
    Quit,
    /// The connection dropped.
    Vanished,
    /// No input for the idle timeout.
    Idle,
    /// The server is stopping.
    Shutdown,
}

struct Solo {
    app: App,
    room: String,
    reported: bool,
}

struct Live {
    replies: Receiver<FromRoom>,
    app: Option<App>,
    joined: bool,
    ended: bool,
    seq: u64,
    generation: u64,
    save: Option<Receiver<Saved>>,
}

enum Screen {
    Lobby,
    Solo(Box<Solo>),
    Live(Box<Live>),
}

type Term = Terminal<CrosstermBackend<Output>>;

struct Session<'a> {
    shared: &'a Shared,
    spec: Spec,
    screen: Screen,
    /// A line for the lobby (why a game could not start, where the last run went).
    message: Option<String>,
    dirty: bool,
    exit: Option<End>,
    /// Ctrl-C in a solo game: leave once the run is saved.
    leaving: bool,
}

/// Runs one session to its end; returns when the player leaves or the connection is gone.
pub fn run(shared: &Shared, spec: Spec, events: Receiver<Event>, out: Output) {
    let area = unpack_size(spec.size.load(Ordering::Relaxed));
    let in_flight = Arc::clone(&out.in_flight);
    let mut out = out;
    // The client's own terminal: alternate screen, hidden cursor, clean slate.
    if out.write_all(b"\x1b[?1049h\x1b[?25l\x1b[2J").and_then(|()| out.flush()).is_err() {
        return;
    }
    let Ok(mut terminal) =
        Terminal::with_options(CrosstermBackend::new(out), TerminalOptions { viewport: Viewport::Fixed(area) })
    else {
        return;
    };
    let command = spec.command.clone();
    let mut s = Session { shared, spec, screen: Screen::Lobby, message: None, dirty: true, exit: None, leaving: false };
    match command.as_deref() {
        Some("solo") => s.start_solo(),
        Some("live") => s.start_live(),
        _ => {}
    }
    let end = s.main_loop(&mut terminal, &events, &in_flight);
    s.leave(end);
    let goodbye = match end {
        End::Quit => format!("bye {}: your runs are ghosts in room {}\r\n", s.spec.name, shared.room),
        End::Idle => "closed after no input for a while\r\n".to_string(),
        End::Shutdown => "the server is stopping; see you soon\r\n".to_string(),
        End::Vanished => String::new(),
    };
    if end != End::Vanished {
        let w = terminal.backend_mut();
        let _ = w.write_all(format!("\x1b[0m\x1b[2J\x1b[H\x1b[?25h\x1b[?1049l{goodbye}").as_bytes());
        let _ = w.flush();
    }
}

impl Session<'_> {
    fn main_loop(&mut self, terminal: &mut Term, events: &Receiver<Event>, in_flight: &AtomicUsize) -> End {
        let limits = self.shared.limits;
        let interval = limits.frame_interval();
        let start = Instant::now();
        let mut parser = Parser::new();
        let mut bucket = Bucket::new(limits.input_rate, start);
        let mut keys = Vec::new();
        let mut last_input = start;
        let mut esc_deadline: Option<Instant> = None;
        let mut next_tick = start + FRAME;
        let mut last_draw = start.checked_sub(interval).unwrap_or(start);
        loop {
            if self.shared.stop.load(Ordering::Relaxed) {
                return End::Shutdown;
            }
            if let Some(end) = self.exit {
                return end;
            }
            let now = Instant::now();
            let mut wait = Duration::from_millis(250);
            if self.animating() {
                wait = wait.min(next_tick.saturating_duration_since(now));
            }
            if let Some(d) = esc_deadline {
                wait = wait.min(d.saturating_duration_since(now));
            }
            if self.dirty {
                wait = wait.min((last_draw + interval).saturating_duration_since(now).max(Duration::from_millis(1)));
            }
            match events.recv_timeout(wait) {
                Ok(Event::Data(bytes)) => {
                    last_input = Instant::now();
                    parser.feed(&bytes, &mut keys);
                    esc_deadline = parser.is_pending().then(|| last_input + ESC_TIMEOUT);
                }
                Ok(Event::Resize) => {
                    let area = unpack_size(self.spec.size.load(Ordering::Relaxed));
                    if terminal.resize(area).is_err() {
                        return End::Vanished;
                    }
                    self.dirty = true;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return End::Vanished,
            }
            let now = Instant::now();
            if esc_deadline.is_some_and(|d| now >= d) {
                parser.timeout(&mut keys);
                esc_deadline = None;
            }
            for k in keys.drain(..) {
                // Over the input rate, keys are dropped: a flood carries no more intent.
                if bucket.take(now) {
                    self.key(k);
                }
            }
            self.poll_room();
            if self.animating() {
                let mut steps = 0;
                while now >= next_tick && steps < 5 {
                    self.frame();
                    next_tick += FRAME;
                    steps += 1;
                }
                // After a stall, skip ahead rather than racing to catch up.
                if now >= next_tick {
                    next_tick = now + FRAME;
                }
            } else {
                next_tick = now + FRAME;
            }
            self.after_update();
            if now.duration_since(last_input) >= limits.idle_timeout {
                return End::Idle;
            }
            if self.dirty && now >= last_draw + interval {
                if in_flight.load(Ordering::Relaxed) > limits.max_pending_output {
                    // The client is not keeping up: skip this frame, draw a later one.
                    self.shared.stats.skipped.fetch_add(1, Ordering::Relaxed);
                } else {
                    if terminal.draw(|f| self.render(f.area(), f.buffer_mut())).is_err() {
                        return End::Vanished;
                    }
                    self.shared.stats.frames.fetch_add(1, Ordering::Relaxed);
                    self.dirty = false;
                    last_draw = now;
                }
            }
        }
    }

    fn animating(&self) -> bool {
        match &self.screen {
            Screen::Solo(s) => s.app.is_animating(),
            Screen::Live(l) => l.joined && !l.ended,
            Screen::Lobby => false,
        }
    }

    fn user_loaded(&self) -> sds_run::catalog::Loaded {
        let mut loaded = self.shared.loaded.clone();
        for a in loaded.scenario.agents.iter_mut().filter(|a| a.human) {
            a.name = self.spec.name.clone();
        }
        loaded
    }

    fn start_solo(&mut self) {
        let loaded = self.user_loaded();
        let opts = sds_game::session::PlayOptions { room: Some(self.shared.room.clone()), goal: None, seed: None };
        let agents = &self.shared.agents;
        let factory = |s: &sds_core::episode::Setup| agents.controller(s);
        match sds_game::session::play_session(&self.shared.store, &loaded, &opts, &factory) {
            Ok((mut app, room)) => {
                app.title = format!("{} · {}", app.title, self.spec.name);
                self.screen = Screen::Solo(Box::new(Solo { app, room, reported: false }));
            }
            Err(e) => {
                eprintln!("session {}: could not start a game: {e:#}", self.spec.id);
                self.message = Some(format!("could not start a game: {e}"));
                self.screen = Screen::Lobby;
            }
        }
        self.dirty = true;
    }

    fn start_live(&mut self) {
        let (tx, rx) = mpsc::channel();
        self.shared.live.send(ToRoom::Join { id: self.spec.id, name: self.spec.name.clone(), reply: tx });
        self.screen = Screen::Live(Box::new(Live {
            replies: rx,
            app: None,
            joined: false,
            ended: false,
            seq: 0,
            generation: u64::MAX,
            save: None,
        }));
        self.dirty = true;
    }

    /// Back to the lobby, or out when the session was started for one game.
    fn game_over(&mut self) {
        if self.spec.command.is_some() {
            self.exit = Some(End::Quit);
        } else {
            self.screen = Screen::Lobby;
            self.dirty = true;
        }
    }

    fn key(&mut self, k: CtKey) {
        let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
        let force = ctrl && matches!(k.code, KeyCode::Char('c' | 'd'));
        match &mut self.screen {
            Screen::Lobby => match k.code {
                _ if force => self.exit = Some(End::Quit),
                KeyCode::Char('s' | 'S' | '1') | KeyCode::Enter => {
                    self.message = None;
                    self.start_solo();
                }
                KeyCode::Char('l' | 'L' | '2') => {
                    self.message = None;
                    self.start_live();
                }
                KeyCode::Char('q' | 'Q') | KeyCode::Esc => self.exit = Some(End::Quit),
                _ => {}
            },
            Screen::Solo(solo) => {
                if let Some(msg) = sds_game::input::map_key(k, &solo.app) {
                    self.leaving |= msg == Msg::ForceQuit;
                    solo.app.update(msg);
                }
                self.dirty |= solo.app.dirty;
            }
            Screen::Live(live) => {
                let id = self.spec.id;
                let Some(app) = live.app.as_mut() else {
                    if force || matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                        self.shared.live.send(ToRoom::Leave { id, why: Leave::Quit });
                        self.exit = force.then_some(End::Quit);
                        if !force {
                            self.game_over();
                        }
                    }
                    return;
                };
                match sds_game::input::map_key(k, app) {
                    Some(Msg::AgentKey(key)) if !live.ended => {
                        self.shared.live.send(ToRoom::Keys { id, keys: vec![key] });
                    }
                    Some(Msg::Quit | Msg::ForceQuit) if !live.ended => {
                        // As `q` in `sds play`: the run ends here and is saved.
                        self.shared.live.send(ToRoom::Leave { id, why: Leave::Quit });
                        if force {
                            live.ended = true;
                            self.exit = Some(End::Quit);
                        }
                    }
                    Some(Msg::Quit | Msg::ForceQuit) => {
                        if force {
                            self.exit = Some(End::Quit);
                        } else {
                            self.game_over();
                        }
                    }
                    Some(Msg::Again) if live.ended => self.start_live(),
                    Some(m @ (Msg::ToggleHelp | Msg::ToggleTrails | Msg::ToggleOverlay | Msg::ToggleRings)) => {
                        app.update(m);
                        self.dirty = true;
                    }
                    _ => {}
                }
            }
        }
    }

    /// One 1/60 s frame of game time.
    fn frame(&mut self) {
        match &mut self.screen {
            Screen::Solo(solo) => {
                solo.app.update(Msg::Frame);
                self.dirty |= solo.app.dirty;
            }
            Screen::Live(live) => {
                if let Some(snap) = self.shared.live.latest()
                    && snap.seq != live.seq
                    && !live.ended
                {
                    live.seq = snap.seq;
                    self.dirty |= view_snapshot(live, &snap, self.spec.id, &self.shared.room, self.shared.live.round);
                }
            }
            Screen::Lobby => {}
        }
    }

    /// Messages from the live room.
    fn poll_room(&mut self) {
        let Screen::Live(live) = &mut self.screen else { return };
        while let Ok(msg) = live.replies.try_recv() {
            match msg {
                FromRoom::Joined => live.joined = true,
                FromRoom::Refused(why) => {
                    self.message = Some(why);
                    self.screen = Screen::Lobby;
                    self.dirty = true;
                    return;
                }
                FromRoom::Ended { metrics, save } => {
                    live.ended = true;
                    live.save = save;
                    if let Some(app) = live.app.as_mut() {
                        let slot = app.human.unwrap_or(0);
                        app.ended = Some(vec![metrics; slot + 1]);
                        app.saved = live.save.is_none().then(|| "your run was too short to keep".to_string());
                    }
                    self.dirty = true;
                }
            }
        }
        if let Some(rx) = &live.save
            && let Ok(saved) = rx.try_recv()
        {
            if let Some(app) = live.app.as_mut() {
                app.saved = Some(saved_message(&self.shared.room, &saved));
            }
            live.save = None;
            self.dirty = true;
        }
    }

    /// Saves a solo run once it ends, and follows the app's exit.
    fn after_update(&mut self) {
        let Screen::Solo(solo) = &mut self.screen else { return };
        if solo.app.ended.is_some() && !solo.reported {
            solo.reported = true;
            if let Some(rec) = solo.app.human_recording() {
                let saved = self.shared.saver.save(&solo.room, rec);
                solo.app.saved = Some(saved_message(&solo.room, &saved));
            }
            solo.app.dirty = true;
            self.dirty = true;
        }
        match solo.app.exit {
            Exit::Running => {}
            Exit::Again => self.start_solo(),
            Exit::Quit if self.leaving => self.exit = Some(End::Quit),
            Exit::Quit => {
                if solo.app.ended.is_some() && self.exit.is_none() {
                    self.game_over();
                }
            }
        }
    }

    /// The session is over: a run still going gets the unfinished-run rule (or, on `q`, is saved).
    fn leave(&mut self, end: End) {
        match &mut self.screen {
            Screen::Solo(solo) if solo.app.ended.is_none() => {
                solo.app.update(Msg::Quit);
                let Some(rec) = solo.app.human_recording() else { return };
                if end == End::Quit || keep_unfinished(&rec, self.shared.limits.min_ghost_seconds) {
                    self.shared.saver.save(&solo.room, rec).ok();
                } else {
                    eprintln!(
                        "session {}: dropped an unfinished {:.1} s run (shorter than {} s)",
                        self.spec.id,
                        run_seconds(&rec),
                        self.shared.limits.min_ghost_seconds
                    );
                }
            }
            Screen::Solo(solo) if !solo.reported => {
                if let Some(rec) = solo.app.human_recording() {
                    self.shared.saver.save(&solo.room, rec).ok();
                }
            }
            Screen::Live(live) if !live.ended => {
                let why = if end == End::Quit { Leave::Quit } else { Leave::Vanished };
                self.shared.live.send(ToRoom::Leave { id: self.spec.id, why });
            }
            _ => {}
        }
    }

    fn render(&self, area: Rect, buf: &mut Buffer) {
        match &self.screen {
            Screen::Lobby => self.render_lobby(area, buf),
            Screen::Solo(solo) => (&solo.app).render(area, buf),
            Screen::Live(live) => match &live.app {
                Some(app) => app.render(area, buf),
                None => Paragraph::new(" joining the live room…").render(area, buf),
            },
        }
    }

    fn render_lobby(&self, area: Rect, buf: &mut Buffer) {
        let ghosts = self.shared.store.recording_files(&self.shared.room).map_or(0, |f| f.len());
        let players = self.shared.live.players.load(Ordering::Relaxed);
        let mut lines = vec![
            Line::from(" sds — the Social Distancing Simulator".bold()),
            Line::from(""),
            Line::from(format!(" hello {}", self.spec.name)),
            Line::from(""),
            Line::from(format!(" [s] solo game among the {ghosts} ghosts of room {}", self.shared.room)),
            Line::from(format!(" [l] live room with everyone connected ({players} playing now)")),
            Line::from(" [q] quit"),
            Line::from(""),
            Line::from(" arrows or WASD steer · ? help in game".dark_gray()),
        ];
        if let Some(m) = &self.message {
            lines.push(Line::from(""));
            lines.push(Line::from(format!(" {m}")).style(Style::new().yellow()));
        }
        let w = 64.min(area.width);
        let h = (lines.len() as u16 + 2).min(area.height);
        let r = Rect { x: area.x + (area.width - w) / 2, y: area.y + (area.height - h) / 2, width: w, height: h };
        Clear.render(area, buf);
        Paragraph::new(lines).wrap(Wrap { trim: false }).block(Block::bordered().title(" sds serve ")).render(r, buf);
    }
}

/// Updates a live view from a new snapshot; returns whether anything is to be drawn.
fn view_snapshot(live: &mut Live, snap: &Snapshot, id: u64, room: &str, round: u64) -> bool {
    let Some(me) = snap.players.iter().find(|p| p.id == id) else { return false };
    let app = live.app.get_or_insert_with(|| {
        let title = format!("sds live · {} · room {room}", snap.episode.scenario);
        App::new(Mode::Play, title, snap.episode.clone(), Vec::new())
    });
    app.episode = snap.episode.clone();
    app.human = Some(me.slot);
    let n = app.episode.world.bodies().len();
    if live.generation != snap.generation || app.trails.len() != n {
        live.generation = snap.generation;
        app.trails = vec![VecDeque::new(); n];
    }
    app.push_trails();
    let mine = snap.tick.saturating_sub(me.joined) as f64 * sds_core::dynamics::DT;
    let limit = round as f64 * sds_core::dynamics::DT;
    app.notices = vec![format!("live: {} playing · your time {mine:.0}/{limit:.0} s", snap.players.len())];
    app.dirty = true;
    true
}
