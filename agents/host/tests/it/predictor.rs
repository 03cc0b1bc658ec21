//! The GRU predictor inside the wasm planner forecasts what the same model forecasts natively:
//! `rrt-mpc` with `predictor = "rnn"` runs a real episode among goal-revealing walkers, and every
//! tick its drawn predictions are checked against native `sds-predictor` inference on the same
//! observations and weights.

use std::sync::{Arc, Mutex};

use sds_core::agent::{ActOutput, AgentConfig, AgentFault, AgentInfo, Asset, Controller, Observation};
use sds_core::dynamics::Action;
use sds_core::episode::Episode;
use sds_core::goal::GoalKind;
use sds_host::{Host, HostConfig, Limits};
use sds_planning::{History, P2, Predictor, Seen, State};
use sds_predictor::{FeatureConfig, GoalScope, ModelSet, PredictorModel, RnnPredictor};

// `hold_standing = 0`: the planner's held forecast for someone standing is its own, not the
// network's, so it is off for the comparison.
const SCENARIO: &str = r#"
name = "rnn_agreement"
map = "three_rooms"
time_limit = 2.0
goals_visible = true
end_on_collision = false

[[agents]]
name = "robot"
kind = "rrt-mpc"
params = { predictor = "rnn", hold_standing = "0" }
act_fuel = 2_000_000_000
goal = "green-gem"
spawn = { at = [100, 150], heading = 90 }

[[agents]]
name = "walker"
kind = "greedy"
goal = "random"
count = 6
spawn = { room = "west" }
"#;

/// Passes everything through to the planner and keeps what it saw and said.
struct Spy {
    inner: Box<dyn Controller>,
    seen: Arc<Mutex<Vec<(Observation, ActOutput)>>>,
}

impl Controller for Spy {
    fn init(&mut self, config: &AgentConfig) -> Result<AgentInfo, AgentFault> {
        self.inner.init(config)
    }

    fn act(&mut self, observation: &Observation) -> Result<ActOutput, AgentFault> {
        let out = self.inner.act(observation)?;
        self.seen.lock().expect("not poisoned").push((observation.clone(), out.clone()));
        Ok(out)
    }
}

fn unicycle(a: Option<Action>) -> Option<(f64, f64)> {
    match a {
        Some(Action::Unicycle { v_p, v_r }) => Some((v_p, v_r)),
        _ => None,
    }
}

fn social(kind: GoalKind) -> Option<GoalKind> {
    GoalKind::SOCIAL.into_iter().find(|g| g.name() == kind.name())
}

/// What `rrt-mpc` records of one observation, rebuilt here from the host's side.
fn observe(history: &mut History, obs: &Observation, radius: f64) {
    let seen = obs.others.iter().map(|o| {
        let state = State { x: o.pose.x, y: o.pose.y, theta: o.pose.theta };
        let goal = o.goal.and_then(social);
        let ghost = o.ghost;
        (o.id, Seen { tick: obs.tick, state, last_action: unicycle(o.last_action), radius: o.radius, goal, ghost })
    });
    history.observe(obs.tick, seen);
    let state = State { x: obs.pose.x, y: obs.pose.y, theta: obs.pose.theta };
    let me = Seen {
        tick: obs.tick,
        state,
        last_action: unicycle(obs.last_action),
        radius,
        goal: social(obs.goal.kind),
        ghost: false,
    };
    history.observe_self(me);
}

#[test]
fn wasm_and_native_gru_predictions_agree() {
    let model = PredictorModel::new(FeatureConfig::conditioned(), GoalScope::Conditioned, 42);
    check_agreement(SCENARIO, model.to_bytes());
}

