//! Compiles the guest crates to `wasm32-wasip2` components with a nested `cargo build`.
//!
//! The nested build uses its own target dir (`$CARGO_TARGET_DIR/guests`, else
//! `<workspace>/target/guests`) and a scrubbed environment, so flags and the jobserver of the
//! outer build do not leak into it.

use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const TARGET: &str = "wasm32-wasip2";

/// Bundled agents: (name, folder under agents/).
const AGENTS: [&str; 8] = ["keyboard", "greedy", "social", "example", "rrt-mpc", "dqn", "orca", "social-force"];
/// Test guests.
const HOSTILE: [&str; 2] = ["hostile", "wrong-world"];
/// The workspace's library crates the guests link, by folder.
const GUEST_LIBRARIES: [&str; 5] = ["core/kernel", "agents/planning", "agents/nn", "agents/predictor", "agents/walker"];

fn main() {
    let manifest_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets this"));
    let workspace = manifest_dir
        .parent()
        .and_then(Path::parent)
        .expect("agents/bundled sits two levels below the workspace")
        .to_owned();
    let out_dir = PathBuf::from(env::var("OUT_DIR").expect("cargo sets this"));
    let root_manifest = workspace.join("Cargo.toml");
    let root_text = fs::read_to_string(&root_manifest).expect("workspace Cargo.toml is readable");

    // A guest is built when its folder is a workspace member (social arrives later).
    let present = |folder: &str| {
        workspace.join("agents").join(folder).join("Cargo.toml").is_file()
            && root_text.contains(&format!("\"agents/{folder}\""))
    };
    let agents: Vec<&str> = AGENTS.into_iter().filter(|a| present(a)).collect();
    let hostile: Vec<&str> = HOSTILE.into_iter().filter(|a| present(a)).collect();

    println!("cargo::rerun-if-changed={}", root_manifest.display());
    println!("cargo::rerun-if-changed={}", workspace.join("Cargo.lock").display());
    println!("cargo::rerun-if-changed={}", workspace.join("agents/wit").display());
    println!("cargo::rerun-if-changed={}", workspace.join("agents/sdk").display());
    // Library crates the guests link: a change there changes the guests (the invariant
    // `every_library_a_guest_links_rebuilds_the_bundled_agents` keeps this list whole).
    for lib in GUEST_LIBRARIES {
        println!("cargo::rerun-if-changed={}", workspace.join(lib).join("src").display());
        println!("cargo::rerun-if-changed={}", workspace.join(lib).join("Cargo.toml").display());
    }
    println!("cargo::rerun-if-env-changed=CARGO_TARGET_DIR");
    for folder in agents.iter().chain(&hostile) {
        let dir = workspace.join("agents").join(folder);
        for part in ["src", "Cargo.toml", "wit"] {
            if dir.join(part).exists() {
                println!("cargo::rerun-if-changed={}", dir.join(part).display());
            }
        }
    }

    let target_dir = match env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => PathBuf::from(dir).join("guests"),
        None => workspace.join("target").join("guests"),
    };
    let cargo = env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    ensure_target();

    let mut cmd = Command::new(&cargo);
    cmd.arg("build")
        .arg("--release")
        .arg("--target")
        .arg(TARGET)
        .arg("--manifest-path")
        .arg(&root_manifest)
        .arg("--target-dir")
        .arg(&target_dir);
    for folder in agents.iter().chain(&hostile) {
        cmd.arg("-p").arg(format!("sds-{folder}"));
    }
    scrub(&mut cmd);
    // Guests are small and shipped inside the binary: no debug info.
    cmd.env("CARGO_PROFILE_RELEASE_DEBUG", "false").env("CARGO_PROFILE_RELEASE_STRIP", "debuginfo");
    // Whole-program optimisation: a guest is one small component, so fat LTO with one codegen
    // unit costs little build time and makes rrt-mpc's tick about 15% faster (docs/BENCHMARKS.md).
    // It changes the instructions, so fuel counts move, but not the floating-point results: Rust
    // neither reassociates nor contracts them.
    cmd.env("CARGO_PROFILE_RELEASE_LTO", "fat").env("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "1");
    // 128-bit SIMD (wasmtime enables it by default; relaxed SIMD stays off): the network and
    // planner kernels keep fixed lane-wise summation orders, so the bits do not change, only the
    // speed (about 3x on the GRU's dot products).
    cmd.env("CARGO_ENCODED_RUSTFLAGS", "-Ctarget-feature=+simd128");
    let status = cmd.status().unwrap_or_else(|e| panic!("cannot run nested `cargo build` for the guests: {e}"));
    if !status.success() {
        panic!(
            "building the bundled agents failed ({status}); reproduce with: cargo build --release --target {TARGET} {}",
            agents.iter().chain(&hostile).map(|f| format!("-p sds-{f}")).collect::<Vec<_>>().join(" ")
        );
    }

    let wasm_dir = target_dir.join(TARGET).join("release");
    let mut code = String::new();
    for (list, names) in [("AGENTS", &agents), ("HOSTILE", &hostile)] {
        writeln!(code, "/// Name and component bytes.").expect("write to string");
        writeln!(code, "pub static {list}: &[(&str, &[u8])] = &[").expect("write to string");
        for name in names.iter() {
            let built = wasm_dir.join(format!("sds_{}.wasm", name.replace('-', "_")));
            let copied = out_dir.join(format!("{name}.wasm"));
            fs::copy(&built, &copied).unwrap_or_else(|e| panic!("cannot copy {}: {e}", built.display()));
            writeln!(code, "    ({name:?}, include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{name}.wasm\"))),")
                .expect("write to string");
        }
        writeln!(code, "];").expect("write to string");
    }
    fs::write(out_dir.join("embedded.rs"), code).expect("OUT_DIR is writable");
}

