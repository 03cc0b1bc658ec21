//! Why a walker refuses to play: errors naming the configuration field at fault.

/// A configuration the walker cannot play with; `init` returns its message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// A parameter that is not a number.
    #[error("params.{key}: {value:?} is not a number")]
    NotANumber {
        /// The parameter's key.
        key: String,
        /// Its text.
        value: String,
    },
    /// A switch that is neither `true` nor `false`.
    #[error("params.{key}: {value:?} is not true or false")]
    NotAFlag {
        /// The parameter's key.
        key: String,
        /// Its text.
        value: String,
    },
    /// A number outside the range the model accepts.
    #[error("params.{key}: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The parameter's key.
        key: String,
        /// The value given.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A key the agent does not know (a typo would otherwise be a silent default).
    #[error("params.{key}: unknown parameter (known: {known})")]
    UnknownParam {
        /// The parameter's key.
        key: String,
        /// The keys the agent accepts.
        known: String,
    },
    /// Grid kinematics.
    #[error("kinematics: this walker drives a unicycle; grid kinematics is not supported")]
    Grid,
    /// A point goal without a target.
    #[error("goal.target: a point goal needs a target")]
    NoTarget,
    /// A gem the map does not have.
    #[error("goal: the map has no {0}")]
    NoGem(String),
    /// A target outside the world.
    #[error("goal.target: [{x}, {y}] is outside the {width} x {height} world")]
    TargetOutside {
        /// Target x.
        x: f64,
        /// Target y.
        y: f64,
        /// World width.
        width: f64,
        /// World height.
        height: f64,
    },
    /// A target that no disc of the agent's radius can come within reach of.
    #[error(
        "goal {goal}: [{x}, {y}] is inside a wall: no spot within reach_distance {reach} px is free for radius {radius}"
    )]
    TargetBlocked {
        /// The goal's name.
        goal: String,
        /// Target x.
        x: f64,
        /// Target y.
        y: f64,
        /// The rules' reach distance.
        reach: f64,
        /// The agent's radius.
        radius: f64,
    },
    /// A target with no route to it from any room of the map.
    #[error("goal {goal}: [{x}, {y}] is unreachable from room `{room}`")]
    Unreachable {
        /// The goal's name.
        goal: String,
        /// Target x.
        x: f64,
        /// Target y.
        y: f64,
        /// A room with no route to it.
        room: String,
    },
}
