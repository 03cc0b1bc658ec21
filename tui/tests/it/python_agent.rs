//! Python agents as a user builds them: the pinned componentize-py in a venv under the target
//! dir builds the example and `sds agent new` projects, which `sds agent check`, `sds run` and
//! tournaments load (compiled once, then served by the cache) and replay bit for bit.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Instant;

use serde_json::Value;

/// The cargo target dir this test was built into (`target/debug/sds` → `target`).
fn target_dir() -> PathBuf {
    let exe = Path::new(env!("CARGO_BIN_EXE_sds"));
    exe.parent().and_then(Path::parent).unwrap().to_owned()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Runs `cmd`, failing the test with its output unless it succeeds.
fn ok(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(o.status.success(), "{cmd:?} failed:\n{}", text(&o));
    o
}

/// `sds` with its own data dir and compile cache, so the test sees the cache start cold.
fn sds(home: &Path, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sds"));
    cmd.arg("--data-dir").arg(home.join("data")).args(args).env("XDG_CACHE_HOME", home.join("cache"));
    cmd
}

/// The example built by `agents/python/build.sh` (which sets up the venv first), once per run.
fn example() -> &'static Path {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT.get_or_init(|| {
        let start = Instant::now();
        let o = ok(Command::new(repo().join("agents/python/build.sh")).env("CARGO_TARGET_DIR", target_dir()));
        let wasm = PathBuf::from(String::from_utf8_lossy(&o.stdout).lines().last().unwrap().trim());
        let bytes = std::fs::metadata(&wasm).unwrap().len();
        eprintln!("venv and build of the python example: {:.1} s, {bytes} bytes", start.elapsed().as_secs_f64());
        wasm
    })
}

/// The venv `build.sh` made, with the pinned componentize-py.
fn venv() -> PathBuf {
    example();
    target_dir().join("python-venv")
}

#[test]
fn the_sdk_helpers_and_the_example_pass_their_python_tests_natively() {
    let scratch = tempfile::tempdir().unwrap();
    let bindings = scratch.path().join("bindings");
    let venv = venv();
    let wit = repo().join("agents/wit");
    ok(Command::new(venv.join("bin/componentize-py")).args([
        "-q",
        "-d",
        wit.to_str().unwrap(),
        "-w",
        "agent",
        "bindings",
        bindings.to_str().unwrap(),
    ]));
    let sdk = repo().join("agents/python");
    let path = format!("{}:{}", bindings.display(), sdk.join("example").display());
    let o = ok(Command::new(venv.join("bin/python"))
        .args(["-m", "unittest", "test_sds_sdk"])
        .current_dir(&sdk)
        .env("PYTHONPATH", path)
        .env("PYTHONDONTWRITEBYTECODE", "1"));
    let report = text(&o);
    assert!(report.trim_end().ends_with("OK") && !report.contains("Ran 0 tests"), "{report}");
}

#[test]
fn the_readme_shows_the_python_example() {
    let readme = std::fs::read_to_string(repo().join("agents/README.md")).unwrap();
    let example = std::fs::read_to_string(repo().join("agents/python/example/app.py")).unwrap();
    assert!(readme.contains(&example), "agents/README.md must show agents/python/example/app.py");
}

const SCENARIO: &str = r#"
name = "py_duel"
map = "three_rooms"
time_limit = 10.0
[[agents]]
name = "runner"
kind = "greedy"
goal = "blue-gem"
spawn = { room = "west" }
[[agents]]
name = "passer"
kind = "social"
goal = "random"
count = 2
spawn = { room = "west" }
"#;

/// The Python example and the Rust one (the same walker, both told `speed`) and greedy, solo in the
/// runner's place among two Rust `social` agents.
fn tournament(wasm: &Path) -> String {
    format!(
        r#"name = "py"
seed = 7
episodes = 3
bootstrap = 100
replays = "none"
[[entrants]]
kind = "{}"
label = "python"
params = {{ speed = "1.2" }}
[[entrants]]
kind = "example"
label = "rust"
params = {{ speed = "1.2" }}
[[entrants]]
kind = "greedy"
[[scenarios]]
scenario = "py_duel.toml"
slots = ["runner"]
"#,
        wasm.display()
    )
}

const NOTE: &str = "compiling py-walker (18 MB, first time only)";

