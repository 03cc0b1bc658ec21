//! The model file (parameter count, round trip, refusals) and the planner's `RnnPredictor`.
#![expect(clippy::unwrap_used, reason = "tests")]

use std::collections::BTreeMap;

use sds_nn::{Params, load_safetensors, save_safetensors};
use sds_planning::predict::{ConstantVelocity, History, Predictor};
use sds_planning::{GoalKind, Seen, State};
use sds_predictor::features::FeatureConfig;
use sds_predictor::model::{GoalScope, ModelError, PredictorModel};
use sds_predictor::rnn::{ModelSet, RnnPredictor};

fn model(goal: GoalKind, seed: u64) -> PredictorModel {
    PredictorModel::new(FeatureConfig::default(), GoalScope::goal(goal), seed)
}

#[test]
fn the_parameter_count_is_table_a2() {
    let m = model(GoalKind::GreenGem, 1);
    let sizes: Vec<usize> = m.net.params().iter().map(|p| p.len()).collect();
    let layer = |r: std::ops::Range<usize>| sizes[r].iter().sum::<usize>();
    assert_eq!((layer(0..4), layer(4..8), layer(8..10), layer(10..12)), (18_048, 24_960, 2_600, 820));
    assert_eq!(m.param_count(), 46_428);
    let conditioned = PredictorModel::new(FeatureConfig::conditioned(), GoalScope::Conditioned, 1);
    assert_eq!(conditioned.param_count(), 46_428 + 3 * 64 * 5);
}

fn windows(m: &PredictorModel, batch: usize) -> Vec<f32> {
    (0..batch * m.features().window_len()).map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.7).collect()
}

#[test]
fn a_round_trip_gives_identical_outputs() {
    let mut m = model(GoalKind::Isolate, 3);
    m.norm.in_mean[0] = 300.0;
    m.norm.in_std[0] = 150.0;
    m.norm.out_std[3] = 0.5;
    m.meta.val_loss = vec![0.5, 0.25];
    let back = PredictorModel::from_bytes(&m.to_bytes()).unwrap();
    assert_eq!(back, m);
    let x = windows(&m, 3);
    let (a, b) = (m.predict_raw(&x, 3), back.predict_raw(&x, 3));
    assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    let actions = back.predict_actions(&x, 3);
    assert_eq!(actions.len(), 30);
    assert!(actions.iter().all(|(v, w)| v.abs() <= 2.0 && w.abs() <= 2.0));
}

/// Rewrites a model file with one metadata field replaced, or one tensor dropped or shortened.
fn tampered(meta: Option<(&str, &str, &str)>, tensor: Option<(&str, usize)>) -> Vec<u8> {
    let st = load_safetensors(&model(GoalKind::BlueGem, 1).to_bytes()).unwrap();
    let mut md: BTreeMap<String, String> = st.metadata.clone();
    if let Some((key, from, to)) = meta {
        let v = md.get(key).unwrap().replace(from, to);
        md.insert(key.to_string(), v);
    }
    let mut tensors = st.tensors.clone();
    if let Some((name, keep)) = tensor {
        let t = tensors.iter_mut().find(|t| t.name == name).unwrap();
        t.data.truncate(keep);
        t.shape = vec![keep];
    }
    tensors.retain(|t| !t.data.is_empty());
    save_safetensors(&tensors, &md).unwrap()
}

fn check_refused(bytes: &[u8], expected: &str) {
    let e = PredictorModel::from_bytes(bytes).unwrap_err();
    assert!(e.to_string().contains(expected), "{e}");
}

#[test]
fn bad_files_are_refused_with_what_is_wrong() {
    check_refused(b"not a model", "model tensors");
    check_refused(&tampered(Some(("format", "sds-predictor", "other")), None), "format is `other`");
    check_refused(
        &tampered(Some(("meta", "\"feature_version\":1", "\"feature_version\":99")), None),
        "feature version 99",
    );
    check_refused(&tampered(Some(("meta", "\"neighbours\":11", "\"neighbours\":10")), None), "gru0.w_ih");
    check_refused(&tampered(None, Some(("norm.out_std", 19))), "norm.out_std");
    check_refused(&tampered(None, Some(("norm.in_mean", 0))), "norm.in_mean");
    check_refused(&tampered(Some(("meta", "\"goal_onehot\":false", "\"goal_onehot\":true")), None), "scope");
    let e =
        PredictorModel::from_bytes(&tampered(Some(("meta", "\"feature_version\":1", "\"feature_version\":99")), None));
    assert_eq!(e.unwrap_err(), ModelError::FeatureVersion { found: 99 });
}

