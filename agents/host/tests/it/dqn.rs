//! The bundled `dqn` wasm agent plays exactly the moves that native `sds-dqn` inference picks
//! from the same weights and observations.

use sds_core::agent::{Asset, Controller};
use sds_core::dynamics::{Action, GridMove};
use sds_core::episode::Episode;
use sds_dqn::{Checkpoint, CheckpointMeta, FeatureKind, FeatureSpec, PAPER_HIDDEN, QNet, features};
use sds_host::{Host, HostConfig, Limits};
use sds_nn::Rng;

const SCENARIO: &str = r#"
name = "dqn_agreement"
map = "three_rooms"
time_limit = 12.0           # 720 ticks: 144 moves of 5 ticks

[[agents]]
name = "dqn"
kind = "dqn"
goal = "point"
target = [150, 500]
kinematics = "grid"
grid_step = 10.0
spawn = { at = [400, 100] }

[[agents]]
name = "walker"
kind = "greedy"
goal = "blue-gem"
spawn = { at = [450, 150] }

[[agents]]
name = "walker2"
kind = "greedy"
goal = "green-gem"
spawn = { at = [500, 60] }
"#;

/// Runs the wasm agent (slot 0) beside two greedy walkers and checks every move against native
/// inference; returns how many moves were compared. Agents are asked only when they await a
/// decision, as `Episode::tick` does, so the dqn agent decides once per 5-tick move.
fn check_agreement(kind: FeatureKind, position_cells: usize, seed: u64) -> usize {
    let spec =
        FeatureSpec { kind, width: 600.0, height: 600.0, pm_scale: 400.0, neighbour_range: 100.0, position_cells };
    let net = QNet::new(spec.inputs(), &PAPER_HIDDEN, &mut Rng::new(seed));
    let meta = CheckpointMeta {
        variant: "agreement-test".into(),
        features: spec,
        grid_step: 10.0,
        scenario: "dqn_agreement".into(),
        episode: 0,
        seed,
        extra: Default::default(),
    };
    let weights = Checkpoint { net: net.clone(), meta }.to_bytes();
    let scenario = crate::support::scenario(SCENARIO, "dqn_agreement.toml");
    let mut episode = Episode::new(&scenario, &[], 3).expect("agents spawn");
    episode.setups[0].config.assets.push(Asset { name: "weights".into(), data: weights });
    let host = Host::new(HostConfig::default()).expect("engine");
    let mut controllers: Vec<Box<dyn Controller>> = episode
        .setups
        .iter()
        .map(|s| {
            let plugin = host.load(&s.kind, sds_bundled::bundled(&s.kind).expect("bundled")).expect("loads");
            Box::new(plugin.controller(Limits::default())) as Box<dyn Controller>
        })
        .collect();
    episode.init(&mut controllers);
    let mut compared = 0;
    let mut moves = 0u64;
    while !episode.is_done() && episode.world.is_running(0) {
        let answers: Vec<_> = (0..episode.world.live().len())
            .map(|slot| {
                episode.world.awaits_decision(slot).then(|| {
                    let obs = episode.world.observe(slot, &episode.config, Vec::new());
                    if slot == 0 {
                        let others: Vec<(u32, [f64; 2])> =
                            obs.others.iter().map(|o| (o.id, [o.pose.x, o.pose.y])).collect();
                        let f = features(&spec, [obs.pose.x, obs.pose.y], moves, &others);
                        let native = Action::Grid(GridMove::ALL[net.greedy(&f)]);
                        let wasm = controllers[slot].act(&obs).expect("the dqn agent acts");
                        assert_eq!(wasm.action, native, "tick {}", obs.tick);
                        compared += 1;
                        moves += 1;
                        Ok(wasm)
                    } else {
                        controllers[slot].act(&obs)
                    }
                })
            })
            .collect();
        episode.step_with(&answers);
    }
    compared
}

#[test]
fn wasm_and_native_inference_pick_the_same_moves() {
    assert!(check_agreement(FeatureKind::Own, 0, 1) >= 60);
    assert!(check_agreement(FeatureKind::Rich { k: 4 }, 0, 2) >= 60);
    // The one-hot position of the shipped preset, alone and with neighbours.
    assert!(check_agreement(FeatureKind::Own, 60, 3) >= 60);
    assert!(check_agreement(FeatureKind::Rich { k: 4 }, 60, 4) >= 60);
}
