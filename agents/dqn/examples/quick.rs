//! Quick tuning runs without ghosts: `cargo run --release -p sds-dqn --features train --example quick -- SCENARIO EPISODES SEED`.
#![expect(clippy::unwrap_used, clippy::print_stderr, reason = "example")]

use sds_core::scenario::parse_scenario;
use sds_dqn::train::{DqnConfig, Trainer};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("paper_fig5", String::as_str);
    let episodes: u64 = args.get(2).map_or(200, |s| s.parse().unwrap());
    let seed: u64 = args.get(3).map_or(0, |s| s.parse().unwrap());
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let text = std::fs::read_to_string(format!("{dir}/{name}.toml")).unwrap();
    let load_map = |m: &str| {
        let file = format!("{dir}/maps/{m}.toml");
        std::fs::read_to_string(&file).ok().map(|t| (file, t))
    };
    let scenario = parse_scenario(&text, name, &load_map).unwrap();
    let mut cfg = DqnConfig::improved(600.0);
    if let Ok(h) = std::env::var("HIDDEN") {
        cfg.hidden = h.split(',').map(|w| w.parse().unwrap()).collect();
    }
    if let Ok(v) = std::env::var("GAMMA") {
        cfg.gamma = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("DECAY") {
        cfg.epsilon_decay = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("GOAL") {
        cfg.reward.goal = v.parse().unwrap();
    }
    let mut t = Trainer::new(&scenario, Vec::new(), cfg, seed).unwrap();
    let mut wins = Vec::new();
    let start = std::time::Instant::now();
    for _ in 0..episodes {
        let s = t.train_episode().unwrap();
        wins.push(s.success);
        let last = &wins[wins.len().saturating_sub(100)..];
        let rate = last.iter().filter(|w| **w).count() as f64 / last.len() as f64;
        eprintln!(
            "ep {:>4} steps {:>4} ret {:>8.2} succ {} rate {:.2} eps {:.3} loss {:.4} dist {:.0} t {:.0}s",
            s.episode,
            s.steps,
            s.ret,
            s.success,
            rate,
            s.epsilon,
            s.loss,
            s.final_distance,
            start.elapsed().as_secs_f64()
        );
    }
    eprintln!("greedy: {:?}", t.evaluate(None).unwrap());
}
