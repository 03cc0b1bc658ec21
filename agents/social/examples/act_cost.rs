//! Prints the median native cost of one `Brain::act` call with 12 others in view.
//!
//! `cargo run --release -p sds-social --example act_cost`

use std::time::Instant;

use sds_social::{Brain, Goal, GoalKind, LastMotion, MapInfo, Other, Pose, Rules, Setup, Vec2, View};

fn main() {
    let map = MapInfo::three_rooms();
    for kind in [GoalKind::GreenGem, GoalKind::Isolate, GoalKind::Socialize] {
        let goal = Goal { kind, target: (kind == GoalKind::GreenGem).then_some(Vec2::new(150.0, 500.0)) };
        let setup = Setup { radius: 10.0, goal, map: map.clone(), rules: Rules::default(), seed: 1 };
        let mut brain = Brain::new(&setup);
        let mut pose = Pose::new(300.0, 420.0, 0.0);
        let mut samples = Vec::new();
        for tick in 0..2000u64 {
            // Twelve walkers circling the north room, so avoidance always has work to do.
            let others: Vec<Other> = (0..12)
                .map(|i| {
                    let a = (tick as f64 * 0.01 + i as f64 * 0.52).rem_euclid(std::f64::consts::TAU);
                    Other {
                        id: i,
                        pose: Pose::new(300.0 + 150.0 * a.cos(), 450.0 + 100.0 * a.sin(), a.to_degrees()),
                        last: Some(LastMotion::Unicycle { v_p: 1.2, v_r: 0.5 }),
                        radius: 10.0,
                        ghost: i % 2 == 0,
                    }
                })
                .collect();
            let start = Instant::now();
            let cmd = brain.act(&View { tick, pose, goal, others: &others });
            samples.push(start.elapsed().as_nanos());
            let h = Vec2::from_heading(pose.theta) * cmd.v_p;
            let p = pose.position() + h;
            if map.clearance(p) >= 10.0 {
                pose.x = p.x;
                pose.y = p.y;
            }
            pose.theta = sds_social::geom::wrap_deg(pose.theta + cmd.v_r);
        }
        let worst = samples.iter().enumerate().max_by_key(|(_, s)| **s).map_or(0, |(i, _)| i);
        let slow = samples.iter().filter(|&&s| s > 100_000).count();
        samples.sort_unstable();
        println!(
            "{kind:?}: median {} ns, p99 {} ns, max {} ns (tick {worst}), {slow} calls over 100 us",
            samples[samples.len() / 2],
            samples[samples.len() * 99 / 100],
            samples[samples.len() - 1]
        );
    }
}
