//! `sds serve bench`: a load test of the live room over real SSH on loopback.
//!
//! It starts `sds serve` as a child process (so the figures are the server's alone), connects
//! `--sessions` clients to the live room, each typing a key every 100 ms and reading everything,
//! and after `--seconds` reports the server's CPU time (from `/proc/<pid>/stat`), its peak
//! resident memory (`VmHWM`), and the bytes each session received per second.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::error::{Context, Error, Result};

use super::client::{Client, Connect, connect};

/// Options of `sds serve bench`.
#[derive(Debug, Clone)]
pub struct Args {
    /// Concurrent SSH sessions in the live room.
    pub sessions: usize,
    /// Frames per second per session (the server's --fps).
    pub fps: f64,
    /// Measured seconds.
    pub seconds: f64,
    /// Terminal size of every client, columns.
    pub cols: u32,
    /// Terminal size of every client, rows.
    pub rows: u32,
    /// Also write the figures as JSON.
    pub json: Option<PathBuf>,
}

/// A `sds serve` child process on a loopback port of its own.
pub struct ServerProcess {
    child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
    stderr: std::thread::JoinHandle<String>,
}

impl ServerProcess {
    /// Starts `exe serve --listen 127.0.0.1:0 --data-dir DIR ARGS...` and waits until it listens.
    pub fn start(exe: &Path, data_dir: &Path, args: &[&str]) -> Result<Self> {
        let mut child = Command::new(exe)
            .arg("--data-dir")
            .arg(data_dir)
            .args(["serve", "--listen", "127.0.0.1:0"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("starting {}", exe.display()))?;
        let mut stderr = child.stderr.take().context("no stderr")?;
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            stderr.read_to_string(&mut s).ok();
            s
        });
        let stdout = child.stdout.take().context("no stdout")?;
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(addr) = line.trim().strip_prefix("sds serve: listening on ") else {
            child.kill().ok();
            let log = stderr.join().unwrap_or_default();
            sds_run::bail!("the server did not start: {}{log}", line.trim());
        };
        Ok(Self { addr: addr.to_string(), child, stderr })
    }

    /// The server's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// True while the process runs.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Stops the server as Ctrl-C would (SIGTERM on Unix) and returns its log.
    pub fn stop(mut self) -> Result<String> {
        #[cfg(unix)]
        {
            Command::new("kill").args(["-TERM", &self.child.id().to_string()]).status().context("running kill")?;
        }
        #[cfg(not(unix))]
        {
            self.child.kill().ok();
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.running() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        if self.running() {
            self.child.kill().ok();
        }
        self.child.wait().ok();
        Ok(self.stderr.join().unwrap_or_default())
    }
}

/// CPU seconds (user + system) used so far by process `pid`, from `/proc/<pid>/stat`.
pub fn cpu_seconds(pid: u32) -> Option<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may contain spaces.
    let rest = &text[text.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    // Linux reports clock ticks of 1/100 s on every mainstream configuration.
    Some((utime + stime) / 100.0)
}

/// A `/proc/<pid>/status` figure in kilobytes (`VmHWM`, `VmRSS`).
pub fn status_kb(pid: u32, field: &str) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The load test's figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    /// Sessions connected.
    pub sessions: usize,
    /// Sessions that received frames while in the room.
    pub sessions_with_frames: usize,
    /// Frames per second asked of the server.
    pub fps: f64,
    /// Measured seconds.
    pub seconds: f64,
    /// Server CPU time over the window divided by the window (1.0 is one core).
    pub server_cpu_cores: Option<f64>,
    /// Server peak resident memory, MiB.
    pub server_peak_rss_mib: Option<f64>,
    /// Mean bytes per session per second.
    pub bytes_per_session_per_sec: f64,
    /// Smallest per-session rate.
    pub min_bytes_per_session_per_sec: f64,
    /// Largest per-session rate.
    pub max_bytes_per_session_per_sec: f64,
    /// Whether the server was still running at the end.
    pub server_stayed_up: bool,
    /// The server's closing summary line.
    pub server_summary: String,
}

/// Seconds a session that has drawn nothing yet keeps waiting past the measured window.
const FIRST_FRAME_GRACE: f64 = 10.0;

async fn player(opts: Connect, seconds: f64, i: usize) -> Result<(u64, f64)> {
    let mut c: Client = connect(&opts).await?;
    // Wait until in the room, so the measured window holds only live frames.
    c.wait_for("live:", Duration::from_secs(30)).await;
    let start = Instant::now();
    let before = c.received;
    let keys: [&[u8]; 6] = [b"\x1b[A", b"\x1b[C", b"w", b"\x1b[D", b"d", b"\x1b[A"];
    let mut k = i;
    // On a loaded machine a session's first frame after joining can come late: it gets up to
    // `FIRST_FRAME_GRACE` more seconds, so the test counts sessions that are served, not fast ones
    // (the rate divides by the seconds actually measured).
    let measuring = |c: &Client| {
        let t = start.elapsed().as_secs_f64();
        t < seconds || (c.received == before && t < seconds + FIRST_FRAME_GRACE)
    };
    while measuring(&c) && !c.closed {
        c.send(keys[k % keys.len()]).await.ok();
        k += 1;
        c.read_for(Duration::from_millis(100)).await;
    }
    let secs = start.elapsed().as_secs_f64();
    let got = c.received - before;
    c.disconnect().await;
    Ok((got, secs))
}

