//! `sds agent new`: a ready agent project, in Rust or Python, that builds with one command and passes `sds agent check`.
//!
//! The templates are the example agents themselves (`agents/example`, `agents/python/example`),
//! embedded at build time, so a new project always starts from the code the docs show and the
//! tests run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::store::{StoreError, write_atomic};

/// The language of a new agent project.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lang {
    /// A Rust crate on `sds-sdk`, built with cargo for `wasm32-wasip2`.
    Rust,
    /// A Python module on `sds_sdk.py`, built with componentize-py.
    Python,
}

impl std::str::FromStr for Lang {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rust" => Ok(Self::Rust),
            "python" => Ok(Self::Python),
            _ => Err(format!("unknown language `{s}`: use rust or python")),
        }
    }
}

/// Why a project could not be written.
#[derive(Debug, thiserror::Error)]
pub enum NewError {
    /// The folder's name cannot name a package.
    #[error(
        "agent name `{0}` is not allowed: start with a letter, then letters, digits, '-' or '_', at most 64 in all, not a name cargo reserves"
    )]
    BadName(String),
    /// The folder exists and holds something.
    #[error("{}: already exists and is not empty", .0.display())]
    Exists(PathBuf),
    /// The Rust SDK is not where the project would point.
    #[error("cannot find sds-sdk at {}: pass --sdk with the agents/sdk folder of an sds checkout", .0.display())]
    NoSdk(PathBuf),
    /// Creating a folder failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Write(#[from] StoreError),
}

/// A project as written: where, and how to build and check it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Project {
    /// The project folder.
    pub dir: PathBuf,
    /// The agent's name (the folder's name).
    pub name: String,
    /// Its language.
    pub lang: Lang,
    /// Every file written, relative to `dir`, in the order written.
    pub files: Vec<PathBuf>,
    /// The build command, run in `dir`.
    pub build: Vec<String>,
    /// Where the build puts the component, relative to `dir`.
    pub component: PathBuf,
}

impl Project {
    /// What to do next, for the terminal.
    pub fn next_steps(&self) -> String {
        let (lang, once) = match self.lang {
            Lang::Rust => ("rust", "rustup target add wasm32-wasip2".to_owned()),
            Lang::Python => ("python", format!("python3 -m venv .venv && .venv/bin/pip install {}", componentize_py())),
        };
        let files: Vec<String> = self.files.iter().map(|f| f.display().to_string()).collect();
        let mut text =
            format!("created {lang} agent `{}` in {} ({})\n", self.name, self.dir.display(), files.join(", "));
        let _ = writeln!(text, "then, in {}:", self.dir.display());
        let _ = writeln!(text, "  once:   {once}");
        let _ = writeln!(text, "  build:  {}", self.build.join(" "));
        let _ = writeln!(text, "  check:  sds agent check {}", self.component.display());
        text
    }
}

/// The pinned componentize-py requirement, as `agents/python/build.sh` installs it.
pub fn componentize_py() -> &'static str {
    include_str!("../../../agents/python/requirements.txt").trim()
}

/// `agents/sdk` of the checkout this binary was built from.
pub fn default_sdk() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agents/sdk")
}

const RUST_EXAMPLE: &str = include_str!("../../../agents/example/src/lib.rs");
const PYTHON_EXAMPLE: &str = include_str!("../../../agents/python/example/app.py");
const PYTHON_SDK: &str = include_str!("../../../agents/python/sds_sdk.py");
const WIT: &str = include_str!("../../../agents/wit/agent.wit");

/// Names cargo refuses for a package, beside the SDK's own.
const RESERVED: [&str; 8] = ["sds-sdk", "sds_sdk", "test", "core", "std", "alloc", "proc_macro", "proc-macro"];

/// True for a name that is a valid package name in both languages and safe inside any quotes.
pub fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        && name.len() <= 64
        && !RESERVED.contains(&name)
}