/// The shipped ETH/UCY model: goal-free (serves walkers whose goal is hidden), in the walker's
/// own frame, residual over constant velocity, 24-tick strides.
#[test]
fn wasm_and_native_agree_with_the_goal_free_residual_ethucy_model() {
    let file = format!("{}/../../scenarios/weights/ethucy/any.safetensors", env!("CARGO_MANIFEST_DIR"));
    let bytes = std::fs::read(&file).expect("shipped model");
    let model = PredictorModel::from_bytes(&bytes).expect("model reads");
    let f = model.features();
    assert!(model.meta.scope == GoalScope::Any && f.relative && f.residual && f.history_stride == 24);
    let hidden = SCENARIO
        .replace("goals_visible = true", "goals_visible = false")
        .replace("time_limit = 2.0", "time_limit = 3.0");
    check_agreement(&hidden, bytes);
}

fn check_agreement(scenario_text: &str, bytes: Vec<u8>) {
    let scenario = crate::support::scenario(scenario_text, "rnn_agreement.toml");
    let mut episode = Episode::new(&scenario, &[], 9).expect("agents spawn");
    episode.setups[0].config.assets.push(Asset { name: "model".into(), data: bytes.clone() });

    let host = Host::new(HostConfig::default()).expect("engine builds");
    let seen: Arc<Mutex<Vec<(Observation, ActOutput)>>> = Arc::default();
    let mut controllers: Vec<Box<dyn Controller>> = episode
        .setups
        .iter()
        .enumerate()
        .map(|(slot, s)| {
            let plugin = host.load(&s.kind, sds_bundled::bundled(&s.kind).expect("bundled")).expect("loads");
            let c: Box<dyn Controller> = Box::new(plugin.controller(Limits::from_scenario(&s.limits)));
            if slot == 0 { Box::new(Spy { inner: c, seen: Arc::clone(&seen) }) } else { c }
        })
        .collect();
    episode.init(&mut controllers);
    while !episode.is_done() {
        episode.tick(&mut controllers, &mut |_| Vec::new());
    }
    let seen = seen.lock().expect("not poisoned");

    let models = ModelSet::from_blobs(&[bytes]).expect("model reads");
    // rrt-mpc's defaults with the social preset: every 12 ticks, and every tick within 80 px.
    let mut native = RnnPredictor::with_refresh(models.clone(), 12).near_refresh(80.0, 1);
    let mut history = History::new(models.history_ticks() + 1);
    let radius = episode.setups[0].config.radius;
    let (mut compared, mut points) = (0, 0);
    for (robot, out) in seen.iter() {
        observe(&mut history, robot, radius);
        let drawn: Vec<_> = out.debug.iter().filter(|p| p.label == "prediction").collect();
        // The planner predicts every tick (standing neighbours shape its global path) but draws
        // its forecasts only once it has a path: predicting here every tick too keeps the two
        // predictors' caches in step.
        let mut expected = native.predict(&history, 60);
        if drawn.is_empty() {
            continue;
        }
        let me = P2::new(robot.pose.x, robot.pose.y);
        expected.sort_by(|a, b| {
            let da = a.positions.first().map_or(f64::INFINITY, |p| p.distance(me));
            let db = b.positions.first().map_or(f64::INFINITY, |p| p.distance(me));
            da.total_cmp(&db).then(a.id.cmp(&b.id))
        });
        expected.truncate(11);
        assert_eq!(drawn.len(), expected.len(), "tick {}", robot.tick);
        for (d, e) in drawn.iter().zip(&expected) {
            let want: Vec<P2> = e.positions.iter().step_by(3).copied().collect();
            assert_eq!(d.points.len(), want.len(), "tick {}", robot.tick);
            for (p, q) in d.points.iter().zip(&want) {
                // f32 network outputs that differed in one bit would move these by ~1e-6 px;
                // 1e-9 leaves room only for the f64 rollout's last-bit libm rounding.
                let close = (p.x - q.x).abs() < 1e-9 && (p.y - q.y).abs() < 1e-9;
                assert!(close, "tick {}: {p:?} vs {q:?}", robot.tick);
                points += 1;
            }
        }
        compared += 1;
    }
    assert!(compared > 60, "compared {compared} ticks");
    assert!(native.forward_passes > 20, "the network, not the fallback, made the forecasts: {}", native.forward_passes);
    assert!(points > 1000, "compared {points} points");
}
