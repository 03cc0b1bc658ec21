//! Feature extraction and targets against hand-computed fixtures.

use sds_planning::GoalKind;
use sds_predictor::features::{FAR, FeatureConfig, Neighbour, Normalizer, TrackPoint, targets, window};

fn pt(tick: u64, x: f64, y: f64, theta: f64, action: Option<(f64, f64)>) -> TrackPoint {
    TrackPoint { tick, x, y, theta, action }
}

/// 3 steps 2 ticks apart, 3 neighbour slots (12 inputs), 2 targets of 2 ticks each.
fn tiny(goal_onehot: bool) -> FeatureConfig {
    FeatureConfig {
        history: 3,
        history_stride: 2,
        horizon: 2,
        horizon_stride: 2,
        neighbours: 3,
        goal_onehot,
        relative: false,
        residual: false,
    }
}

fn check_window(cfg: &FeatureConfig, tick: u64, target: &[TrackPoint], others: &[Neighbour<'_>], expected: &[f32]) {
    let mut out = Vec::new();
    assert!(window(cfg, tick, target, others, Some(GoalKind::RedGem), &mut out));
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

mod frame {
    use super::*;
    use proptest::prelude::*;
    use sds_predictor::features::baseline_actions;

    /// A turned copy of a scene: every point rotated by `deg` about `(cx, cy)`, headings turned too.
    fn turned(points: &[TrackPoint], deg: f64, cx: f64, cy: f64) -> Vec<TrackPoint> {
        let (s, c) = deg.to_radians().sin_cos();
        points
            .iter()
            .map(|p| {
                let (dx, dy) = (p.x - cx, p.y - cy);
                pt(p.tick, cx + dx * c - dy * s, cy + dx * s + dy * c, p.theta + deg, p.action)
            })
            .collect()
    }

    fn walk(x0: f64, y0: f64, theta: f64, turn: f64) -> Vec<TrackPoint> {
        let mut out = Vec::new();
        let (mut x, mut y, mut th) = (x0, y0, theta);
        for t in 0..12u64 {
            out.push(pt(t, x, y, th, Some((1.0, turn))));
            x += th.to_radians().cos();
            y += th.to_radians().sin();
            th += turn;
        }
        out
    }

    proptest! {
        /// In the target's own frame a scene and any rotated, shifted copy of it give the same window.
        #[test]
        fn relative_windows_do_not_depend_on_the_world_frame(
            deg in -180.0f64..180.0, cx in 0.0f64..600.0, cy in 0.0f64..600.0,
            theta in -180.0f64..180.0, turn in -2.0f64..2.0,
        ) {
            let cfg = FeatureConfig { relative: true, ..tiny(false) };
            let me = walk(300.0, 300.0, theta, turn);
            let other = walk(320.0, 290.0, theta + 90.0, -turn);
            let mut a = Vec::new();
            window(&cfg, 11, &me, &[Neighbour { id: 1, points: &other }], None, &mut a);
            let (me2, other2) = (turned(&me, deg, cx, cy), turned(&other, deg, cx, cy));
            let mut b = Vec::new();
            window(&cfg, 11, &me2, &[Neighbour { id: 1, points: &other2 }], None, &mut b);
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                prop_assert!((x - y).abs() < 1e-3, "feature {}: {} vs {}", k, x, y);
            }
            // The newest step is the origin, heading along +x.
            let newest = &a[2 * cfg.inputs()..];
            prop_assert!(newest[0].abs() < 1e-6 && newest[1].abs() < 1e-6 && (newest[3] - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn the_baseline_retraces_constant_velocity_from_the_current_heading() {
        use sds_planning::State;
        use sds_planning::predict::rollout;
        let cfg = FeatureConfig { history_stride: 24, horizon: 3, horizon_stride: 24, ..tiny(false) };
        // Moving (12, 16) px per 24 ticks (53°) but heading 30°: the arcs bend onto the line of motion.
        let track = vec![pt(0, 0.0, 0.0, 30.0, None), pt(24, 12.0, 16.0, 30.0, None)];
        let b = baseline_actions(&cfg, 24, &track);
        let per: Vec<(f64, f64)> = b.iter().flat_map(|&a| std::iter::repeat_n(a, 24)).collect();
        let rolled = rollout(State { x: 12.0, y: 16.0, theta: 30.0 }, &per);
        for k in 1..=3 {
            let q = rolled[24 * k - 1];
            let want = (12.0 + 12.0 * k as f64, 16.0 + 16.0 * k as f64);
            assert!((q.x - want.0).abs() < 1.0 && (q.y - want.1).abs() < 1.0, "block {k}: {q:?} vs {want:?}");
        }
        // Standing still, or seen for less than a stride: no move.
        let still = vec![pt(0, 5.0, 5.0, 0.0, None), pt(24, 5.2, 5.0, 0.0, None)];
        assert_eq!(baseline_actions(&cfg, 24, &still), vec![(0.0, 0.0); 3]);
        assert_eq!(baseline_actions(&cfg, 0, &track), vec![(0.0, 0.0); 3]);
    }
}
