//! The `orca` agent natively, in the walkers' small closed loop: bounds, walls, head-on
//! encounters, routing through the passages, and the init errors (the checks every walker model
//! shares, in `sds_walker::testing::checks`).

use proptest::prelude::*;
use sds_orca::Orca;
use sds_walker::testing::checks;

#[test]
fn every_room_reaches_every_gem_through_the_passages() {
    checks::every_room_reaches_every_gem::<Orca>();
}

#[test]
fn bad_goals_and_params_are_init_errors_naming_the_field() {
    checks::bad_goals_and_params_are_init_errors::<Orca>(
        "speed, time_horizon, obstacle_horizon, neighbour_distance, max_neighbours, margin, responsibility, give_way, keep_clear",
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn head_on_in_open_space_never_touches(offset in -8.0..8.0f64, speed in 0.6..2.0f64, gap in 200.0..400.0f64) {
        let r = checks::head_on::<Orca>(offset, speed, gap, 900);
        prop_assert!(r.actions_ok);
        prop_assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
        prop_assert!(r.arrived.iter().all(Option::is_some), "{:?}", r.arrived);
    }

    #[test]
    /// Keeping clear, nobody in the crowd touches anyone either (without it `orca` walkers
    /// touched in 45 of 1500 such crowds when this was written).
    #[test]
    fn a_crowd_never_ends_a_tick_in_a_wall_or_in_someone(seed in 0u64..1000, n in 2usize..7) {
        let r = checks::crowd::<Orca>(seed, n, &[]);
        prop_assert!(r.actions_ok);
        prop_assert!(r.min_wall_gap >= 0.0, "wall gap {}", r.min_wall_gap);
        prop_assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
    }
}

/// Counterflow through a 50 px passage, one to three walkers from each side, 20 draws of spots and
/// headings each: giving way at the door, everyone arrives within 20 s and keeps off the walls
/// (without it, 3 of the 20 three-a-side draws froze for the whole 30 s when this was written),
/// and keeping clear nobody touches (without it, 6 of the 60 draws did).
#[test]
fn counterflow_through_a_door_never_jams() {
    checks::counterflow_through_a_door_never_jams::<Orca>(1200, true);
}

/// A map that is not the three rooms: two walkers meet in a corridor between two open halves of
/// the world. Giving way, both arrive from every draw in corridors 40-55 px wide and 100-300 px
/// long; without it the 200 x 40 px corridor froze them in 7 of the 10 draws when this was written.
#[test]
fn counterflow_through_a_corridor_never_jams() {
    let stuck = checks::corridors_never_jam::<Orca>(false, (200.0, 40.0));
    assert!(stuck >= 5, "only {stuck} of 10 froze without giving way");
}

/// Someone stands beside the west passage's mouth (as the robot does while it waits) and one to
/// three walkers a side cross through it, 20 draws each: keeping clear, no walker ever touches
/// anyone, and no fewer arrive (without it, 12 of the 60 draws had a contact when this was written).
#[test]
fn never_walks_into_someone_standing_by_a_door() {
    let touched = checks::never_walks_into_someone_standing_by_a_door::<Orca>();
    assert!(touched >= 6, "only {touched} of 60 draws touch without keeping clear");
}

/// A map of many walls (`checks::forest`, 121 pillars): four walkers cross it corner to corner at
/// once and arrive within a minute (about 28 s when this was written), never touching a pillar or
/// each other. Routing there used to run out of fuel on the first tick inside wasm.
#[test]
fn walkers_cross_a_forest_of_pillars() {
    checks::walkers_cross_a_forest::<Orca>();
}
