//! Datasets from recordings, training, determinism and evaluation (feature `train`).
#![cfg(feature = "train")]

use sds_core::agent::Outcome;
use sds_core::dynamics::{Action, Kinematics, Pose};
use sds_core::goal::{Goal, GoalKind};
use sds_core::recording::{Frame, RECORDING_FORMAT, RECORDING_VERSION, RecordedAgent, Recording};
use sds_planning::State;
use sds_planning::mpc::unicycle_tick;
use sds_predictor::dataset::{Dataset, DatasetConfig};
use sds_predictor::eval::evaluate;
use sds_predictor::features::{FAR, FeatureConfig};
use sds_predictor::model::GoalScope;
use sds_predictor::rnn::ModelSet;
use sds_predictor::train::{TrainConfig, Trainer};

/// A small shape so that tests train in seconds: 8 steps, 2 neighbours, 4 targets of 3 ticks.
fn shape() -> FeatureConfig {
    FeatureConfig {
        history: 8,
        history_stride: 2,
        horizon: 4,
        horizon_stride: 3,
        neighbours: 2,
        goal_onehot: false,
        relative: false,
        residual: false,
    }
}

/// A scripted walker: speed oscillating with a goal-specific period, a goal-specific turn.
fn walker(seed: u64, kind: GoalKind, start: (f64, f64), ticks: usize, wobble: f64) -> Recording {
    let turn = match kind {
        GoalKind::BlueGem => 0.8,
        GoalKind::Isolate => -1.2,
        _ => 0.0,
    };
    let mut s = State { x: start.0, y: start.1, theta: (seed * 37 % 360) as f64 - 180.0 };
    let mut frames = Vec::with_capacity(ticks);
    for t in 0..ticks {
        let v = (1.0 + wobble * (t as f64 / 15.0 + seed as f64).sin()).clamp(-2.0, 2.0);
        let w = turn * (t as f64 / 40.0).cos();
        let action = (t + 1 < ticks).then_some(Action::Unicycle { v_p: v, v_r: w });
        frames.push(Frame { pose: Pose { x: s.x, y: s.y, theta: s.theta }, action });
        s = unicycle_tick(s, v, w);
    }
    Recording {
        format: RECORDING_FORMAT.into(),
        version: RECORDING_VERSION,
        scenario: "synthetic".into(),
        seed,
        agent: RecordedAgent {
            name: format!("w{seed}"),
            kind: "social".into(),
            human: false,
            goal: Goal { kind, target: None },
            radius: 10.0,
            kinematics: Kinematics::Unicycle,
        },
        start_tick: 0,
        outcome: Outcome::Timeout,
        frames,
        fuel: Vec::new(),
    }
}

fn room(seed: u64) -> Vec<Recording> {
    (0..4)
        .map(|i| {
            let kind = if i % 2 == 0 { GoalKind::BlueGem } else { GoalKind::Isolate };
            walker(seed * 10 + i, kind, (200.0 + 40.0 * i as f64, 300.0), 160, 0.6)
        })
        .collect()
}

fn dataset(rooms: &[u64]) -> Dataset {
    let cfg = DatasetConfig { features: shape(), sample_every: 4 };
    let mut d = Dataset::empty(shape());
    for &r in rooms {
        d.extend(Dataset::from_room(&format!("r{r}"), &room(r), &cfg));
    }
    d
}

fn config(seed: u64) -> TrainConfig {
    TrainConfig {
        epochs: 3,
        batch: 32,
        lr: 3e-3,
        patience: 3,
        seed,
        scope: GoalScope::Conditioned,
        max_samples: Some(160),
        clip_norm: 1.0,
    }
}

#[test]
fn each_player_sees_the_earlier_runs_and_its_own_episode() {
    let mut recs = room(1);
    recs[2].seed = recs[1].seed;
    let cfg = DatasetConfig { features: FeatureConfig { history: 1, ..shape() }, sample_every: 50 };
    let d = Dataset::from_room("r", &recs, &cfg);
    let w = cfg.features.window_len();
    let first = |rec: usize| {
        let per = d.len() / recs.len();
        &d.windows[rec * per * w..rec * per * w + w]
    };
    // The first player ran alone; the second saw the first and the third (same episode).
    assert_eq!(first(0)[6..10], [FAR.0, FAR.1, FAR.0, FAR.1]);
    assert_eq!(first(1)[6..10], [-40.0, 0.0, 40.0, 0.0]);
    assert_eq!(first(3)[6..8], [-40.0, 0.0]);
    assert_eq!(d.goal_counts(), [2 * d.len() / 4, 0, 0, 2 * d.len() / 4, 0]);
}

