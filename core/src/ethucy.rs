//! ETH/UCY pedestrian files: parsing with line-numbered errors, the track rules, and import as recordings.
//!
//! A file has one row per (frame, pedestrian): `frame_id ped_id x y`, whitespace separated,
//! metres in the world plane, annotated every `frame_step` frames (10 frames = 0.4 s, 2.5 Hz).
//! Rules (copied into docs/DESIGN.md):
//! - **Bad rows** (not four numbers, a non-integral or negative frame or id, a non-finite
//!   coordinate) are skipped and reported with their 1-based line number; a file without one
//!   good row is an error.
//! - **Duplicated rows** (same frame and pedestrian): an exact repeat is dropped silently
//!   (counted); a repeat with another position keeps the first row and is reported with both lines.
//! - **Frame step**: the most common difference between consecutive annotations of one
//!   pedestrian (ties to the smaller), so a file annotated every 6 or 10 frames needs no flag.
//! - **Gaps**: consecutive annotations of one pedestrian further apart than one step are bridged
//!   by the interpolation when at most [`MAX_BRIDGED_STEPS`] steps apart (up to two missing
//!   annotations, 1.2 s); a longer gap means the person left and came back, and the track is
//!   split into two recordings (`part` 1, 2, …).
//! - **Time**: tick `= (frame − first frame of the file) · 24 / frame_step`, so one step is 0.4 s
//!   at 60 ticks per second and every pedestrian of the file shares one clock (tick 0 = the
//!   file's first frame, or `from` when importing a segment).
//! - **Resampling**: positions are interpolated *linearly* between consecutive annotations.
//!   Linear, not a spline, because a spline would let the path before an annotation depend on the
//!   annotations after it, and the benchmark must not leak the future into the observed part.
//! - **Headings and actions** come from a closed-loop tracker in the simulator's own dynamics
//!   (eq. 6 moves along the current heading, then turns): each tick the agent moves the
//!   projection of the offset to the next interpolated point on its heading (backwards when the
//!   point lies behind), clamped to ±2 px/tick, and turns by at most 2°/tick toward the
//!   annotation that ends the current segment. A person standing still (a segment under 1 px)
//!   keeps their heading instead of spinning toward annotation noise. The recording is then exactly what
//!   `world::advance` produces, so it replays bit for bit; the report gives how far the tracked
//!   path strays from the annotations (it lags where a person turns faster than 120°/s or walks
//!   faster than 2 px/tick).

use crate::agent::Outcome;
use crate::dynamics::{Action, Kinematics, Pose, Vec2, wrap_degrees};
use crate::goal::{Goal, GoalKind};
use crate::map::Map;
use crate::recording::{Frame, RECORDING_FORMAT, RECORDING_VERSION, RecordedAgent, Recording};

/// Ticks per annotation step: 0.4 s at 60 ticks per second.
pub const TICKS_PER_STEP: u64 = 24;

/// Annotation steps a gap may span and still be bridged (two missing annotations).
pub const MAX_BRIDGED_STEPS: i64 = 3;

/// A row that was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct BadRow {
    /// 1-based line number.
    pub line: usize,
    /// Why it was skipped.
    pub reason: String,
}

/// One annotation of one pedestrian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Frame id.
    pub frame: i64,
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// 1-based line it came from.
    pub line: usize,
}

/// One pedestrian's annotations between two long gaps, sorted by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Pedestrian id in the file.
    pub ped: i64,
    /// 1 for the first appearance, 2 after the first long gap, …
    pub part: u32,
    /// Annotations, sorted by frame, at least one.
    pub samples: Vec<Sample>,
}

/// What parsing found besides the tracks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParseReport {
    /// Good rows read.
    pub rows: usize,
    /// Skipped rows.
    pub bad_rows: Vec<BadRow>,
    /// Exact repeats dropped.
    pub duplicates: usize,
    /// Repeats with another position: (kept line, dropped line).
    pub conflicts: Vec<(usize, usize)>,
    /// Gaps bridged by interpolation.
    pub bridged_gaps: usize,
    /// Long gaps that split a pedestrian into two tracks.
    pub splits: usize,
}

