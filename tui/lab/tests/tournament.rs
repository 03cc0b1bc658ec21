//! Tournaments end to end with native controllers: the same results on any number of threads, in
//! shards, after an interruption; a faulting entrant changes nothing but its own rows.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

use std::fs;
use std::path::{Path, PathBuf};

use sds_core::agent::{Controller, FaultKind, Outcome};
use sds_core::episode::Setup;
use sds_core::testing::{Faulty, Seek, Wander};
use sds_lab::tournament::results::{self, EpisodeLine};
use sds_lab::tournament::{RunOptions, Shard, SyncFactory, config, merge, report, run, stats};
use sds_run::agents::Agents;
use sds_run::store::{Store, read_recording};
use sds_run::{Error, Result};

const SCENARIOS: &[(&str, &str)] = &[
    (
        "duel.toml",
        r#"
name = "duel"
map = "three_rooms"
time_limit = 6.0
[[agents]]
name = "runner"
kind = "keyboard"
human = true
goal = "point"
target = [150, 200]
spawn = { room = "west" }
[[agents]]
name = "walker"
kind = "social"
goal = "random"
count = 2
spawn = { room = "west" }
"#,
    ),
    (
        "crowd.toml",
        r#"
name = "crowd"
map = "three_rooms"
time_limit = 5.0
[[agents]]
name = "a"
kind = "social"
goal = "isolate"
count = 3
spawn = { room = "north" }
"#,
    ),
];

/// Native stand-ins for agent kinds, so these tests need no WASM.
fn native(setup: &Setup) -> Result<Box<dyn Controller>> {
    Ok(match setup.kind.as_str() {
        "seek" | "greedy" | "keyboard" => Box::new(Seek),
        "wander" | "social" => Box::new(Wander::default()),
        "faulty" => Box::new(Faulty { at: 20, nan: false }),
        other => sds_run::bail!("unknown agent kind `{other}`"),
    })
}

struct Fixture {
    dir: tempfile::TempDir,
    file: PathBuf,
}

fn fixture(entrants: &[&str], shared: bool) -> Fixture {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in SCENARIOS {
        fs::write(dir.path().join(name), text).unwrap();
    }
    let mut t = String::from("name = \"test\"\nseed = 42\nepisodes = 6\nbootstrap = 200\nplot_episodes = [1]\n");
    for e in entrants {
        // A bare kind, or the body of an `[[entrants]]` table.
        let body = if e.contains('=') { e.to_string() } else { format!("kind = \"{e}\"") };
        t.push_str(&format!("[[entrants]]\n{body}\n"));
    }
    t.push_str("[[scenarios]]\nscenario = \"duel.toml\"\n");
    if shared {
        t.push_str("[[scenarios]]\nscenario = \"crowd.toml\"\nmode = \"shared\"\nepisodes = 4\n");
    }
    let file = dir.path().join("t.toml");
    fs::write(&file, t).unwrap();
    Fixture { dir, file }
}

fn opts(out: &Path, jobs: usize) -> RunOptions {
    RunOptions { out: out.to_path_buf(), jobs, shard: Shard::ALL, resume: false, limit: None, progress: false }
}

/// Runs into `out` and returns `summary.json` as text.
fn check_run(f: &Fixture, o: RunOptions) -> String {
    check_run_with(f, o, &native)
}

fn check_run_with(f: &Fixture, o: RunOptions, factory: &SyncFactory<'_>) -> String {
    let prep = config::load(&f.file).unwrap();
    let store = Store::new(f.dir.path().join("data"));
    run(&prep, &store, factory, &o).unwrap();
    fs::read_to_string(o.out.join("summary.json")).unwrap()
}

/// The results lines of a directory, sorted by id.
fn lines(dir: &Path) -> Vec<EpisodeLine> {
    let mut v = results::read(&dir.join("results.jsonl")).unwrap().lines;
    v.sort_by(|a, b| a.id.cmp(&b.id));
    v
}