/// Writes a new project into `dir` (created; it may exist if empty), named after its last component.
///
/// A Rust project depends on `sds-sdk` by path (`sdk`, default [`default_sdk`]), since the SDK is
/// not published; a Python one carries its own copy of the SDK and the WIT.
pub fn create(dir: &Path, lang: Lang, sdk: Option<&Path>) -> Result<Project, NewError> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !valid_name(&name) {
        return Err(NewError::BadName(name));
    }
    let occupied = std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_some());
    if occupied || dir.is_file() {
        return Err(NewError::Exists(dir.to_owned()));
    }
    let (files, build, component) = match lang {
        Lang::Rust => {
            let wanted = sdk.map_or_else(default_sdk, Path::to_owned);
            let sdk = std::path::absolute(&wanted)
                .ok()
                .and_then(|p| p.canonicalize().ok())
                .filter(|p| p.join("Cargo.toml").is_file())
                .ok_or(NewError::NoSdk(wanted))?;
            rust_files(&name, &sdk)
        }
        Lang::Python => python_files(&name),
    };
    for (path, text) in &files {
        let full = dir.join(path);
        let parent = full.parent().unwrap_or(dir);
        std::fs::create_dir_all(parent).map_err(|source| NewError::Io { path: parent.to_owned(), source })?;
        write_atomic(&full, text.as_bytes())?;
    }
    Ok(Project {
        dir: dir.to_owned(),
        name,
        lang,
        files: files.into_iter().map(|(p, _)| p).collect(),
        build,
        component,
    })
}

type Files = Vec<(PathBuf, String)>;

/// The example's source without its test module (which reads sds's own README).
fn rust_lib(name: &str) -> String {
    let source = RUST_EXAMPLE.split("\n#[cfg(test)]").next().unwrap_or(RUST_EXAMPLE);
    source.replace("AgentInfo::new(\"example\",", &format!("AgentInfo::new(\"{name}\","))
}

fn python_app(name: &str) -> String {
    PYTHON_EXAMPLE.replace("AgentInfo(\"py-walker\",", &format!("AgentInfo(\"{name}\","))
}

fn rust_files(name: &str, sdk: &Path) -> (Files, Vec<String>, PathBuf) {
    let sdk_path = toml::Value::String(sdk.display().to_string()).to_string();
    let manifest = format!(
        r#"[package]
name = "{name}"
version = "0.1.0"
edition = "2024"
publish = false

[lib]
crate-type = ["cdylib", "rlib"]

[dependencies]
# The SDK of the sds checkout this project was made from: it is not published, so this path
# must follow the checkout if it moves.
sds-sdk = {{ path = {sdk_path} }}

# A workspace of its own, so the project builds inside an sds checkout as well as outside it.
[workspace]
"#
    );
    let wasm = format!("target/wasm32-wasip2/release/{}.wasm", name.replace('-', "_"));
    let readme = format!(
        "# {name}\n\n\
         An agent for the Social Distancing Simulator, made by `sds agent new {name} --lang rust`.\n\
         `src/lib.rs` is the example agent of sds's `agents/README.md`: change `act` to make it yours.\n\
         `sds-sdk` comes by path from {sdk} (the interface, `agents/wit/agent.wit`, comes with it).\n\n\
         Set up once:\n\n    rustup target add wasm32-wasip2\n\n\
         Build:\n\n    cargo build --release --target wasm32-wasip2\n\n\
         Check and play:\n\n    sds agent check {wasm}\n    sds run three_rooms --agent you={wasm}\n",
        sdk = sdk.display()
    );
    let files = vec![
        (PathBuf::from("Cargo.toml"), manifest),
        (PathBuf::from("src/lib.rs"), rust_lib(name)),
        (PathBuf::from("README.md"), readme),
        (PathBuf::from(".gitignore"), "/target\n".to_owned()),
    ];
    let build = ["cargo", "build", "--release", "--target", "wasm32-wasip2"].map(str::to_owned).to_vec();
    (files, build, PathBuf::from(wasm))
}