/// Removes what the outer build sets and a nested cargo must not inherit.
fn scrub(cmd: &mut Command) {
    for (key, _) in env::vars_os() {
        let Some(key) = key.to_str() else { continue };
        let inherited_by_cargo = key.starts_with("CARGO_")
            && key != "CARGO_HOME"
            && key != "CARGO_NET_OFFLINE"
            && !key.starts_with("CARGO_REGISTRIES_")
            && !key.starts_with("CARGO_HTTP_");
        let flags = matches!(
            key,
            "RUSTFLAGS"
                | "RUSTDOCFLAGS"
                | "MAKEFLAGS"
                | "MFLAGS"
                | "RUSTC_WRAPPER"
                | "RUSTC_WORKSPACE_WRAPPER"
                | "CLIPPY_ARGS"
                | "OUT_DIR"
                | "TARGET"
                | "HOST"
                | "PROFILE"
                | "OPT_LEVEL"
                | "DEBUG"
                | "NUM_JOBS"
                | "RUSTC_LINKER"
                | "__CARGO_FIX_PLZ"
        );
        if inherited_by_cargo || flags {
            cmd.env_remove(key);
        }
    }
}

/// Makes sure the wasm32-wasip2 standard library is installed, installing it through rustup.
fn ensure_target() {
    let rustc = env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let sysroot = Command::new(&rustc)
        .args(["--print", "sysroot"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    let installed =
        |root: &Option<PathBuf>| root.as_ref().is_some_and(|r| r.join("lib/rustlib").join(TARGET).join("lib").is_dir());
    if installed(&sysroot) {
        return;
    }
    println!("cargo::warning=the {TARGET} target is missing; running `rustup target add {TARGET}`");
    let added = Command::new("rustup").args(["target", "add", TARGET]).status().is_ok_and(|s| s.success());
    if !added || !installed(&sysroot) {
        panic!(
            "the {TARGET} target is not installed and could not be added automatically; run `rustup target add {TARGET}` and build again"
        );
    }
}