/// A parsed file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Frames between consecutive annotations.
    pub frame_step: i64,
    /// Smallest frame id in the file.
    pub first_frame: i64,
    /// Largest frame id in the file.
    pub last_frame: i64,
    /// Tracks, by pedestrian id then part.
    pub tracks: Vec<Track>,
    /// What was skipped, merged or split.
    pub report: ParseReport,
}

/// Why a file cannot be used at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EthUcyError {
    /// No good row.
    #[error("{file}: no usable row ({bad} bad rows{first})")]
    Empty {
        /// File name.
        file: String,
        /// Bad rows seen.
        bad: usize,
        /// The first bad row, spelled out.
        first: String,
    },
    /// The import settings put the scene outside the world.
    #[error("{file}: {message}")]
    Placement {
        /// File name.
        file: String,
        /// What is wrong.
        message: String,
    },
}

fn parse_row(text: &str) -> Result<(i64, i64, f64, f64), String> {
    let fields: Vec<&str> = text.split_whitespace().collect();
    if fields.len() != 4 {
        return Err(format!("expected 4 fields `frame ped x y`, found {}", fields.len()));
    }
    let num = |i: usize, what: &str| -> Result<f64, String> {
        fields[i].parse::<f64>().map_err(|_| format!("{what} `{}` is not a number", fields[i]))
    };
    let int = |i: usize, what: &str| -> Result<i64, String> {
        let v = num(i, what)?;
        if v.is_finite() && v.fract() == 0.0 && (0.0..9.0e15).contains(&v) {
            Ok(v as i64)
        } else {
            Err(format!("{what} `{}` is not a non-negative whole number", fields[i]))
        }
    };
    let frame = int(0, "frame")?;
    let ped = int(1, "pedestrian id")?;
    let (x, y) = (num(2, "x")?, num(3, "y")?);
    if !(x.is_finite() && y.is_finite()) {
        return Err(format!("position ({}, {}) is not finite", fields[2], fields[3]));
    }
    Ok((frame, ped, x, y))
}

/// Parses a file's text; `file` names it in errors. Blank lines and `#` comments are ignored.
pub fn parse(text: &str, file: &str) -> Result<Scene, EthUcyError> {
    let mut report = ParseReport::default();
    let mut rows: Vec<(i64, Sample)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        match parse_row(t) {
            Ok((frame, ped, x, y)) => rows.push((ped, Sample { frame, x, y, line })),
            Err(reason) => report.bad_rows.push(BadRow { line, reason }),
        }
    }
    if rows.is_empty() {
        let first = report.bad_rows.first().map(|b| format!("; line {}: {}", b.line, b.reason)).unwrap_or_default();
        return Err(EthUcyError::Empty { file: file.to_string(), bad: report.bad_rows.len(), first });
    }
    report.rows = rows.len();
    // Stable: among equal (ped, frame) the earlier line comes first and is the one kept.
    rows.sort_by_key(|(ped, s)| (*ped, s.frame));
    let mut by_ped: Vec<(i64, Vec<Sample>)> = Vec::new();
    for (ped, s) in rows {
        match by_ped.last_mut() {
            Some((p, v)) if *p == ped => {
                let last = v.last().copied();
                match last {
                    Some(l) if l.frame == s.frame => {
                        if l.x.to_bits() == s.x.to_bits() && l.y.to_bits() == s.y.to_bits() {
                            report.duplicates += 1;
                        } else {
                            report.conflicts.push((l.line, s.line));
                        }
                    }
                    _ => v.push(s),
                }
            }
            _ => by_ped.push((ped, vec![s])),
        }
    }
    let frame_step = common_step(&by_ped);
    let first_frame = by_ped.iter().flat_map(|(_, v)| v.first()).map(|s| s.frame).min().unwrap_or(0);
    let last_frame = by_ped.iter().flat_map(|(_, v)| v.last()).map(|s| s.frame).max().unwrap_or(0);
    let mut tracks = Vec::new();
    for (ped, samples) in by_ped {
        let mut part = 1;
        let mut cur: Vec<Sample> = Vec::new();
        for s in samples {
            if let Some(l) = cur.last() {
                let gap = s.frame - l.frame;
                if gap > MAX_BRIDGED_STEPS * frame_step {
                    tracks.push(Track { ped, part, samples: std::mem::take(&mut cur) });
                    part += 1;
                    report.splits += 1;
                } else if gap > frame_step {
                    report.bridged_gaps += 1;
                }
            }
            cur.push(s);
        }
        tracks.push(Track { ped, part, samples: cur });
    }
    Ok(Scene { frame_step, first_frame, last_frame, tracks, report })
}

