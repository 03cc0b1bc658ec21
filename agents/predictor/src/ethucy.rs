//! The ETH/UCY benchmark: Social-GAN's windows, constant velocity, and the GRU on imported scenes.
//!
//! The protocol everyone reports: observe 8 annotations (3.2 s), predict the next 12 (4.8 s) at
//! 0.4 s, leave one scene out, ADE and FDE in metres averaged over every (window, pedestrian).
//! Windows follow Social-GAN's loader exactly: over the sorted distinct frames of a file, every
//! run of 20 consecutive frames is a window; a pedestrian counts if it is annotated in all 20;
//! a window is kept only if more than one pedestrian counts (`min_ped = 1`, `> min_ped`).
//!
//! The GRU sees the scene as the simulator does: the file is imported (`sds_core::ethucy`) at
//! a fixed scale into recordings at 60 ticks per second, windows are the eq. 9-10 features of
//! those recordings at the tick of the 8th annotation (history 8 × 24 ticks, positions relative
//! to the newest, 11 neighbour slots), and the 12 predicted mean actions (each held 24 ticks)
//! are rolled out through eq. 6. The training targets are fitted to the annotations (one arc per
//! 0.4 s block, [`fitted_targets`]) rather than averaged from the reconstruction, so a perfect
//! prediction retraces the annotated future. The rolled-out displacement is added to the *annotated* last
//! observed position and compared with the annotations, so the importer's tracking error never
//! counts against the model.
//!
//! The goal-conditioned variant gets, as its five-way one-hot, the direction in which the
//! person's whole track leaves (east, north, west, south, or "stays" within 1 m): an oracle, like
//! the simulator's visible goals, and marked as such wherever it is reported.

use sds_core::dynamics::Vec2;
use sds_core::ethucy::{EthUcyError, ImportConfig, Scene, TICKS_PER_STEP, import, parse};
use sds_core::map::Map;
use sds_core::recording::Recording;
use sds_planning::predict::rollout;
use sds_planning::{GoalKind, State};

use crate::dataset::{Dataset, track_from_recording};
pub use crate::features::arc_action;
use crate::features::{FeatureConfig, Neighbour, TrackPoint, action_of, baseline_actions, targets, window};
use crate::model::PredictorModel;

/// Observed annotations per window.
pub const OBS: usize = 8;
/// Predicted annotations per window.
pub const PRED: usize = 12;

/// The feature shape of the ETH/UCY models: 8 × 24-tick history, 12 × 24-tick horizon, relative positions.
pub fn features(goal_onehot: bool) -> FeatureConfig {
    FeatureConfig {
        history: OBS,
        history_stride: TICKS_PER_STEP as usize,
        horizon: PRED,
        horizon_stride: TICKS_PER_STEP as usize,
        neighbours: 11,
        goal_onehot,
        relative: true,
        residual: true,
    }
}

/// Pixels per metre of the benchmark's import (2 px/tick is then 4.8 m/s, above any walker).
pub const BENCH_SCALE: f64 = 25.0;

/// One scene file, parsed and imported.
#[derive(Debug, Clone)]
pub struct SceneData {
    /// File name, for errors and tables.
    pub name: String,
    /// The parsed annotations.
    pub scene: Scene,
    /// One recording per track (tracks with one annotation have none).
    pub recordings: Vec<Recording>,
    /// Each recording as a feature track.
    pub tracks: Vec<Vec<TrackPoint>>,
    /// Pixels per metre.
    pub scale: f64,
    /// Each pedestrian's destination class (see the module docs), by pedestrian id.
    goal_class: Vec<(i64, usize)>,
    /// For each track of the scene, its recording.
    rec_of_track: Vec<Option<usize>>,
}

/// The destination class of a displacement: 0 east, 1 north, 2 west, 3 south, 4 stays within 1 m.
pub fn destination_class(d: Vec2) -> usize {
    if d.length() < 1.0 {
        return 4;
    }
    let a = libm::atan2(d.y, d.x).to_degrees();
    match a {
        a if (-45.0..45.0).contains(&a) => 0,
        a if (45.0..135.0).contains(&a) => 1,
        a if (-135.0..-45.0).contains(&a) => 3,
        _ => 2,
    }
}

