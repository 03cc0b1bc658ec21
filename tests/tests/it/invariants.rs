//! Architecture invariants written as absences, checked by reading the sources.

use std::fs;
use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push((path.display().to_string(), fs::read_to_string(&path).unwrap()));
        }
    }
}

fn check_absent(dir: &str, forbidden: &[&str]) {
    let mut files = Vec::new();
    sources(&sds_tests::repo_root().join(dir), &mut files);
    assert!(!files.is_empty(), "no sources under {dir}");
    let hits: Vec<String> = files
        .iter()
        .flat_map(|(name, text)| forbidden.iter().filter(|f| text.contains(**f)).map(move |f| format!("{name}: {f}")))
        .collect();
    assert!(hits.is_empty(), "{dir} must not use these: {hits:#?}");
}

#[test]
fn core_does_no_io_reads_no_clock_and_spawns_no_threads() {
    check_absent(
        "core/src",
        &[
            "std::fs",
            "std::net",
            "std::process",
            "Instant::now",
            "SystemTime",
            "thread::spawn",
            "thread_rng",
            "HashMap",
            "HashSet",
            "println!",
            "eprintln!",
        ],
    );
}

#[test]
fn only_the_host_names_wasmtime_and_only_the_tui_names_the_terminal() {
    check_absent("core/src", &["wasmtime", "ratatui", "crossterm"]);
    for dir in ["tui/src", "tui/run/src", "tui/game/src", "tui/serve/src", "tui/lab/src"] {
        check_absent(dir, &["wasmtime"]);
    }
    check_absent("agents/host/src", &["ratatui", "crossterm"]);
}

/// The normal (not dev) dependencies of the package in `dir`, by package name.
fn dependencies(dir: &str) -> Vec<String> {
    let text = fs::read_to_string(sds_tests::repo_root().join(dir).join("Cargo.toml")).unwrap();
    let manifest: toml::Table = text.parse().unwrap();
    manifest.get("dependencies").and_then(|d| d.as_table()).map(|d| d.keys().cloned().collect()).unwrap_or_default()
}

/// Every workspace member's folder, from the root `Cargo.toml`.
fn members() -> Vec<String> {
    let text = fs::read_to_string(sds_tests::repo_root().join("Cargo.toml")).unwrap();
    let root: toml::Table = text.parse().unwrap();
    let members = root["workspace"]["members"].as_array().unwrap();
    members.iter().map(|m| m.as_str().unwrap().to_string()).collect()
}

#[test]
fn only_the_binary_parses_arguments_and_each_outside_library_has_one_crate() {
    let owners: [(&str, &[&str]); 6] = [
        ("clap", &["tui"]),
        ("anyhow", &["tui"]),
        ("russh", &["tui/serve"]),
        ("tokio", &["tui/serve"]),
        ("crossterm", &["tui/game", "tui/serve"]),
        ("ratatui", &["tui/game", "tui/serve", "tui/python"]),
    ];
    // The Python package lists tokio among the build-sharing dependencies that give maturin's
    // build of it the workspace's features (tui/python/Cargo.toml); its sources never name it.
    let build_sharing: [(&str, &str); 1] = [("tui/python", "tokio")];
    let members = members();
    assert!(members.len() > 20, "{members:?}");
    for member in &members {
        let deps: Vec<String> = dependencies(member)
            .into_iter()
            .filter(|d| !build_sharing.contains(&(member.as_str(), d.as_str())))
            .collect();
        for (dep, allowed) in owners {
            assert!(
                !deps.iter().any(|d| d == dep) || allowed.contains(&member.as_str()),
                "{member} must not depend on {dep}"
            );
        }
    }
    for dir in ["tui/run/src", "tui/game/src", "tui/serve/src", "tui/lab/src", "tui/python/src"] {
        check_absent(dir, &["clap::", "anyhow"]);
    }
    for (member, dep) in build_sharing {
        check_absent(&format!("{member}/src"), &[&format!("{dep}::")]);
    }
}

