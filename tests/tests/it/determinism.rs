//! Same seed and inputs give bit-identical runs; recordings replay exactly; snapshots continue identically.

use std::sync::Arc;

use sds_core::agent::Controller;
use sds_core::episode::{Episode, EpisodeResult, run_episode};
use sds_core::recording::Recording;
use sds_core::testing::Seek;
use sds_tests::{native_controllers, scenario};

fn run(name: &str, ghosts: &[Arc<Recording>], seed: u64) -> EpisodeResult {
    let s = scenario(name);
    let mut c = native_controllers(&s);
    run_episode(Episode::new(&s, ghosts, seed).unwrap(), &mut c)
}

fn json(r: &EpisodeResult) -> Vec<String> {
    r.recordings.iter().map(Recording::to_json).collect()
}

#[test]
fn same_seed_gives_identical_recordings() {
    let a = run("three_rooms", &[], 7);
    let b = run("three_rooms", &[], 7);
    assert_eq!(json(&a), json(&b));
    assert_eq!(a.metrics, b.metrics);
    let c = run("three_rooms", &[], 8);
    assert_ne!(json(&a), json(&c), "a different seed should spawn differently");
}

#[test]
fn results_do_not_depend_on_threads() {
    let sequential: Vec<Vec<String>> = (0..4).map(|s| json(&run("crowded", &[], s))).collect();
    let parallel: Vec<Vec<String>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4).map(|s| scope.spawn(move || json(&run("crowded", &[], s)))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(sequential, parallel);
}

#[test]
fn recordings_round_trip_and_replay_bit_exactly() {
    let s = scenario("crowded");
    let r = run("crowded", &[], 3);
    for rec in &r.recordings {
        let back = Recording::from_json(&rec.to_json(), "mem.json").unwrap();
        assert_eq!(&back, rec);
        let last = back.frames.last().unwrap().pose;
        assert_eq!(last.x.to_bits(), rec.frames.last().unwrap().pose.x.to_bits());
        back.verify_replay(&s.map).unwrap_or_else(|(k, m)| panic!("{}: frame {k}: {m}", rec.agent.name));
    }
}

#[test]
fn ghosts_follow_their_recordings_exactly() {
    let first = run("crowded", &[], 1);
    let ghosts: Vec<Arc<Recording>> = first.recordings.into_iter().map(Arc::new).collect();
    let s = scenario("mixed_rooms");
    let mut c = native_controllers(&s);
    let mut ep = Episode::new(&s, &ghosts, 2).unwrap();
    ep.init(&mut c);
    let n_live = ep.world.live.len();
    while !ep.is_done() {
        ep.tick(&mut c, &mut |_| Vec::new());
        for (k, g) in ghosts.iter().enumerate() {
            let body = &ep.world.bodies[n_live + k];
            match g.frame_at(ep.world.tick) {
                Some(f) => assert!(body.present && body.pose == f.pose, "ghost {k} at tick {}", ep.world.tick),
                None => assert!(!body.present, "ghost {k} should have left by tick {}", ep.world.tick),
            }
        }
    }
}

#[test]
fn snapshot_restored_mid_run_continues_identically() {
    // Seek is stateless, so the world snapshot is the whole state of the run.
    let s = scenario("crowded");
    let seekers =
        || -> Vec<Box<dyn Controller>> { s.agents.iter().map(|_| Box::new(Seek) as Box<dyn Controller>).collect() };
    let mut ep = Episode::new(&s, &[], 5).unwrap();
    let mut c = seekers();
    ep.init(&mut c);
    for _ in 0..300 {
        ep.tick(&mut c, &mut |_| Vec::new());
    }
    let snapshot = ep.clone();
    let finish = |mut e: Episode| {
        let mut c = seekers();
        while !e.is_done() {
            e.tick(&mut c, &mut |_| Vec::new());
        }
        json(&e.result())
    };
    let uninterrupted = finish(ep);
    let restored = finish(snapshot);
    assert_eq!(uninterrupted, restored);
}