fn seen(tick: u64, x: f64, goal: Option<GoalKind>) -> Seen {
    Seen {
        tick,
        state: State { x, y: 100.0, theta: 0.0 },
        last_action: Some((1.0, 0.0)),
        radius: 10.0,
        goal,
        ghost: false,
    }
}

/// Three agents walking for 40 ticks: one gem seeker, one with an unknown goal, one with no model.
fn history() -> History {
    let mut h = History::new(60);
    for t in 0..40u64 {
        let x = t as f64;
        h.observe_self(seen(t, 300.0, Some(GoalKind::Isolate)));
        h.observe(
            t,
            [
                (1, seen(t, 100.0 + x, Some(GoalKind::GreenGem))),
                (2, seen(t, 200.0 + x, None)),
                (3, seen(t, 50.0 + x, Some(GoalKind::RedGem))),
            ],
        );
    }
    h
}

#[test]
fn rnn_predicts_agents_with_a_known_goal_and_falls_back_to_cv() {
    let h = history();
    let set = ModelSet::from_blobs(&[model(GoalKind::GreenGem, 5).to_bytes()]).unwrap();
    let mut rnn = RnnPredictor::new(set);
    let p = rnn.predict(&h, 75);
    let cv = ConstantVelocity.predict(&h, 75);
    assert_eq!(p.iter().map(|p| p.id).collect::<Vec<_>>(), vec![1, 2, 3]);
    assert!(p.iter().all(|p| p.actions.len() == 75 && p.positions.len() == 75));
    assert_ne!(p[0], cv[0], "the gem seeker is predicted by the network");
    // Actions are held for 6 ticks, and the last beyond the model's 60.
    assert_eq!(p[0].actions[0], p[0].actions[5]);
    assert_eq!(p[0].actions[59], p[0].actions[74]);
    assert_eq!((&p[1], &p[2]), (&cv[1], &cv[2]), "no goal shown, no model: constant velocity");
    assert_eq!(rnn.forward_passes, 1);
}

#[test]
fn a_conditioned_model_serves_every_goal_in_one_pass() {
    let h = history();
    let m = PredictorModel::new(FeatureConfig::conditioned(), GoalScope::Conditioned, 2);
    let mut rnn = RnnPredictor::with_refresh(ModelSet::from_blobs(&[m.to_bytes()]).unwrap(), 1);
    let p = rnn.predict(&h, 60);
    let cv = ConstantVelocity.predict(&h, 60);
    assert!(p[0] != cv[0] && p[2] != cv[2] && p[1] == cv[1]);
    assert_eq!(rnn.forward_passes, 1);
}

#[test]
fn between_refreshes_the_cached_actions_are_shifted_and_rolled_out_from_the_new_pose() {
    let mut h = history();
    let set = ModelSet::from_blobs(&[model(GoalKind::GreenGem, 5).to_bytes()]).unwrap();
    let mut rnn = RnnPredictor::with_refresh(set, 4);
    let first = rnn.predict(&h, 60);
    // Tick 40 with agent 1 at phase (40 + 1) % 4 != 0: no new forward pass.
    h.observe(40, [(1, seen(40, 140.0, Some(GoalKind::GreenGem)))]);
    let second = rnn.predict(&h, 60);
    assert_eq!(rnn.forward_passes, 1);
    assert_eq!(second[0].actions[..59], first[0].actions[1..]);
    assert_eq!(second[0].positions.len(), 60);
}