#[test]
fn jobs_and_shards_give_identical_summaries() {
    let f = fixture(&["seek", "wander"], true);
    let out = |n: &str| f.dir.path().join(n);
    let one = check_run(&f, opts(&out("one"), 1));
    let two = check_run(&f, opts(&out("two"), 2));
    assert_eq!(one, two);
    for i in 0..2 {
        let shard = Shard { index: i, count: 2 };
        check_run(&f, RunOptions { shard, ..opts(&out(&format!("shard{i}")), 2) });
    }
    let m = merge::merge(&[out("shard0"), out("shard1")], &out("merged")).unwrap();
    assert_eq!(m.episodes, 6 * 2 + 4);
    assert_eq!(fs::read_to_string(out("merged").join("summary.json")).unwrap(), one);
    assert_eq!(
        fs::read_to_string(out("merged").join("summary.csv")).unwrap(),
        fs::read_to_string(out("one").join("summary.csv")).unwrap()
    );
    assert_eq!(lines(&out("one")), lines(&out("two")));
    let summary: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert_eq!(summary["complete"], true);
    // The two entrants really differ, or the equalities above would be trivially true.
    let lb = summary["leaderboard"].as_array().unwrap();
    let path = |e: &str| {
        lb.iter().find(|r| r["scenario"] == "duel" && r["entrant"] == e).unwrap()["path_length"]["mean"]
            .as_f64()
            .unwrap()
    };
    assert_ne!(path("seek"), path("wander"));
    // Merging a shard with itself twice over counts its episodes once.
    let again = merge::merge(&[out("shard0"), out("shard1"), out("shard0")], &out("merged2")).unwrap();
    assert_eq!((again.episodes, again.duplicates), (16, m.episodes - 16 + 8));
}

#[test]
fn an_interrupted_run_resumes_to_the_same_results() {
    let f = fixture(&["seek", "wander"], true);
    let full = f.dir.path().join("full");
    let want = check_run(&f, opts(&full, 2));
    let cut = f.dir.path().join("cut");
    check_run(&f, RunOptions { limit: Some(7), ..opts(&cut, 2) });
    assert_eq!(lines(&cut).len(), 7);
    // A kill in the middle of a write leaves a partial last line.
    let path = cut.join("results.jsonl");
    let text = fs::read_to_string(&path).unwrap();
    fs::write(&path, &text[..text.len() - 40]).unwrap();
    let prep = config::load(&f.file).unwrap();
    let store = Store::new(f.dir.path().join("data"));
    let refused = run(&prep, &store, &native, &opts(&cut, 2)).unwrap_err().to_string();
    assert!(refused.contains("--resume"), "{refused}");
    let r = run(&prep, &store, &native, &RunOptions { resume: true, ..opts(&cut, 2) }).unwrap();
    assert_eq!((r.skipped, r.ran, r.missing), (6, 10, 0));
    assert_eq!(fs::read_to_string(cut.join("summary.json")).unwrap(), want);
    assert_eq!(lines(&cut), lines(&full));
    // Resuming a finished run runs nothing.
    let r = run(&prep, &store, &native, &RunOptions { resume: true, ..opts(&cut, 1) }).unwrap();
    assert_eq!((r.ran, r.skipped), (0, 16));
    // A line the plan never schedules (a results file edited or concatenated by hand) is refused
    // by line and id, not summed into the summary.
    let text = fs::read_to_string(&path).unwrap();
    let first = text.lines().next().unwrap();
    let id = serde_json::from_str::<serde_json::Value>(first).unwrap()["id"].as_str().unwrap().to_owned();
    let foreign = first.replacen(&format!("\"id\":\"{id}\""), "\"id\":\"elsewhere/seek/99\"", 1);
    assert_ne!(foreign, first, "the id was replaced");
    fs::write(&path, format!("{text}{foreign}\n")).unwrap();
    let refused = run(&prep, &store, &native, &RunOptions { resume: true, ..opts(&cut, 1) }).unwrap_err().to_string();
    assert!(refused.contains("line 17") && refused.contains("elsewhere/seek/99"), "{refused}");
    assert_eq!(fs::read_to_string(cut.join("summary.json")).unwrap(), want, "the summary is untouched");
}

