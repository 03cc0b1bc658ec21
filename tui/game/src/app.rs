//! The game's state machine: `App` holds an episode and its controllers, `update(Msg)` advances it.
//!
//! Nothing here touches a terminal or a clock: the driver (`term.rs`, later the SSH server) sends
//! `Msg::Frame` sixty times a second and key messages as they come, and draws `&App` when asked.

use std::collections::VecDeque;

use sds_core::agent::{Controller, KeyAction, KeyEvent, Outcome};
use sds_core::dynamics::Vec2;
use sds_core::episode::Episode;
use sds_core::metrics::AgentMetrics;
use sds_core::recording::Recording;

use sds_run::agentlog::LogPane;

/// What the app is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// A person plays the keyboard agent among ghosts.
    Play,
    /// Agents play; a person watches.
    Watch,
    /// Recordings are replayed; nobody acts.
    Replay,
}

/// Input to the app, already decoded from whatever terminal or connection it came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    /// One frame of real time passed (1/60 s).
    Frame,
    /// A key for the human agent.
    AgentKey(KeyEvent),
    /// Pause or resume.
    TogglePause,
    /// Show or hide the key help.
    ToggleHelp,
    /// Show or hide trails.
    ToggleTrails,
    /// Show or hide agents' debug drawing (plans, predictions).
    ToggleOverlay,
    /// Show or hide personal-space rings.
    ToggleRings,
    /// Show or hide the selected agent's log (watch and replay).
    ToggleLog,
    /// Select the next agent (watch and replay): the panel and the log follow it.
    NextAgent,
    /// Select the previous agent (watch and replay).
    PrevAgent,
    /// Simulation speed up (watch and replay).
    Faster,
    /// Simulation speed down (watch and replay).
    Slower,
    /// Advance one tick while paused (watch and replay).
    StepOnce,
    /// Jump by this many seconds (replay).
    Seek(f64),
    /// Play again from the end screen.
    Again,
    /// Leave: a running game ends (and is saved) and shows its end screen; otherwise the app quits.
    Quit,
    /// Leave at once (Ctrl-C): ends and saves a running game, then quits.
    ForceQuit,
}

/// What the driver should do after the app stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Keep going.
    Running,
    /// Start a new game.
    Again,
    /// Leave.
    Quit,
}

/// Speeds offered by `+` and `-`, in ticks per frame.
pub const SPEEDS: [f64; 7] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];

/// Trail length in ticks.
pub const TRAIL: usize = 240;

/// A terminal-independent game session.
pub struct App {
    /// What kind of session this is.
    pub mode: Mode,
    /// Title shown on the frame (scenario and room).
    pub title: String,
    /// The running episode.
    pub episode: Episode,
    controllers: Vec<Box<dyn Controller>>,
    /// Slot of the human agent in play mode.
    pub human: Option<usize>,
    pending_keys: Vec<KeyEvent>,
    /// Paused by the user.
    pub paused: bool,
    /// Index into [`SPEEDS`].
    pub speed: usize,
    accum: f64,
    /// Key help visible.
    pub show_help: bool,
    /// Trails visible.
    pub show_trails: bool,
    /// Debug drawing visible.
    pub show_overlay: bool,
    /// Personal-space rings visible.
    pub show_rings: bool,
    /// Recent positions per body, newest last.
    pub trails: Vec<VecDeque<Vec2>>,
    /// Last tick of the replay, in replay mode.
    pub replay_end: u64,
    /// Set once the run is over: metrics of every live agent.
    pub ended: Option<Vec<AgentMetrics>>,
    /// The exit the user asked for.
    pub exit: Exit,
    /// Set when the app state changed since the last draw.
    pub dirty: bool,
    /// Human recording saved by the driver, with where it went.
    pub saved: Option<String>,
    /// Lines for the status bar (warnings such as skipped recordings).
    pub notices: Vec<String>,
    /// Agents' log lines, for the log pane.
    pub log: LogPane,
    /// Log pane visible (watch and replay).
    pub show_log: bool,
    /// The selected agent: a live slot in watch mode, a recording in replay mode.
    pub selected: usize,
}