fn python_files(name: &str) -> (Files, Vec<String>, PathBuf) {
    let pin = componentize_py();
    let pyproject = format!(
        r#"# An sds agent in Python, built into a WebAssembly component by componentize-py (README.md).
[project]
name = "{name}"
version = "0.1.0"
description = "An agent for the Social Distancing Simulator"
requires-python = ">=3.11"
dependencies = []

[dependency-groups]
# The build tool, pinned to the version sds is tested with.
build = ["{pin}"]
"#
    );
    let wasm = format!("{name}.wasm");
    let build: Vec<String> =
        [".venv/bin/componentize-py", "-d", "wit", "-w", "agent", "componentize", "app", "-o", &wasm]
            .map(str::to_owned)
            .to_vec();
    let readme = format!(
        "# {name}\n\n\
         An agent for the Social Distancing Simulator, made by `sds agent new {name} --lang python`.\n\
         `app.py` is the Python example agent of sds's `agents/README.md`: change `act` to make it yours.\n\
         `sds_sdk.py` (the SDK) and `wit/agent.wit` (the interface) are copies from sds {version}; leave them as they are.\n\n\
         Set up once (Python 3.11 or later):\n\n    python3 -m venv .venv\n    .venv/bin/pip install {pin}\n\n\
         Build (about 10 s; the component is about 18 MB, most of it the Python interpreter):\n\n    \
         {build}\n\n\
         Check and play (the first load compiles the component, about 15 s; the cache serves every later run):\n\n    \
         sds agent check {wasm}\n    sds run three_rooms --agent you={wasm}\n",
        version = env!("CARGO_PKG_VERSION"),
        build = build.join(" "),
    );
    let files = vec![
        (PathBuf::from("pyproject.toml"), pyproject),
        (PathBuf::from("app.py"), python_app(name)),
        (PathBuf::from("sds_sdk.py"), PYTHON_SDK.to_owned()),
        (PathBuf::from("wit/agent.wit"), WIT.to_owned()),
        (PathBuf::from("README.md"), readme),
        (PathBuf::from(".gitignore"), "*.wasm\n.venv/\n__pycache__/\n".to_owned()),
    ];
    (files, build, PathBuf::from(wasm))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_must_name_a_package() {
        for good in ["me", "my-agent", "walker_2", "A"] {
            assert!(valid_name(good), "{good}");
        }
        for bad in ["", "2fast", "-x", "a b", "a/b", "a\"b", "sds-sdk", "test", &"x".repeat(65)] {
            assert!(!valid_name(bad), "{bad}");
        }
    }

    #[test]
    fn templates_are_the_examples_with_the_name_put_in() {
        let lib = rust_lib("zed");
        assert!(lib.contains("AgentInfo::new(\"zed\","), "{lib}");
        assert!(!lib.contains("cfg(test)") && lib.contains("export_agent!(Walker)"));
        let app = python_app("zed");
        assert!(app.contains("AgentInfo(\"zed\","), "{app}");
        assert!(app.contains("WitWorld = export_agent(Walker)"));
        assert!(componentize_py().starts_with("componentize-py=="), "{}", componentize_py());
    }

    #[test]
    fn a_project_is_refused_over_a_folder_in_use_and_written_into_an_empty_one() {
        let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let dir = d.path().join("walker");
        std::fs::create_dir(&dir).unwrap_or_else(|e| panic!("{e}"));
        let project = create(&dir, Lang::Python, None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(project.component, PathBuf::from("walker.wasm"));
        for f in &project.files {
            assert!(dir.join(f).is_file(), "{}", f.display());
        }
        assert!(matches!(create(&dir, Lang::Python, None), Err(NewError::Exists(_))));
        let missing = d.path().join("no-sdk");
        assert!(matches!(create(&missing, Lang::Rust, Some(&d.path().join("nope"))), Err(NewError::NoSdk(_))));
        assert!(!missing.exists(), "a refused project leaves nothing behind");
    }
}
