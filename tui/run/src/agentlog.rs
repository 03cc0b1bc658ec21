//! Agent logs where authors look: a controller wrapper that collects every line and fault of a
//! WASM agent into a shared sink, and the one-line text form `sds run --log` writes.
//!
//! A deterministic agent logs the same lines at the same ticks on every run, so the text is part
//! of the deterministic output: it carries no clock and no thread.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, PoisonError};

use crate::error::Error;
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

/// Every kind, in the order of [`LineKind::name`], for parsing.
const KINDS: [LineKind; 6] = [
    LineKind::Log(LogLevel::Debug),
    LineKind::Log(LogLevel::Info),
    LineKind::Log(LogLevel::Warn),
    LineKind::Log(LogLevel::Error),
    LineKind::Log(LogLevel::Stderr),
    LineKind::Fault,
];

/// One line of a log file read back: `sds run --log` output (with its `episode N` prefix) or a
/// tournament episode's log (without).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParsedLine {
    /// The `episode N` prefix, if the line had one.
    pub episode: Option<u64>,
    /// The line.
    pub line: AgentLogLine,
}

/// Reads one line of a log file back. `names` are the agents the reader knows of: a name that
/// holds spaces or a word such as `info:` is matched whole against them before the first
/// `KIND:` word is taken as the end of the name.
pub fn parse_line(text: &str, names: &[&str]) -> Option<ParsedLine> {
    let (episode, rest) = match text.strip_prefix("episode ") {
        Some(r) => {
            let (n, rest) = r.split_once(' ')?;
            (Some(n.parse::<u64>().ok()?), rest)
        }
        None => (None, text),
    };
    let (tick, rest) = if let Some(r) = rest.strip_prefix("init ") {
        (None, r)
    } else {
        let (t, r) = rest.strip_prefix("tick ")?.split_once(' ')?;
        (Some(t.parse::<u64>().ok()?), r)
    };
    let with_kind = |name: &str, after: &str| {
        KINDS.iter().find_map(|k| {
            let message = after.strip_prefix(k.name())?.strip_prefix(':')?;
            let message = message.strip_prefix(' ').unwrap_or(message);
            Some(AgentLogLine { agent: name.to_owned(), tick, kind: *k, message: message.to_owned() })
        })
    };
    let known = names
        .iter()
        .filter(|n| rest.len() > n.len() && rest.starts_with(**n) && rest.as_bytes()[n.len()] == b' ')
        .max_by_key(|n| n.len())
        .and_then(|n| with_kind(n, &rest[n.len() + 1..]));
    let line = known.or_else(|| rest.match_indices(' ').find_map(|(i, _)| with_kind(&rest[..i], &rest[i + 1..])))?;
    Some(ParsedLine { episode, line })
}

/// Lines the log pane keeps while agents play; older ones go first (and are counted).
pub const PANE_LINES: usize = 4096;

/// What the log pane of `sds watch` and `sds replay` shows: every agent's lines, newest last.
///
/// A live pane pulls from the sink the agents write to and keeps the newest [`PANE_LINES`]; a
/// replay's pane holds a file's lines, which were bounded when it was read. Each line carries the
/// tick it belongs to: its own, or for a line outside `act` (init, standard error before a fault,
/// end of episode) the tick at which it was written.
#[derive(Debug, Default)]
pub struct LogPane {
    source: Option<LogSink>,
    lines: VecDeque<(u64, AgentLogLine)>,
    /// Lines dropped past [`PANE_LINES`].
    pub dropped: u64,
}

impl LogPane {
    /// A pane fed by the controllers that write to `sink`.
    pub fn live(sink: LogSink) -> Self {
        Self { source: Some(sink), ..Self::default() }
    }

    /// A pane over lines read from a file, in file order. A line without a tick belongs to the
    /// tick of the line before it, except standard error written for a fault, which belongs to
    /// the fault's tick.
    pub fn fixed(lines: Vec<AgentLogLine>) -> Self {
        let mut at = vec![None; lines.len()];
        // Backwards: an untimed stderr run right before a fault of the same agent takes its tick.
        let mut fault: Option<(&str, u64)> = None;
        for (i, l) in lines.iter().enumerate().rev() {
            match (l.kind, l.tick) {
                (LineKind::Fault, Some(t)) => fault = Some((&l.agent, t)),
                (LineKind::Log(LogLevel::Stderr), None) if fault.is_some_and(|(a, _)| a == l.agent) => {
                    at[i] = fault.map(|(_, t)| t);
                }
                _ if l.agent == fault.map_or("", |(a, _)| a) => fault = None,
                _ => {}
            }
        }
        // Forwards: any other untimed line takes its agent's latest tick (0 before its first act).
        let mut last: std::collections::HashMap<String, u64> = std::collections::HashMap::new();
        let lines = lines
            .into_iter()
            .zip(at)
            .map(|(l, at)| {
                let t = l.tick.or(at).unwrap_or_else(|| last.get(&l.agent).copied().unwrap_or(0));
                last.insert(l.agent.clone(), t);
                (t, l)
            })
            .collect();
        Self { source: None, lines, dropped: 0 }
    }

