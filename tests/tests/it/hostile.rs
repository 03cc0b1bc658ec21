//! Hostile text through the parsers: scenario, map, recording and ETH/UCY parsing never panic, and
//! whatever they accept lies inside the documented ranges (`sds_core::limits`).
//!
//! Each property runs 256 cases (about ten seconds in a debug build); CI runs them with the rest of
//! the `it` binary, so the time is bounded by the case count.

use proptest::prelude::*;
use sds_core::ethucy::{ImportConfig, import};
use sds_core::limits;
use sds_core::recording::Recording;
use sds_core::scenario::{Spawn, parse_map};

/// Values a hostile but fair user types.
const HOSTILE: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e15",
    "1e7",
    "18446744073709551615",
    "0.0000001",
    "\"x\"",
    "[]",
    "{}",
    "true",
];

/// Byte ranges of the numbers in `text` (digits, optional sign, dot and exponent).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut v = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || matches!(b[i - 1], b'_' | b'.' | b'-')));
        if starts {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E')) {
                i += 1;
            }
            v.push((s, i));
        } else {
            i += 1;
        }
    }
    v
}

/// `text` with up to three of its numbers replaced by hostile values or arbitrary floats.
fn mutated(text: &'static str) -> impl Strategy<Value = String> {
    let spans = numbers(text);
    let value = prop_oneof![
        prop::sample::select(HOSTILE).prop_map(str::to_string),
        any::<f64>().prop_map(|f| format!("{f:e}")),
    ];
    prop::collection::vec((prop::sample::select(spans), value), 1..4).prop_map(move |mut edits| {
        edits.sort_by_key(|((s, _), _)| std::cmp::Reverse(*s));
        edits.dedup_by_key(|((s, _), _)| *s);
        let mut t = text.to_string();
        for ((s, e), v) in edits {
            t.replace_range(s..e, &v);
        }
        t
    })
}

const SCENARIO: &str = r#"name = "h"
time_limit = 30
observe_limit = 8
[rules]
reach_distance = 15.0
isolate_distance = 150.0
isolate_hold = 3.0
socialize_distance = 50.0
socialize_hold = 3.0
personal_space = 40.0
[map]
width = 600
height = 600
walls = [{ x = 290, y = 0, w = 20, h = 250 }]
gems = [{ color = "green", at = [150, 500], radius = 8 }]
rooms = [{ name = "west", x = 0, y = 0, w = 290, h = 600 }]
[[agents]]
kind = "greedy"
goal = "point"
target = [450, 300]
spawn = { at = [100, 100], heading = 90 }
radius = 10
count = 2
[[agents]]
kind = "social"
goal = "green-gem"
spawn = { region = { x = 10, y = 10, w = 200, h = 200 }, heading = -45 }
kinematics = "grid"
grid_step = 1.5
memory_mib = 64
act_fuel = 1000
"#;

const RECORDING: &str = r#"{"format":"sds-recording","version":1,"scenario":"h","seed":7,"agent":{"name":"x","kind":"greedy","human":false,"goal":{"kind":"point","target":{"x":450.0,"y":300.0}},"radius":10.0,"kinematics":{"type":"unicycle"}},"start_tick":3,"outcome":"timeout","frames":[[100.0,150.0,90.0,1.5,-0.5],[100.0,151.5,89.5,2.0,0.0],[100.0,153.5,89.5]],"fuel":[12,13]}"#;

const GRID_RECORDING: &str = r#"{"format":"sds-recording","version":1,"scenario":"h","seed":7,"agent":{"name":"x","kind":"greedy","human":false,"goal":{"kind":"isolate","target":null},"radius":10.0,"kinematics":{"type":"grid","step":1.0}},"start_tick":0,"outcome":"success","frames":[[100.0,150.0,90.0,0],[100.0,151.0,90.0,3],[101.0,151.0,90.0]]}"#;

const SCENE: &str =
    "0 1 1.0 2.0\n10 1 1.5 2.0\n20 1 2.0 2.5\n0 2 -3.0 0.5\n10 2 -2.5 0.5\n20 2 -2.0 1.0\n30 2 -1.5 1.0\n";