/// The episodes of one entrant from `results.jsonl`, by index.
fn runs(results: &str, label: &str) -> Vec<Value> {
    let mut rows: Vec<Value> = results
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|l| l["entrants"][0]["entrant"] == label)
        .collect();
    rows.sort_by_key(|l| l["episode"].as_u64());
    rows.into_iter().map(|l| l["entrants"][0].clone()).collect()
}

#[test]
fn the_python_example_checks_and_plays_beside_rust_agents_compiled_once_and_deterministic() {
    let wasm = example();
    let home = tempfile::tempdir().unwrap();
    let h = home.path();
    std::fs::write(h.join("py_duel.toml"), SCENARIO).unwrap();
    std::fs::write(h.join("t.toml"), tournament(wasm)).unwrap();
    let t = h.join("t.toml");
    let tournament = |out: &str| {
        let start = Instant::now();
        let o = ok(&mut sds(
            h,
            &["tournament", t.to_str().unwrap(), "--out", h.join(out).to_str().unwrap(), "--jobs", "2"],
        ));
        eprintln!("tournament {out}: {:.1} s", start.elapsed().as_secs_f64());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };

    // Cold cache: the tournament compiles once (two threads, one line) and says so.
    let cold = tournament("a");
    assert_eq!(cold.matches(NOTE).count(), 1, "one compile note:\n{cold}");

    // Warm: every later load is served by the cache, the check included.
    let start = Instant::now();
    let check = ok(&mut sds(h, &["agent", "check", wasm.to_str().unwrap()]));
    eprintln!("agent check, cached: {:.2} s", start.elapsed().as_secs_f64());
    let report = text(&check);
    assert!(!report.contains("compiling"), "{report}");
    for want in ["interface  sds:agent@0.1.0", "info       py-walker 0.1.0", "result     ok", "walks at 1.5 px/tick"] {
        assert!(report.contains(want), "want {want:?} in:\n{report}");
    }
    eprintln!("{report}");
    let warm = tournament("b");
    assert!(!warm.contains("compiling"), "{warm}");
    let json = h.join("run.json");
    let spec = format!("runner={}", wasm.display());
    let run = ok(&mut sds(
        h,
        &["run", h.join("py_duel.toml").to_str().unwrap(), "--agent", &spec, "--json", json.to_str().unwrap()],
    ));
    assert!(!text(&run).contains("compiling"), "{}", text(&run));
    let run: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let runner = &run["runs"][0]["agents"][0];
    assert_eq!((&runner["agent"], &runner["faults"]), (&Value::from("runner"), &Value::from(0)), "{runner}");

    // The same file gives the same results, byte for byte (lines in finishing order, so sorted).
    let read = |out: &str, file: &str| std::fs::read_to_string(h.join(out).join(file)).unwrap();
    assert_eq!(read("a", "summary.json"), read("b", "summary.json"));
    let sorted = |s: String| {
        let mut lines: Vec<String> = s.lines().map(str::to_owned).collect();
        lines.sort();
        lines
    };
    assert_eq!(sorted(read("a", "results.jsonl")), sorted(read("b", "results.jsonl")));

    // The Python walker kept its speed across calls and walks as the Rust one does: the same
    // outcome, within a tick and a pixel (their maths libraries may differ in the last bit).
    let results = read("a", "results.jsonl");
    let (python, rust) = (runs(&results, "python"), runs(&results, "rust"));
    assert_eq!((python.len(), rust.len()), (3, 3), "{results}");
    for (p, r) in python.iter().zip(&rust) {
        assert_eq!(p["fault"], Value::Null, "{p}");
        assert_eq!(p["outcome"], "success", "{p}");
        assert_eq!(p["outcome"], r["outcome"], "python {p}\nrust {r}");
        let near = |key: &str, tol: f64| (p[key].as_f64().unwrap() - r[key].as_f64().unwrap()).abs() <= tol;
        assert!(near("time_to_goal", 1.5 / 60.0) && near("path_length", 1.0), "python {p}\nrust {r}");
        eprintln!("fuel per run: python {} rust {}", p["fuel"], r["fuel"]);
    }
}

