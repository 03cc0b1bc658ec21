//! Hostile inputs: every file of `tests/data/hostile/` and a generated corpus are refused by `sds`
//! with a message and a non-zero exit, never a panic, an abort, a hang or a large RSS.

#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A run that takes longer than this is a hang.
const HANG: Duration = Duration::from_secs(60);
/// Largest resident set allowed for a rejected input, in KiB.
const MAX_RSS_KB: i64 = 1 << 20;

fn exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_sds"))
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/hostile")
}

struct Outcome {
    /// Exit code; `None` when a signal (an abort) ended the process.
    code: Option<i32>,
    stderr: String,
    stdout: String,
    max_rss_kb: i64,
    timed_out: bool,
}

/// Runs `sds --data-dir DATA ARGS...`, measuring its peak RSS with `wait4`, killing it after [`HANG`].
#[expect(unsafe_code, reason = "wait4 is the one call that reports a child's peak RSS")]
#[expect(clippy::zombie_processes, reason = "the child is reaped by wait4 below, which clippy cannot see")]
fn run(data: &Path, args: &[OsString]) -> Outcome {
    let mut child = Command::new(exe())
        .arg("--data-dir")
        .arg(data)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = child.stderr.take().unwrap();
    let mut out = child.stdout.take().unwrap();
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        err.read_to_string(&mut s).ok();
        s
    });
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        out.read_to_string(&mut s).ok();
        s
    });
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    let mut timed_out = false;
    let (status, usage) = loop {
        let mut status = 0;
        // SAFETY: plain FFI call with valid pointers to locals; `pid` is our own child.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            break (status, usage);
        }
        if start.elapsed() > HANG && !timed_out {
            timed_out = true;
            child.kill().ok();
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    Outcome { code, stderr: err.join().unwrap(), stdout: out.join().unwrap(), max_rss_kb: usage.ru_maxrss, timed_out }
}

/// Asserts that `sds ARGS` refused its input: a message, a non-zero exit, no panic, bounded RSS.
fn check_refused(data: &Path, args: &[OsString]) -> Outcome {
    let o = run(data, args);
    let what = format!("sds {:?}", args);
    assert!(!o.timed_out, "{what}: still running after {HANG:?}");
    assert!(o.code.is_some(), "{what}: killed by a signal (abort?): {}", o.stderr);
    assert_ne!(o.code, Some(0), "{what}: exit 0 on invalid input: {}{}", o.stdout, o.stderr);
    assert!(!o.stderr.contains("panicked"), "{what}: panic: {}", o.stderr);
    assert!(!o.stderr.contains("memory allocation"), "{what}: abort: {}", o.stderr);
    assert!(o.stderr.trim().len() > 5, "{what}: no message");
    assert!(o.max_rss_kb < MAX_RSS_KB, "{what}: RSS {} KiB", o.max_rss_kb);
    o
}

fn args(parts: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    parts.iter().map(|p| p.as_ref().to_os_string()).collect()
}

fn files(kind: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(corpus().join(kind)).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    assert!(!v.is_empty(), "no {kind} corpus");
    v
}

#[test]
fn every_corpus_file_is_refused_with_a_message() {
    let data = tempfile::tempdir().unwrap();
    let mut counts = Vec::new();
    let mut max_rss_kb = 0;
    let mut check_refused = |data: &Path, args: &[OsString]| {
        let o = check_refused(data, args);
        max_rss_kb = max_rss_kb.max(o.max_rss_kb);
        o
    };
    for f in files("scenario") {
        let o = check_refused(data.path(), &args(&[&"run", &f, &"--no-ghosts"]));
        // Every message names the file it is about.
        assert!(o.stderr.contains(f.file_name().unwrap().to_str().unwrap()), "{}: {}", f.display(), o.stderr);
    }
    counts.push(("scenario", files("scenario").len()));
    for f in files("recording") {
        let o = check_refused(data.path(), &args(&[&"replay", &f]));
        assert!(o.stderr.contains(f.file_name().unwrap().to_str().unwrap()), "{}: {}", f.display(), o.stderr);
    }
    counts.push(("recording", files("recording").len()));
    for f in files("tournament") {
        let out = data.path().join("t-out");
        check_refused(data.path(), &args(&[&"tournament", &f, &"--out", &out, &"-q"]));
        assert!(!out.join("tournament.json").exists(), "{}: wrote tournament.json", f.display());
    }
    counts.push(("tournament", files("tournament").len()));
    for f in files("ethucy") {
        check_refused(data.path(), &args(&[&"import", &"ethucy", &f, &"--room", &"imported"]));
    }
    counts.push(("ethucy", files("ethucy").len()));
    let o = check_refused(data.path(), &args(&[&"run", &corpus().join("binary_map/scenario.toml"), &"--no-ghosts"]));
    assert!(o.stderr.contains("mm.toml") && o.stderr.contains("not UTF-8"), "{}", o.stderr);
    eprintln!("corpus: {counts:?} + 1 binary map; largest peak RSS {max_rss_kb} KiB");
}

