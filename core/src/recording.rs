//! Recordings: one agent's run, tick by tick, in a versioned JSON format that replays bit-exactly.
//!
//! The format is documented in `docs/FORMATS.md`. Floats are written by serde_json in their
//! shortest round-tripping form and read back with `float_roundtrip`, so bits survive.

use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::agent::Outcome;
use crate::dynamics::{Action, GridMove, Kinematics, Pose, free_motion, grid_move_ticks, validate_action};
use crate::goal::Goal;
use crate::limits::{self, MAX_TICKS};
use crate::map::Map;

/// Value of the `format` field of every recording.
pub const RECORDING_FORMAT: &str = "sds-recording";
/// Current version of the recording format.
///
/// Version 2: a grid move of `step` px spans `ceil(step / 2)` frames, each carrying the move, and
/// fuel has one entry per decision. Version 1 (still read and replayed as written): a grid move
/// took one frame. Unicycle recordings mean the same in both.
pub const RECORDING_VERSION: u32 = 2;
/// The oldest recording version this build reads.
pub const RECORDING_VERSION_MIN: u32 = 1;

/// Who produced a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedAgent {
    /// Display name (a player's name or the scenario's agent name).
    pub name: String,
    /// Agent kind: a bundled agent name such as "keyboard" or "social", or `"wasm:<file>"`.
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
        self.start_tick.saturating_add(self.frames.len().saturating_sub(1) as u64)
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
            Some(RECORDING_VERSION_MIN..=RECORDING_VERSION) => {}
            Some(v) => {
                return Err(version_err(format!(
                    "recording format version {v} is not supported (this build reads versions {RECORDING_VERSION_MIN} to {RECORDING_VERSION})"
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

    /// Frames one decision spans: a grid move's ticks from version 2 on, else one.
    fn frames_per_decision(&self) -> u32 {
        match self.agent.kinematics {
            Kinematics::Grid { step } if self.version >= 2 => grid_move_ticks(step),
            _ => 1,
        }
    }

    /// Number of `act` calls the run made: one per grid move, one per tick otherwise.
    pub fn decisions(&self) -> usize {
        let acts = self.frames.len().saturating_sub(1);
        acts.div_ceil(self.frames_per_decision() as usize)
    }

    /// Checks the content as a reader would; writers call it first, so nothing saved is refused
    /// when read back. The error names the first bad frame (0 for the header's numbers).
    pub fn check(&self) -> Result<(), (usize, String)> {
        self.validate()
    }

    fn validate(&self) -> Result<(), (usize, String)> {
        if self.frames.is_empty() {
            return Err((0, "a recording needs at least one frame".into()));
        }
        limits::check("agent.radius", self.agent.radius, limits::RADIUS).map_err(|m| (0, m))?;
        if let crate::dynamics::Kinematics::Grid { step } = self.agent.kinematics {
            limits::check("agent.kinematics.step", step, limits::GRID_STEP).map_err(|m| (0, m))?;
        }
        if let Some(t) = self.agent.goal.target {
            limits::check("agent.goal.target.x", t.x, limits::RECORDED_COORDINATE).map_err(|m| (0, m))?;
            limits::check("agent.goal.target.y", t.y, limits::RECORDED_COORDINATE).map_err(|m| (0, m))?;
        }
        // Bounding the ticks keeps `end_tick` and every replay length far from overflow.
        let len = self.frames.len() as u64;
        if self.start_tick > MAX_TICKS || len > MAX_TICKS + 1 - self.start_tick {
            return Err((
                0,
                format!(
                    "start_tick {} with {len} frames ends after tick {MAX_TICKS}, the longest episode",
                    self.start_tick
                ),
            ));
        }
        let last = self.frames.len() - 1;
        let per = self.frames_per_decision() as usize;
        for (k, f) in self.frames.iter().enumerate() {
            let inside =
                limits::RECORDED_COORDINATE.contains(f.pose.x) && limits::RECORDED_COORDINATE.contains(f.pose.y);
            if !f.pose.is_finite() || !inside || !(-180.0..180.0).contains(&f.pose.theta) {
                return Err((
                    k,
                    format!(
                        "pose {:?} is not finite, outside {} px or its heading is outside [-180, 180)",
                        f.pose,
                        limits::RECORDED_COORDINATE
                    ),
                ));
            }
            match f.action {
                Some(a) => {
                    if k == last {
                        return Err((k, "the last frame must not carry an action".into()));
                    }
                    validate_action(a, self.agent.kinematics).map_err(|e| (k, e.to_string()))?;
                    if k % per != 0 && self.frames[k - 1].action != Some(a) {
                        return Err((k, format!("a grid move lasts {per} frames, but the move changes within one")));
                    }
                }
                None if k != last => {
                    return Err((k, "only the last frame may lack an action".into()));
                }
                None => {}
            }
        }
        let acts = self.decisions();
        if !self.fuel.is_empty() && self.fuel.len() != acts {
            return Err((0, format!("{} fuel entries for {acts} decisions", self.fuel.len())));
        }
        Ok(())
    }

    /// Re-simulates the recorded actions from the first pose and checks every pose bit for bit.
    ///
    /// Agents never push each other, so a run depends only on its own actions and the walls. A
    /// grid move starts at the first frame and every `ceil(step / 2)` frames after it (a move is
    /// never cut short while the run goes on), so the frame index gives its tick.
    pub fn verify_replay(&self, map: &Map) -> Result<(), (usize, String)> {
        let (r, kinematics) = (self.agent.radius, self.agent.kinematics);
        let per = self.frames_per_decision() as usize;
        let legacy_grid = self.version < 2 && matches!(kinematics, Kinematics::Grid { .. });
        let mut pose = self.frames[0].pose;
        for (k, pair) in self.frames.windows(2).enumerate() {
            let Some(action) = pair[0].action else { break };
            pose = if legacy_grid {
                // Version 1 walked a whole grid move in one tick.
                let (delta, theta) = free_motion(pose, action, kinematics);
                let end = map.move_disc(pose.position(), r, delta).end;
                Pose { x: end.x, y: end.y, theta }
            } else {
                let tick = (k % per) as u32; // below frames_per_decision, a u32
                crate::world::advance_tick(map, pose, r, action, kinematics, tick).0
            };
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
