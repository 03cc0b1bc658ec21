//! Agent logs where authors look: a controller wrapper that collects every line and fault of a
//! WASM agent into a shared sink, and the one-line text form `sds run --log` writes.
//!
//! A deterministic agent logs the same lines at the same ticks on every run, so the text is part
//! of the deterministic output: it carries no clock and no thread.

use std::sync::{Arc, Mutex, PoisonError};

use sds_core::agent::{ActOutput, AgentConfig, AgentFault, AgentInfo, Controller, FaultKind, Observation, Outcome};
use sds_host::{LogLevel, WasmController};

/// One line of an agent's log, or its fault.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentLogLine {
    /// The agent's name in the scenario.
    pub agent: String,
    /// Tick of the call; `None` for init and end of episode.
    pub tick: Option<u64>,
    /// What kind of line.
    pub kind: LineKind,
    /// The text: the message, or the fault's reason.
    pub message: String,
}

/// A log level, standard error, or a fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineKind {
    /// A line the agent logged, at this level.
    Log(LogLevel),
    /// The fault that stopped the agent.
    Fault,
}

impl LineKind {
    /// Lower-case name, as printed.
    pub fn name(self) -> &'static str {
        match self {
            LineKind::Log(LogLevel::Debug) => "debug",
            LineKind::Log(LogLevel::Info) => "info",
            LineKind::Log(LogLevel::Warn) => "warn",
            LineKind::Log(LogLevel::Error) => "error",
            LineKind::Log(LogLevel::Stderr) => "stderr",
            LineKind::Fault => "fault",
        }
    }

    /// True for warn, error, standard error (a panic's message) and faults: worth a file in a tournament.
    pub fn is_notable(self) -> bool {
        !matches!(self, LineKind::Log(LogLevel::Debug | LogLevel::Info))
    }
}

impl AgentLogLine {
    /// `tick 12 walker-1 info: message` (`init` instead of a tick outside `act`).
    pub fn text(&self) -> String {
        let at = self.tick.map_or_else(|| "init".to_owned(), |t| format!("tick {t}"));
        format!("{at} {} {}: {}", self.agent, self.kind.name(), self.message)
    }
}

/// Where the wrapped controllers put their lines, in call order.
pub type LogSink = Arc<Mutex<Vec<AgentLogLine>>>;

thread_local! {
    /// The sink of the controllers built on this thread, for runners that give each episode a
    /// thread of its own at a time (tournament workers).
    static THREAD_SINK: LogSink = LogSink::default();
}

/// This thread's sink: see [`crate::agents::Agents::with_thread_log`].
pub fn thread_sink() -> LogSink {
    THREAD_SINK.with(Arc::clone)
}

/// Bytes of one tournament episode's log file; later lines are cut with a note saying how many.
pub const EPISODE_LOG_BYTES: usize = 1 << 20;

/// The text of one episode's log file, at most [`EPISODE_LOG_BYTES`] plus the closing note.
pub fn episode_file(lines: &[AgentLogLine]) -> String {
    let mut text = String::new();
    let mut cut = 0usize;
    for line in lines {
        let t = line.text();
        if cut > 0 || text.len() + t.len() + 1 > EPISODE_LOG_BYTES {
            cut += 1;
            continue;
        }
        text.push_str(&t);
        text.push('\n');
    }
    if cut > 0 {
        text.push_str(&format!("... {cut} more line(s) cut at {EPISODE_LOG_BYTES} bytes\n"));
    }
    text
}

/// Takes every line collected so far.
pub fn drain(sink: &LogSink) -> Vec<AgentLogLine> {
    std::mem::take(&mut *sink.lock().unwrap_or_else(PoisonError::into_inner))
}

/// A WASM controller whose log lines and fault go to a [`LogSink`] after every call.
pub struct Logged {
    inner: WasmController,
    agent: String,
    sink: LogSink,
    /// Set once the fault is in the sink: a faulted agent keeps answering with the same fault.
    reported: bool,
    /// The host's count of dropped lines when this episode began.
    dropped_before: u64,
}

impl Logged {
    /// Wraps `inner`, which plays the agent `agent`.
    pub fn new(inner: WasmController, agent: &str, sink: LogSink) -> Self {
        Self { inner, agent: agent.to_owned(), sink, reported: false, dropped_before: 0 }
    }

    fn flush(&mut self, tick: Option<u64>, fault: Option<&AgentFault>) {
        let lines = self.inner.drain_log();
        let mut sink = self.sink.lock().unwrap_or_else(PoisonError::into_inner);
        for line in lines {
            sink.push(AgentLogLine {
                agent: self.agent.clone(),
                tick: line.tick,
                kind: LineKind::Log(line.level),
                message: line.message,
            });
        }
        if let Some(fault) = fault
            && !self.reported
        {
            self.reported = true;
            sink.push(AgentLogLine {
                agent: self.agent.clone(),
                tick,
                kind: LineKind::Fault,
                message: format!("{}: {}", kind_name(fault.kind), fault.message),
            });
        }
    }
}

/// A fault kind as its persisted kebab-case name (`out-of-fuel`).
fn kind_name(kind: FaultKind) -> String {
    serde_json::to_string(&kind).map(|s| s.trim_matches('"').to_owned()).unwrap_or_else(|_| format!("{kind:?}"))
}

impl Controller for Logged {
    fn init(&mut self, config: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        self.reported = false;
        self.dropped_before = self.inner.dropped_log_lines();
        let result = self.inner.init(config);
        self.flush(None, result.as_ref().err());
        result
    }

    fn act(&mut self, observation: &Observation) -> Result<ActOutput, AgentFault> {
        let result = self.inner.act(observation);
        self.flush(Some(observation.tick), result.as_ref().err());
        result
    }

    fn end_episode(&mut self, outcome: Outcome) {
        self.inner.end_episode(outcome);
        self.flush(None, None);
        let dropped = self.inner.dropped_log_lines() - self.dropped_before;
        if dropped > 0 {
            self.sink.lock().unwrap_or_else(PoisonError::into_inner).push(AgentLogLine {
                agent: self.agent.clone(),
                tick: None,
                kind: LineKind::Log(LogLevel::Warn),
                message: format!("the host dropped {dropped} more log line(s) this episode, past its bound"),
            });
        }
    }
}
