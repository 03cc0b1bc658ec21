//! The keyboard agent: a human drives with the arrow keys or WASD.
//!
//! Terminals usually report a held key as one press followed, after a delay of about half a
//! second, by a stream of repeats (about 30 a second), and never report the release. The feel is
//! built around that:
//!
//! - Forward (Up or W) and back (Down or S): each press or repeat nudges the speed by
//!   [`SPEED_STEP`] towards +2 or -2 px/tick, so holding a key accelerates smoothly and a tap
//!   adds a little speed. Back first brakes, then reverses.
//! - Speed is kept for [`SPEED_HOLD`] ticks from the last forward/back event (this bridges the
//!   terminal's initial repeat delay), then decays by [`SPEED_DECAY`] per tick to a stop.
//! - Left (Left or A) and right (Right or D) turn at the full 2 deg/tick: a tap turns for
//!   [`TURN_TAP`] ticks (20 degrees), each repeat keeps turning for [`TURN_REPEAT`] more ticks, so
//!   turning stops within a tenth of a second of letting go.
//! - Space stops at once.
//! - Where the terminal reports releases (the kitty keyboard protocol), the agent switches to
//!   exact mode the first time it sees one: a key acts from press to release, with no timers.
//!
//! Grid agents step in the direction of the last arrow while it is held, and mark time
//! (left, right, left...) otherwise.

use sds_sdk::{Action, Agent, AgentInfo, Config, GridMove, Key, KeyAction, KeyEvent, Kinematics, Observation};

/// Speed change per press or repeat of forward/back, in px/tick.
pub const SPEED_STEP: f64 = 0.25;
/// Ticks the speed is held after the last forward/back event, before it decays.
pub const SPEED_HOLD: u32 = 36;
/// Factor applied to the speed on each tick of decay.
pub const SPEED_DECAY: f64 = 0.9;
/// Ticks a single tap of left/right turns for.
pub const TURN_TAP: u32 = 10;
/// Ticks each repeat of left/right keeps turning for.
pub const TURN_REPEAT: u32 = 6;
/// Full speed and full turn rate.
const MAX: f64 = 2.0;

/// What a key means to the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Command {
    Forward,
    Back,
    Left,
    Right,
    Stop,
}

fn command(key: Key) -> Option<Command> {
    match key {
        Key::Up | Key::Char('w' | 'W') => Some(Command::Forward),
        Key::Down | Key::Char('s' | 'S') => Some(Command::Back),
        Key::Left | Key::Char('a' | 'A') => Some(Command::Left),
        Key::Right | Key::Char('d' | 'D') => Some(Command::Right),
        Key::Space => Some(Command::Stop),
        Key::Char(_) => None,
    }
}

/// The keyboard agent's state.
#[derive(Debug, Clone, Default)]
pub struct Keyboard {
    grid: bool,
    /// Current linear speed in px/tick.
    pub v_p: f64,
    /// Ticks left before the speed starts to decay.
    speed_hold: u32,
    /// Ticks left to keep turning, and in which direction (+1 left, -1 right).
    turn_ticks: u32,
    turn_sign: f64,
    /// Exact mode: the terminal reports releases.
    exact: bool,
    /// In exact mode: which of forward, back, left, right are held.
    held: [bool; 4],
    last_grid: Option<GridMove>,
    /// Which way the next step of marking time goes; alternated per move, not per tick,
    /// because a grid move spans several ticks.
    mark_left: bool,
    /// Tick of the previous decision, so a grid agent's key timers run for every tick of a move.
    last_tick: Option<u64>,
}

impl Keyboard {
    /// A keyboard agent for unicycle (`grid = false`) or grid kinematics.
    pub fn new(grid: bool) -> Self {
        Self { grid, ..Self::default() }
    }

    /// Advances one tick with the key events since the previous tick; returns `(v_p, v_r)`.
    pub fn step(&mut self, keys: &[KeyEvent]) -> (f64, f64) {
        if keys.iter().any(|k| k.action == KeyAction::Release) {
            self.exact = true;
        }
        for event in keys {
            let Some(cmd) = command(event.key) else { continue };
            if self.exact {
                self.exact_event(cmd, event.action);
            } else {
                self.repeat_event(cmd, event.action);
            }
        }
        if self.exact {
            if self.held[0] {
                self.v_p = (self.v_p + SPEED_STEP).min(MAX);
            } else if self.held[1] {
                self.v_p = (self.v_p - SPEED_STEP).max(-MAX);
            } else {
                self.decay();
            }
            let turn = f64::from(u8::from(self.held[2])) - f64::from(u8::from(self.held[3]));
            return (self.v_p, MAX * turn);
        }
        if self.speed_hold > 0 {
            self.speed_hold -= 1;
        } else {
            self.decay();
        }
        let v_r = if self.turn_ticks > 0 {
            self.turn_ticks -= 1;
            MAX * self.turn_sign
        } else {
            0.0
        };
        (self.v_p, v_r)
    }

    fn decay(&mut self) {
        self.v_p *= SPEED_DECAY;
        if self.v_p.abs() < 0.05 {
            self.v_p = 0.0;
        }
    }

