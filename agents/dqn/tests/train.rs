//! The trainer (feature `train`): a short seeded run reproduces the same weights twice.
#![cfg(feature = "train")]
#![expect(clippy::unwrap_used, reason = "tests")]

use std::sync::Arc;

use sds_core::agent::ActOutput;
use sds_core::dynamics::{Action, GridMove};
use sds_core::episode::Episode;
use sds_core::recording::Recording;
use sds_core::scenario::{Scenario, parse_scenario};
use sds_dqn::RewardCase;
use sds_dqn::train::{DqnConfig, TickSeen, Trainer, macro_case};
use sds_nn::Params;

fn scenario() -> Scenario {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let text = std::fs::read_to_string(format!("{dir}/paper_fig5.toml")).unwrap();
    let load_map = |name: &str| {
        let file = format!("{dir}/maps/{name}.toml");
        std::fs::read_to_string(&file).ok().map(|t| (file, t))
    };
    parse_scenario(&text, "paper_fig5.toml", &load_map).unwrap()
}

/// The improved preset shrunk to test size: a small net, short episodes.
fn tiny(variant: fn(f64) -> DqnConfig) -> DqnConfig {
    let mut c = variant(600.0);
    c.hidden = vec![16, 16];
    c.max_steps = 40;
    c.batch = 8;
    c.target_sync = 20;
    c
}

fn train(cfg: DqnConfig, seed: u64) -> (Vec<u32>, Vec<u8>) {
    train_in(vec![Vec::new()], cfg, seed).0
}

/// Trains 3 episodes among `rooms`; returns the weights' bits, the checkpoint and the contact
/// onsets seen.
fn train_in(rooms: Vec<Vec<Arc<Recording>>>, cfg: DqnConfig, seed: u64) -> ((Vec<u32>, Vec<u8>), u32) {
    let mut t = Trainer::with_rooms(&scenario(), rooms, cfg, seed).unwrap();
    let mut contacts = 0;
    for _ in 0..3 {
        let s = t.train_episode().unwrap();
        assert!(s.steps > 0 && s.steps <= 40 && s.ret.is_finite());
        contacts += s.contacts;
    }
    let bits = t.net().mlp.params().iter().flat_map(|p| p.iter().map(|v| v.to_bits())).collect();
    ((bits, t.checkpoint()), contacts)
}

/// A ghost that starts on the dqn agent's spawn and moves `dir` in 5 px grid moves (3 ticks
/// each, 2 + 2 + 1 px), so early moves touch it.
fn ghost(dir: GridMove) -> Arc<Recording> {
    let mut s = scenario();
    s.agents[0].kinematics = sds_core::dynamics::Kinematics::Grid { step: 5.0 };
    s.agents[0].name = "ghost".into();
    let mut ep = Episode::new(&s, &[], 0).unwrap();
    for _ in 0..60 {
        ep.step_with(&[Some(Ok(ActOutput::action(Action::Grid(dir))))]);
    }
    Arc::new(ep.result().recordings.remove(0))
}

#[test]
fn a_short_seeded_run_reproduces_the_same_weights() {
    for variant in [DqnConfig::improved as fn(f64) -> DqnConfig, DqnConfig::rich] {
        let (a, ck_a) = train(tiny(variant), 5);
        let (b, ck_b) = train(tiny(variant), 5);
        assert_eq!(a, b);
        assert_eq!(ck_a, ck_b);
        assert_ne!(a, train(tiny(variant), 6).0);
    }
}

#[test]
fn the_faithful_preset_is_table_a1() {
    let c = DqnConfig::faithful(15_000, 600.0);
    assert_eq!((c.hidden.as_slice(), c.gamma, c.lr, c.epsilon_decay), (&[600, 600, 800][..], 0.9, 1e-3, 0.999));
    assert_eq!((c.grid_step, c.max_steps, c.reward.goal, c.target_sync, c.n_step), (1.0, 15_000, 15_000.0, 0, 1));
    let t = Trainer::new(&scenario(), Vec::new(), c, 0).unwrap();
    assert_eq!(t.net().mlp.param_count(), 847_004);
}