#[test]
fn agents_near_the_observer_are_refreshed_sooner_and_the_rest_stay_cached() {
    // The observer stands at x = 150: agent 1 (x = 140 at tick 40) is near, agent 3 (x = 90) not.
    let mut h = History::new(60);
    for t in 0..40u64 {
        let x = t as f64;
        h.observe_self(seen(t, 150.0, Some(GoalKind::Isolate)));
        h.observe(
            t,
            [(1, seen(t, 100.0 + x, Some(GoalKind::GreenGem))), (3, seen(t, 50.0 + x, Some(GoalKind::RedGem)))],
        );
    }
    let m = PredictorModel::new(FeatureConfig::conditioned(), GoalScope::Conditioned, 2);
    let set = ModelSet::from_blobs(&[m.to_bytes()]).unwrap();
    let mut near = RnnPredictor::with_refresh(set.clone(), 12).near_refresh(30.0, 1);
    // Reach 0 is off.
    let mut off = RnnPredictor::with_refresh(set.clone(), 12).near_refresh(0.0, 1);
    let mut far = RnnPredictor::with_refresh(set, 12);
    let (first, _, _) = (near.predict(&h, 60), off.predict(&h, 60), far.predict(&h, 60));
    h.observe_self(seen(40, 150.0, Some(GoalKind::Isolate)));
    // Neither agent is due by the stagger at tick 40: (40 + 1) % 12 and (40 + 3) % 12 are not 0.
    h.observe(40, [(1, seen(40, 140.0, Some(GoalKind::GreenGem))), (3, seen(40, 90.0, Some(GoalKind::RedGem)))]);
    let (second, cached) = (near.predict(&h, 60), far.predict(&h, 60));
    assert_eq!(off.predict(&h, 60), cached);
    assert_eq!((near.forward_passes, off.forward_passes, far.forward_passes), (2, 1, 1));
    assert_eq!(cached[0].actions[..59], first[0].actions[1..], "without `near_refresh` agent 1 stays cached");
    assert_ne!(second[0].actions[..59], first[0].actions[1..], "agent 1, 10 px away, is forecast afresh");
    assert_eq!(second[1], cached[1], "agent 3, 60 px away, stays cached");
}

#[test]
fn an_empty_set_is_constant_velocity() {
    let h = history();
    assert_eq!(RnnPredictor::new(ModelSet::new()).predict(&h, 30), ConstantVelocity.predict(&h, 30));
}

