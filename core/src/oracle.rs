//! The oracle asset: every ghost's recorded path, packed for the analysis-only `oracle`
//! predictor, which reads the ghosts' true future instead of forecasting it.
//!
//! Layout, little-endian: the magic `SDSORCL1`, a `u32` track count, then per track its
//! `u64` start tick, a `u32` frame count and that many `(f64 x, f64 y)` centres. Only positions
//! are packed: the planner needs where the others will be, nothing else.

use std::sync::Arc;

use crate::recording::Recording;

/// Name of the asset the oracle predictor reads.
pub const ORACLE_ASSET: &str = "oracle-ghosts";

/// The first eight bytes of an oracle asset.
pub const ORACLE_MAGIC: &[u8; 8] = b"SDSORCL1";

/// Packs the ghosts' recorded centres, in track order.
pub fn encode(ghosts: &[Arc<Recording>]) -> Vec<u8> {
    let frames: usize = ghosts.iter().map(|g| g.frames.len()).sum();
    let mut out = Vec::with_capacity(12 + ghosts.len() * 12 + frames * 16);
    out.extend_from_slice(ORACLE_MAGIC);
    out.extend_from_slice(&(ghosts.len() as u32).to_le_bytes());
    for g in ghosts {
        out.extend_from_slice(&g.start_tick.to_le_bytes());
        out.extend_from_slice(&(g.frames.len() as u32).to_le_bytes());
        for f in &g.frames {
            out.extend_from_slice(&f.pose.x.to_le_bytes());
            out.extend_from_slice(&f.pose.y.to_le_bytes());
        }
    }
    out
}
