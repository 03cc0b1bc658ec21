//! Recordings: one agent's run, tick by tick, in a versioned JSON format that replays bit-exactly.
//!
//! The format is documented in `docs/FORMATS.md`. Floats are written by serde_json in their
//! shortest round-tripping form and read back with `float_roundtrip`, so bits survive.

use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::agent::Outcome;
use crate::dynamics::{Action, GridMove, Kinematics, Pose, validate_action};
use crate::goal::Goal;
use crate::map::Map;

/// Value of the `format` field of every recording.
pub const RECORDING_FORMAT: &str = "sds-recording";
/// Current version of the recording format.
pub const RECORDING_VERSION: u32 = 1;

/// Who produced a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedAgent {
    /// Display name (a player's name or the scenario's agent name).
    pub name: String,
    /// Agent kind: a bundled agent name such as "keyboard" or "social", or "wasm:<file>".
    pub kind: String,
    /// True when a person drove it.
    pub human: bool,
    /// The goal it pursued.
    pub goal: Goal,
    /// Disc radius in pixels.
    pub radius: f64,
    /// How it moved.
    pub kinematics: Kinematics,
}

/// One tick of a run: the pose at the start of the tick and the action taken during it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Pose at this tick.
    pub pose: Pose,
    /// Action taken from this pose; `None` on the last frame.
    pub action: Option<Action>,
}

/// A finished run of one agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// Always [`RECORDING_FORMAT`].
    pub format: String,
    /// Format version, [`RECORDING_VERSION`] when written by this build.
    pub version: u32,
    /// Name of the scenario the run came from.
    pub scenario: String,
    /// The episode seed.
    pub seed: u64,
    /// The agent.
    pub agent: RecordedAgent,
    /// Episode tick of the first frame.
    pub start_tick: u64,
    /// How the run ended.
    pub outcome: Outcome,
    /// One frame per tick, first to last.
    pub frames: Vec<Frame>,
    /// Fuel each `act` call used, parallel to the frames that carry an action (empty if unmetered).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fuel: Vec<u64>,
}

/// What is wrong with a recording file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    /// Not JSON, or JSON of the wrong shape.
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// Not a recording at all, or one written by an incompatible version.
    #[error("{file}: {message}")]
    Version {
        /// File name.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Well-formed but inconsistent content.
    #[error("{file}: frame {frame}: {message}")]
    Content {
        /// File name.
        file: String,
        /// Index of the first bad frame.
        frame: usize,
        /// What is wrong.
        message: String,
    },
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
}

impl Recording {
    /// Last tick at which the agent is present (inclusive).
    pub fn end_tick(&self) -> u64 {
        self.start_tick + self.frames.len().saturating_sub(1) as u64
    }

    /// Frame shown at episode tick `tick`, if the agent is present then.
    pub fn frame_at(&self, tick: u64) -> Option<&Frame> {
        let k = tick.checked_sub(self.start_tick)?;
        self.frames.get(usize::try_from(k).ok()?)
    }

    /// Serialises to the JSON format.
    pub fn to_json(&self) -> String {
        // Serialising plain data with finite floats cannot fail.
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
    }