impl App {
    /// Appends every present body's position to its trail (absent bodies lose theirs).
    pub fn push_trails(&mut self) {
        for (b, trail) in self.episode.world.bodies().iter().zip(self.trails.iter_mut()) {
            if b.present {
                trail.push_back(b.pose.position());
                if trail.len() > TRAIL {
                    trail.pop_front();
                }
            } else {
                trail.clear();
            }
        }
    }

    /// Starts a session; calls `init` on every controller.
    pub fn new(mode: Mode, title: String, mut episode: Episode, mut controllers: Vec<Box<dyn Controller>>) -> Self {
        episode.init(&mut controllers);
        let human = (mode == Mode::Play).then(|| episode.setups.iter().position(|s| s.human)).flatten();
        let replay_end = episode.world.ghosts().iter().map(|g| g.end_tick()).max().unwrap_or(0);
        let n = episode.world.bodies().len();
        Self {
            mode,
            title,
            episode,
            controllers,
            human,
            pending_keys: Vec::new(),
            paused: false,
            speed: 2,
            accum: 0.0,
            show_help: false,
            show_trails: mode == Mode::Replay,
            show_overlay: mode == Mode::Watch,
            show_rings: false,
            trails: vec![VecDeque::new(); n],
            replay_end,
            ended: None,
            exit: Exit::Running,
            dirty: true,
            saved: None,
            notices: Vec::new(),
            log: LogPane::default(),
            show_log: mode != Mode::Play,
            selected: 0,
        }
    }

    /// Gives the session its agents' log lines; a replay starts on the first agent whose log has
    /// a warning or a fault, since that is what an author opens it for.
    pub fn with_log(mut self, log: LogPane) -> Self {
        self.log = log;
        self.log.pull(self.tick());
        if self.mode == Mode::Replay
            && let Some(i) = (0..self.selectable()).find(|&i| self.name_of(i).is_some_and(|n| self.log.has_notable(n)))
        {
            self.selected = i;
        }
        self
    }

    /// How many agents Tab cycles through: live agents when watching, recordings in a replay.
    fn selectable(&self) -> usize {
        match self.mode {
            Mode::Play => 0,
            Mode::Watch => self.episode.world.live().len(),
            Mode::Replay => self.episode.world.ghosts().len(),
        }
    }

    fn name_of(&self, i: usize) -> Option<&str> {
        match self.mode {
            Mode::Play => None,
            Mode::Watch => self.episode.world.live().get(i).map(|a| a.name.as_str()),
            Mode::Replay => self.episode.world.ghosts().get(i).map(|g| g.agent.name.as_str()),
        }
    }

    /// The name of the selected agent, whose log the pane shows (watch and replay).
    pub fn selected_name(&self) -> Option<&str> {
        self.name_of(self.selected)
    }

    /// True when frames would change the picture (not paused, not ended).
    pub fn is_animating(&self) -> bool {
        !self.paused && self.ended.is_none() && !self.show_help
    }

    /// Current tick.
    pub fn tick(&self) -> u64 {
        self.episode.world.tick()
    }

    /// The human's recording once the run has ended (play mode).
    pub fn human_recording(&self) -> Option<Recording> {
        let slot = self.human?;
        self.ended.as_ref()?;
        self.episode.world.recordings(&self.episode.scenario, self.episode.seed).into_iter().nth(slot)
    }

    fn finished(&self) -> bool {
        match (self.mode, self.human) {
            (Mode::Play, Some(slot)) => self.episode.world.live()[slot].outcome.is_some() || self.episode.is_done(),
            (Mode::Replay, _) => self.tick() >= self.replay_end,
            _ => self.episode.is_done(),
        }
    }

    fn end(&mut self) {
        if self.ended.is_none() {
            let controllers = &mut self.controllers;
            for (slot, c) in controllers.iter_mut().enumerate() {
                c.end_episode(self.episode.world.live()[slot].outcome.unwrap_or(Outcome::Timeout));
            }
            self.ended = Some(self.episode.result().metrics);
            self.log.pull(self.tick());
        }
    }

