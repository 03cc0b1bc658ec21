//! Host-side bindings generated from `agents/wit/agent.wit`.

wasmtime::component::bindgen!({
    path: "../wit",
    world: "agent",
});

pub use sds::agent::types;