fn check_scenario_in_range(s: &sds_core::scenario::Scenario) -> Result<(), TestCaseError> {
    prop_assert!(limits::WORLD_SIZE.contains(s.map.width) && limits::WORLD_SIZE.contains(s.map.height));
    prop_assert!(s.time_limit >= 1 && s.time_limit <= limits::MAX_TICKS);
    let r = &s.rules;
    for d in [r.reach_distance, r.isolate_distance, r.socialize_distance, r.personal_space] {
        prop_assert!(limits::DISTANCE.contains(d), "{d}");
    }
    prop_assert!(r.isolate_hold >= 1 && r.socialize_hold >= 1);
    for a in &s.agents {
        prop_assert!(limits::RADIUS.contains(a.radius));
        if let sds_core::dynamics::Kinematics::Grid { step } = a.kinematics {
            prop_assert!(limits::GRID_STEP.contains(step));
        }
        match &a.spawn {
            Spawn::At(p) => prop_assert!(s.map.disc_is_free(p.position(), a.radius), "{p:?}"),
            Spawn::Region { area, heading, .. } => {
                prop_assert!(s.map.bounds().contains(area.min) && s.map.bounds().contains(area.max));
                prop_assert!(area.width() > 0.0 && area.height() > 0.0);
                prop_assert!(heading.is_none_or(f64::is_finite));
            }
        }
        if let sds_core::scenario::GoalSpec::Fixed(_, Some(t)) = a.goal {
            prop_assert!(s.map.bounds().contains(t));
        }
    }
    Ok(())
}

fn check_recording(text: &str) -> Result<(), TestCaseError> {
    if let Ok(rec) = Recording::from_json(text, "r.json") {
        // Accepted means the writer's check passes and the bytes read back to the same value.
        prop_assert!(rec.check().is_ok());
        prop_assert!(rec.end_tick() <= limits::MAX_TICKS);
        let back = Recording::from_json(&rec.to_json(), "again.json");
        prop_assert_eq!(back.ok(), Some(rec));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn scenarios_with_hostile_numbers_are_refused_or_in_range(text in mutated(SCENARIO)) {
        if let Ok(s) = sds_tests::parse(&text, "h.toml") {
            check_scenario_in_range(&s)?;
            // Spawning may fail for a crowded map, but never panics.
            sds_core::episode::Episode::new(&s, &[], 1).ok();
        }
    }

    #[test]
    fn arbitrary_text_never_panics_the_scenario_or_map_parser(text in ".{0,400}") {
        sds_tests::parse(&text, "h.toml").ok();
        parse_map(&text, "m.toml").ok();
    }

    #[test]
    fn recordings_with_hostile_numbers_are_refused_or_read_back(
        text in prop_oneof![mutated(RECORDING), mutated(GRID_RECORDING)],
    ) {
        check_recording(&text)?;
    }

    #[test]
    fn arbitrary_json_never_panics_the_recording_reader(text in "[\\[\\]{}\",:0-9a-z.e-]{0,300}") {
        check_recording(&text)?;
    }

    #[test]
    fn scenes_with_hostile_numbers_import_only_readable_recordings(text in mutated(SCENE), radius in prop_oneof![Just(10.0), any::<f64>()]) {
        let map = parse_map("width = 600\nheight = 600\n", "open.toml").unwrap_or_else(|e| panic!("{e}"));
        if let Ok(scene) = sds_core::ethucy::parse(&text, "s.txt") {
            let (scale, _) = ImportConfig::fit(&scene, &map, 40.0, 15.0);
            let cfg = ImportConfig {
                scale,
                offset: ImportConfig::centred(&scene, &map, scale),
                radius,
                scenario: "ethucy:s".into(),
                kind: "ethucy:s".into(),
                from_frame: None,
                to_frame: None,
            };
            if let Ok((recs, _)) = import(&scene, &map, &cfg, "s.txt") {
                for r in recs {
                    prop_assert!(r.check().is_ok(), "{:?}", r.check());
                }
            }
        }
    }
}

#[test]
fn the_mutation_strategy_finds_the_numbers() {
    // The fixture holds 36 numbers; the strategy must find every one of them.
    assert_eq!(numbers(SCENARIO).len(), 36);
    assert_eq!(numbers("a = [1.5, -2e3]"), vec![(5, 8), (10, 14)]);
}