    fn advance(&mut self) {
        if self.finished() {
            self.end();
            return;
        }
        // Lines written during this tick's calls (standard error before a fault) belong to it.
        let acting = self.tick();
        let keys = std::mem::take(&mut self.pending_keys);
        let human = self.human;
        let mut keys = Some(keys);
        self.episode.tick(&mut self.controllers, &mut |slot| {
            if Some(slot) == human { keys.take().unwrap_or_default() } else { Vec::new() }
        });
        self.log.pull(acting);
        self.push_trails();
        if self.finished() {
            self.end();
        }
    }

    /// Moves a replay to tick `target` (ghost poses are a function of the tick).
    fn seek_to(&mut self, target: u64) {
        // A replay's world holds ghosts only, which the core can place at any tick.
        let rules = self.episode.config.rules;
        self.episode.world.seek(target.min(self.replay_end), &rules);
        for t in self.trails.iter_mut() {
            t.clear();
        }
        self.ended = None;
    }

    /// Applies one message.
    pub fn update(&mut self, msg: Msg) {
        let before = (self.tick(), self.paused, self.ended.is_some());
        match msg {
            Msg::Frame => {
                if self.is_animating() {
                    let rate = if self.mode == Mode::Play { 1.0 } else { SPEEDS[self.speed] };
                    self.accum += rate;
                    while self.accum >= 1.0 && self.ended.is_none() {
                        self.accum -= 1.0;
                        self.advance();
                    }
                }
                // Only frames that moved something need drawing.
                if (self.tick(), self.paused, self.ended.is_some()) == before {
                    return;
                }
            }
            Msg::AgentKey(k) => {
                if self.mode == Mode::Play && self.ended.is_none() {
                    // Bound the queue: a flood of repeats between two ticks carries no more intent.
                    if self.pending_keys.len() < 64 {
                        self.pending_keys.push(k);
                    }
                    if self.paused && k.action != KeyAction::Release {
                        self.paused = false;
                    }
                }
                return;
            }
            Msg::TogglePause => self.paused = !self.paused,
            Msg::ToggleHelp => self.show_help = !self.show_help,
            Msg::ToggleTrails => self.show_trails = !self.show_trails,
            Msg::ToggleOverlay => self.show_overlay = !self.show_overlay,
            Msg::ToggleRings => self.show_rings = !self.show_rings,
            Msg::ToggleLog => self.show_log = !self.show_log,
            Msg::NextAgent | Msg::PrevAgent => {
                let n = self.selectable();
                if n == 0 {
                    return;
                }
                let step = if msg == Msg::NextAgent { 1 } else { n - 1 };
                self.selected = (self.selected.min(n - 1) + step) % n;
            }
            Msg::Faster => self.speed = (self.speed + 1).min(SPEEDS.len() - 1),
            Msg::Slower => self.speed = self.speed.saturating_sub(1),
            Msg::StepOnce => {
                if self.mode != Mode::Play && self.ended.is_none() {
                    self.paused = true;
                    self.advance();
                }
            }
            Msg::Seek(seconds) => {
                if self.mode == Mode::Replay {
                    let delta = (seconds * 60.0).round() as i64;
                    let target = (self.tick() as i64 + delta).max(0) as u64;
                    self.seek_to(target);
                }
            }
            Msg::Again => {
                if self.ended.is_some() {
                    self.exit = Exit::Again;
                }
            }
            Msg::Quit | Msg::ForceQuit => {
                let running = self.ended.is_none();
                if running && self.mode == Mode::Play {
                    if let Some(slot) = self.human {
                        // Leaving mid-run still records the run: the next player meets it as a ghost.
                        self.episode.end_run(slot, Outcome::Timeout);
                    }
                    self.end();
                }
                if !running || self.mode != Mode::Play || msg == Msg::ForceQuit {
                    self.exit = Exit::Quit;
                }
            }
        }
        self.dirty = true;
    }
}
