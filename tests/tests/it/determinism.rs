//! Same seed and inputs give bit-identical runs; recordings replay exactly; snapshots continue identically.

use std::sync::Arc;

use sds_core::agent::Controller;
use sds_core::episode::{Episode, EpisodeResult, run_episode};
use sds_core::recording::Recording;
use sds_core::testing::Wander;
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
    // Episodes on threads share what real runs share, the ghosts' recordings, and run at the
    // same time in opposite orders, so any state one episode leaks into another shows.
    let ghosts: Vec<Arc<Recording>> = run("crowded", &[], 99).recordings.into_iter().map(Arc::new).collect();
    let ghosts = &ghosts;
    let sequential: Vec<Vec<String>> = (0..4).map(|s| json(&run("mixed_rooms", ghosts, s))).collect();
    let parallel: Vec<Vec<Vec<String>>> = std::thread::scope(|scope| {
        let forward = scope.spawn(move || (0..4).map(|s| json(&run("mixed_rooms", ghosts, s))).collect::<Vec<_>>());
        let backward =
            scope.spawn(move || (0..4).rev().map(|s| json(&run("mixed_rooms", ghosts, s))).collect::<Vec<_>>());
        let mut backward = backward.join().unwrap();
        backward.reverse();
        vec![forward.join().unwrap(), backward]
    });
    assert_eq!(parallel[0], sequential);
    assert_eq!(parallel[1], sequential);
    assert_ne!(sequential[0], sequential[1], "seeds must matter, or the comparison shows nothing");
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
    let n_live = ep.world.live().len();
    while !ep.is_done() {
        ep.tick(&mut c, &mut |_| Vec::new());
        for (k, g) in ghosts.iter().enumerate() {
            let body = &ep.world.bodies()[n_live + k];
            match g.frame_at(ep.world.tick()) {
                Some(f) => assert!(body.present && body.pose == f.pose, "ghost {k} at tick {}", ep.world.tick()),
                None => assert!(!body.present, "ghost {k} should have left by tick {}", ep.world.tick()),
            }
        }
    }
}

#[test]
fn snapshot_restored_mid_run_continues_identically() {
    // Wanderers carry their own random state, so the snapshot is the episode and the controllers
    // together; the two copies then run interleaved, tick by tick, so state shared between an
    // episode and its clone would make them drift apart.
    let s = scenario("crowded");
    let mut ep = Episode::new(&s, &[], 5).unwrap();
    let start = json(&ep.clone().result());
    let c: Vec<Wander> = s.agents.iter().map(|_| Wander::default()).collect();
    let boxed = |c: &[Wander]| -> Vec<Box<dyn Controller>> {
        c.iter().cloned().map(|w| Box::new(w) as Box<dyn Controller>).collect()
    };
    let mut live = boxed(&c);
    ep.init(&mut live);
    for _ in 0..300 {
        ep.tick(&mut live, &mut |_| Vec::new());
    }
    let mut copy = ep.clone();
    assert_ne!(json(&copy.result()), start, "300 ticks in, the world has moved");
    // The controllers' state is not reachable through `dyn Controller`: replay the same inits
    // and ticks on fresh clones to bring them to the same point.
    let mut twin = boxed(&c);
    let mut warm = Episode::new(&s, &[], 5).unwrap();
    warm.init(&mut twin);
    for _ in 0..300 {
        warm.tick(&mut twin, &mut |_| Vec::new());
    }
    assert_eq!(json(&warm.result()), json(&copy.result()));
    while !ep.is_done() || !copy.is_done() {
        if !ep.is_done() {
            ep.tick(&mut live, &mut |_| Vec::new());
        }
        if !copy.is_done() {
            copy.tick(&mut twin, &mut |_| Vec::new());
        }
    }
    assert_eq!(json(&ep.result()), json(&copy.result()));
}
