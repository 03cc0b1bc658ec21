//! A sample of docs/RESULTS.md's figures, rerun and compared byte for byte with the outputs the
//! build before the crate split wrote (`tests/data/figures/`, made by `docs/tools/figures.sh`).
//! Only the `bench` summary's fuel columns were rewritten since: when the bundled agents began
//! checking their parameters, and when the guests' plane vector moved into sds-kernel (the
//! social player's lengths now take wasm's `f64.sqrt` instead of a libm call; docs/RESULTS.md
//! and docs/DESIGN.md say how the rest was checked unchanged), when the guests began to be
//! built with fat LTO (agents/bundled/build.rs: other instructions, the same floating-point bits),
//! and when the social player's grid began to work out its cell costs and moves once and its
//! `isolate` choice to cut the field from itself where no spot can win (the same choices, less
//! fuel; only the `social` rows' fuel moved), and when contacts that began with one disc
//! appearing on the other got their own count (`contact_blame.at_spawn`, 0 in every row here),
//! and when the tables, summaries and CSVs gained the share of runs in which a contact began
//! (`started_contact_rate`, "contact began"), `at_spawn_contacts` and its paired McNemar test: only
//! those fields and columns were added.

use std::path::Path;
use std::process::Command;

#[test]
fn a_sample_of_the_results_figures_is_byte_identical_to_the_build_before_the_split() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = tempfile::tempdir().unwrap();
    let status = Command::new("bash")
        .arg(root.join("docs/tools/figures.sh"))
        .arg(env!("CARGO_BIN_EXE_sds"))
        .arg(out.path())
        .status()
        .unwrap();
    assert!(status.success(), "docs/tools/figures.sh failed");
    let golden = root.join("tests/data/figures");
    let mut names: Vec<String> =
        std::fs::read_dir(&golden).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert!(names.len() >= 10, "{names:?}");
    for name in &names {
        let want = std::fs::read(golden.join(name)).unwrap();
        let got = std::fs::read(out.path().join(name)).unwrap_or_default();
        assert!(got == want, "{name} differs from tests/data/figures/{name}:\n{}", String::from_utf8_lossy(&got));
    }
    let made = std::fs::read_dir(out.path()).unwrap().count();
    assert_eq!(made, names.len(), "the script writes a file the golden set lacks");
}