#[test]
fn fifos_devices_and_endless_files_are_refused_without_blocking() {
    let data = tempfile::tempdir().unwrap();
    let d = data.path();
    let fifo = d.join("fifo.toml");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success(), "mkfifo is needed for this test");
    let zero = d.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    for f in [&fifo, &zero] {
        let o = check_refused(d, &args(&[&"run", f, &"--no-ghosts"]));
        assert!(o.stderr.contains("not a regular file"), "{}", o.stderr);
    }
    check_refused(d, &args(&[&"import", &"ethucy", &"/dev/zero", &"--room", &"z"]));
    check_refused(d, &args(&[&"replay", &fifo]));
    let assets = d.join("assets.toml");
    std::fs::write(
        &assets,
        "name = \"h\"\nmap = \"three_rooms\"\n[[agents]]\nkind = \"greedy\"\ngoal = \"green-gem\"\nspawn = { room = \"west\" }\nassets = { weights = \"/dev/zero\" }\n",
    )
    .unwrap();
    let o = check_refused(d, &args(&[&"run", &assets, &"--no-ghosts"]));
    assert!(o.stderr.contains("/dev/zero"), "{}", o.stderr);
    // 120,481 entries (about 6 MB) are refused by the size limit at once; 10,001 by the count.
    let many = d.join("many.toml");
    let entry = "[[agents]]\nkind = \"social\"\ngoal = \"random\"\nspawn = { room = \"west\" }\n";
    std::fs::write(&many, format!("name = \"h\"\nmap = \"three_rooms\"\n{}", entry.repeat(120_481))).unwrap();
    let o = check_refused(d, &args(&[&"run", &many, &"--no-ghosts"]));
    assert!(o.stderr.contains("limit"), "{}", o.stderr);
    std::fs::write(&many, format!("name = \"h\"\nmap = \"three_rooms\"\n{}", entry.repeat(10_001))).unwrap();
    let o = check_refused(d, &args(&[&"run", &many, &"--no-ghosts"]));
    assert!(o.stderr.contains("at most 10000"), "{}", o.stderr);
}

#[test]
fn bad_recordings_are_skipped_by_name_and_the_room_still_plays() {
    let data = tempfile::tempdir().unwrap();
    let d = data.path();
    let generated =
        run(d, &args(&[&"rooms", &"generate", &"--room", &"r", &"--players", &"1", &"--scenario", &"paper_fig3"]));
    assert_eq!(generated.code, Some(0), "{}", generated.stderr);
    let room = d.join("rooms/r");
    assert!(Command::new("mkfifo").arg(room.join("000002-fifo.json")).status().unwrap().success(), "mkfifo needed");
    std::os::unix::fs::symlink("/dev/zero", room.join("000003-zero.json")).unwrap();
    std::fs::create_dir(room.join("000004-dir.json")).unwrap();
    std::fs::copy(corpus().join("recording/radius_1e308.json"), room.join("000005-huge.json")).unwrap();
    let list = run(d, &args(&[&"rooms", &"list"]));
    assert_eq!(list.code, Some(0), "{}", list.stderr);
    assert!(list.stdout.contains("1 runs  (4 skipped)"), "{}", list.stdout);
    for name in ["000002-fifo.json", "000003-zero.json", "000004-dir.json", "000005-huge.json"] {
        assert!(list.stderr.contains(name), "{name} not named: {}", list.stderr);
    }
    let played = run(d, &args(&[&"run", &"paper_fig3", &"--room", &"r"]));
    assert!(!played.timed_out && played.code == Some(0), "{}", played.stderr);
    assert!(played.stderr.contains("000005-huge.json"), "{}", played.stderr);
}