#[test]
fn the_tui_crates_depend_one_way() {
    // Each crate may use the ones listed before it, never one after it or beside it.
    let never: [(&str, &[&str]); 5] = [
        ("tui/run", &["sds-game", "sds-serve", "sds-lab", "sds"]),
        ("tui/game", &["sds-serve", "sds-lab", "sds"]),
        ("tui/serve", &["sds-lab", "sds"]),
        ("tui/lab", &["sds-game", "sds-serve", "sds"]),
        ("tui/python", &["sds-serve", "sds-lab", "sds"]),
    ];
    for (dir, forbidden) in never {
        let deps = dependencies(dir);
        for f in forbidden {
            assert!(!deps.iter().any(|d| d == f), "{dir} must not depend on {f}");
        }
    }
    for dep in ["sds-run", "sds-game", "sds-serve", "sds-lab"] {
        assert!(dependencies("tui").iter().any(|d| d == dep), "the binary wires {dep}");
    }
}

#[test]
fn the_binary_is_thin() {
    let dir = sds_tests::repo_root().join("tui/src");
    let mut names: Vec<String> =
        fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["cli.rs", "main.rs"], "tui/src holds only the argument structs and their dispatch");
    let lines: usize = names.iter().map(|n| fs::read_to_string(dir.join(n)).unwrap().lines().count()).sum();
    assert!(lines < 800, "tui/src has {lines} lines");
}

#[test]
fn agents_know_only_the_interface_and_their_own_algorithms() {
    for dir in [
        "sdk",
        "example",
        "greedy",
        "keyboard",
        "social",
        "planning",
        "rrt-mpc",
        "hostile",
        "nn",
        "walker",
        "orca",
        "social-force",
    ] {
        check_absent(
            &format!("agents/{dir}/src"),
            &["wasmtime", "sds_core", "sds_host", "ratatui", "std::fs", "std::net"],
        );
    }
}

#[test]
fn learning_agents_reach_the_simulator_only_behind_their_train_feature() {
    // sds-dqn and sds-predictor are linked into guests and into the native trainers; only their
    // `train` modules may name the simulator, and the guest build never enables that feature.
    for (krate, gated) in
        [("dqn", &["train.rs"][..]), ("predictor", &["dataset.rs", "ethucy.rs", "eval.rs", "train.rs"][..])]
    {
        let dir = sds_tests::repo_root().join("agents").join(krate).join("src");
        let mut files = Vec::new();
        sources(&dir, &mut files);
        let code =
            |text: &str| text.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
        for (name, text) in &files {
            let file = Path::new(name).file_name().and_then(|f| f.to_str()).unwrap_or_default();
            if !gated.contains(&file) {
                assert!(!code(text).contains("sds_core"), "{name} names sds_core outside the train feature");
            }
        }
        let lib = fs::read_to_string(dir.join("lib.rs")).unwrap();
        for module in gated {
            let decl = format!("#[cfg(feature = \"train\")]\npub mod {};", module.trim_end_matches(".rs"));
            assert!(lib.contains(&decl), "agents/{krate}/src/lib.rs must gate `{module}` behind `train`");
        }
    }
}

