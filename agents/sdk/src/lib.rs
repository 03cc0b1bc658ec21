//! `sds-sdk`: write a Social Distancing Simulator agent as a WebAssembly component.
//!
//! Implement [`Agent`] for your type and call [`export_agent!`] once:
//!
//! ```
//! use sds_sdk::{Action, Agent, AgentInfo, Config, Observation};
//!
//! struct Still;
//!
//! impl Agent for Still {
//!     fn init(_config: Config) -> Result<Self, String> {
//!         Ok(Still)
//!     }
//!     fn info(&self) -> AgentInfo {
//!         AgentInfo::new("still", "0.1.0", "stands where it spawned")
//!     }
//!     fn act(&mut self, _observation: &Observation) -> Action {
//!         Action::stop()
//!     }
//! }
//!
//! sds_sdk::export_agent!(Still);
//! ```
//!
//! Build it with `cargo build --release --target wasm32-wasip2`; the crate needs
//! `crate-type = ["cdylib", "rlib"]`. On other targets [`export_agent!`] expands to nothing, so the
//! same crate also compiles natively and its logic can be unit-tested or benchmarked directly.
//!
//! Units: pixels, ticks (1/60 s) and degrees; y grows upwards; headings are counter-clockwise from
//! +x in [-180, 180). Unicycle actions are `(v_p px/tick, v_r deg/tick)`, each in [-2, 2].

mod geometry;

pub use geometry::clamp_action;
/// What guests share with the simulator: the angle wrap, the eq. 6 tick, the seeded generators
/// and the goal vocabulary (the WIT's generated [`GoalKind`] and [`GemColor`] convert into its
/// enums with `From`).
pub use sds_kernel as kernel;
pub use sds_kernel::wrap_degrees;

#[doc(hidden)]
pub mod bindings {
    //! Bindings generated from `agents/wit/agent.wit`; agent authors use the re-exports instead.
    #![allow(missing_docs, reason = "generated code; the WIT carries the docs")]

    wit_bindgen::generate!({
        path: "../wit",
        world: "agent",
        pub_export_macro: true,
        export_macro_name: "__export_agent_world",
        default_bindings_module: "::sds_sdk::bindings",
    });
}

pub use bindings::sds::agent::types::{Action, Goal};
pub use bindings::sds::agent::types::{
    AgentInfo, Asset, Config, Gem, GemColor, GoalKind, GoalRules, GridMove, Key, KeyAction, KeyEvent, Kinematics,
    LogLevel, Motion, Observation, Other, Outcome, Polyline, Pose, Rect, Room, StaticMap, UnicycleAction, Vec2,
};

impl From<GoalKind> for kernel::GoalKind {
    fn from(g: GoalKind) -> Self {
        match g {
            GoalKind::BlueGem => kernel::GoalKind::BlueGem,
            GoalKind::GreenGem => kernel::GoalKind::GreenGem,
            GoalKind::RedGem => kernel::GoalKind::RedGem,
            GoalKind::Isolate => kernel::GoalKind::Isolate,
            GoalKind::Socialize => kernel::GoalKind::Socialize,
            GoalKind::Point => kernel::GoalKind::Point,
        }
    }
}

impl From<GemColor> for kernel::GemColor {
    fn from(c: GemColor) -> Self {
        match c {
            GemColor::Blue => kernel::GemColor::Blue,
            GemColor::Green => kernel::GemColor::Green,
            GemColor::Red => kernel::GemColor::Red,
        }
    }
}

impl From<kernel::GemColor> for GemColor {
    fn from(c: kernel::GemColor) -> Self {
        match c {
            kernel::GemColor::Blue => GemColor::Blue,
            kernel::GemColor::Green => GemColor::Green,
            kernel::GemColor::Red => GemColor::Red,
        }
    }
}

impl From<&GoalRules> for kernel::GoalRules {
    fn from(r: &GoalRules) -> Self {
        kernel::GoalRules {
            reach_distance: r.reach_distance,
            isolate_distance: r.isolate_distance,
            isolate_hold: r.isolate_hold,
            socialize_distance: r.socialize_distance,
            socialize_hold: r.socialize_hold,
            personal_space: r.personal_space,
        }
    }
}

impl From<kernel::GoalRules> for GoalRules {
    fn from(r: kernel::GoalRules) -> Self {
        GoalRules {
            reach_distance: r.reach_distance,
            isolate_distance: r.isolate_distance,
            isolate_hold: r.isolate_hold,
            socialize_distance: r.socialize_distance,
            socialize_hold: r.socialize_hold,
            personal_space: r.personal_space,
        }
    }
}

/// The interface version this SDK speaks (the WIT package version).
pub const INTERFACE_VERSION: &str = "sds:agent@0.1.0";

/// Bound on both unicycle action components; larger values fault the agent.
pub const ACTION_LIMIT: f64 = 2.0;
/// At most this many polylines per action, or the agent faults.
pub const MAX_DEBUG_POLYLINES: usize = 64;
/// At most this many debug points per action in all, or the agent faults.
pub const MAX_DEBUG_POINTS: usize = 4096;