#[test]
fn a_faulting_entrant_loses_its_episodes_and_nothing_else_changes() {
    let clean = fixture(&["seek", "wander"], false);
    let with_faulty = fixture(&["seek", "faulty", "wander"], false);
    let a = clean.dir.path().join("out");
    let b = with_faulty.dir.path().join("out");
    check_run(&clean, opts(&a, 2));
    check_run(&with_faulty, opts(&b, 2));
    let (la, lb) = (lines(&a), lines(&b));
    let (faulty, others): (Vec<&EpisodeLine>, Vec<&EpisodeLine>) = lb.iter().partition(|l| l.id.contains("/faulty/"));
    assert_eq!(faulty.len(), 6);
    for l in &faulty {
        let r = &l.entrants[0];
        assert_eq!(r.outcome, Outcome::Fault);
        assert_eq!(r.fault.as_ref().map(|f| (f.kind, f.tick)), Some((FaultKind::Trap, 20)));
    }
    assert_eq!(others.into_iter().cloned().collect::<Vec<_>>(), la);
    let sa: report::Summary = report::summarize(&config::load(&clean.file).unwrap().plan, &la).unwrap();
    let sb = report::summarize(&config::load(&with_faulty.file).unwrap().plan, &lb).unwrap();
    let row = |s: &report::Summary, e: &str| s.leaderboard.iter().find(|r| r.entrant == e).unwrap().clone();
    for e in ["seek", "wander"] {
        let (ra, rb) = (row(&sa, e), row(&sb, e));
        // Compared as JSON: empty estimates hold NaN, which is never equal to itself.
        let json = |r: report::Row| serde_json::to_string(&report::Row { rank: 0, ..r }).unwrap();
        assert_eq!(json(ra), json(rb));
    }
    let f = row(&sb, "faulty");
    assert_eq!((f.fault_rate.mean, f.success_rate.mean, f.episodes), (1.0, 0.0, 6));
}

#[test]
fn a_hostile_wasm_agent_loses_its_episodes_and_nothing_else_changes() {
    // The real host and bundled components: greedy and social as WASM, and a guest that loops
    // forever from its third tick.
    let agents = Agents::new(None, Default::default()).unwrap();
    let wasm = |s: &Setup| agents.controller(s);
    let hostile = "kind = \"hostile.wasm\"\nparams = { mode = \"loop\" }\nact_fuel = 2000000";
    let clean = fixture(&["greedy"], false);
    let field = fixture(&["greedy", hostile], false);
    fs::write(field.dir.path().join("hostile.wasm"), sds_bundled::hostile("hostile").unwrap()).unwrap();
    let (a, b) = (clean.dir.path().join("out"), field.dir.path().join("out"));
    check_run_with(&clean, opts(&a, 2), &wasm);
    check_run_with(&field, opts(&b, 2), &wasm);
    let (la, lb) = (lines(&a), lines(&b));
    let (looped, others): (Vec<&EpisodeLine>, Vec<&EpisodeLine>) = lb.iter().partition(|l| l.id.contains("/hostile/"));
    assert_eq!(looped.len(), 6);
    for l in &looped {
        let r = &l.entrants[0];
        assert_eq!(
            (r.outcome, r.fault.as_ref().map(|f| f.kind)),
            (Outcome::Fault, Some(FaultKind::OutOfFuel)),
            "{l:?}"
        );
    }
    assert_eq!(others.into_iter().cloned().collect::<Vec<_>>(), la);
    assert!(la.iter().all(|l| l.entrants[0].fuel.is_some_and(|f| f > 0)), "wasm runs are metered");
}

/// An agent refusing its configuration (a misspelt parameter, here) is a mistake in the
/// tournament file: found before anything runs, naming the entrant, the scenario and the
/// parameter, with `--out` untouched. An agent that panics in `init` is the agent's fault: the
/// tournament runs and records it in that entrant's rows.
#[test]
fn a_refused_configuration_stops_the_tournament_before_it_starts() {
    let agents = Agents::new(None, Default::default()).unwrap();
    let wasm = |s: &Setup| agents.controller(s);
    let store = |f: &Fixture| Store::new(f.dir.path().join("data"));
    let typo = fixture(&["greedy", "kind = \"orca\"\nparams = { give_wya = true }"], false);
    let out = typo.dir.path().join("out");
    let prep = config::load(&typo.file).unwrap();
    let err = run(&prep, &store(&typo), &wasm, &opts(&out, 2)).unwrap_err().to_string();
    assert!(
        err.contains("t.toml:")
            && err.contains(
                "entrants[1]: in scenario `duel`: agent orca refused to play: params.give_wya: unknown parameter"
            ),
        "{err}"
    );
    assert!(!out.exists(), "nothing was written");
    for mode in ["init-refuse", "init-panic"] {
        let hostile = format!("kind = \"hostile.wasm\"\nparams = {{ mode = \"{mode}\" }}");
        let field = fixture(&["greedy", &hostile], false);
        fs::write(field.dir.path().join("hostile.wasm"), sds_bundled::hostile("hostile").unwrap()).unwrap();
        let out = field.dir.path().join("out");
        let prep = config::load(&field.file).unwrap();
        let got = run(&prep, &store(&field), &wasm, &opts(&out, 2));
        if mode == "init-refuse" {
            let err = got.unwrap_err().to_string();
            assert!(err.contains("entrants[1]: in scenario `duel`: agent hostile refused to play"), "{err}");
        } else {
            got.unwrap();
            let faults: Vec<_> = lines(&out)
                .into_iter()
                .filter(|l| l.id.contains("/hostile/"))
                .map(|l| l.entrants[0].fault.as_ref().map(|f| f.kind))
                .collect();
            assert_eq!(faults, vec![Some(FaultKind::Init); 6]);
        }
    }
}

