//! The paper's three-rooms world (Sec. III-A) as numbers, for the tests, benchmarks and examples
//! of crates that cannot read `scenarios/maps/three_rooms.toml`.
//!
//! The TOML file is what the simulator plays; `sds-core`'s tests check that it and these
//! numbers agree.

/// World width, pixels.
pub const WIDTH: f64 = 600.0;
/// World height, pixels.
pub const HEIGHT: f64 = 600.0;

/// The three walls as `[x, y, w, h]`: lower-left corner and size, y up.
pub const WALLS: [[f64; 4]; 3] = [[0.0, 290.0, 240.0, 20.0], [360.0, 290.0, 240.0, 20.0], [290.0, 0.0, 20.0, 310.0]];

/// The gems as (colour, centre).
pub const GEMS: [(crate::GemColor, [f64; 2]); 3] = [
    (crate::GemColor::Green, [150.0, 500.0]),
    (crate::GemColor::Blue, [70.0, 220.0]),
    (crate::GemColor::Red, [520.0, 80.0]),
];

/// The three rooms as (name, `[x, y, w, h]`).
pub const ROOMS: [(&str, [f64; 4]); 3] =
    [("west", [0.0, 0.0, 290.0, 290.0]), ("east", [310.0, 0.0, 290.0, 290.0]), ("north", [0.0, 310.0, 600.0, 290.0])];