/// An agent: built once from its [`Config`], then asked for one [`Action`] per tick.
///
/// There is one instance per agent per episode, in a fresh sandbox; state kept in `self` lasts
/// for the episode. A panic stops the agent for the rest of the episode (a fault), as does running
/// past the fuel or memory budget.
pub trait Agent: Sized + 'static {
    /// Builds the agent before the first tick; an `Err` refuses to play and is reported as a fault.
    fn init(config: Config) -> Result<Self, String>;
    /// Name, version and a one-line description, reported to the host right after [`Agent::init`].
    fn info(&self) -> AgentInfo;
    /// Chooses the action for this tick.
    fn act(&mut self, observation: &Observation) -> Action;
    /// Called once when the agent's run ends; the default does nothing.
    fn end_episode(&mut self, _outcome: Outcome) {}
}

/// Writes a line to the host's log for this agent (the host keeps a bounded number of lines).
///
/// Outside WebAssembly (native tests and benchmarks) the line goes to standard error.
pub fn log(level: LogLevel, message: &str) {
    #[cfg(target_arch = "wasm32")]
    bindings::log(level, message);
    #[cfg(not(target_arch = "wasm32"))]
    eprintln!("[{level:?}] {message}");
}

impl AgentInfo {
    /// Builds an info record.
    pub fn new(name: &str, version: &str, description: &str) -> Self {
        Self { name: name.to_owned(), version: version.to_owned(), description: description.to_owned() }
    }
}

impl Action {
    /// A unicycle command: `v_p` px/tick forward, `v_r` deg/tick counter-clockwise.
    pub fn unicycle(v_p: f64, v_r: f64) -> Self {
        Self { motion: Motion::Unicycle(UnicycleAction { v_p, v_r }), debug: Vec::new() }
    }

    /// A grid move, for agents with grid kinematics.
    pub fn grid(step: GridMove) -> Self {
        Self { motion: Motion::Grid(step), debug: Vec::new() }
    }

    /// Standing still (unicycle).
    pub fn stop() -> Self {
        Self::unicycle(0.0, 0.0)
    }

    /// Adds a labelled polyline for the UI overlay.
    pub fn with_debug(mut self, label: &str, points: Vec<Vec2>) -> Self {
        self.debug.push(Polyline { label: label.to_owned(), points });
        self
    }
}

impl Config {
    /// The scenario parameter `key`, if given.
    pub fn param(&self, key: &str) -> Option<&str> {
        self.params.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// Refuses a parameter the agent does not read, naming it and the known ones: without this
    /// a misspelt parameter is silently ignored and its default kept.
    ///
    /// # Errors
    /// `params.KEY: unknown parameter (known: a, b)`, for the first unknown key.
    pub fn refuse_unknown_params(&self, known: &[&str]) -> Result<(), String> {
        match self.params.iter().find(|(k, _)| !known.contains(&k.as_str())) {
            None => Ok(()),
            Some((key, _)) if known.is_empty() => {
                Err(format!("params.{key}: unknown parameter (this agent takes none)"))
            }
            Some((key, _)) => Err(format!("params.{key}: unknown parameter (known: {})", known.join(", "))),
        }
    }

    /// The asset called `name`, if the scenario gave one.
    pub fn asset(&self, name: &str) -> Option<&[u8]> {
        self.assets.iter().find(|a| a.name == name).map(|a| a.data.as_slice())
    }
}

/// Registers `$agent` (a type implementing [`Agent`]) as this component's agent.
///
/// Call it once, at the crate root. It expands to nothing outside WebAssembly.
#[macro_export]
macro_rules! export_agent {
    ($agent:ty) => {
        #[cfg(target_arch = "wasm32")]
        const _: () = {
            struct __SdsGuest;

            ::std::thread_local! {
                static __SDS_AGENT: ::std::cell::RefCell<::std::option::Option<$agent>> =
                    const { ::std::cell::RefCell::new(::std::option::Option::None) };
            }

            impl $crate::bindings::Guest for __SdsGuest {
                fn init(config: $crate::Config) -> ::std::result::Result<$crate::AgentInfo, ::std::string::String> {
                    let agent = <$agent as $crate::Agent>::init(config)?;
                    let info = $crate::Agent::info(&agent);
                    __SDS_AGENT.with(|cell| *cell.borrow_mut() = ::std::option::Option::Some(agent));
                    ::std::result::Result::Ok(info)
                }

                fn act(observation: $crate::Observation) -> $crate::Action {
                    __SDS_AGENT.with(|cell| match cell.borrow_mut().as_mut() {
                        ::std::option::Option::Some(agent) => $crate::Agent::act(agent, &observation),
                        ::std::option::Option::None => ::std::panic!("act called before init"),
                    })
                }

                fn end_episode(outcome: $crate::Outcome) {
                    __SDS_AGENT.with(|cell| {
                        if let ::std::option::Option::Some(agent) = cell.borrow_mut().as_mut() {
                            $crate::Agent::end_episode(agent, outcome);
                        }
                    })
                }
            }

            $crate::bindings::__export_agent_world!(__SdsGuest);
        };
    };
}
