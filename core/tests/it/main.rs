//! The simulator through its public API: grid moves, the run lifecycle (end_run, seek, resume) and the kernel's numbers against the bundled map.
//!
//! One test binary for the crate (each file a module), so the integration tests link once.

mod grid_moves;
mod kernel_world;
mod lifecycle;
