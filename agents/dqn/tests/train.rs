//! The trainer (feature `train`): a short seeded run reproduces the same weights twice.
#![cfg(feature = "train")]
#![expect(clippy::unwrap_used, reason = "tests")]

use sds_core::scenario::{Scenario, parse_scenario};
use sds_dqn::train::{DqnConfig, Trainer};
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
    let mut t = Trainer::new(&scenario(), Vec::new(), cfg, seed).unwrap();
    for _ in 0..3 {
        let s = t.train_episode().unwrap();
        assert!(s.steps > 0 && s.steps <= 40 && s.ret.is_finite());
    }
    let bits = t.net().mlp.params().iter().flat_map(|p| p.iter().map(|v| v.to_bits())).collect();
    (bits, t.checkpoint())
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
