//! Feature extraction and targets against hand-computed fixtures.

use sds_planning::SocialGoal;
use sds_predictor::features::{FAR, FeatureConfig, Neighbour, Normalizer, TrackPoint, targets, window};

fn pt(tick: u64, x: f64, y: f64, theta: f64, action: Option<(f64, f64)>) -> TrackPoint {
    TrackPoint { tick, x, y, theta, action }
}

/// 3 steps 2 ticks apart, 3 neighbour slots (12 inputs), 2 targets of 2 ticks each.
fn tiny(goal_onehot: bool) -> FeatureConfig {
    FeatureConfig { history: 3, history_stride: 2, horizon: 2, horizon_stride: 2, neighbours: 3, goal_onehot }
}

fn check_window(cfg: &FeatureConfig, tick: u64, target: &[TrackPoint], others: &[Neighbour<'_>], expected: &[f32]) {
    let mut out = Vec::new();
    assert!(window(cfg, tick, target, others, Some(SocialGoal::RedGem), &mut out));
    assert_eq!(out.len(), cfg.window_len());
    for (k, (a, e)) in out.iter().zip(expected).enumerate() {
        assert!(
            (a - e).abs() < 1e-5,
            "feature {k} (step {}, column {}): {a} != {e}",
            k / cfg.inputs(),
            k % cfg.inputs()
        );
    }
}

/// The scene: the target appeared at tick 8 (short track), neighbour A was seen at ticks 6 and
/// 10 (a gap at 8), B appeared at tick 10, C was last seen at tick 9 (absent now), one slot is empty.
fn scene() -> (Vec<TrackPoint>, Vec<TrackPoint>, Vec<TrackPoint>, Vec<TrackPoint>) {
    let target = vec![
        pt(8, 100.0, 100.0, 0.0, None),
        pt(9, 101.0, 100.0, 0.0, Some((1.0, 0.0))),
        // No action shown: inferred from tick 9 as (1 px along the old heading, +1.5°).
        pt(10, 102.0, 100.0, 1.5, None),
    ];
    let a = vec![pt(6, 110.0, 100.0, 0.0, None), pt(10, 114.0, 100.0, 0.0, None)];
    let b = vec![pt(10, 102.0, 130.0, 0.0, None)];
    let c = vec![pt(9, 102.0, 101.0, 0.0, None)];
    (target, a, b, c)
}

#[rustfmt::skip]
fn expected_window() -> Vec<f32> {
    let (s, c) = 1.5f64.to_radians().sin_cos();
    let (fx, fy) = FAR;
    vec![
        // tick 6: before the track, the oldest pose standing; A at tick 6; B not yet seen; empty slot.
        100.0, 100.0, 0.0, 1.0, 0.0, 0.0,   10.0, 0.0,  fx, fy,  fx, fy,
        // tick 8: first pose, no action and no earlier pose: standing; A holds its tick-6 pose.
        100.0, 100.0, 0.0, 1.0, 0.0, 0.0,   10.0, 0.0,  fx, fy,  fx, fy,
        // tick 10: the inferred action; A (12 px) is nearer than B (30 px); C is absent at tick 10.
        102.0, 100.0, s as f32, c as f32, 1.0, 1.5,   12.0, 0.0,  0.0, 30.0,  fx, fy,
    ]
}

#[test]
fn window_matches_the_hand_computed_fixture() {
    let (target, a, b, c) = scene();
    let others = [Neighbour { id: 7, points: &b }, Neighbour { id: 3, points: &c }, Neighbour { id: 5, points: &a }];
    check_window(&tiny(false), 10, &target, &others, &expected_window());
}

#[test]
fn the_one_hot_is_appended_to_every_step() {
    let (target, a, b, c) = scene();
    let others = [Neighbour { id: 5, points: &a }, Neighbour { id: 7, points: &b }, Neighbour { id: 3, points: &c }];
    let base = expected_window();
    let expected: Vec<f32> = base.chunks(12).flat_map(|s| s.iter().copied().chain([0.0, 0.0, 1.0, 0.0, 0.0])).collect();
    check_window(&tiny(true), 10, &target, &others, &expected);
}

#[test]
fn ties_in_distance_go_to_the_smaller_id() {
    let target = vec![pt(4, 0.0, 0.0, 0.0, None)];
    let left = vec![pt(4, -5.0, 0.0, 0.0, None)];
    let right = vec![pt(4, 5.0, 0.0, 0.0, None)];
    let cfg = FeatureConfig { history: 1, neighbours: 1, ..tiny(false) };
    let others = [Neighbour { id: 9, points: &right }, Neighbour { id: 2, points: &left }];
    check_window(&cfg, 4, &target, &others, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -5.0, 0.0]);
}

#[test]
fn a_target_not_yet_seen_gives_no_window() {
    let mut out = Vec::new();
    assert!(!window(&tiny(false), 3, &[pt(4, 0.0, 0.0, 0.0, None)], &[], None, &mut out));
    assert!(out.is_empty());
}

fn future() -> Vec<TrackPoint> {
    vec![
        pt(10, 0.0, 0.0, 0.0, Some((9.0, 9.0))),
        pt(11, 1.0, 0.0, 0.0, Some((1.0, 0.5))),
        pt(12, 3.0, 0.0, 1.0, Some((2.0, 1.0))),
        pt(13, 3.5, 0.0, 0.0, Some((0.5, -1.0))),
        pt(14, 5.0, 0.0, -2.0, Some((1.5, -2.0))),
    ]
}

#[test]
fn targets_are_block_means_v_p_first() {
    // Blocks: actions taken at ticks 10-11 (they led to 11 and 12) and at 12-13.
    assert_eq!(targets(&tiny(false), 10, &future()).unwrap(), vec![1.5, 1.0, 0.75, -1.5]);
}

#[test]
fn targets_need_the_whole_future() {
    assert_eq!(targets(&tiny(false), 11, &future()), None);
    let mut gap = future();
    gap.remove(2);
    assert_eq!(targets(&tiny(false), 10, &gap), None);
}

#[test]
fn the_default_shape_is_the_papers() {
    let f = FeatureConfig::default();
    assert_eq!((f.inputs(), f.outputs(), f.window_len(), f.horizon_ticks(), f.history_ticks()), (28, 20, 840, 60, 60));
    assert_eq!(FeatureConfig::conditioned().inputs(), 33);
}

#[test]
fn normalisation_guards_constant_features_and_leaves_the_one_hot() {
    let cfg = FeatureConfig { history: 1, neighbours: 0, horizon: 1, ..tiny(true) };
    // Two windows of 11 inputs: x varies, the rest is constant, then the one-hot.
    let w = [
        [0.0, 5.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [2.0, 5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
    ]
    .concat();
    let n = Normalizer::fit(&cfg, &w, &[1.0, 2.0, 3.0, 2.0]);
    assert_eq!((n.in_mean[0], n.in_std[0], n.in_mean[1], n.in_std[1]), (1.0, 1.0, 5.0, 1.0));
    assert_eq!((n.in_mean[6], n.in_std[6]), (0.0, 1.0));
    assert_eq!((n.out_mean.clone(), n.out_std.clone()), (vec![2.0, 2.0], vec![1.0, 1.0]));
}
