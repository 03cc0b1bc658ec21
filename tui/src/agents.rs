//! Turning a scenario's agent kinds into controllers.
//!
//! Until the WASM host lands, only native stand-ins exist; this module is where kinds resolve.

use anyhow::Result;
use sds_core::agent::Controller;
use sds_core::episode::Setup;
use sds_core::testing::{Seek, Wander};

/// A factory resolving each agent's kind.
pub fn factory() -> Result<impl Fn(&Setup) -> Result<Box<dyn Controller>>> {
    Ok(|setup: &Setup| -> Result<Box<dyn Controller>> {
        match setup.kind.as_str() {
            "wander" => Ok(Box::new(Wander::default())),
            "seek" => Ok(Box::new(Seek)),
            other => anyhow::bail!("agent `{}`: unknown agent kind `{other}`", setup.config.name),
        }
    })
}
