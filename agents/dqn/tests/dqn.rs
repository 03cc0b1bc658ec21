//! The shared pieces of the DQN agent: eq. 22, Table A.1's network, features, checkpoints and
//! the agent's init errors.
#![expect(clippy::unwrap_used, reason = "tests")]

use sds_dqn::{
    Checkpoint, CheckpointMeta, DqnAgent, FeatureKind, FeatureSpec, PAPER_HIDDEN, QNet, RewardCase, RewardConfig,
    argmax, features, move_reward, reward,
};
use sds_nn::Rng;
use sds_sdk::kernel::GoalRules;
use sds_sdk::{Agent, Config, Goal, GoalKind, Kinematics, StaticMap};

fn check_reward(case: RewardCase, distance: f64, want: f32) {
    let got = reward(&RewardConfig::paper(15_000.0, 600.0), case, distance);
    assert!((got - want).abs() < 1e-6, "{case:?} at {distance}: {got} != {want}");
}

#[test]
fn reward_follows_the_cases_of_eq_22() {
    check_reward(RewardCase::Obstacle, 100.0, -0.25);
    check_reward(RewardCase::Goal, 0.0, 15_000.0);
    check_reward(RewardCase::Visited, 300.0, -0.4);
    // Not visited, not an obstacle, not the goal: −0.04 − 0.1·d with d in world widths.
    check_reward(RewardCase::Step, 0.0, -0.04);
    check_reward(RewardCase::Step, 300.0, -0.09);
    check_reward(RewardCase::Step, 600.0, -0.14);
}

#[test]
fn reward_cases_are_classified_in_order() {
    assert_eq!(RewardCase::classify(true, true, true), RewardCase::Goal);
    assert_eq!(RewardCase::classify(false, true, true), RewardCase::Obstacle);
    assert_eq!(RewardCase::classify(false, false, true), RewardCase::Visited);
    assert_eq!(RewardCase::classify(false, false, false), RewardCase::Step);
    let scaled = RewardConfig { scale: 0.5, ..RewardConfig::paper(10.0, 600.0) };
    assert!((reward(&scaled, RewardCase::Goal, 0.0) - 5.0).abs() < 1e-6);
}

fn check_move_reward(contact_onset: f32, case: RewardCase, onset: bool, want: f32) {
    let cfg = RewardConfig { contact_onset, scale: 0.5, ..RewardConfig::paper(10.0, 600.0) };
    let got = move_reward(&cfg, case, 300.0, onset);
    assert!((got - want).abs() < 1e-6, "{case:?} onset {onset}: {got} != {want}");
}

#[test]
fn a_contact_onset_adds_its_scaled_penalty_and_nothing_else_does() {
    // The paper's reward has no onset term: eq. 22 alone, whether or not a contact began.
    check_move_reward(0.0, RewardCase::Obstacle, true, -0.125);
    check_move_reward(-2.0, RewardCase::Obstacle, true, -1.125);
    check_move_reward(-2.0, RewardCase::Obstacle, false, -0.125);
    check_move_reward(-2.0, RewardCase::Goal, true, 4.0);
    check_move_reward(-2.0, RewardCase::Step, false, -0.045);
    assert_eq!(RewardConfig::paper(10.0, 600.0).contact_onset, 0.0);
}

#[test]
fn the_network_has_table_a1_shape() {
    let net = QNet::new(3, &PAPER_HIDDEN, &mut Rng::new(1));
    let sizes: Vec<(usize, usize)> = net.mlp.layers.iter().map(|(d, _)| (d.inputs, d.outputs)).collect();
    assert_eq!(sizes, vec![(3, 600), (600, 600), (600, 800), (800, 4)]);
    assert_eq!(net.mlp.param_count(), 847_004);
    assert_eq!(net.q(&[0.5, 0.5, 0.0]).len(), 4);
}

fn spec(kind: FeatureKind) -> FeatureSpec {
    FeatureSpec { kind, width: 600.0, height: 600.0, pm_scale: 400.0, neighbour_range: 100.0, position_cells: 0 }
}

fn one_hot(n: usize, i: usize) -> Vec<f32> {
    (0..n).map(|j| if j == i { 1.0 } else { 0.0 }).collect()
}

#[test]
fn a_one_hot_position_marks_one_column_and_one_row() {
    let s = FeatureSpec { position_cells: 60, ..spec(FeatureKind::Own) };
    assert_eq!(s.inputs(), 123);
    let want = |xy: [f32; 2], col, row, pm| [xy.to_vec(), one_hot(60, col), one_hot(60, row), vec![pm]].concat();
    assert_eq!(features(&s, [300.0, 150.0], 100, &[]), want([0.5, 0.25], 30, 15, 0.25));
    // Rounding noise around a grid position stays in its cell; the edges clamp.
    assert_eq!(features(&s, [299.999_9, 154.9], 0, &[])[2..], want([0.0; 2], 30, 15, 0.0)[2..]);
    assert_eq!(features(&s, [0.0, 600.0], 0, &[]), want([0.0, 1.0], 0, 59, 0.0));
    assert_eq!(features(&s, [-6.0, 660.0], 0, &[]), want([-0.01, 1.1], 0, 59, 0.0));
    let rich = FeatureSpec { position_cells: 60, ..spec(FeatureKind::Rich { k: 2 }) };
    let f = features(&rich, [400.0, 100.0], 0, &[(1, [450.0, 100.0])]);
    assert_eq!((f.len(), &f[123..]), (rich.inputs(), &[0.5, 0.0, 1.0, 0.0, 0.0, 0.0][..]));
}