#[test]
fn the_kernel_is_small_pure_and_its_contents_exist_once() {
    let mut deps = dependencies("core/kernel");
    deps.sort();
    assert_eq!(deps, ["libm", "serde"], "sds-kernel is linked into every guest: libm and an optional serde only");
    check_absent(
        "core/kernel/src",
        &["std::fs", "std::net", "std::time", "std::thread", "std::env", "HashMap", "sds_core", "wit_bindgen"],
    );
    // What the kernel holds is defined nowhere else: the angle wrap, the seeded generators'
    // arithmetic, the goal and gem enums and their names, the goal rules' defaults, the
    // three-rooms walls. (The WIT's generated enums
    // live in `sds-sdk`'s bindings, which are not source files.)
    let defining = [
        "fn wrap_degrees",
        "fn wrap_deg(",
        "rem_euclid(360",
        "0xBF58_476D_1CE4_E5B9",
        "fn splitmix64",
        "enum GoalKind",
        "enum GemColor",
        "enum SocialGoal",
        "290.0, 240.0, 20.0",
        "reach_distance: 15.0",
        "\"blue-gem\" =>",
        "=> \"blue-gem\"",
        "struct P2 {",
        "fn clamp_length(",
    ];
    let root = sds_tests::repo_root();
    let mut files = Vec::new();
    for m in members() {
        if m == "core/kernel" || m == "tests" {
            continue;
        }
        for sub in ["src", "tests", "examples", "benches"] {
            let dir = root.join(&m).join(sub);
            if dir.is_dir() {
                sources(&dir, &mut files);
            }
        }
    }
    assert!(files.len() > 100, "read only {} files", files.len());
    let hits: Vec<String> = files
        .iter()
        .flat_map(|(name, text)| defining.iter().filter(|f| text.contains(**f)).map(move |f| format!("{name}: {f}")))
        .collect();
    assert!(hits.is_empty(), "defined again outside sds-kernel: {hits:#?}");
    // One plane vector for the guests; the simulator keeps its own, which measures with `hypot`
    // (the figures were measured with it; docs/DESIGN.md, "The shared kernel").
    let vectors: Vec<&String> = files
        .iter()
        .filter(|(name, text)| text.contains("struct Vec2 {") && !name.ends_with("core/src/dynamics.rs"))
        .map(|(name, _)| name)
        .collect();
    assert!(vectors.is_empty(), "a plane vector type outside sds-kernel and sds-core: {vectors:#?}");
}

#[test]
fn each_crates_integration_tests_link_once() {
    // Every file directly in a crate's tests/ is a test binary of its own, linked against all of
    // the crate's dependencies (wasmtime, russh, ...): on 2 cores that is minutes of CI. So a
    // crate's integration tests are one binary, `tests/it/main.rs` with a module per subject;
    // a second file needs a reason: a `[[test]]` entry with `required-features` in the manifest.
    let root = sds_tests::repo_root();
    let mut offenders = Vec::new();
    for m in members() {
        let dir = root.join(&m).join("tests");
        let Ok(entries) = fs::read_dir(&dir) else { continue };
        let files: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".rs"))
            .collect();
        let manifest = fs::read_to_string(root.join(&m).join("Cargo.toml")).unwrap();
        let gated =
            |f: &String| manifest.contains(&format!("name = \"{}\"\nrequired-features", f.trim_end_matches(".rs")));
        let plain = files.iter().filter(|f| !gated(f)).count();
        if plain > 1 {
            offenders.push(format!("{m}/tests: {files:?}"));
        }
    }
    assert!(offenders.is_empty(), "more than one test binary: {offenders:#?}");
}

#[test]
fn a_crate_that_skips_its_harness_has_no_test_it_would_skip() {
    // `test = false` and `doctest = false` save a compile and link per crate in CI, but cargo then
    // ignores a unit test or a doc example added later without a word. So they stand only where
    // there is nothing to skip.
    let root = sds_tests::repo_root();
    let mut offenders = Vec::new();
    for m in members() {
        let manifest: toml::Table = fs::read_to_string(root.join(&m).join("Cargo.toml")).unwrap().parse().unwrap();
        let mut targets: Vec<&toml::Table> = manifest.get("lib").and_then(|l| l.as_table()).into_iter().collect();
        targets
            .extend(manifest.get("bin").and_then(|b| b.as_array()).into_iter().flatten().filter_map(|b| b.as_table()));
        let off = |key: &str| targets.iter().any(|t| t.get(key).and_then(|v| v.as_bool()) == Some(false));
        let (no_tests, no_doctests) = (off("test"), off("doctest"));
        if !no_tests && !no_doctests {
            continue;
        }
        let mut files = Vec::new();
        sources(&root.join(&m).join("src"), &mut files);
        for (name, text) in &files {
            if no_tests && (text.contains("#[test]") || text.contains("#[cfg(test)]")) {
                offenders.push(format!("{name}: a unit test in a crate with `test = false`"));
            }
            let doctest = has_doc_example(text);
            if no_doctests && doctest {
                offenders.push(format!("{name}: a doc example in a crate with `doctest = false`"));
            }
        }
    }
    assert!(offenders.is_empty(), "tests cargo would skip: {offenders:#?}");
}

