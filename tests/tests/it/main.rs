//! The one integration-test binary of sds: each module guards one property across crates.
#![expect(clippy::unwrap_used, reason = "test helpers fail loudly on unexpected errors")]

mod bad_scenarios;
mod contact_blame;
mod determinism;
mod dynamics;
mod ethucy;
mod events;
mod hostile;
mod invariants;