    /// Moves what the agents wrote since the last pull, at tick `tick`, into the pane.
    pub fn pull(&mut self, tick: u64) {
        let Some(sink) = &self.source else { return };
        for line in drain(sink) {
            if self.lines.len() == PANE_LINES {
                self.lines.pop_front();
                self.dropped += 1;
            }
            self.lines.push_back((line.tick.unwrap_or(tick), line));
        }
    }

    /// The lines of `agent` that belong to tick `tick` or earlier, with the tick each belongs to.
    pub fn lines_of<'a>(&'a self, agent: &'a str, tick: u64) -> impl Iterator<Item = (u64, &'a AgentLogLine)> + 'a {
        self.lines.iter().filter(move |(at, l)| l.agent == agent && *at <= tick).map(|(at, l)| (*at, l))
    }

    /// True when `agent` has a warn, error, standard-error or fault line.
    pub fn has_notable(&self, agent: &str) -> bool {
        self.lines.iter().any(|(_, l)| l.agent == agent && l.kind.is_notable())
    }

    /// True when the pane holds no line at all.
    pub fn is_empty(&self) -> bool {
        self.lines.is_empty()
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

/// A log file read back for a replay: the lines of one episode, and notes on what was left out.
#[derive(Debug, Default)]
pub struct LogFile {
    /// The lines, in file order.
    pub lines: Vec<AgentLogLine>,
    /// Notes for the status panel: skipped lines, other episodes in the file, a cut.
    pub notes: Vec<String>,
}

/// Reads the log file `path` (at most [`crate::bounded::Kind::Log`]'s limit) for a replay of the
/// agents `names`. A file of `sds run --log` may hold several episodes: `episode` picks one, and
/// by default the first is taken and the notes say which others there are.
pub fn read_log_file(path: &std::path::Path, names: &[&str], episode: Option<u64>) -> crate::error::Result<LogFile> {
    let text = crate::bounded::read_text(path, crate::bounded::Kind::Log)?;
    let mut out = LogFile::default();
    let mut episodes: Vec<u64> = Vec::new();
    let (mut first_bad, mut bad) = (0usize, 0usize);
    for (i, raw) in text.lines().enumerate() {
        if raw.is_empty() || (raw.starts_with("... ") && raw.contains(" more line(s) cut at ")) {
            if !raw.is_empty() {
                out.notes.push(format!("{}: {raw}", path.display()));
            }
            continue;
        }
        let Some(parsed) = parse_line(raw, names) else {
            if bad == 0 {
                first_bad = i + 1;
            }
            bad += 1;
            continue;
        };
        if let Some(e) = parsed.episode
            && !episodes.contains(&e)
        {
            episodes.push(e);
        }
        let wanted = episode.or(episodes.first().copied());
        if parsed.episode.is_none() || parsed.episode == wanted {
            out.lines.push(parsed.line);
        }
    }
    if bad > 0 {
        out.notes.push(format!("{}:{first_bad}: not a log line; {bad} such line(s) skipped", path.display()));
    }
    if let Some(e) = episode
        && !episodes.contains(&e)
    {
        crate::bail!(
            "{}: no lines of episode {e} (the file holds {})",
            path.display(),
            if episodes.is_empty() { "no episode numbers".to_owned() } else { format!("episodes {episodes:?}") }
        );
    }
    if episode.is_none() && episodes.len() > 1 {
        out.notes.push(format!(
            "{}: showing episode {} of {} (pick one with --log-episode)",
            path.display(),
            episodes[0],
            episodes.len()
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(agent: &str, tick: Option<u64>, kind: LineKind, message: &str) -> AgentLogLine {
        AgentLogLine { agent: agent.to_owned(), tick, kind, message: message.to_owned() }
    }

    #[test]
    fn every_written_line_reads_back_as_itself() {
        let names = ["robot", "walker 2", "info: odd", "a"];
        let cases = [
            line("robot", Some(12), LineKind::Log(LogLevel::Info), "replanned: 3 waypoints"),
            line("walker 2", None, LineKind::Log(LogLevel::Stderr), "thread panicked at x.rs:1:2:"),
            line("info: odd", Some(0), LineKind::Log(LogLevel::Warn), "warn: nested: colons"),
            line("a", Some(u64::MAX), LineKind::Fault, "out-of-fuel: used 10000000"),
            line("robot", Some(7), LineKind::Log(LogLevel::Debug), ""),
        ];
        for case in cases {
            let text = case.text();
            let plain = parse_line(&text, &names).unwrap_or_else(|| panic!("{text:?} did not parse"));
            assert_eq!((plain.episode, &plain.line), (None, &case), "{text:?}");
            let run = format!("episode 41 {text}");
            let prefixed = parse_line(&run, &names).unwrap_or_else(|| panic!("{run:?} did not parse"));
            assert_eq!((prefixed.episode, &prefixed.line), (Some(41), &case), "{run:?}");
        }
    }

    #[test]
    fn an_unknown_name_ends_at_the_first_kind_word() {
        let p = parse_line("tick 3 ghost-9 error: lost: the path", &[]).unwrap();
        assert_eq!(p.line, line("ghost-9", Some(3), LineKind::Log(LogLevel::Error), "lost: the path"));
    }

    #[test]
    fn lines_that_are_not_log_lines_are_refused() {
        for text in
            ["", "tick x robot info: a", "episode robot info: a", "tick 3 robot", "init robot verbose: a", "hello"]
        {
            assert_eq!(parse_line(text, &["robot"]), None, "{text:?}");
        }
    }

    #[test]
    fn a_replay_pane_files_each_line_under_the_tick_it_belongs_to() {
        let pane = LogPane::fixed(vec![
            line("s", Some(3), LineKind::Log(LogLevel::Info), "s first"),
            line("r", None, LineKind::Log(LogLevel::Info), "init"),
            line("r", Some(5), LineKind::Log(LogLevel::Info), "five"),
            line("r", None, LineKind::Log(LogLevel::Stderr), "panicked"),
            line("s", Some(7), LineKind::Log(LogLevel::Info), "other agent"),
            line("r", Some(9), LineKind::Fault, "trap"),
            line("r", None, LineKind::Log(LogLevel::Info), "end"),
            line("s", None, LineKind::Log(LogLevel::Stderr), "not before a fault of s"),
        ]);
        assert_eq!(pane.lines_of("s", 9).map(|(at, _)| at).collect::<Vec<_>>(), [3, 7, 7]);
        let at = |t| pane.lines_of("r", t).map(|(at, l)| (at, l.message.as_str())).collect::<Vec<_>>();
        assert_eq!(at(0), [(0, "init")]);
        assert_eq!(at(8), [(0, "init"), (5, "five")]);
        assert_eq!(at(9), [(0, "init"), (5, "five"), (9, "panicked"), (9, "trap"), (9, "end")]);
        assert!(pane.has_notable("r"));
        let quiet = LogPane::fixed(vec![line("q", Some(1), LineKind::Log(LogLevel::Info), "x")]);
        assert!(!quiet.has_notable("q"));
    }

    #[test]
    fn a_live_pane_keeps_the_newest_lines_within_its_bound() {
        let sink = LogSink::default();
        let mut pane = LogPane::live(Arc::clone(&sink));
        for i in 0..PANE_LINES as u64 + 10 {
            sink.lock().unwrap_or_else(PoisonError::into_inner).push(line(
                "r",
                Some(i),
                LineKind::Log(LogLevel::Info),
                "x",
            ));
            if i % 100 == 0 {
                pane.pull(i);
            }
        }
        pane.pull(u64::MAX);
        assert_eq!(pane.lines_of("r", u64::MAX).count(), PANE_LINES);
        assert_eq!(pane.dropped, 10);
        assert_eq!(pane.lines_of("r", u64::MAX).next().map(|(at, _)| at), Some(10));
    }

    #[test]
    fn a_log_file_of_several_episodes_shows_one_and_says_so() {
        let dir = std::env::temp_dir().join(format!("sds-agentlog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let path = dir.join("run.log");
        let text = "episode 0 tick 1 r info: a\nepisode 1 tick 1 r info: b\nnot a line\nepisode 1 tick 2 r warn: c\n";
        std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
        let first = read_log_file(&path, &["r"], None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(first.lines.iter().map(|l| l.message.as_str()).collect::<Vec<_>>(), ["a"]);
        assert!(
            first.notes.iter().any(|n| n.ends_with("run.log:3: not a log line; 1 such line(s) skipped")),
            "{:?}",
            first.notes
        );
        assert!(first.notes.iter().any(|n| n.contains("showing episode 0 of 2")), "{:?}", first.notes);
        let second = read_log_file(&path, &["r"], Some(1)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(second.lines.iter().map(|l| l.message.as_str()).collect::<Vec<_>>(), ["b", "c"]);
        let missing = read_log_file(&path, &["r"], Some(7)).map(|_| ()).unwrap_err().to_string();
        assert!(missing.contains("no lines of episode 7 (the file holds episodes [0, 1])"), "{missing}");
        std::fs::remove_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    }
}