#[test]
fn entrants_probing_the_host_cost_the_others_nothing() {
    // Guests that sleep, leak host resources, or log lines too large for a host call: each is
    // neutralised or faults in its own rows, and every other row is the one of a run without it.
    let agents = Agents::new(None, Default::default()).unwrap();
    let wasm = |s: &Setup| agents.controller(s);
    let clean = fixture(&["greedy"], false);
    let a = clean.dir.path().join("out");
    check_run_with(&clean, opts(&a, 2), &wasm);
    let la = lines(&a);
    for (mode, fault) in
        [("sleep", None), ("resource-leak", Some(FaultKind::Memory)), ("log-flood", Some(FaultKind::Memory))]
    {
        let hostile = format!("kind = \"hostile.wasm\"\nparams = {{ mode = \"{mode}\" }}");
        let field = fixture(&["greedy", &hostile], false);
        fs::write(field.dir.path().join("hostile.wasm"), sds_bundled::hostile("hostile").unwrap()).unwrap();
        let b = field.dir.path().join("out");
        check_run_with(&field, opts(&b, 2), &wasm);
        let lb = lines(&b);
        let (own, others): (Vec<&EpisodeLine>, Vec<&EpisodeLine>) = lb.iter().partition(|l| l.id.contains("/hostile/"));
        assert_eq!(own.len(), 6, "{mode}");
        for l in &own {
            assert_eq!(l.entrants[0].fault.as_ref().map(|f| f.kind), fault, "{mode}: {l:?}");
        }
        assert_eq!(others.into_iter().cloned().collect::<Vec<_>>(), la, "{mode}");
    }
}

#[test]
fn replays_and_plots_are_written() {
    let f = fixture(&["seek", "wander"], true);
    let out = f.dir.path().join("out");
    check_run(&f, opts(&out, 2));
    let prep = config::load(&f.file).unwrap();
    for l in lines(&out) {
        for e in &l.entrants {
            let rec = read_recording(&out.join(e.replay.as_ref().unwrap())).unwrap();
            assert_eq!(rec.seed, l.seed);
            assert_eq!(rec.outcome, e.outcome);
            rec.verify_replay(&prep.loaded[0].scenario.map).unwrap();
        }
    }
    let plot = fs::read_to_string(out.join("plots/trajectory-duel.seek.000001.svg")).unwrap();
    assert!(
        plot.starts_with("<svg") && plot.contains("stroke=\"#000000\" stroke-width=\"3\""),
        "the entrant is drawn in black"
    );
    assert!(out.join("plots/trajectory-crowd.shared.000001-wander.svg").exists());
    let bars = fs::read_to_string(out.join("plots/metrics.svg")).unwrap();
    assert!(bars.contains("success rate") && bars.matches("<rect").count() > 10);
}

#[test]
fn an_unknown_entrant_is_an_error_naming_the_line() {
    let f = fixture(&["seek", "rrt-mpc"], false);
    let prep = config::load(&f.file).unwrap();
    let store = Store::new(f.dir.path().join("data"));
    let e = run(&prep, &store, &native, &opts(&f.dir.path().join("out"), 1)).unwrap_err().to_string();
    assert_eq!(e, format!("{}:9:8: entrants[1].kind: unknown agent kind `rrt-mpc`", f.file.display()));
}

#[test]
fn the_shipped_paper_tournament_resolves_every_entrant() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/tournaments/paper.toml");
    let prep = config::load(&file).unwrap();
    let labels: Vec<&str> = prep.plan.entrants.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(labels, ["greedy", "social", "rrt-mpc (cv)"]);
    // With no episode to run, `run` still asks the host for every entrant's controller.
    let agents = Agents::new(None, Default::default()).unwrap();
    let wasm = |s: &Setup| agents.controller(s);
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path().join("data"));
    let r = run(&prep, &store, &wasm, &RunOptions { limit: Some(0), ..opts(&dir.path().join("out"), 1) }).unwrap();
    assert_eq!((r.ran, r.summary.episodes.expected), (0, 3 * 3 * 50 + 30));
}