/// Whether a doc comment holds a code block rustdoc would compile and run: one whose fence names
/// no language, or Rust, or only rustdoc's attributes.
fn has_doc_example(text: &str) -> bool {
    const RUST: [&str; 9] = [
        "rust",
        "no_run",
        "should_panic",
        "compile_fail",
        "edition2018",
        "edition2021",
        "edition2024",
        "test_harness",
        "standalone_crate",
    ];
    let mut inside = false;
    for line in text.lines().map(str::trim_start) {
        let Some(doc) = line.strip_prefix("///").or_else(|| line.strip_prefix("//!")) else { continue };
        let Some(lang) = doc.trim_start().strip_prefix("```") else { continue };
        if inside {
            inside = false;
            continue;
        }
        inside = true;
        let lang = lang.trim();
        if lang.is_empty() || lang.split(',').any(|tag| RUST.contains(&tag.trim())) {
            return true;
        }
    }
    false
}

#[test]
fn every_library_a_guest_links_rebuilds_the_bundled_agents() {
    // `agents/bundled/build.rs` rebuilds the guests only when a watched folder changes: a library
    // they link but it does not watch leaves the game playing stale agents (the kernel's was).
    let root = sds_tests::repo_root();
    let build = fs::read_to_string(root.join("agents/bundled/build.rs")).unwrap();
    let line = build.lines().find(|l| l.starts_with("const GUEST_LIBRARIES")).expect("GUEST_LIBRARIES in build.rs");
    let watched: Vec<&str> = line.split('"').skip(1).step_by(2).collect();
    let guests: Vec<String> = ["AGENTS", "HOSTILE"]
        .iter()
        .flat_map(|list| {
            let line = build.lines().find(|l| l.starts_with(&format!("const {list}"))).unwrap();
            line.split('"').skip(1).step_by(2).map(|a| format!("agents/{a}")).collect::<Vec<_>>()
        })
        .collect();
    assert!(guests.len() >= 10, "{guests:?}");
    let folder_of: std::collections::BTreeMap<String, String> = members()
        .into_iter()
        .map(|m| {
            let manifest: toml::Table = fs::read_to_string(root.join(&m).join("Cargo.toml")).unwrap().parse().unwrap();
            (manifest["package"]["name"].as_str().unwrap().to_owned(), m)
        })
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    let mut todo = guests.clone();
    // Optional dependencies (the learners' `train` feature) never enter the guest build.
    let linked = |dir: &str| -> Vec<String> {
        let manifest: toml::Table = fs::read_to_string(root.join(dir).join("Cargo.toml")).unwrap().parse().unwrap();
        let deps = manifest.get("dependencies").and_then(|d| d.as_table()).cloned().unwrap_or_default();
        deps.into_iter()
            .filter(|(_, spec)| spec.get("optional").and_then(|o| o.as_bool()) != Some(true))
            .map(|(name, _)| name)
            .collect()
    };
    while let Some(dir) = todo.pop() {
        for dep in linked(&dir) {
            if let Some(folder) = folder_of.get(&dep)
                && seen.insert(folder.clone())
            {
                todo.push(folder.clone());
            }
        }
    }
    let missing: Vec<&String> =
        seen.iter().filter(|f| *f != "agents/sdk" && !guests.contains(f) && !watched.contains(&f.as_str())).collect();
    assert!(missing.is_empty(), "guests link these, build.rs does not watch them: {missing:?}");
    assert!(seen.contains("core/kernel"), "{seen:?}");
}
