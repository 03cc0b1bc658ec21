//! Criterion benchmarks: RRT* on three_rooms and the MPC solve with 11 other agents.

use criterion::{Criterion, criterion_group, criterion_main};
use sds_planning::geometry::three_rooms;
use sds_planning::mpc::reference_along;
use sds_planning::predict::rollout;
use sds_planning::{Mpc, MpcConfig, MpcProblem, Obstacles, P2, Prediction, RrtConfig, State, rrt_star};

fn rrt(c: &mut Criterion) {
    let (w, h, walls) = three_rooms();
    let map = Obstacles::new(w, h, walls, 10.0);
    let mut seed = 0;
    c.bench_function("rrt_star_2000_three_rooms", |b| {
        b.iter(|| {
            seed += 1;
            let cfg = RrtConfig { seed, ..RrtConfig::default() };
            rrt_star::plan(&map, P2::new(100.0, 150.0), P2::new(150.0, 500.0), &cfg)
        })
    });
}

/// One MPC tick in the north room with 11 others walking about (constant-velocity predictions),
/// warm-started from the previous tick as in the agent.
fn mpc(c: &mut Criterion) {
    let (w, h, walls) = three_rooms();
    let map = Obstacles::new(w, h, walls, 15.0);
    let cfg = MpcConfig::default();
    let ticks = cfg.horizon * cfg.step;
    let path = [P2::new(150.0, 350.0), P2::new(450.0, 520.0)];
    let others: Vec<Prediction> = (0..11)
        .map(|i| {
            let f = f64::from(i);
            let s = State { x: 120.0 + 35.0 * f, y: 380.0 + 15.0 * (f * 1.7).sin() * 8.0, theta: 40.0 * f - 180.0 };
            let actions = vec![(1.5, 0.5 - 0.1 * f); ticks];
            Prediction { id: i, radius: 10.0, positions: rollout(s, &actions), actions }
        })
        .collect();
    let mut mpc = Mpc::new(cfg.clone());
    // The scene stays put: the bench measures warm-started solves, not a walk out of the room.
    let state = State { x: 150.0, y: 350.0, theta: 30.0 };
    let mut last = (0.0, 0.0);
    let mut cursor = 0;
    c.bench_function("mpc_tick_11_agents", |b| {
        b.iter(|| {
            let reference = reference_along(&path, P2::new(state.x, state.y), &mut cursor, 24.0, cfg.horizon);
            let problem = MpcProblem {
                state,
                last_action: last,
                radius: 10.0,
                reference: &reference,
                map: &map,
                others: &others,
            };
            let out = mpc.solve(&problem);
            last = out.action;
            out
        })
    });
}

criterion_group!(benches, rrt, mpc);
criterion_main!(benches);