/// The most common difference between consecutive frames of one pedestrian (10 if there is none).
fn common_step(by_ped: &[(i64, Vec<Sample>)]) -> i64 {
    let mut diffs: Vec<i64> = by_ped.iter().flat_map(|(_, v)| v.windows(2).map(|w| w[1].frame - w[0].frame)).collect();
    diffs.sort_unstable();
    let mut best = (0usize, 10i64);
    let mut i = 0;
    while i < diffs.len() {
        let j = diffs[i..].iter().position(|&d| d != diffs[i]).map_or(diffs.len(), |k| i + k);
        if j - i > best.0 {
            best = (j - i, diffs[i]);
        }
        i = j;
    }
    best.1.max(1)
}

impl Scene {
    /// The tick of `frame` on this file's clock, counted from `origin_frame`.
    pub fn tick_of(&self, frame: i64, origin_frame: i64) -> f64 {
        (frame - origin_frame) as f64 * TICKS_PER_STEP as f64 / self.frame_step as f64
    }

    /// Smallest and largest coordinates of all annotations: `(min, max)` in metres.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for s in self.tracks.iter().flat_map(|t| &t.samples) {
            lo = Vec2::new(lo.x.min(s.x), lo.y.min(s.y));
            hi = Vec2::new(hi.x.max(s.x), hi.y.max(s.y));
        }
        (lo, hi)
    }
}

/// How a scene is placed in the world and cut into recordings.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportConfig {
    /// Pixels per metre.
    pub scale: f64,
    /// World position in pixels of the scene's origin (0, 0) m.
    pub offset: Vec2,
    /// Disc radius of each pedestrian, pixels.
    pub radius: f64,
    /// The `scenario` field written into every recording.
    pub scenario: String,
    /// Kind written into every recording (e.g. `ethucy:biwi_eth`).
    pub kind: String,
    /// Keep annotations from this frame on (the file's first frame when `None`); tick 0 is this frame.
    pub from_frame: Option<i64>,
    /// Keep annotations up to this frame (inclusive; the last frame when `None`).
    pub to_frame: Option<i64>,
}

impl ImportConfig {
    /// The world position of a point in metres.
    pub fn to_world(&self, x: f64, y: f64) -> Vec2 {
        Vec2::new(self.offset.x + self.scale * x, self.offset.y + self.scale * y)
    }

    /// The largest scale up to `max_scale` px/m, and the offset, that centre the scene in the
    /// world with `margin` pixels to spare on every side.
    pub fn fit(scene: &Scene, map: &Map, max_scale: f64, margin: f64) -> (f64, Vec2) {
        let (lo, hi) = scene.bounds();
        let (w, h) = ((hi.x - lo.x).max(1e-9), (hi.y - lo.y).max(1e-9));
        let room = |world: f64| (world - 2.0 * margin).max(1.0);
        let scale = max_scale.min(room(map.width) / w).min(room(map.height) / h);
        (scale, Self::centred(scene, map, scale))
    }

    /// The offset that puts the centre of the scene's annotations at the centre of the world at `scale` px/m.
    pub fn centred(scene: &Scene, map: &Map, scale: f64) -> Vec2 {
        let (lo, hi) = scene.bounds();
        Vec2::new(map.width / 2.0 - scale * (lo.x + hi.x) / 2.0, map.height / 2.0 - scale * (lo.y + hi.y) / 2.0)
    }
}