#[test]
fn a_checkpoint_plays_the_same_moves_as_the_trainer() {
    let mut t = Trainer::new(&scenario(), Vec::new(), tiny(DqnConfig::improved), 7).unwrap();
    t.train_episode().unwrap();
    let ck = sds_dqn::Checkpoint::from_bytes(&t.checkpoint()).unwrap();
    assert_eq!(&ck.net, t.net());
    assert_eq!((ck.meta.grid_step, ck.meta.episode, ck.meta.seed), (10.0, 1, 7));
    let a = t.evaluate(None).unwrap();
    let b = sds_dqn::train::greedy_rollout(t.scenario(), &[], &ck.net, &ck.meta.features, 10.0, 40, 7).unwrap();
    assert_eq!(a, b);
}

#[test]
fn the_learning_rate_decays_per_episode_to_its_floor() {
    let mut cfg = tiny(DqnConfig::improved);
    (cfg.lr_decay, cfg.lr_min) = (0.5, 1e-4);
    let mut t = Trainer::new(&scenario(), Vec::new(), cfg, 1).unwrap();
    let mut rates = vec![t.learning_rate()];
    for _ in 0..5 {
        t.train_episode().unwrap();
        rates.push(t.learning_rate());
    }
    assert_eq!(rates, vec![1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4, 1e-4]);
    // The faithful preset keeps Table A.1's constant rate, and a decayed run learns different
    // weights.
    assert_eq!(DqnConfig::faithful(15_000, 600.0).lr_decay, 1.0);
    assert_ne!(train(cfg_with(|c| c.lr_decay = 1.0), 5).0, train(cfg_with(|c| c.lr_decay = 0.5), 5).0);
}

fn cfg_with(f: impl Fn(&mut DqnConfig)) -> DqnConfig {
    let mut c = tiny(DqnConfig::improved);
    f(&mut c);
    c
}

#[test]
fn a_contact_penalty_changes_what_is_learned_among_ghosts() {
    let room = vec![ghost(GridMove::Left)];
    let (plain, contacts) = train_in(vec![room.clone()], cfg_with(|c| c.reward.contact_onset = 0.0), 3);
    assert!(contacts > 0, "the ghost on the spawn must be touched");
    let (penalised, _) = train_in(vec![room.clone()], cfg_with(|c| c.reward.contact_onset = -2.0), 3);
    assert_ne!(plain.0, penalised.0);
    assert_eq!(penalised, train_in(vec![room], cfg_with(|c| c.reward.contact_onset = -2.0), 3).0);
    // Without ghosts there is no onset, so the penalty changes no weight.
    assert!(
        train(cfg_with(|c| c.reward.contact_onset = 0.0), 3).0
            == train(cfg_with(|c| c.reward.contact_onset = -2.0), 3).0
    );
}

#[test]
fn training_over_rooms_takes_them_in_blocks_and_is_deterministic() {
    let rooms = || vec![Vec::new(), vec![ghost(GridMove::Left)], vec![ghost(GridMove::Down)]];
    let (a, contacts) = train_in(rooms(), tiny(DqnConfig::rich), 4);
    assert!(contacts > 0, "episodes 2 and 3 play among a ghost");
    assert_eq!(train_in(rooms(), tiny(DqnConfig::rich), 4).0, a);
    // Blocks of 3 episodes keep all three in the ghost-free first room.
    let (b, none) = train_in(rooms(), cfg_with(|c| c.room_block = 3), 4);
    assert_eq!(none, 0);
    assert_eq!(b, train_in(vec![Vec::new()], cfg_with(|c| c.room_block = 3), 4).0);
    assert_eq!(Trainer::with_rooms(&scenario(), Vec::new(), tiny(DqnConfig::rich), 0).unwrap().rooms(), 1);
}

