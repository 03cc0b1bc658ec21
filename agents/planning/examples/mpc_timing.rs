//! Prints median and 99th-percentile MPC solve times per tick over a closed-loop walk through the
//! north room with 11 other agents, predicted at constant velocity.
//!
//! `cargo run --release -p sds-planning --example mpc_timing -- [ticks]`

use std::time::Instant;

use sds_planning::geometry::three_rooms;
use sds_planning::mpc::{reference_along, unicycle_tick};
use sds_planning::predict::rollout;
use sds_planning::{Mpc, MpcConfig, MpcProblem, MpcStatus, Obstacles, P2, Prediction, State};

fn main() {
    let ticks: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(600);
    let (w, h, walls) = three_rooms();
    let map = Obstacles::new(w, h, walls, 15.0);
    let cfg = MpcConfig::default();
    let horizon = cfg.horizon * cfg.step;
    let path = [P2::new(60.0, 350.0), P2::new(540.0, 560.0)];
    // Eleven others circling in the north room.
    let mut others: Vec<(State, (f64, f64))> = (0..11)
        .map(|i| {
            let f = f64::from(i);
            (
                State { x: 80.0 + 42.0 * f, y: 400.0 + 60.0 * (f * 1.3).sin(), theta: 33.0 * f - 180.0 },
                (1.2, 0.6 - 0.12 * f),
            )
        })
        .collect();
    let mut mpc = Mpc::new(cfg.clone());
    let mut s = State { x: 60.0, y: 350.0, theta: 0.0 };
    let (mut last, mut cursor) = ((0.0, 0.0), 0);
    let mut times = Vec::with_capacity(ticks);
    let mut fallbacks = 0;
    for _ in 0..ticks {
        let predictions: Vec<Prediction> = others
            .iter()
            .enumerate()
            .map(|(i, &(o, a))| {
                let actions = vec![a; horizon];
                Prediction { id: i as u32, radius: 10.0, positions: rollout(o, &actions), actions }
            })
            .collect();
        let reference = reference_along(&path, P2::new(s.x, s.y), &mut cursor, 2.0 * cfg.step as f64, cfg.horizon);
        let problem = MpcProblem {
            state: s,
            last_action: last,
            radius: 10.0,
            reference: &reference,
            map: &map,
            others: &predictions,
        };
        let t0 = Instant::now();
        let out = mpc.solve(&problem);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        fallbacks += usize::from(out.status == MpcStatus::Fallback);
        last = out.action;
        s = unicycle_tick(s, out.action.0, out.action.1);
        for (o, a) in &mut others {
            *o = unicycle_tick(*o, a.0, a.1);
            o.x = o.x.clamp(15.0, 585.0);
            o.y = o.y.clamp(325.0, 585.0);
        }
    }
    times.sort_by(f64::total_cmp);
    let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
    println!(
        "mpc tick with 11 agents over {ticks} ticks: median {:.0} us, p99 {:.0} us, max {:.0} us; fallbacks {fallbacks}",
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