impl SceneData {
    /// Parses and imports `text` at `scale` px/m into an open world that just holds it.
    pub fn load(name: &str, text: &str, scale: f64) -> Result<SceneData, EthUcyError> {
        let scene = parse(text, name)?;
        let (lo, hi) = scene.bounds();
        let margin = 20.0;
        let map = Map::new(
            scale * (hi.x - lo.x) + 2.0 * margin,
            scale * (hi.y - lo.y) + 2.0 * margin,
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        let cfg = ImportConfig {
            scale,
            offset: Vec2::new(margin - scale * lo.x, margin - scale * lo.y),
            radius: 10.0,
            scenario: format!("ethucy:{name}"),
            kind: format!("ethucy:{name}"),
            from_frame: None,
            to_frame: None,
        };
        let (recordings, report) = import(&scene, &map, &cfg, name)?;
        let mut rec_of_track = vec![None; scene.tracks.len()];
        for (r, &t) in report.sources.iter().enumerate() {
            rec_of_track[t] = Some(r);
        }
        let tracks = recordings.iter().map(track_from_recording).collect();
        let mut goal_class: Vec<(i64, usize)> = Vec::new();
        for t in &scene.tracks {
            let (first, last) = (t.samples[0], t.samples[t.samples.len() - 1]);
            match goal_class.iter_mut().find(|(p, _)| *p == t.ped) {
                // Parts come in order, so the last part's end is the person's exit.
                Some(_) => {}
                None => {
                    let end = scene.tracks.iter().filter(|u| u.ped == t.ped).flat_map(|u| u.samples.last()).last();
                    let end = end.copied().unwrap_or(last);
                    goal_class.push((t.ped, destination_class(Vec2::new(end.x - first.x, end.y - first.y))));
                }
            }
        }
        Ok(SceneData { name: name.to_string(), scene, recordings, tracks, scale, goal_class, rec_of_track })
    }

    fn class_of(&self, ped: i64) -> usize {
        self.goal_class.iter().find(|(p, _)| *p == ped).map_or(4, |(_, c)| *c)
    }
}

/// One (window, pedestrian) of the protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Pedestrian id.
    pub ped: i64,
    /// The 20 annotations, metres, oldest first (8 observed, 12 to predict).
    pub points: Vec<(f64, f64)>,
    /// Their frames.
    pub frames: Vec<i64>,
    /// The recording that covers the window, if one does (a window across a long gap has none).
    pub recording: Option<usize>,
    /// Destination class of the person (the oracle goal).
    pub goal_class: usize,
}

/// Social-GAN's windows of the annotations with frames in `range` (inclusive; all when `None`).
pub fn sgan_samples(sd: &SceneData, range: Option<(i64, i64)>) -> Vec<Sample> {
    let seq = OBS + PRED;
    let within = |f: i64| range.is_none_or(|(a, b)| f >= a && f <= b);
    let mut frames: Vec<i64> =
        sd.scene.tracks.iter().flat_map(|t| t.samples.iter().map(|s| s.frame)).filter(|&f| within(f)).collect();
    frames.sort_unstable();
    frames.dedup();
    let index = |f: i64| frames.binary_search(&f).ok();
    // Per pedestrian, all its parts' annotations in frame order, with their index among `frames`.
    let mut peds: Vec<i64> = sd.scene.tracks.iter().map(|t| t.ped).collect();
    peds.dedup();
    let mut by_start: Vec<Vec<Sample>> = vec![Vec::new(); frames.len()];
    for ped in peds {
        let rows: Vec<(usize, usize, &sds_core::ethucy::Sample)> = sd
            .scene
            .tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.ped == ped)
            .flat_map(|(ti, t)| t.samples.iter().map(move |s| (ti, s)))
            .filter(|(_, s)| within(s.frame))
            .filter_map(|(ti, s)| index(s.frame).map(|i| (i, ti, s)))
            .collect();
        let mut run_start = 0;
        for k in 0..rows.len() {
            if k > 0 && rows[k].0 != rows[k - 1].0 + 1 {
                run_start = k;
            }
            if k + 1 >= run_start + seq {
                let w = &rows[k + 1 - seq..=k];
                let (first_track, last_track) = (w[0].1, w[seq - 1].1);
                let recording = if first_track == last_track { sd.rec_of_track[first_track] } else { None };
                by_start[w[0].0].push(Sample {
                    ped,
                    points: w.iter().map(|(_, _, s)| (s.x, s.y)).collect(),
                    frames: w.iter().map(|(_, _, s)| s.frame).collect(),
                    recording,
                    goal_class: sd.class_of(ped),
                });
            }
        }
    }
    by_start.into_iter().filter(|v| v.len() > 1).flatten().collect()
}

