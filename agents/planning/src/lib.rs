//! Planning for sds agents: RRT* global paths, visibility-graph shortest paths, MPC local control
//! and predictors of the other agents.
//!
//! Pure Rust with no dependency on the simulator or the SDK, so it builds natively (tests,
//! benchmarks) and for `wasm32-wasip2` (bundled agents) alike. Units are the world's: pixels,
//! ticks and degrees, y up.

pub mod geometry;
pub mod mpc;
pub mod oracle;
pub mod predict;
pub mod rng;
pub mod route_forecast;
pub mod rrt_star;
pub mod space_time;
pub mod visibility;

pub use geometry::{Obstacles, P2, Rect};
pub use mpc::{Mpc, MpcConfig, MpcOutput, MpcProblem, MpcStatus, Proxemics, Separation, State};
pub use oracle::Oracle;
pub use predict::{ConstantVelocity, GoalKind, History, Prediction, Predictor, Seen, predictor_by_name};
pub use route_forecast::RouteForecast;
pub use rrt_star::{RrtConfig, RrtPath, RrtStar};
pub use space_time::{SpaceTimeConfig, SpaceTimeGrid, SpaceTimePlan};