#[test]
fn the_shipped_ethucy_tournament_resolves_every_entrant_and_room() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/tournaments/ethucy.toml");
    let prep = config::load(&file).unwrap();
    let labels: Vec<&str> = prep.plan.entrants.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(labels, ["cv", "rnn (ETH/UCY)", "cv, margin 6 growth 4"]);
    let rooms: Vec<&str> = prep.plan.scenarios.iter().filter_map(|s| s.room.as_deref()).collect();
    // The import script creates exactly the rooms the tournament replays.
    let script = std::fs::read_to_string(file.with_file_name("ethucy_rooms.sh")).unwrap();
    let imported: Vec<&str> =
        script.lines().filter(|l| l.starts_with("imp ")).filter_map(|l| l.split_whitespace().nth(2)).collect();
    assert_eq!(rooms, imported);
    let agents = Agents::new(None, Default::default()).unwrap();
    let wasm = |s: &Setup| agents.controller(s);
    let dir = tempfile::tempdir().unwrap();
    let store = Store::new(dir.path().join("data"));
    let r = run(&prep, &store, &wasm, &RunOptions { limit: Some(0), ..opts(&dir.path().join("out"), 1) }).unwrap();
    assert_eq!((r.ran, r.summary.episodes.expected), (0, 3 * 10 * 40));
}

#[test]
fn statistics_match_known_values() {
    // McNemar on 1 vs 9 discordant pairs: exact p = 22/1024, mid-p = 12/1024.
    let mut pairs = vec![(true, false)];
    pairs.extend(vec![(false, true); 9]);
    pairs.extend(vec![(true, true); 4]);
    let m = stats::mcnemar(&pairs);
    assert!((m.p_exact - 22.0 / 1024.0).abs() < 1e-15 && (m.p_mid - 12.0 / 1024.0).abs() < 1e-15);
    // R: binom.test(40, 100)$p.value = 0.05688793.
    let mut pairs = vec![(true, false); 40];
    pairs.extend(vec![(false, true); 60]);
    assert!((stats::mcnemar(&pairs).p_exact - 0.056_887_93).abs() < 1e-8);
    // Percentile bootstrap of 1..=100 against the normal-theory 50.5 ± 5.69.
    let xs: Vec<f64> = (1..=100).map(f64::from).collect();
    let e = stats::bootstrap_mean(&xs, 4000, 1);
    assert!((e.lo - 44.81).abs() < 0.4 && (e.hi - 56.19).abs() < 0.4, "{e:?}");
    assert!((stats::quantile(&[1.0, 2.0, 3.0, 4.0], 0.25) - 1.75).abs() < 1e-12);
    // Sign-flip test, exact: five positive differences reach |mean| only all-plus or all-minus.
    assert_eq!(stats::sign_flip_p(&[1.0, 2.0, 3.0, 4.0, 5.0], 1000, 1), 2.0 / 32.0);
    assert_eq!(stats::paired_bootstrap(&[-16.27, -0.27], 1000, 1).p, 0.5);
}

#[test]
fn a_second_run_into_the_same_out_while_one_is_writing_is_refused() {
    let f = fixture(&["seek", "wander"], true);
    let out = f.dir.path().join("busy");
    fs::create_dir_all(&out).unwrap();
    // Another `sds tournament` holding the directory, as the runner itself holds it.
    let held = fs::File::create(out.join(".lock")).unwrap();
    held.lock().unwrap();
    let prep = config::load(&f.file).unwrap();
    let store = Store::new(f.dir.path().join("data"));
    let refused = run(&prep, &store, &native, &RunOptions { resume: true, ..opts(&out, 1) }).unwrap_err().to_string();
    assert!(refused.contains("another `sds tournament`"), "{refused}");
    assert!(!out.join("results.jsonl").exists(), "wrote results while another run held the directory");
    held.unlock().unwrap();
    check_run(&f, opts(&out, 1));
}

/// Every tournament file the repository ships parses, with its scenarios and assets: a file
/// copied by hand (the fourteenth round's first `social_val_fourteenth.toml` lost its header
/// to a comment's `seed =`) is caught here, not by the researcher who runs it.
#[test]
fn every_shipped_tournament_file_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/tournaments");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() > 20, "{} tournament files in {}", files.len(), dir.display());
    for path in &files {
        let prepared = config::load(path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        assert!(!prepared.plan.entrants.is_empty() && !prepared.plan.scenarios.is_empty(), "{}", path.display());
    }
}