/// Constant velocity: the last observed step repeated, in metres.
pub fn cv_prediction(s: &Sample) -> Vec<(f64, f64)> {
    let (a, b) = (s.points[OBS - 2], s.points[OBS - 1]);
    (1..=PRED).map(|k| (b.0 + k as f64 * (b.0 - a.0), b.1 + k as f64 * (b.1 - a.1))).collect()
}

/// Mean ADE and FDE (metres) of `preds` against the samples' last 12 annotations.
pub fn ade_fde(samples: &[Sample], preds: &[Vec<(f64, f64)>]) -> (f64, f64) {
    let (mut ade, mut fde) = (0.0, 0.0);
    for (s, p) in samples.iter().zip(preds) {
        let d: Vec<f64> =
            p.iter().zip(&s.points[OBS..]).map(|(a, b)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()).collect();
        ade += d.iter().sum::<f64>() / d.len() as f64;
        fde += d[d.len() - 1];
    }
    let n = samples.len().max(1) as f64;
    (ade / n, fde / n)
}

/// The tick of a sample's `k`-th annotation on the recordings' clock.
fn tick_of(sd: &SceneData, frame: i64) -> u64 {
    sd.scene.tick_of(frame, sd.scene.first_frame).round() as u64
}

fn neighbours(sd: &SceneData, skip: usize) -> Vec<Neighbour<'_>> {
    sd.tracks
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != skip)
        .map(|(i, t)| Neighbour { id: i as u32, points: t.as_slice() })
        .collect()
}

/// The actions that retrace `points` (metres, one per block, after the last observed
/// annotation) from `start`: block `k`'s action is the arc from where the previous blocks'
/// rollout ends to point `k`, placed relative to `start` as it lies relative to the last
/// observed annotation.
fn arcs_through(sd: &SceneData, s: &Sample, start: State, f: &FeatureConfig, points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let last = s.points[OBS - 1];
    let mut state = start;
    points
        .iter()
        .take(f.horizon)
        .map(|q| {
            let to = (start.x + (q.0 - last.0) * sd.scale, start.y + (q.1 - last.1) * sd.scale);
            let (v, w) = arc_action(state, to, f.horizon_stride);
            for _ in 0..f.horizon_stride {
                state = sds_planning::mpc::unicycle_tick(state, v, w);
            }
            (v, w)
        })
        .collect()
}

/// Eq. 11 targets fitted to the annotations: rolled out from the recorded pose they retrace
/// the annotated future instead of the importer's reconstruction of it.
pub fn fitted_targets(sd: &SceneData, s: &Sample, start: State, f: &FeatureConfig) -> Vec<f32> {
    let actions = arcs_through(sd, s, start, f, &s.points[OBS..]);
    let mut out = vec![0.0f32; f.outputs()];
    for (k, (v, w)) in actions.into_iter().enumerate() {
        out[k] = v as f32;
        out[f.horizon + k] = w as f32;
    }
    out
}

/// The residual models' baseline in the benchmark: the arcs that retrace constant velocity
/// computed from the *annotations* (the last observed step repeated), so that a residual of
/// zero scores as constant velocity does. The planner, which observes poses rather than
/// annotations, computes the same baseline from them ([`crate::features::baseline_actions`]).
pub fn cv_baselines(sd: &SceneData, s: &Sample, start: State, f: &FeatureConfig) -> Vec<(f64, f64)> {
    arcs_through(sd, s, start, f, &cv_prediction(s))
}

/// Which constant velocity a residual model's targets are taken against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    /// From the annotations ([`cv_baselines`]): the benchmark, scored against annotations.
    Annotations,
    /// From the recorded poses ([`crate::features::baseline_actions`]): what the planner
    /// observes, so a model trained this way gets at deployment the baseline it learnt against.
    Observations,
}

