//! The observe/act interface every agent kind goes through: what an agent is told, what it answers.
//!
//! The WASM host (`sds-host`) implements [`Controller`] for plugins; tests use native doubles.
//! These types mirror `agents/wit/agent.wit` one to one.

use crate::dynamics::{Action, Kinematics, Pose, Vec2};
use crate::goal::{Goal, GoalKind, GoalRules};
use crate::map::Map;

/// A key the keyboard agent understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Key {
    /// Arrow up.
    Up,
    /// Arrow down.
    Down,
    /// Arrow left.
    Left,
    /// Arrow right.
    Right,
    /// Space bar.
    Space,
    /// Any other printable character (WASD arrive as characters).
    Char(char),
}

/// Whether a key went down, repeated while held, or came up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KeyAction {
    /// First press.
    Press,
    /// Auto-repeat while held.
    Repeat,
    /// Release; only some terminals report it.
    Release,
}

/// A keyboard event delivered to an agent marked human.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KeyEvent {
    /// Which key.
    pub key: Key,
    /// What happened to it.
    pub action: KeyAction,
}

/// A named binary blob (model weights) handed to an agent at init; the guest never opens files.
#[derive(Debug, Clone, PartialEq)]
pub struct Asset {
    /// Name given in the scenario.
    pub name: String,
    /// File contents.
    pub data: Vec<u8>,
}

/// Everything an agent is told once, before the first tick.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// Agent id, unique within the episode (ghosts included).
    pub id: u32,
    /// Display name.
    pub name: String,
    /// How the agent moves.
    pub kinematics: Kinematics,
    /// Disc radius in pixels.
    pub radius: f64,
    /// The agent's social goal.
    pub goal: Goal,
    /// The static map.
    pub map: Map,
    /// Numbers that decide when goals count as reached.
    pub rules: GoalRules,
    /// Scenario parameters for this agent, sorted by key.
    pub params: Vec<(String, String)>,
    /// Seed for the agent's own randomness.
    pub seed: u64,
    /// Binary assets named in the scenario.
    pub assets: Vec<Asset>,
    /// Time step in seconds.
    pub dt: f64,
    /// Episode time limit in ticks.
    pub time_limit: u64,
}

/// What an agent says about itself at init.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AgentInfo {
    /// Agent name.
    pub name: String,
    /// Agent version.
    pub version: String,
    /// One-line description.
    pub description: String,
}

/// Another agent as seen in an observation: the relational view of eq. 9-10.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherView {
    /// Its id.
    pub id: u32,
    /// Its pose.
    pub pose: Pose,
    /// The action it took on the previous tick, if any.
    pub last_action: Option<Action>,
    /// Its radius.
    pub radius: f64,
    /// True for replayed recordings.
    pub ghost: bool,
    /// Its goal, only when the scenario makes goals visible.
    pub goal: Option<GoalKind>,
}

/// What an agent sees at the start of a tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Current tick, counted from the start of the episode.
    pub tick: u64,
    /// Own pose.
    pub pose: Pose,
    /// Own previous action.
    pub last_action: Option<Action>,
    /// Own goal.
    pub goal: Goal,
    /// Progress towards the goal in [0, 1] (distance covered, or hold timer filled).
    pub goal_progress: f64,
    /// Every other agent present in the world, ordered by id.
    pub others: Vec<OtherView>,
    /// Key events since the previous tick (human agents only).
    pub keys: Vec<KeyEvent>,
}

/// A labelled polyline an agent asks the UI to draw (planned path, predictions).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    /// Label such as "plan" or "prediction".
    pub label: String,
    /// Points in world pixels.
    pub points: Vec<Vec2>,
}

/// Bounds on debug drawing, so a guest cannot flood the host.
pub const MAX_DEBUG_POLYLINES: usize = 64;
/// Bounds on the total number of debug points per tick.
pub const MAX_DEBUG_POINTS: usize = 4096;

/// An agent's answer to one observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ActOutput {
    /// The motion to take this tick.
    pub action: Action,
    /// Optional overlay drawing.
    pub debug: Vec<Polyline>,
    /// Fuel the call consumed, when the agent runs metered (WASM plugins).
    pub fuel: Option<u64>,
}

impl ActOutput {
    /// An output with no drawing and no fuel figure.
    pub fn action(action: Action) -> Self {
        Self { action, debug: Vec::new(), fuel: None }
    }
}

/// Why an agent was stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// `init` failed or returned an error.
    Init,
    /// The guest trapped (panic, unreachable, bad memory access).
    Trap,
    /// The per-call fuel budget ran out.
    OutOfFuel,
    /// The memory cap was hit.
    Memory,
    /// The stack cap was hit.
    StackOverflow,
    /// The wall-clock safety net fired.
    Deadline,
    /// The action was NaN, out of range or of the wrong kinematics.
    InvalidAction,
    /// The debug drawing exceeded its bounds.
    OversizedDebug,
    /// Anything else the host could not classify.
    Other,
}

/// A misbehaving agent, as a value: the episode records it and goes on.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind:?}: {message}")]
pub struct AgentFault {
    /// Category.
    pub kind: FaultKind,
    /// Human-readable reason, lower-case.
    pub message: String,
}

impl AgentFault {
    /// Builds a fault.
    pub fn new(kind: FaultKind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into() }
    }
}

/// How an agent's episode ended, as told to the agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The goal was reached.
    Success,
    /// The run ended on a collision (only when the scenario ends runs on collision).
    Collision,
    /// The time limit passed.
    Timeout,
    /// The agent faulted.
    Fault,
}

/// Anything that can drive an agent: a WASM plugin, a native test double.
///
/// `Send` so that tournaments can run whole episodes on worker threads.
pub trait Controller: Send {
    /// Called once before the first tick.
    fn init(&mut self, config: &AgentConfig) -> Result<AgentInfo, AgentFault>;
    /// Called once per tick while the agent is running (a grid agent: once per move, when the
    /// previous move is done).
    fn act(&mut self, observation: &Observation) -> Result<ActOutput, AgentFault>;
    /// Called once when the agent's run ends; errors are ignored.
    fn end_episode(&mut self, _outcome: Outcome) {}
}
