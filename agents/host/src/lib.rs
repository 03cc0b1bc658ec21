//! `sds-host`: runs Social Distancing Simulator agents as sandboxed WebAssembly components.
//!
//! The only crate that names wasmtime. A [`Host`] owns the engine (fuel, epoch backstop, optional NaN
//! canonicalisation, stack cap) and an optional on-disk cache of compiled components;
//! [`Host::load`] turns component bytes into a [`Plugin`], checked against the `sds:agent` world;
//! [`Plugin::controller`] gives a [`WasmController`], an [`sds_core::agent::Controller`] with
//! one fresh, capped store per episode.

mod bindings;
mod check;
mod controller;
mod convert;
mod error;
mod host;
mod sandbox;

pub use check::{CheckOptions, CheckReport, check_agent, check_agent_with};
pub use controller::{Limits, LogLevel, LogLine, WasmController, is_refusal};
pub use error::HostError;
pub use host::{CacheStats, Host, HostConfig, MAX_COMPONENT_BYTES, Plugin, precheck};
pub use sandbox::{
    HOST_CALL_FUEL, MAX_COMPONENT_HANDLES, MAX_HOST_CALL_BYTES, MAX_HOST_RESOURCES, MAX_INSTANCES, MAX_MEMORIES,
    MAX_RANDOM_BYTES, MAX_TABLE_ELEMENTS, MAX_TABLES,
};

/// The interface this host speaks: the WIT package of `agents/wit/agent.wit`.
pub const INTERFACE_VERSION: &str = "sds:agent@0.1.0";
