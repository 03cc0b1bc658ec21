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
    check_absent("tui/src", &["wasmtime"]);
    check_absent("agents/host/src", &["ratatui", "crossterm"]);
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