#[test]
fn samples_stop_where_the_future_runs_out() {
    let cfg = DatasetConfig { features: shape(), sample_every: 1 };
    let d = Dataset::from_room("r", &[walker(1, GoalKind::BlueGem, (100.0, 100.0), 30, 0.0)], &cfg);
    // Ticks 0 ..= 29 − 12.
    assert_eq!(d.len(), 18);
    assert_eq!(d.futures.len(), 18 * 12);
}

#[test]
fn constant_velocity_is_exact_on_a_steady_walker() {
    let cfg = DatasetConfig { features: shape(), sample_every: 3 };
    let mut steady = walker(1, GoalKind::GreenGem, (100.0, 100.0), 80, 0.0);
    for f in steady.frames.iter_mut() {
        f.action = f.action.map(|_| Action::Unicycle { v_p: 1.0, v_r: 0.0 });
    }
    let mut s = State { x: 100.0, y: 100.0, theta: steady.frames[0].pose.theta };
    for f in steady.frames.iter_mut() {
        f.pose = Pose { x: s.x, y: s.y, theta: s.theta };
        s = unicycle_tick(s, 1.0, 0.0);
    }
    // The first frame shows no action that led to it, so constant velocity stands there: skip it.
    let d = Dataset::from_room("r", &[steady], &cfg).select(|i| i > 0);
    let table = evaluate(&ModelSet::new(), &d);
    let all = table.rows.last().unwrap();
    assert_eq!((all.goal.as_str(), all.samples, all.predicted), ("all", d.len(), 0));
    assert!(all.cv.ade < 1e-9 && all.cv.fde < 1e-9 && all.cv.mae_vp < 1e-6, "{all:?}");
}

#[test]
fn a_short_training_run_lowers_the_validation_loss() {
    let (train, val) = (dataset(&[1, 2]), dataset(&[3]));
    let mut t = Trainer::new(&train, &val, config(7)).unwrap();
    let before = t.val_loss();
    let untrained = evaluate(&ModelSet::from_blobs(&[t.model().to_bytes()]).unwrap(), &val).rows.last().unwrap().model;
    let mut last = None;
    while !t.done() {
        last = Some(t.epoch());
    }
    let model = t.model();
    assert_eq!(model.meta.epochs, 3);
    let best = model.meta.val_loss.iter().copied().fold(f32::INFINITY, f32::min);
    assert!(best < 0.8 * before, "validation loss {before} -> {best} ({last:?})");
    let table = evaluate(&ModelSet::from_blobs(&[model.to_bytes()]).unwrap(), &val);
    let all = table.rows.last().unwrap();
    assert_eq!(all.predicted, val.len());
    // Rolled out tick by tick, the trained network must also track the walkers better than it
    // did before training.
    assert!(all.model.ade < 0.8 * untrained.ade && all.model.fde < untrained.fde, "{all:?} against {untrained:?}");
}

#[test]
fn two_seeded_runs_give_bit_identical_weights() {
    let (train, val) = (dataset(&[1]), dataset(&[3]));
    let run = |seed| {
        let mut t =
            Trainer::new(&train, &val, TrainConfig { epochs: 2, max_samples: Some(64), ..config(seed) }).unwrap();
        while !t.done() {
            t.epoch();
        }
        t.model().to_bytes()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn a_goal_without_samples_is_an_error() {
    let (train, val) = (dataset(&[1]), dataset(&[3]));
    let cfg = TrainConfig { scope: GoalScope::goal(GoalKind::RedGem), ..config(1) };
    let e = Trainer::new(&train, &val, cfg).unwrap_err();
    assert_eq!(e.to_string(), "no training samples for `red-gem`");
}
