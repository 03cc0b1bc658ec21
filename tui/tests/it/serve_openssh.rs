//! `sds serve` against the real OpenSSH client (`ssh`, `sftp`, `ssh-keygen`), loopback only:
//! every unsupported request is refused with a message and the client exits; nothing is held open.

#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::io::Read;
use std::net::TcpStream;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sds_serve::bench::ServerProcess;

/// A generous bound guarding against a hang; a refusal normally takes well under a second.
const HANG: Duration = Duration::from_secs(10);

fn exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_sds"))
}

/// Fails (rather than passing silently) when an OpenSSH tool is missing.
fn require(tool: &str, arg: &str) {
    let ok = Command::new(tool).arg(arg).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok();
    assert!(ok, "`{tool}` (OpenSSH) is needed for this test");
}

struct Ran {
    code: Option<i32>,
    stderr: String,
    stdout: String,
}

/// Runs an OpenSSH client against `server`, killing it (and failing) after [`HANG`].
fn client(tool: &str, server: &ServerProcess, extra: &[&str], env: &[(&str, &str)]) -> Ran {
    require(tool, "-V");
    let port = server.addr.rsplit(':').next().unwrap();
    let port_flag = if tool == "sftp" { "-P" } else { "-p" };
    let mut cmd = Command::new(tool);
    cmd.args([port_flag, port])
        .args(["-o", "StrictHostKeyChecking=no", "-o", "UserKnownHostsFile=/dev/null", "-o", "BatchMode=yes"])
        .args(["-o", "ConnectTimeout=5", "-o", "LogLevel=ERROR", "-F", "/dev/null"])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
            let mut stdout = String::new();
            child.stdout.take().unwrap().read_to_string(&mut stdout).unwrap();
            return Ran { code: status.code(), stderr, stdout };
        }
        if start.elapsed() > HANG {
            child.kill().ok();
            panic!("`{tool} {extra:?}` still connected after {HANG:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn data_dir() -> tempfile::TempDir {
    // A room with one run already, so the server need not seed it with social players.
    let dir = tempfile::tempdir().unwrap();
    let mut s = sds_run::catalog::load("three_rooms").unwrap().scenario;
    s.agents.truncate(1);
    s.agents[0].human = false;
    s.time_limit = 60;
    let mut c: Vec<Box<dyn sds_core::agent::Controller>> = vec![Box::new(sds_core::testing::Wander::default())];
    let rec = sds_core::episode::run_episode(sds_core::episode::Episode::new(&s, &[], 1).unwrap(), &mut c)
        .recordings
        .remove(0);
    sds_run::store::Store::new(dir.path()).save("three_rooms", &rec).unwrap();
    dir
}

#[test]
fn subsystems_sftp_and_x11_get_an_answer_and_the_client_exits() {
    let dir = data_dir();
    let server = ServerProcess::start(exe(), dir.path(), &[]).unwrap();
    let r = client("ssh", &server, &["-s", "alice@127.0.0.1", "sftp"], &[]);
    assert_ne!(r.code, Some(0));
    assert!(r.stderr.contains("subsystem"), "ssh -s: {}", r.stderr);
    let r = client("sftp", &server, &["-b", "/dev/null", "alice@127.0.0.1"], &[]);
    assert_ne!(r.code, Some(0), "sftp: {}{}", r.stdout, r.stderr);
    // X11: a failure reply the client reports; the session itself then runs (here: no PTY, told why).
    let r = client("ssh", &server, &["-X", "alice@127.0.0.1", "live"], &[("DISPLAY", ":7")]);
    assert_eq!(r.code, Some(1), "{}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("needs a terminal"), "{}", r.stdout);
    assert!(r.stderr.contains("X11 forwarding request failed"), "{}", r.stderr);
    let log = server.stop().unwrap();
    assert!(!log.contains("panicked"), "{log}");
}

#[test]
fn a_connection_without_a_session_is_closed_at_the_idle_timeout() {
    let dir = data_dir();
    let server = ServerProcess::start(exe(), dir.path(), &["--idle-timeout", "1"]).unwrap();
    // `ssh -N` authenticates and opens nothing: only the server's watchdog can end it.
    let r = client("ssh", &server, &["-N", "alice@127.0.0.1"], &[]);
    assert_ne!(r.code, Some(0), "{}", r.stderr);
    let log = server.stop().unwrap();
    assert!(log.contains("idle"), "{log}");
}

#[test]
fn silent_connections_meet_the_pre_authentication_limits() {
    let dir = data_dir();
    let server =
        ServerProcess::start(exe(), dir.path(), &["--login-grace-time", "2", "--max-unauthenticated-per-address", "2"])
            .unwrap();
    let silent: Vec<TcpStream> = (0..2).map(|_| TcpStream::connect(&server.addr).unwrap()).collect();
    // Over the per-address cap: told why at once and closed.
    let mut third = TcpStream::connect(&server.addr).unwrap();
    third.set_read_timeout(Some(HANG)).unwrap();
    let mut said = String::new();
    third.read_to_string(&mut said).unwrap();
    assert!(said.contains("too many connections logging in"), "{said:?}");
    let r = client("ssh", &server, &["alice@127.0.0.1", "live"], &[]);
    assert_ne!(r.code, Some(0));
    // Past the login grace time the silent ones are closed: reading reaches the end.
    for mut s in silent {
        s.set_read_timeout(Some(HANG)).unwrap();
        let mut sink = Vec::new();
        s.read_to_end(&mut sink).expect("closed by the server, not timed out");
    }
    // And their places are free again.
    let r = client("ssh", &server, &["alice@127.0.0.1", "live"], &[]);
    assert!(r.stdout.contains("needs a terminal"), "{}{}", r.stdout, r.stderr);
    server.stop().unwrap();
}

#[test]
fn authorized_keys_with_quoted_options_admit_their_key() {
    require("ssh-keygen", "-?");
    let dir = data_dir();
    let key = dir.path().join("id_ed25519");
    let made = Command::new("ssh-keygen")
        .args(["-q", "-t", "ed25519", "-N", "", "-f"])
        .arg(&key)
        .status()
        .expect("ssh-keygen is needed for this test");
    assert!(made.success());
    let public = std::fs::read_to_string(key.with_extension("pub")).unwrap();
    let keys = dir.path().join("authorized_keys");
    std::fs::write(&keys, format!("command=\"a b\",no-pty {public}")).unwrap();
    let server = ServerProcess::start(exe(), dir.path(), &["--authorized-keys", keys.to_str().unwrap()]).unwrap();
    let key_arg = key.to_str().unwrap();
    let r = client("ssh", &server, &["-i", key_arg, "-o", "IdentitiesOnly=yes", "alice@127.0.0.1", "live"], &[]);
    assert!(r.stdout.contains("needs a terminal"), "admitted: {}{}", r.stdout, r.stderr);
    let other = dir.path().join("other");
    Command::new("ssh-keygen").args(["-q", "-t", "ed25519", "-N", "", "-f"]).arg(&other).status().unwrap();
    let r =
        client("ssh", &server, &["-i", other.to_str().unwrap(), "-o", "IdentitiesOnly=yes", "alice@127.0.0.1"], &[]);
    assert_ne!(r.code, Some(0));
    assert!(r.stderr.contains("Permission denied"), "{}", r.stderr);
    server.stop().unwrap();
}

#[test]
fn zero_limits_stop_the_server_at_start_with_the_option_named() {
    let dir = data_dir();
    for flag in ["--max-sessions", "--idle-timeout", "--fps", "--input-rate", "--max-unauthenticated"] {
        let out = Command::new(exe())
            .arg("--data-dir")
            .arg(dir.path())
            .args(["serve", "--listen", "127.0.0.1:0", flag, "0"])
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_ne!(out.status.code(), Some(0));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(flag), "{flag}: {stderr}");
    }
}