/// How closely the recordings follow the annotations.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImportReport {
    /// Recordings written.
    pub recordings: usize,
    /// Tracks dropped because they have a single annotation in the segment.
    pub single_annotation: usize,
    /// Ticks recorded, over all recordings.
    pub ticks: u64,
    /// Mean distance between the recorded pose and the annotation at annotated ticks, px.
    pub mean_error_px: f64,
    /// Largest such distance, px.
    pub max_error_px: f64,
    /// Ticks on which the tracker's speed hit the ±2 px/tick bound.
    pub saturated_ticks: u64,
    /// For each recording, the index into `Scene::tracks` it came from.
    pub sources: Vec<usize>,
}

/// Linear interpolation of a track at tick `t` (world px), clamped to its ends.
fn interpolate(points: &[(f64, Vec2)], t: f64) -> Vec2 {
    let k = points.partition_point(|p| p.0 <= t);
    if k == 0 {
        return points[0].1;
    }
    if k == points.len() {
        return points[k - 1].1;
    }
    let (t0, a) = points[k - 1];
    let (t1, b) = points[k];
    let u = (t - t0) / (t1 - t0);
    a + (b - a) * u
}

/// Segments shorter than this (pixels) count as standing: the tracker does not turn for them.
const STANDING_PX: f64 = 1.0;

/// The tracker's action from `pose` (eq. 6 moves along the current heading, then turns).
///
/// `target` is the interpolated point of the next tick, `aim` the annotation that ends the
/// current segment and `segment` that segment's displacement. The move is the projection of
/// the offset to `target` on the heading; the turn heads for `aim` (which also corrects any
/// sideways error), or along the segment once `aim` is within a pixel.
pub fn track_action(pose: Pose, target: Vec2, aim: Vec2, segment: Vec2) -> Action {
    let (sin, cos) = libm::sincos(pose.theta.to_radians());
    let d = target - pose.position();
    let v_p = (d.x * cos + d.y * sin).clamp(-2.0, 2.0);
    let to_aim = aim - pose.position();
    let dir = if to_aim.length() >= 1.0 { to_aim } else { segment };
    let v_r = if segment.length() < STANDING_PX || dir.length() < 1e-9 {
        0.0
    } else {
        wrap_degrees(libm::atan2(dir.y, dir.x).to_degrees() - pose.theta).clamp(-2.0, 2.0)
    };
    Action::Unicycle { v_p, v_r }
}

