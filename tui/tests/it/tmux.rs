//! End to end: the real binary in a real terminal (tmux), keys sent, the screen read, the room checked.

#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

struct Tmux {
    socket: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let out = Command::new("tmux").arg("-L").arg(&self.socket).args(args).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn screen(&self) -> String {
        self.run(&["capture-pane", "-p", "-t", "sds"])
    }

    fn wait_for(&self, text: &str, secs: u64) -> String {
        let start = Instant::now();
        loop {
            let s = self.screen();
            if s.contains(text) {
                return s;
            }
            assert!(start.elapsed() < Duration::from_secs(secs), "waited {secs} s for {text:?}; screen:\n{s}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.run(&["kill-server"]);
    }
}

fn tmux_available() -> bool {
    Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success())
}

fn room_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let room = dir.join("rooms").join("three_rooms");
    let mut files: Vec<_> = std::fs::read_dir(room)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == "json")).collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn playing_in_tmux_adds_exactly_one_recording_to_the_room() {
    // A skipped end-to-end test reads as a pass; .ci/run installs tmux where it is missing.
    assert!(tmux_available(), "tmux is not installed (apt-get install tmux): this test plays in a real terminal");
    let data = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_sds");
    let tmux = Tmux { socket: format!("sds-test-{}", std::process::id()) };
    let cmd = format!("{bin} --data-dir {} play --seed 4 --goal green-gem; sleep 30", data.path().display());
    tmux.run(&["new-session", "-d", "-s", "sds", "-x", "120", "-y", "40", &cmd]);

    let start = tmux.wait_for("reach the green gem", 240);
    assert!(start.contains("you"), "{start}");
    let seeded = room_files(data.path()).len();
    assert_eq!(seeded, sds_run::seed::SEED_PLAYERS, "a new room starts with the social players");

    for _ in 0..20 {
        tmux.run(&["send-keys", "-t", "sds", "Up"]);
        std::thread::sleep(Duration::from_millis(50));
    }
    tmux.run(&["send-keys", "-t", "sds", "?"]);
    tmux.wait_for("keys", 10);
    tmux.run(&["send-keys", "-t", "sds", "?"]);
    tmux.run(&["send-keys", "-t", "sds", "q"]);
    let end = tmux.wait_for("the end", 30);
    let end = if end.contains("saved") { end } else { tmux.wait_for("saved", 10) };
    assert!(end.contains("saved"), "{end}");
    tmux.run(&["send-keys", "-t", "sds", "q"]);

    let files = room_files(data.path());
    assert_eq!(files.len(), seeded + 1, "exactly one new recording");
    let human: Vec<_> =
        files.iter().map(|f| sds_run::store::read_recording(f).unwrap()).filter(|r| r.agent.human).collect();
    assert_eq!(human.len(), 1);
    assert!(human[0].frames.len() > 20, "the run moved for a while");
    let moved = human[0].frames[0].pose.position().distance(human[0].frames.last().unwrap().pose.position());
    assert!(moved > 1.0, "the up key moved the player ({moved} px)");
}