#[test]
fn features_are_scaled_own_state_and_nearest_neighbours() {
    assert_eq!(features(&spec(FeatureKind::Own), [300.0, 150.0], 100, &[]), vec![0.5, 0.25, 0.25]);
    let others = [(7, [350.0, 150.0]), (3, [300.0, 120.0]), (9, [900.0, 150.0])];
    let f = features(&spec(FeatureKind::Rich { k: 4 }), [300.0, 150.0], 0, &others);
    assert_eq!(f, vec![0.5, 0.25, 0.0, 0.0, -0.3, 1.0, 0.5, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert_eq!(spec(FeatureKind::Rich { k: 4 }).inputs(), f.len());
}

#[test]
fn argmax_takes_the_first_of_ties() {
    assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
    assert_eq!(argmax(&[f32::NAN, 0.0, -1.0, 0.0]), 1);
}

fn checkpoint(kind: FeatureKind) -> Checkpoint {
    let s = spec(kind);
    Checkpoint {
        net: QNet::new(s.inputs(), &[8, 8], &mut Rng::new(2)),
        meta: CheckpointMeta {
            variant: "test".into(),
            features: s,
            grid_step: 10.0,
            scenario: "paper_fig5".into(),
            episode: 3,
            seed: 4,
            extra: [("gamma".to_string(), "0.9".to_string())].into(),
        },
    }
}

#[test]
fn checkpoints_round_trip() {
    for kind in [FeatureKind::Own, FeatureKind::Rich { k: 2 }] {
        let ck = checkpoint(kind);
        assert_eq!(Checkpoint::from_bytes(&ck.to_bytes()).unwrap(), ck);
    }
    let mut ck = checkpoint(FeatureKind::Own);
    ck.meta.features.position_cells = 6;
    ck.net = QNet::new(ck.meta.features.inputs(), &[8], &mut Rng::new(3));
    assert_eq!(Checkpoint::from_bytes(&ck.to_bytes()).unwrap(), ck);
}

#[test]
fn a_checkpoint_without_position_cells_scales_the_position() {
    // Checkpoints written before the one-hot option carry no `position_cells` key.
    let ck = checkpoint(FeatureKind::Own);
    let mut st = sds_nn::load_safetensors(&ck.to_bytes()).unwrap();
    assert!(st.metadata.remove("position_cells").is_some());
    let old = Checkpoint::from_bytes(&sds_nn::save_safetensors(&st.tensors, &st.metadata).unwrap()).unwrap();
    assert_eq!(old.meta.features.position_cells, 0);
    assert_eq!(old, ck);
}

fn config(weights: Option<Vec<u8>>, step: f64) -> Config {
    Config {
        id: 0,
        name: "dqn".into(),
        kinematics: Kinematics::Grid(step),
        radius: 10.0,
        goal: Goal { kind: GoalKind::Point, target: Some(sds_sdk::Vec2::new(150.0, 500.0)) },
        map: StaticMap { width: 600.0, height: 600.0, walls: vec![], gems: vec![], rooms: vec![] },
        rules: GoalRules { socialize_distance: 60.0, ..GoalRules::default() }.into(),
        params: vec![],
        seed: 0,
        assets: weights.map(|data| vec![sds_sdk::Asset { name: "weights".into(), data }]).unwrap_or_default(),
        dt: 1.0 / 60.0,
        time_limit: 100,
    }
}

fn check_init_error(weights: Option<Vec<u8>>, step: f64, want: &str) {
    let err = DqnAgent::init(config(weights, step)).map(|_| ()).unwrap_err();
    assert!(err.contains(want), "{err:?} should contain {want:?}");
}

#[test]
fn bad_weights_make_init_fail_naming_the_asset() {
    let good = checkpoint(FeatureKind::Own).to_bytes();
    assert!(DqnAgent::init(config(Some(good.clone()), 10.0)).is_ok());
    check_init_error(None, 10.0, "needs an asset `weights`");
    check_init_error(Some(vec![1, 2, 3]), 10.0, "asset `weights`: safetensors data is truncated");
    check_init_error(Some(good[..good.len() - 4].to_vec()), 10.0, "asset `weights`: safetensors data is truncated");
    check_init_error(Some(good), 1.0, "trained with grid_step 10");
    let plain = sds_nn::save_safetensors(&[], &Default::default()).unwrap();
    check_init_error(Some(plain), 10.0, "asset `weights`: checkpoint metadata `format`: missing");
}
