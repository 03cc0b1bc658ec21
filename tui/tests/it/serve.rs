//! `sds serve` end to end: a real server process on loopback, real SSH clients (russh's), real keys.

#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::path::Path;
use std::time::Duration;

use russh::keys::{Algorithm, PrivateKey};
use sds_core::agent::Controller;
use sds_core::episode::{Episode, run_episode};
use sds_core::testing::Wander;
use sds_run::store::Store;
use sds_serve::bench::{self, ServerProcess};
use sds_serve::client::{Client, ClientError, Connect, connect};

const T: Duration = Duration::from_secs(60);

fn exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_sds"))
}

/// A data directory whose room already holds one run, so the server need not seed it.
fn data_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let mut s = sds_run::catalog::load("three_rooms").unwrap().scenario;
    s.agents.truncate(1);
    s.agents[0].human = false;
    s.time_limit = 120;
    let mut c: Vec<Box<dyn Controller>> = vec![Box::new(Wander::default())];
    let rec = run_episode(Episode::new(&s, &[], 1).unwrap(), &mut c).recordings.remove(0);
    Store::new(dir.path()).save("three_rooms", &rec).unwrap();
    dir
}

fn runs(dir: &Path) -> Vec<sds_core::recording::Recording> {
    let room = Store::new(dir).load_room("three_rooms").unwrap();
    assert!(room.skipped.is_empty(), "damaged recordings: {:?}", room.skipped);
    room.recordings.iter().map(|r| (**r).clone()).collect()
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

fn opts(server: &ServerProcess, user: &str, command: Option<&str>) -> Connect {
    Connect {
        addr: server.addr.clone(),
        user: user.into(),
        key: None,
        pty: Some((120, 40)),
        command: command.map(Into::into),
    }
}

/// Starts a solo game from the lobby and steers a little.
async fn play_solo(c: &mut Client) {
    assert!(c.wait_for("sds serve", T).await, "no lobby: {}", String::from_utf8_lossy(&c.screen));
    c.send(b"s").await.unwrap();
    assert!(c.wait_for("three_rooms", T).await, "no game screen");
    for key in [&b"\x1b[A"[..], b"\x1b[A", b"\x1b", b"[C", b"w", b"d"] {
        c.send(key).await.unwrap();
        c.read_for(Duration::from_millis(50)).await;
    }
}

#[test]
fn a_solo_game_over_ssh_is_saved_to_the_room() {
    let dir = data_dir();
    let server = ServerProcess::start(exe(), dir.path(), &[]).unwrap();
    rt().block_on(async {
        let mut c = connect(&opts(&server, "alice", None)).await.unwrap();
        play_solo(&mut c).await;
        // `q` ends the run (saved, as in `sds play`) and shows the end screen.
        c.send(b"q").await.unwrap();
        assert!(c.wait_for("saved", T).await, "no end screen: {}", String::from_utf8_lossy(&c.screen));
        c.send(b"q").await.unwrap();
        assert!(c.wait_for("sds serve", T).await, "no lobby after the game");
        c.send(b"q").await.unwrap();
        c.read_for(Duration::from_secs(2)).await;
        assert!(c.closed, "quitting the lobby closes the session");
    });
    server.stop().unwrap();
    let recs = runs(dir.path());
    assert_eq!(recs.len(), 2);
    let mine = &recs[1];
    assert_eq!((mine.agent.name.as_str(), mine.agent.human), ("alice", true));
    let map = sds_run::catalog::load("three_rooms").unwrap().scenario.map;
    assert_eq!(mine.verify_replay(&map), Ok(()));
}

#[test]
fn a_vanished_client_keeps_its_run_only_past_the_threshold() {
    for (threshold, kept) in [("0", true), ("86400", false)] {
        let dir = data_dir();
        let server = ServerProcess::start(exe(), dir.path(), &["--min-ghost-seconds", threshold]).unwrap();
        rt().block_on(async {
            let mut c = connect(&opts(&server, "bob", None)).await.unwrap();
            play_solo(&mut c).await;
            c.vanish();
        });
        let log = server.stop().unwrap();
        let recs = runs(dir.path());
        assert_eq!(recs.len(), 1 + usize::from(kept), "threshold {threshold}: {log}");
        if kept {
            assert_eq!(recs[1].outcome, sds_core::agent::Outcome::Timeout);
        }
    }
}

#[test]
fn unknown_keys_are_refused_and_the_host_key_survives_a_restart() {
    let dir = data_dir();
    let friend = PrivateKey::random(&mut rand::rng(), Algorithm::Ed25519).unwrap();
    let stranger = PrivateKey::random(&mut rand::rng(), Algorithm::Ed25519).unwrap();
    let keys = dir.path().join("authorized_keys");
    std::fs::write(&keys, format!("{}\n", friend.public_key().to_openssh().unwrap())).unwrap();
    let keys = keys.to_string_lossy().into_owned();
    let mut seen = Vec::new();
    for _ in 0..2 {
        let server = ServerProcess::start(exe(), dir.path(), &["--authorized-keys", &keys]).unwrap();
        rt().block_on(async {
            let with = |key: Option<&PrivateKey>| Connect { key: key.cloned(), ..opts(&server, "carol", None) };
            assert!(matches!(connect(&with(Some(&stranger))).await, Err(ClientError::Refused)));
            assert!(matches!(connect(&with(None)).await, Err(ClientError::Refused)));
            let mut c = connect(&with(Some(&friend))).await.unwrap();
            assert!(c.wait_for("sds serve", T).await);
            seen.push(c.host_key.clone().unwrap());
            c.disconnect().await;
        });
        server.stop().unwrap();
    }
    assert_eq!(seen[0], seen[1], "the host key changed across a restart");
    assert!(seen[0].starts_with("SHA256:"), "{}", seen[0]);
}

#[test]
fn sessions_without_a_pty_are_told_why_and_bad_bytes_change_nothing() {
    let dir = data_dir();
    let mut server = ServerProcess::start(exe(), dir.path(), &[]).unwrap();
    rt().block_on(async {
        let mut c = connect(&Connect { pty: None, ..opts(&server, "dave", None) }).await.unwrap();
        assert!(c.wait_for("needs a terminal", T).await);
        c.read_for(Duration::from_secs(2)).await;
        assert!(c.closed);
        // Garbage, broken escape sequences and floods, in the lobby and in a game.
        let mut c = connect(&opts(&server, "eve", None)).await.unwrap();
        assert!(c.wait_for("sds serve", T).await);
        let junk: Vec<u8> = (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        for chunk in junk.chunks(97) {
            let chunk: Vec<u8> = chunk.iter().copied().filter(|&b| !matches!(b, b'q' | b'Q' | 3 | 4 | 0x1b)).collect();
            c.send(&chunk).await.unwrap();
        }
        c.send(b"\x1b[99999999999999999999;;;;;;;;;;;;~\x1b[<\xff\xfe\xc3").await.unwrap();
        c.resize(70, 25).await.unwrap();
        c.read_for(Duration::from_millis(500)).await;
        c.disconnect().await;
        // The server is still there for the next player.
        let mut c = connect(&opts(&server, "frank", None)).await.unwrap();
        assert!(c.wait_for("sds serve", T).await);
        c.disconnect().await;
    });
    assert!(server.running());
    server.stop().unwrap();
}

#[test]
fn players_in_the_live_room_share_one_world() {
    let dir = data_dir();
    let server = ServerProcess::start(exe(), dir.path(), &[]).unwrap();
    rt().block_on(async {
        let mut a = connect(&opts(&server, "frank", Some("live"))).await.unwrap();
        let mut b = connect(&opts(&server, "grace", Some("live"))).await.unwrap();
        assert!(a.wait_for("live:", T).await);
        assert!(b.wait_for("live:", T).await);
        // Each sees the other in the list of agents (a resize redraws the whole screen).
        a.resize(121, 40).await.unwrap();
        assert!(a.wait_for("grace", T).await, "frank does not see grace");
        a.send(b"\x1b[A").await.unwrap();
        a.send(b"q").await.unwrap();
        assert!(a.wait_for("saved", T).await, "no end screen for frank");
        a.disconnect().await;
        b.send(b"q").await.unwrap();
        assert!(b.wait_for("saved", T).await, "no end screen for grace");
        b.disconnect().await;
    });
    server.stop().unwrap();
    let names: Vec<String> = runs(dir.path()).iter().skip(1).map(|r| r.agent.name.clone()).collect();
    assert_eq!(names, ["frank", "grace"]);
}

#[test]
fn a_small_load_on_the_live_room() {
    let args = bench::Args { sessions: 4, fps: 30.0, seconds: 2.0, cols: 100, rows: 30, json: None };
    let r = bench::run(exe(), &args).unwrap();
    assert_eq!(r.sessions_with_frames, 4, "{r:?}");
    assert!(r.server_stayed_up, "{r:?}");
}
