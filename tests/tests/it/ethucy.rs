//! The ETH/UCY importer on a hand-made fixture: bad rows, duplicates, gaps, resampling, headings, replay.

use sds_core::dynamics::{Action, Vec2};
use sds_core::ethucy::{ImportConfig, TICKS_PER_STEP, import, parse};
use sds_core::map::Map;

const FIXTURE: &str = include_str!("../../data/ethucy/fixture.txt");

fn open_map() -> Map {
    Map::new(600.0, 600.0, Vec::new(), Vec::new(), Vec::new())
}

fn config() -> ImportConfig {
    ImportConfig {
        scale: 40.0,
        offset: Vec2::new(100.0, 100.0),
        radius: 10.0,
        scenario: "fixture".into(),
        kind: "ethucy:fixture".into(),
        from_frame: None,
        to_frame: None,
    }
}

#[test]
fn parse_reports_bad_rows_duplicates_and_gaps_by_line() {
    let scene = parse(FIXTURE, "fixture.txt").unwrap();
    let r = &scene.report;
    let bad: Vec<usize> = r.bad_rows.iter().map(|b| b.line).collect();
    assert_eq!(bad, vec![17, 18, 20], "{:?}", r.bad_rows);
    assert!(r.bad_rows[0].reason.contains("`oops`"), "{}", r.bad_rows[0].reason);
    assert!(r.bad_rows[1].reason.contains("4 fields"), "{}", r.bad_rows[1].reason);
    assert_eq!(r.duplicates, 1);
    assert_eq!(r.conflicts, vec![(5, 16)], "the first row of a conflicting pair is kept");
    assert_eq!(r.bridged_gaps, 1);
    assert_eq!(r.splits, 1);
    assert_eq!(scene.frame_step, 10);
    let shape: Vec<(i64, u32, usize)> = scene.tracks.iter().map(|t| (t.ped, t.part, t.samples.len())).collect();
    assert_eq!(shape, vec![(1, 1, 5), (2, 1, 5), (2, 2, 2)]);
    assert_eq!(scene.tracks[0].samples[2].x, 1.8, "the conflicting row 16 (x = 1.9) was dropped");
}

#[test]
fn a_file_without_good_rows_is_an_error_naming_it() {
    let err = parse("x y\n1 2 3\n", "broken.txt").unwrap_err().to_string();
    assert!(err.contains("broken.txt") && err.contains("line 1"), "{err}");
}

#[test]
fn import_resamples_to_ticks_and_tracks_the_annotations() {
    let scene = parse(FIXTURE, "fixture.txt").unwrap();
    let map = open_map();
    let (recs, report) = import(&scene, &map, &config(), "fixture.txt").unwrap();
    assert_eq!(recs.len(), 3);
    assert_eq!(report.sources.len(), 3);
    // Ped 1: annotations at ticks 0, 24, 48, 72, 96.
    let walker = recs.iter().find(|r| r.agent.name == "ped 1").unwrap();
    assert_eq!(walker.start_tick, 0);
    assert_eq!(walker.frames.len(), 4 * TICKS_PER_STEP as usize + 1);
    assert!(walker.agent.human);
    assert_eq!(walker.frames[0].pose.theta, 0.0, "the first heading is the first step's direction (east)");
    // 0.4 m per 0.4 s at 40 px/m is 0.667 px per tick, straight east on the first leg.
    match walker.frames[1].action.unwrap() {
        Action::Unicycle { v_p, v_r } => {
            assert!((v_p - 16.0 / 24.0).abs() < 1e-9, "{v_p}");
            assert_eq!(v_r, 0.0);
        }
        a => panic!("{a:?}"),
    }
    let p24 = walker.frames[24].pose;
    assert!((p24.x - 156.0).abs() < 1e-6 && (p24.y - 140.0).abs() < 1e-6, "{p24:?}");
    // Two 45° and 31° corners within 0.8 s: at 2°/tick the tracker turns them late, so it ends
    // a few pixels off (the report says how many) and heading roughly along the last step (76°).
    let end = walker.frames.last().unwrap().pose;
    assert!(end.theta > 60.0 && end.theta < 100.0, "{end:?}");
    let err = end.position().distance(Vec2::new(100.0 + 40.0 * 2.2, 100.0 + 40.0 * 1.7));
    assert!(err < 10.0, "{end:?}");
    assert!(report.max_error_px >= err && report.max_error_px < 10.0, "{report:?}");
    assert!(report.mean_error_px > 0.0 && report.mean_error_px < report.max_error_px, "{report:?}");
    // Ped 2 stands, then crosses the bridged gap in one recording; its second part starts at frame 160.
    let stander = recs.iter().find(|r| r.agent.name == "ped 2").unwrap();
    assert_eq!(stander.frames.len(), 6 * TICKS_PER_STEP as usize + 1);
    assert!(stander.frames[..48].iter().all(|f| f.action == Some(Action::STOP)), "standing still is no motion");
    let back = recs.iter().find(|r| r.agent.name == "ped 2 (2)").unwrap();
    assert_eq!(back.start_tick, 16 * TICKS_PER_STEP);
    assert_eq!(back.frames.len(), TICKS_PER_STEP as usize + 1);
    // Every recording is valid and replays bit for bit.
    for r in &recs {
        let text = r.to_json();
        let again = sds_core::recording::Recording::from_json(&text, "x").unwrap();
        again.verify_replay(&map).unwrap();
    }
}

#[test]
fn import_refuses_a_scene_that_does_not_fit_the_world() {
    let scene = parse(FIXTURE, "fixture.txt").unwrap();
    let cfg = ImportConfig { scale: 200.0, ..config() };
    let err = import(&scene, &open_map(), &cfg, "fixture.txt").unwrap_err().to_string();
    assert!(err.contains("fixture.txt") && err.contains("line") && err.contains("--scale"), "{err}");
}

#[test]
fn fit_centres_the_scene_and_caps_the_scale() {
    let scene = parse(FIXTURE, "fixture.txt").unwrap();
    let map = open_map();
    let (scale, offset) = ImportConfig::fit(&scene, &map, 40.0, 10.0);
    assert_eq!(scale, 40.0, "a 4.4 m scene fits at the cap");
    let (lo, hi) = scene.bounds();
    let c = Vec2::new(offset.x + scale * (lo.x + hi.x) / 2.0, offset.y + scale * (lo.y + hi.y) / 2.0);
    assert!((c.x - 300.0).abs() < 1e-9 && (c.y - 300.0).abs() < 1e-9);
}

#[test]
fn a_segment_starts_the_clock_at_its_first_frame() {
    let scene = parse(FIXTURE, "fixture.txt").unwrap();
    let cfg = ImportConfig { from_frame: Some(20), to_frame: Some(60), ..config() };
    let (recs, report) = import(&scene, &open_map(), &cfg, "fixture.txt").unwrap();
    assert_eq!(recs.len(), 2, "ped 2's second part lies outside the segment");
    assert!(recs.iter().all(|r| r.start_tick == 0));
    assert_eq!(report.single_annotation, 0);
}