/// Turns a scene into one recording per track, on `map`'s walls (an open map has none).
///
/// Tracks with one annotation in the segment are dropped (there is no motion to replay).
pub fn import(
    scene: &Scene,
    map: &Map,
    cfg: &ImportConfig,
    file: &str,
) -> Result<(Vec<Recording>, ImportReport), EthUcyError> {
    if !(cfg.scale.is_finite() && cfg.scale > 0.0) {
        return Err(EthUcyError::Placement {
            file: file.into(),
            message: format!("scale {} px/m is not positive", cfg.scale),
        });
    }
    // The options are checked with the ranges a recording reader applies, so every recording
    // written here reads back.
    let placement = |message: String| EthUcyError::Placement { file: file.into(), message };
    crate::limits::check("radius", cfg.radius, crate::limits::RADIUS).map_err(placement)?;
    crate::limits::check("scale", cfg.scale, crate::limits::Range::positive_up_to(crate::limits::MAX_WORLD_SIZE))
        .map_err(placement)?;
    crate::limits::check("offset.x", cfg.offset.x, crate::limits::RECORDED_COORDINATE).map_err(placement)?;
    crate::limits::check("offset.y", cfg.offset.y, crate::limits::RECORDED_COORDINATE).map_err(placement)?;
    let origin = cfg.from_frame.unwrap_or(scene.first_frame);
    let to = cfg.to_frame.unwrap_or(scene.last_frame);
    let mut out = Vec::new();
    let mut report = ImportReport::default();
    let (mut err_sum, mut err_n) = (0.0, 0u64);
    for (source, track) in scene.tracks.iter().enumerate() {
        let kept: Vec<&Sample> = track.samples.iter().filter(|s| s.frame >= origin && s.frame <= to).collect();
        if kept.len() < 2 {
            report.single_annotation += usize::from(kept.len() == 1);
            continue;
        }
        let points: Vec<(f64, Vec2)> =
            kept.iter().map(|s| (scene.tick_of(s.frame, origin), cfg.to_world(s.x, s.y))).collect();
        for (s, (_, p)) in kept.iter().zip(&points) {
            if !map.bounds().inflated(-cfg.radius).contains(*p) {
                return Err(EthUcyError::Placement {
                    file: file.into(),
                    message: format!(
                        "line {}: pedestrian {} at ({}, {}) m lands at ({:.1}, {:.1}) px, outside the {}×{} px world; lower --scale or move --offset",
                        s.line, track.ped, s.x, s.y, p.x, p.y, map.width, map.height
                    ),
                });
            }
        }
        let t0 = points[0].0.round() as u64;
        let t1 = points[points.len() - 1].0.round() as u64;
        // Checked before allocating the frames: a far-off frame id would ask for a huge track.
        if points[points.len() - 1].0.is_nan() || points[points.len() - 1].0 > crate::limits::MAX_TICKS as f64 {
            return Err(placement(format!(
                "line {}: pedestrian {} ends at tick {t1}, after tick {} (the longest episode); use --from and --duration",
                kept[kept.len() - 1].line,
                track.ped,
                crate::limits::MAX_TICKS
            )));
        }
        // The first heading: the direction of the first annotation step that moves at all.
        let theta = points
            .windows(2)
            .map(|w| w[1].1 - w[0].1)
            .find(|d| d.length() > 1e-6)
            .map_or(0.0, |d| libm::atan2(d.y, d.x).to_degrees());
        let mut pose = Pose::new(points[0].1.x, points[0].1.y, theta);
        let mut frames = Vec::with_capacity((t1 - t0 + 1) as usize);
        let mut next_annotation = 0;
        for t in t0..=t1 {
            while next_annotation < points.len() && points[next_annotation].0 < t as f64 - 0.5 {
                next_annotation += 1;
            }
            if next_annotation < points.len() && (points[next_annotation].0 - t as f64).abs() <= 0.5 {
                let e = pose.position().distance(points[next_annotation].1);
                err_sum += e;
                err_n += 1;
                report.max_error_px = report.max_error_px.max(e);
            }
            if t == t1 {
                frames.push(Frame { pose, action: None });
                break;
            }
            // The segment holding tick t + 1: never beyond the next annotation, so no pose looks
            // further ahead than the linear interpolation does.
            let k = points.partition_point(|p| p.0 < (t + 1) as f64).clamp(1, points.len() - 1);
            let (aim, segment) = (points[k].1, points[k].1 - points[k - 1].1);
            let action = track_action(pose, interpolate(&points, (t + 1) as f64), aim, segment);
            if let Action::Unicycle { v_p, .. } = action
                && v_p.abs() >= 2.0
            {
                report.saturated_ticks += 1;
            }
            frames.push(Frame { pose, action: Some(action) });
            pose = crate::world::advance(map, pose, cfg.radius, action, Kinematics::Unicycle).0;
        }
        let last = points[points.len() - 1].1;
        report.ticks += frames.len() as u64;
        let name =
            if track.part == 1 { format!("ped {}", track.ped) } else { format!("ped {} ({})", track.ped, track.part) };
        out.push((
            source,
            Recording {
                format: RECORDING_FORMAT.into(),
                version: RECORDING_VERSION,
                scenario: cfg.scenario.clone(),
                seed: 0,
                agent: RecordedAgent {
                    name,
                    kind: cfg.kind.clone(),
                    human: true,
                    goal: Goal { kind: GoalKind::Point, target: Some(last) },
                    radius: cfg.radius,
                    kinematics: Kinematics::Unicycle,
                },
                start_tick: t0,
                outcome: Outcome::Success,
                frames,
                fuel: Vec::new(),
            },
        ));
    }
    // Ghosts enter the world in the order of their first tick, as they did in the scene.
    out.sort_by_key(|(_, r)| r.start_tick);
    report.recordings = out.len();
    report.sources = out.iter().map(|(s, _)| *s).collect();
    let out = out.into_iter().map(|(_, r)| r).collect();
    report.mean_error_px = if err_n > 0 { err_sum / err_n as f64 } else { 0.0 };
    Ok((out, report))
}