    /// Parses and validates a recording; `file` names it in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Recording, RecordingError> {
        let syntax = |e: serde_json::Error| RecordingError::Syntax {
            file: file.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string().split(" at line").next().unwrap_or_default().to_string(),
        };
        let header: Header = serde_json::from_str(text).map_err(syntax)?;
        let version_err = |message: String| RecordingError::Version { file: file.to_string(), message };
        match header.format.as_deref() {
            Some(RECORDING_FORMAT) => {}
            Some(other) => {
                return Err(version_err(format!("not a recording (format is `{other}`)")));
            }
            None => return Err(version_err("not a recording (no `format` field)".into())),
        }
        match header.version {
            Some(RECORDING_VERSION) => {}
            Some(v) => {
                return Err(version_err(format!(
                    "recording format version {v} is not supported (this build reads version {RECORDING_VERSION})"
                )));
            }
            None => return Err(version_err("no `version` field".into())),
        }
        let rec: Recording = serde_json::from_str(text).map_err(syntax)?;
        rec.validate().map_err(|(frame, message)| RecordingError::Content {
            file: file.to_string(),
            frame,
            message,
        })?;
        Ok(rec)
    }

    fn validate(&self) -> Result<(), (usize, String)> {
        if self.frames.is_empty() {
            return Err((0, "a recording needs at least one frame".into()));
        }
        if !(self.agent.radius.is_finite() && self.agent.radius > 0.0) {
            return Err((0, format!("agent radius {} is not a positive number", self.agent.radius)));
        }
        let last = self.frames.len() - 1;
        for (k, f) in self.frames.iter().enumerate() {
            if !f.pose.is_finite() || !(-180.0..180.0).contains(&f.pose.theta) {
                return Err((k, format!("pose {:?} is not finite or its heading is outside [-180, 180)", f.pose)));
            }
            match f.action {
                Some(a) => {
                    if k == last {
                        return Err((k, "the last frame must not carry an action".into()));
                    }
                    validate_action(a, self.agent.kinematics).map_err(|e| (k, e.to_string()))?;
                }
                None if k != last => {
                    return Err((k, "only the last frame may lack an action".into()));
                }
                None => {}
            }
        }
        let acts = self.frames.len() - 1;
        if !self.fuel.is_empty() && self.fuel.len() != acts {
            return Err((0, format!("{} fuel entries for {acts} actions", self.fuel.len())));
        }
        Ok(())
    }

    /// Re-simulates the recorded actions from the first pose and checks every pose bit for bit.
    ///
    /// Agents never push each other, so a run depends only on its own actions and the walls.
    pub fn verify_replay(&self, map: &Map) -> Result<(), (usize, String)> {
        let mut pose = self.frames[0].pose;
        for (k, pair) in self.frames.windows(2).enumerate() {
            let Some(action) = pair[0].action else { break };
            pose = crate::world::advance(map, pose, self.agent.radius, action, self.agent.kinematics).0;
            let want = pair[1].pose;
            if pose.x.to_bits() != want.x.to_bits()
                || pose.y.to_bits() != want.y.to_bits()
                || pose.theta.to_bits() != want.theta.to_bits()
            {
                return Err((k + 1, format!("replayed pose {pose:?} differs from recorded {want:?}")));
            }
        }
        Ok(())
    }
}

fn grid_code(m: GridMove) -> f64 {
    match m {
        GridMove::Up => 0.0,
        GridMove::Down => 1.0,
        GridMove::Left => 2.0,
        GridMove::Right => 3.0,
    }
}

impl Serialize for Frame {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let n = match self.action {
            None => 3,
            Some(Action::Grid(_)) => 4,
            Some(Action::Unicycle { .. }) => 5,
        };
        let mut seq = s.serialize_seq(Some(n))?;
        seq.serialize_element(&self.pose.x)?;
        seq.serialize_element(&self.pose.y)?;
        seq.serialize_element(&self.pose.theta)?;
        match self.action {
            None => {}
            Some(Action::Grid(m)) => seq.serialize_element(&grid_code(m))?,
            Some(Action::Unicycle { v_p, v_r }) => {
                seq.serialize_element(&v_p)?;
                seq.serialize_element(&v_r)?;
            }
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for Frame {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct FrameVisitor;
        impl<'de> Visitor<'de> for FrameVisitor {
            type Value = Frame;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a frame [x, y, theta], [x, y, theta, move] or [x, y, theta, v_p, v_r]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Frame, A::Error> {
                let mut v = [0.0f64; 5];
                let mut n = 0;
                while let Some(x) = seq.next_element::<f64>()? {
                    if n == 5 {
                        return Err(de::Error::invalid_length(6, &self));
                    }
                    v[n] = x;
                    n += 1;
                }
                let pose = Pose { x: v[0], y: v[1], theta: v[2] };
                let action = match n {
                    3 => None,
                    4 => Some(Action::Grid(match v[3] {
                        0.0 => GridMove::Up,
                        1.0 => GridMove::Down,
                        2.0 => GridMove::Left,
                        3.0 => GridMove::Right,
                        _ => {
                            return Err(de::Error::custom(format!("grid move code {} is not 0-3", v[3])));
                        }
                    })),
                    5 => Some(Action::Unicycle { v_p: v[3], v_r: v[4] }),
                    _ => return Err(de::Error::invalid_length(n, &self)),
                };
                Ok(Frame { pose, action })
            }
        }
        d.deserialize_seq(FrameVisitor)
    }
}