/// Runs the load test against the `sds` binary at `exe`, in a fresh data directory.
pub fn run(exe: &Path, args: &Args) -> Result<Report> {
    let dir = std::env::temp_dir().join(format!("sds-serve-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let n = args.sessions.max(1);
    let limit = (n + 4).to_string();
    let fps = args.fps.to_string();
    let mut server = ServerProcess::start(
        exe,
        &dir,
        &["--open", "--fps", &fps, "--max-sessions", &limit, "--max-per-address", &limit, "--max-live-players", &limit],
    )?;
    let pid = server.pid();
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    let seconds = args.seconds;
    let mut cpu = None;
    let results: Vec<Result<(u64, f64)>> = runtime.block_on(async {
        let mut tasks = Vec::new();
        for i in 0..n {
            let opts = Connect {
                addr: server.addr.clone(),
                user: format!("bench{i}"),
                key: None,
                pty: Some((args.cols, args.rows)),
                command: Some("live".into()),
            };
            tasks.push(tokio::spawn(player(opts, seconds, i)));
        }
        // The window starts once everyone has had a moment to join.
        tokio::time::sleep(Duration::from_secs(2)).await;
        let t0 = Instant::now();
        let c0 = cpu_seconds(pid);
        tokio::time::sleep(Duration::from_secs_f64((seconds - 2.0).max(0.5))).await;
        let c1 = cpu_seconds(pid);
        let dt = t0.elapsed().as_secs_f64();
        cpu = c0.zip(c1).map(|(a, b)| (b - a) / dt);
        let mut out = Vec::new();
        for t in tasks {
            out.push(t.await.map_err(|e| crate::error::Error::Invalid(format!("client task: {e}"))).and_then(|r| r));
        }
        out
    });
    let peak = status_kb(pid, "VmHWM").map(|kb| kb as f64 / 1024.0);
    let up = server.running();
    let log = server.stop()?;
    std::fs::remove_dir_all(&dir).ok();
    let mut rates = Vec::new();
    for r in &results {
        match r {
            Ok((bytes, secs)) => rates.push(*bytes as f64 / secs.max(1e-9)),
            Err(e) => eprintln!("a client failed: {e:#}"),
        }
    }
    let with_frames = rates.iter().filter(|&&r| r > 0.0).count();
    let mean = if rates.is_empty() { 0.0 } else { rates.iter().sum::<f64>() / rates.len() as f64 };
    let summary = log.lines().rev().find(|l| l.starts_with("served ")).unwrap_or("").to_string();
    Ok(Report {
        sessions: n,
        sessions_with_frames: with_frames,
        fps: args.fps,
        seconds,
        server_cpu_cores: cpu,
        server_peak_rss_mib: peak,
        bytes_per_session_per_sec: mean,
        min_bytes_per_session_per_sec: rates.iter().copied().fold(f64::INFINITY, f64::min).min(mean),
        max_bytes_per_session_per_sec: rates.iter().copied().fold(0.0, f64::max),
        server_stayed_up: up,
        server_summary: summary,
    })
}

/// `sds serve bench`: runs the load test on this very binary and prints the figures.
pub fn main(args: &Args) -> Result<()> {
    let exe = std::env::current_exe().context("finding the sds binary")?;
    let r = run(&exe, args)?;
    println!("sessions                {} ({} received frames)", r.sessions, r.sessions_with_frames);
    println!("frames per second       {}", r.fps);
    println!("measured                {:.0} s", r.seconds);
    match r.server_cpu_cores {
        Some(c) => println!("server CPU              {:.0}% of one core", c * 100.0),
        None => println!("server CPU              n/a (no /proc)"),
    }
    match r.server_peak_rss_mib {
        Some(m) => println!("server peak RSS         {m:.0} MiB"),
        None => println!("server peak RSS         n/a (no /proc)"),
    }
    println!(
        "bytes/session/s         {:.0} (min {:.0}, max {:.0})",
        r.bytes_per_session_per_sec, r.min_bytes_per_session_per_sec, r.max_bytes_per_session_per_sec
    );
    println!("server stayed up        {}", r.server_stayed_up);
    println!("server                  {}", r.server_summary);
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&r)? + "\n";
        sds_run::store::write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    }
    if r.sessions_with_frames < r.sessions || !r.server_stayed_up {
        sds_run::bail!("the load test failed: {} of {} sessions received frames", r.sessions_with_frames, r.sessions);
    }
    Ok(())
}
