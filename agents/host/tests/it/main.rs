//! The wasmtime host with real guests: the sandbox's bounds, whole episodes, the DQN and the predictor inside wasm.
//!
//! One test binary for the crate (each file a module), so the integration tests link once.

mod dqn;
mod episode;
mod predictor;
mod sandbox;

/// What the test modules share.
mod support {
    use sds_core::scenario::{Scenario, parse_scenario};

    /// Parses a scenario written in a test, its map read from the bundled `scenarios/maps/`.
    pub fn scenario(text: &str, file: &str) -> Scenario {
        let load_map = |name: &str| {
            let path = format!("{}/../../scenarios/maps/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            std::fs::read_to_string(&path).ok().map(|text| (path, text))
        };
        parse_scenario(text, file, &load_map).expect("scenario parses")
    }
}