    fn repeat_event(&mut self, cmd: Command, action: KeyAction) {
        match cmd {
            Command::Forward => {
                self.v_p = (self.v_p + SPEED_STEP).min(MAX);
                self.speed_hold = SPEED_HOLD;
            }
            Command::Back => {
                self.v_p = (self.v_p - SPEED_STEP).max(-MAX);
                self.speed_hold = SPEED_HOLD;
            }
            Command::Left | Command::Right => {
                let sign = if cmd == Command::Left { 1.0 } else { -1.0 };
                let ticks = if action == KeyAction::Press { TURN_TAP } else { TURN_REPEAT };
                if sign != self.turn_sign {
                    self.turn_ticks = 0;
                }
                self.turn_sign = sign;
                self.turn_ticks = self.turn_ticks.max(ticks);
            }
            Command::Stop => self.stop(),
        }
        if let Some(m) = grid_move(cmd) {
            self.last_grid = Some(m);
        }
    }

    fn exact_event(&mut self, cmd: Command, action: KeyAction) {
        let down = action != KeyAction::Release;
        let slot = match cmd {
            Command::Forward => 0,
            Command::Back => 1,
            Command::Left => 2,
            Command::Right => 3,
            Command::Stop => {
                self.stop();
                return;
            }
        };
        self.held[slot] = down;
        if down {
            self.last_grid = grid_move(cmd);
        } else if grid_move(cmd) == self.last_grid {
            self.last_grid = None;
        }
    }

    fn stop(&mut self) {
        self.v_p = 0.0;
        self.speed_hold = 0;
        self.turn_ticks = 0;
        self.held = [false; 4];
        self.last_grid = None;
    }

    /// The grid move for this decision: the held direction, or marking time.
    fn grid_action(&mut self) -> GridMove {
        let holding =
            if self.exact { self.held.iter().any(|h| *h) } else { self.speed_hold > 0 || self.turn_ticks > 0 };
        match self.last_grid {
            Some(m) if holding => m,
            _ => {
                self.mark_left = !self.mark_left;
                if self.mark_left { GridMove::Left } else { GridMove::Right }
            }
        }
    }
}

fn grid_move(cmd: Command) -> Option<GridMove> {
    match cmd {
        Command::Forward => Some(GridMove::Up),
        Command::Back => Some(GridMove::Down),
        Command::Left => Some(GridMove::Left),
        Command::Right => Some(GridMove::Right),
        Command::Stop => None,
    }
}

impl Agent for Keyboard {
    fn init(config: Config) -> Result<Self, String> {
        config.refuse_unknown_params(&[])?;
        Ok(Keyboard::new(matches!(config.kinematics, Kinematics::Grid(_))))
    }

    fn info(&self) -> AgentInfo {
        AgentInfo::new("keyboard", env!("CARGO_PKG_VERSION"), "driven by a human: arrows or wasd, space stops")
    }

    fn act(&mut self, obs: &Observation) -> Action {
        if self.grid {
            // A grid agent is asked once per move, which spans several ticks: the key timers run
            // through `step` for each tick since the last decision (the keys of the move come
            // last, so they count as fresh), and the move follows the last arrow.
            let elapsed = self.last_tick.map_or(1, |t| obs.tick.saturating_sub(t).max(1));
            self.last_tick = Some(obs.tick);
            for _ in 1..elapsed {
                self.step(&[]);
            }
            self.step(&obs.keys);
            Action::grid(self.grid_action())
        } else {
            let (v_p, v_r) = self.step(&obs.keys);
            Action::unicycle(v_p, v_r)
        }
    }
}

sds_sdk::export_agent!(Keyboard);

#[cfg(test)]
mod tests {
    use super::*;

    fn press(key: Key) -> KeyEvent {
        KeyEvent { key, action: KeyAction::Press }
    }

    fn repeat(key: Key) -> KeyEvent {
        KeyEvent { key, action: KeyAction::Repeat }
    }

    fn release(key: Key) -> KeyEvent {
        KeyEvent { key, action: KeyAction::Release }
    }

    #[test]
    fn held_forward_accelerates_then_decays_after_repeats_stop() {
        let mut k = Keyboard::new(false);
        k.step(&[press(Key::Up)]);
        for _ in 0..20 {
            k.step(&[repeat(Key::Char('w'))]);
        }
        assert_eq!(k.v_p, MAX);
        for _ in 1..SPEED_HOLD {
            assert_eq!(k.step(&[]).0, MAX);
        }
        assert!(k.step(&[]).0 < MAX);
        for _ in 0..100 {
            k.step(&[]);
        }
        assert_eq!(k.v_p, 0.0);
    }

    #[test]
    fn a_tap_turns_twenty_degrees_and_back_brakes_first() {
        let mut k = Keyboard::new(false);
        let tap = [press(Key::Left)];
        let turned: f64 = (0..40).map(|i| k.step(if i == 0 { &tap[..] } else { &[] }).1).sum();
        assert_eq!(turned, 20.0);
        k.step(&[press(Key::Up), press(Key::Up)]);
        assert_eq!(k.step(&[press(Key::Char('s'))]).0, SPEED_STEP);
    }

    #[test]
    fn release_events_switch_to_exact_mode() {
        let mut k = Keyboard::new(false);
        k.step(&[press(Key::Right), release(Key::Right)]);
        assert_eq!(k.step(&[press(Key::Right)]).1, -MAX);
        assert_eq!(k.step(&[]).1, -MAX);
        assert_eq!(k.step(&[release(Key::Right)]).1, 0.0);
        assert_eq!(k.step(&[press(Key::Space)]), (0.0, 0.0));
    }
}