/// FNV-1a over the output bits.
fn fingerprint(values: &[f32]) -> u64 {
    values
        .iter()
        .flat_map(|v| v.to_bits().to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

/// The outputs of a seeded model on fixed windows, pinned: `sds-nn` computes with libm and in a
/// fixed order, so a `wasm32-wasip2` build must reproduce these bits too (the planner's
/// native-versus-wasm check compares against the same numbers).
#[test]
fn seeded_outputs_are_pinned_bit_for_bit() {
    let m = model(GoalKind::BlueGem, 42);
    let y = m.predict_raw(&windows(&m, 2), 2);
    assert_eq!(format!("{:016x}", fingerprint(&y)), "e36f5628cf3a654e");
}

#[test]
fn a_bad_asset_is_named_by_its_position() {
    let good = model(GoalKind::RedGem, 1).to_bytes();
    let e = ModelSet::from_blobs(&[good.as_slice(), b"junk"]).unwrap_err();
    assert_eq!(e.index, 1);
    assert!(e.to_string().starts_with("model 1: model tensors"), "{e}");
}

#[test]
fn a_goal_free_model_serves_agents_whose_goal_is_unknown_and_yields_to_goal_models() {
    let h = history();
    let any = PredictorModel::new(FeatureConfig::default(), GoalScope::Any, 3);
    let set = ModelSet::from_blobs(&[any.to_bytes(), model(GoalKind::GreenGem, 5).to_bytes()]).unwrap();
    let mut rnn = RnnPredictor::with_refresh(set, 1);
    let p = rnn.predict(&h, 60);
    let cv = ConstantVelocity.predict(&h, 60);
    assert!(p.iter().zip(&cv).all(|(a, b)| a != b), "every agent is predicted by a network");
    assert_eq!(rnn.forward_passes, 2, "the gem seeker by its goal's model, the other two by the goal-free one");
    assert_eq!(GoalScope::from_name("any"), Some(GoalScope::Any));
}

#[test]
fn a_residual_model_adds_the_baseline_action() {
    let cfg = FeatureConfig { residual: true, horizon: 2, ..FeatureConfig::default() };
    let m = PredictorModel::new(cfg, GoalScope::Any, 1);
    let mut a = vec![(0.5, 0.1), (0.25, -0.1), (1.9, 1.5), (0.0, 0.0)];
    m.add_baselines(&mut a, &[vec![(1.0, 0.0), (1.0, 0.0)], vec![(0.5, 1.0), (0.5, 1.0)]]);
    assert_eq!(a, vec![(1.5, 0.1), (1.25, -0.1), (2.0, 2.0), (0.5, 1.0)], "added and clamped to ±2");
    let plain = PredictorModel::new(FeatureConfig::default(), GoalScope::Any, 1);
    let mut b = vec![(0.5, 0.1)];
    plain.add_baselines(&mut b, &[vec![(1.0, 1.0)]]);
    assert_eq!(b, vec![(0.5, 0.1)], "a model that is not residual is left alone");
}

/// A ghost (1) and a live agent (2), both seeking the green gem, a ghost (3) beside them, and the
/// observer standing at `me`.
fn mixed_history(me: f64) -> History {
    mixed_history_with(me, 60.0)
}

/// [`mixed_history`] with ghost 3 starting at `x3`.
fn mixed_history_with(me: f64, x3: f64) -> History {
    let mut h = History::new(60);
    for t in 0..40u64 {
        let x = t as f64;
        h.observe_self(Seen { state: State { x: me, y: 110.0, theta: 0.0 }, ..seen(t, 0.0, None) });
        h.observe(
            t,
            [
                (1, Seen { ghost: true, ..seen(t, 100.0 + x, Some(GoalKind::GreenGem)) }),
                (2, seen(t, 200.0 + x, Some(GoalKind::GreenGem))),
                (3, Seen { ghost: true, ..seen(t, x3 + x, Some(GoalKind::RedGem)) }),
            ],
        );
    }
    h
}

// A ghost's recording never saw the live agents of this run: with `blind_ghosts` its forecast is
// the same wherever the observer stands, while a live agent's still depends on it.
#[test]
fn a_blind_ghost_is_forecast_without_the_live_agents() {
    let set = || ModelSet::from_blobs(&[model(GoalKind::GreenGem, 5).to_bytes()]).unwrap();
    let forecast = |blind: bool, me: f64| RnnPredictor::new(set()).blind_ghosts(blind).predict(&mixed_history(me), 60);
    let (near, far) = (forecast(true, 150.0), forecast(true, 500.0));
    assert_eq!(near[0], far[0], "the blind ghost's forecast moved with the observer");
    assert_ne!(near[1], far[1], "the live agent's forecast ignores the observer");
    let (near, far) = (forecast(false, 150.0), forecast(false, 500.0));
    assert_ne!(near[0], far[0], "without the option the ghost's window holds the observer, so this test shows nothing");
}

// Ghost 1 was recorded before ghost 3 and never met it: with `causal_ghosts` its forecast is the
// same wherever ghost 3 walks and wherever the observer stands.
#[test]
fn a_causal_ghost_is_forecast_among_the_earlier_ghosts_only() {
    let set = || ModelSet::from_blobs(&[model(GoalKind::GreenGem, 5).to_bytes()]).unwrap();
    let forecast = |causal: bool, me: f64, x3: f64| {
        RnnPredictor::new(set()).causal_ghosts(causal).predict(&mixed_history_with(me, x3), 60)
    };
    let (near, far, moved) = (forecast(true, 150.0, 60.0), forecast(true, 500.0, 60.0), forecast(true, 150.0, 80.0));
    assert_eq!(near[0], far[0], "the causal ghost's forecast moved with the observer");
    assert_eq!(near[0], moved[0], "the causal ghost's forecast moved with a ghost recorded after it");
    let (near, moved) = (forecast(false, 150.0, 60.0), forecast(false, 150.0, 80.0));
    assert_ne!(near[0], moved[0], "without the option the later ghost is in the window, so this test shows nothing");
}
