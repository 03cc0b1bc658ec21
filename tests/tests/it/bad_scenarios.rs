//! Bad scenario files give errors that name the file, the line and the field.

use std::fs;

#[test]
fn every_bad_fixture_reports_file_line_and_field() {
    let dir = sds_tests::repo_root().join("tests/data/bad_scenarios");
    let mut names: Vec<_> =
        fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    let mut report = String::new();
    for name in names {
        let file = format!("tests/data/bad_scenarios/{name}");
        let text = fs::read_to_string(dir.join(&name)).unwrap();
        match sds_tests::parse(&text, &file) {
            Ok(_) => panic!("{file} parsed but should have failed"),
            Err(e) => {
                assert!(e.to_string().starts_with(&format!("{file}:")), "{e}");
                report.push_str(&format!("{e}\n"));
            }
        }
    }
    insta::assert_snapshot!(report);
}

#[test]
fn every_shipped_scenario_parses() {
    let dir = sds_tests::repo_root().join("scenarios");
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            let s = sds_tests::scenario(&stem);
            assert!(!s.agents.is_empty(), "{stem} has no agents");
        }
    }
}
