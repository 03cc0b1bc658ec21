//! Prints RRT* path length after N iterations relative to the visibility-graph shortest path on
//! three_rooms (median and spread over seeds), with the mean planning time.
//!
//! `cargo run --release -p sds-planning --example rrt_quality -- [iterations] [seeds]`

use std::time::Instant;

use sds_planning::geometry::{path_length, three_rooms};
use sds_planning::{Obstacles, P2, RrtConfig, rrt_star, visibility};

fn main() {
    let mut args = std::env::args().skip(1);
    let iterations: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2000);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let (w, h, walls) = three_rooms();
    let map = Obstacles::new(w, h, walls, 10.0);
    let cases = [
        ("west (100,150) -> green (150,500)", P2::new(100.0, 150.0), P2::new(150.0, 500.0)),
        ("east (400,100) -> green (150,500)", P2::new(400.0, 100.0), P2::new(150.0, 500.0)),
        ("blue (70,220) -> red (520,80)", P2::new(70.0, 220.0), P2::new(520.0, 80.0)),
    ];
    for (name, start, goal) in cases {
        let best = path_length(&visibility::shortest_path(&map, start, goal).expect("connected map"));
        let mut ratios = Vec::new();
        let mut failures = 0;
        let t0 = Instant::now();
        for seed in 0..seeds {
            let cfg = RrtConfig { iterations, seed, ..RrtConfig::default() };
            match rrt_star::plan(&map, start, goal, &cfg) {
                Some(p) => ratios.push(p.length / best),
                None => failures += 1,
            }
        }
        let per_plan = t0.elapsed().as_secs_f64() * 1e3 / seeds as f64;
        ratios.sort_by(f64::total_cmp);
        let q = |f: f64| ratios.get(((ratios.len() as f64 - 1.0) * f).round() as usize).copied().unwrap_or(f64::NAN);
        println!(
            "{name}: shortest {best:.1} px; ratio median {:.4} p10 {:.4} p90 {:.4} max {:.4}; failures {failures}/{seeds}; {per_plan:.2} ms/plan",
            q(0.5),
            q(0.1),
            q(0.9),
            q(1.0)
        );
    }
}