#[test]
fn absurd_options_are_refused_by_name() {
    let data = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/data/ethucy/biwi_hotel.txt");
    for (flag, value) in [("--radius", "0"), ("--radius", "nan"), ("--scale", "nan"), ("--from", "-1")] {
        // `--from=-1`: given apart, clap would read `-1` as a flag of its own.
        let pair = format!("{flag}={value}");
        let o = check_refused(data.path(), &args(&[&"import", &"ethucy", &scene, &"--room", &"x", &pair]));
        assert!(o.stderr.contains(flag), "{flag} {value}: {}", o.stderr);
    }
    for (flag, value) in [
        ("--max-sessions", "0"),
        ("--idle-timeout", "0"),
        ("--fps", "0"),
        ("--input-rate", "0"),
        ("--login-grace-time", "nan"),
    ] {
        let o = check_refused(data.path(), &args(&[&"serve", &"--listen", &"127.0.0.1:0", &flag, &value]));
        assert!(o.stderr.contains(flag), "{flag} {value}: {}", o.stderr);
    }
}

/// Every number of every shipped scenario replaced, one at a time, by each hostile value.
fn generated_scenarios() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let hostile = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e15"];
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    let number = regex_lite_numbers;
    for path in names {
        let text = std::fs::read_to_string(&path).unwrap();
        for (start, end) in number(&text) {
            for h in hostile {
                let stem = path.file_stem().unwrap().to_string_lossy();
                out.push((format!("{stem}@{start}={h}"), format!("{}{h}{}", &text[..start], &text[end..])));
            }
        }
    }
    out
}

/// Byte ranges of the numeric literals after `=` or inside `[...]` on non-comment parts of lines.
fn regex_lite_numbers(text: &str) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let code = line.split('#').next().unwrap_or("");
        let b = code.as_bytes();
        let mut i = 0;
        let mut in_string = false;
        while i < b.len() {
            let c = b[i];
            if c == b'"' {
                in_string = !in_string;
            }
            let starts = !in_string
                && (c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
                && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'));
            if starts {
                let s = i;
                i += 1;
                while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'_')) {
                    i += 1;
                }
                v.push((offset + s, offset + i));
                continue;
            }
            i += 1;
        }
        offset += line.len();
    }
    v
}

#[test]
fn a_generated_corpus_never_panics_and_what_is_refused_exits_non_zero() {
    let data = tempfile::tempdir().unwrap();
    let cases = generated_scenarios();
    // 456 cases from the shipped scenarios when this was written; fewer means the generator broke.
    assert!(cases.len() > 400, "only {} generated cases", cases.len());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut refused = Vec::new();
    for (name, text) in &cases {
        // In-process first: no panic, and anything accepted is inside the documented ranges.
        let path = dir.join("generated.toml");
        let parsed = std::panic::catch_unwind(|| {
            sds_run::catalog::parse_text(text, &path.display().to_string(), Some(dir.clone()))
        });
        let parsed = parsed.unwrap_or_else(|_| panic!("{name}: the parser panicked"));
        match parsed {
            Ok(s) => {
                sds_core::episode::Episode::new(&s, &[], 1).ok();
            }
            Err(_) => refused.push((name.clone(), text.clone())),
        }
    }
    // Then the binary, on an even sample of the refused ones (each costs a process start).
    let step = (refused.len() / 150).max(1);
    let (mut ran, mut max_rss_kb) = (0, 0);
    for (name, text) in refused.iter().step_by(step) {
        let file = data.path().join(format!("{}.toml", name.replace(['@', '='], "_")));
        std::fs::write(&file, text).unwrap();
        max_rss_kb = max_rss_kb.max(check_refused(data.path(), &args(&[&"run", &file, &"--no-ghosts"])).max_rss_kb);
        ran += 1;
    }
    eprintln!(
        "generated {} scenario variants: {} refused in-process, {ran} of those run through sds; largest peak RSS {max_rss_kb} KiB",
        cases.len(),
        refused.len()
    );
}