#[test]
fn a_training_episode_without_exploration_or_updates_is_the_greedy_rollout() {
    // Training and evaluation must see the same world: with ε = 0 and no update, a training
    // episode is the greedy rollout, move for move.
    for (room, cells) in [(vec![ghost(GridMove::Left)], 0), (vec![ghost(GridMove::Down)], 60)] {
        let cfg = cfg_with(|c| {
            (c.epsilon_start, c.epsilon_min, c.batch, c.max_steps) = (0.0, 0.0, 1_000_000, 200);
            c.position_cells = cells;
        });
        let mut t = Trainer::with_rooms(&scenario(), vec![room], cfg, 9).unwrap();
        let g = t.evaluate(None).unwrap();
        let s = t.train_episode().unwrap();
        assert_eq!(
            (s.success, s.contacts, s.steps, s.final_distance),
            (g.success, g.contacts, g.steps, g.final_distance)
        );
    }
}

#[test]
fn the_improved_preset_is_the_documented_one() {
    let c = DqnConfig::improved(600.0);
    assert_eq!((c.grid_step, c.max_steps, c.gamma, c.epsilon_decay), (10.0, 400, 0.99, 0.999_93));
    assert_eq!((c.lr, c.lr_decay, c.lr_min, c.reward.goal, c.reward.contact_onset), (1e-3, 0.997, 1e-4, 10.0, -3.0));
    assert_eq!((c.target_sync, c.double, c.loss, c.n_step), (500, true, sds_dqn::train::Loss::Huber(1.0), 3));
    assert_eq!((c.hidden.as_slice(), c.position_cells, c.batch, c.train_every), (&[128, 128, 128][..], 60, 32, 2));
    let t = Trainer::new(&scenario(), Vec::new(), c, 0).unwrap();
    assert_eq!((t.spec().inputs(), t.net().mlp.param_count()), (123, 49_412));
    assert_eq!(DqnConfig::rich(600.0).features, sds_dqn::FeatureKind::Rich { k: 4 });
}

/// The eq. 22 case and the onset flag of a move whose ticks show `ticks`.
fn check_macro(ticks: &[TickSeen], visited: bool, want: (RewardCase, bool)) {
    assert_eq!(macro_case(ticks, visited), want, "{ticks:?}");
}

#[test]
fn a_move_of_five_ticks_is_one_transition_with_one_eq22_case() {
    let quiet = TickSeen::default();
    let touch = TickSeen { touching: true, ..quiet };
    let onset = TickSeen { onset: true, touching: true, ..quiet };
    let wall = TickSeen { wall_blocked: true, ..quiet };
    let goal = TickSeen { at_goal: true, ..quiet };
    check_macro(&[quiet; 5], false, (RewardCase::Step, false));
    check_macro(&[quiet; 5], true, (RewardCase::Visited, false));
    // Touching someone on a middle tick only is still a move on an obstacle, with its onset.
    check_macro(&[quiet, onset, touch, quiet, quiet], false, (RewardCase::Obstacle, true));
    check_macro(&[quiet, quiet, quiet, quiet, wall], true, (RewardCase::Obstacle, false));
    // Two onsets in one move are one penalty; the goal wins over a contact on the same move.
    check_macro(&[onset, quiet, onset, quiet, quiet], false, (RewardCase::Obstacle, true));
    check_macro(&[quiet, onset, goal], false, (RewardCase::Goal, true));
}

#[test]
fn one_move_is_five_ticks_of_the_episode() {
    let cfg = cfg_with(|c| c.max_steps = 30);
    let t = Trainer::new(&scenario(), Vec::new(), cfg, 2).unwrap();
    let g = t.evaluate(None).unwrap();
    assert!(g.steps > 0);
    if g.success {
        assert!(g.ticks > 5 * (g.steps - 1) && g.ticks <= 5 * g.steps, "{g:?}");
    } else {
        assert_eq!(g.ticks, 5 * g.steps, "{g:?}");
    }
    // The move budget follows the time limit at 5 ticks per move: 250 s of paper_fig5 is
    // 15,000 ticks, 3,000 moves.
    assert_eq!(sds_dqn::train::move_budget(u64::MAX, &scenario(), 10.0), 3_000);
    assert_eq!(sds_dqn::train::move_budget(u64::MAX, &scenario(), 1.0), 15_000);
}