#[test]
fn a_python_component_too_large_or_truncated_gets_one_line_naming_the_file() {
    let wasm = example();
    let home = tempfile::tempdir().unwrap();
    let h = home.path();
    let bytes = std::fs::read(wasm).unwrap();
    // The size is refused before anything is parsed, so what pads the component does not matter.
    let mut large = bytes.clone();
    large.resize(65 << 20, 0);
    let cases = [
        ("huge.wasm", large, "agent huge: the component is"),
        ("cut.wasm", bytes[..bytes.len() / 2].to_vec(), "agent cut: failed to parse WebAssembly module"),
    ];
    for (file, body, want) in cases {
        let path = h.join(file);
        std::fs::write(&path, body).unwrap();
        let spec = format!("seeker={}", path.display());
        for args in [vec!["agent", "check", path.to_str().unwrap()], vec!["run", "mixed_rooms", "--agent", &spec]] {
            let o = sds(h, &args).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr).into_owned();
            assert!(!o.status.success(), "{args:?} should fail");
            // Both are refused from the bytes alone, before any compile: no compile note either.
            let errors: Vec<&str> = err.lines().collect();
            assert_eq!(errors.len(), 1, "{args:?}: one line:\n{err}");
            assert!(
                errors[0].starts_with("error: ") && errors[0].contains(&format!("{}: {want}", path.display())),
                "{args:?}: {err}"
            );
        }
    }
}

/// `sds agent new` in a fresh folder, returning the folder and the printed build and check lines.
fn new_project(parent: &Path, name: &str, lang: &str) -> (PathBuf, String, String) {
    let dir = parent.join(name);
    let o = ok(&mut sds(parent, &["agent", "new", dir.to_str().unwrap(), "--lang", lang]));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = |key: &str| out.lines().find_map(|l| l.trim().strip_prefix(key)).unwrap().trim().to_owned();
    (dir, line("build:"), line("check:"))
}

#[test]
fn agent_new_python_writes_a_project_that_builds_with_its_one_command_and_checks() {
    let home = tempfile::tempdir().unwrap();
    let (dir, build, check) = new_project(home.path(), "py-new", "python");
    for f in ["pyproject.toml", "app.py", "sds_sdk.py", "wit/agent.wit", "README.md"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(readme.contains(&build), "the README documents the build command:\n{readme}");
    // The documented `.venv` is the one build.sh set up.
    std::os::unix::fs::symlink(venv(), dir.join(".venv")).unwrap();
    let start = Instant::now();
    ok(Command::new("bash").arg("-c").arg(&build).current_dir(&dir).env_remove("VIRTUAL_ENV"));
    eprintln!("build of the python template: {:.1} s", start.elapsed().as_secs_f64());
    let wasm = check.strip_prefix("sds agent check ").unwrap();
    let report = text(&ok(sds(home.path(), &["agent", "check", wasm]).current_dir(&dir)));
    assert!(report.contains("info       py-new 0.1.0") && report.contains("result     ok"), "{report}");
}

#[test]
fn agent_new_rust_writes_a_project_that_builds_outside_the_workspace_and_checks() {
    let home = tempfile::tempdir().unwrap();
    let (dir, build, check) = new_project(home.path(), "rust-new", "rust");
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let sdk = repo().join("agents/sdk").canonicalize().unwrap();
    assert!(manifest.contains(&format!("path = \"{}\"", sdk.display())), "{manifest}");
    assert_eq!(build, "cargo build --release --target wasm32-wasip2");
    // Its own target dir, kept between runs; nothing of the outer cargo's environment leaks in.
    let mut cargo = Command::new("cargo");
    cargo.args(build.split(' ').skip(1)).current_dir(&dir);
    for (key, _) in std::env::vars_os() {
        let key = key.to_string_lossy();
        if (key.starts_with("CARGO_") && key != "CARGO_HOME") || (key.starts_with("RUST") && key != "RUSTUP_HOME") {
            cargo.env_remove(&*key);
        }
    }
    let target = target_dir().join("agent-new-rust");
    let start = Instant::now();
    ok(cargo.env("CARGO_TARGET_DIR", &target));
    eprintln!("build of the rust template: {:.1} s", start.elapsed().as_secs_f64());
    let wasm = target.join(check.strip_prefix("sds agent check target/").unwrap());
    let report = text(&ok(&mut sds(home.path(), &["agent", "check", wasm.to_str().unwrap()])));
    assert!(report.contains("info       rust-new 0.1.0") && report.contains("result     ok"), "{report}");
}