/// Training samples of `samples` (those with a recording reaching the 12th future annotation).
pub fn dataset(sd: &SceneData, samples: &[Sample], f: &FeatureConfig, baseline: Baseline) -> Dataset {
    let base = f.base();
    let mut out = Dataset::empty(base);
    out.rooms.push(sd.name.clone());
    for s in samples {
        let Some(r) = s.recording else { continue };
        let t = tick_of(sd, s.frames[OBS - 1]);
        let track = &sd.tracks[r];
        if targets(&base, t, track).is_none() {
            continue;
        }
        let k = track.partition_point(|p| p.tick <= t) - 1;
        let mut y = fitted_targets(sd, s, State { x: track[k].x, y: track[k].y, theta: track[k].theta }, &base);
        if base.residual {
            let start = State { x: track[k].x, y: track[k].y, theta: track[k].theta };
            let b = match baseline {
                Baseline::Annotations => cv_baselines(sd, s, start, &base),
                Baseline::Observations => baseline_actions(&base, t, track),
            };
            for (j, b) in b.into_iter().enumerate() {
                y[j] -= b.0 as f32;
                y[base.horizon + j] -= b.1 as f32;
            }
        }
        if !window(&base, t, track, &neighbours(sd, r), None, &mut out.windows) {
            continue;
        }
        out.targets.extend_from_slice(&y);
        out.goals.push(GoalKind::SOCIAL[s.goal_class]);
        out.starts.push((track[k].x, track[k].y, track[k].theta));
        out.last_actions.push(action_of(track, k));
        out.room_of.push(0);
    }
    out
}

/// The model's predictions for `samples`, metres; constant velocity where no recording covers the window.
pub fn model_predictions(model: &PredictorModel, sd: &SceneData, samples: &[Sample]) -> Vec<Vec<(f64, f64)>> {
    let f = *model.features();
    let mut windows = Vec::new();
    let mut served = Vec::new();
    let mut baselines = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let Some(r) = s.recording else { continue };
        let t = tick_of(sd, s.frames[OBS - 1]);
        let goal = f.goal_onehot.then(|| GoalKind::SOCIAL[s.goal_class]);
        if window(&f, t, &sd.tracks[r], &neighbours(sd, r), goal, &mut windows) {
            served.push(i);
            let track = &sd.tracks[r];
            let p = track[track.partition_point(|q| q.tick <= t) - 1];
            baselines.push(cv_baselines(sd, s, State { x: p.x, y: p.y, theta: p.theta }, &f));
        }
    }
    let mut out: Vec<Vec<(f64, f64)>> = samples.iter().map(cv_prediction).collect();
    // Batches keep the memory of one forward pass bounded.
    const BATCH: usize = 256;
    let w = f.window_len();
    for (c, chunk) in served.chunks(BATCH).enumerate() {
        let start = c * BATCH * w;
        let mut actions = model.predict_actions(&windows[start..start + chunk.len() * w], chunk.len());
        model.add_baselines(&mut actions, &baselines[c * BATCH..c * BATCH + chunk.len()]);
        for (k, &i) in chunk.iter().enumerate() {
            let s = &samples[i];
            let r = s.recording.unwrap_or_default();
            let t = tick_of(sd, s.frames[OBS - 1]);
            let track = &sd.tracks[r];
            let p = track[track.partition_point(|q| q.tick <= t) - 1];
            let strided = &actions[k * f.horizon..(k + 1) * f.horizon];
            let per_tick: Vec<(f64, f64)> =
                strided.iter().flat_map(|&a| std::iter::repeat_n(a, f.horizon_stride)).collect();
            let rolled = rollout(State { x: p.x, y: p.y, theta: p.theta }, &per_tick);
            let last = s.points[OBS - 1];
            out[i] = s.frames[OBS..]
                .iter()
                .map(|&fr| {
                    let d = (tick_of(sd, fr) - t) as usize;
                    let q = rolled[d.min(rolled.len()) - 1];
                    (last.0 + (q.x - p.x) / sd.scale, last.1 + (q.y - p.y) / sd.scale)
                })
                .collect();
        }
    }
    out
}

/// The five splits: name and the files they test on.
pub const SPLITS: [(&str, &[&str]); 5] = [
    ("eth", &["biwi_eth.txt"]),
    ("hotel", &["biwi_hotel.txt"]),
    ("univ", &["students001.txt", "students003.txt"]),
    ("zara1", &["crowds_zara01.txt"]),
    ("zara2", &["crowds_zara02.txt"]),
];

/// Every scene file of the benchmark.
pub const FILES: [&str; 8] = [
    "biwi_eth.txt",
    "biwi_hotel.txt",
    "crowds_zara01.txt",
    "crowds_zara02.txt",
    "crowds_zara03.txt",
    "students001.txt",
    "students003.txt",
    "uni_examples.txt",
];

/// The frame range of a file's first `fraction` of time, and of the rest: (train, validation).
pub fn time_split(scene: &Scene, fraction: f64) -> ((i64, i64), (i64, i64)) {
    let cut = scene.first_frame + ((scene.last_frame - scene.first_frame) as f64 * fraction) as i64;
    ((scene.first_frame, cut), (cut + 1, scene.last_frame))
}
