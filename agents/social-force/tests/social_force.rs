//! The `social-force` agent natively, in the walkers' small closed loop: bounds, walls, head-on
//! encounters, routing through the passages, and the init errors (the checks every walker model
//! shares, in `sds_walker::testing::checks`).

use proptest::prelude::*;
use sds_social_force::SocialForce;
use sds_walker::testing::checks;

#[test]
fn every_room_reaches_every_gem_through_the_passages() {
    checks::every_room_reaches_every_gem::<SocialForce>();
}

#[test]
fn bad_goals_and_params_are_init_errors_naming_the_field() {
    checks::bad_goals_and_params_are_init_errors::<SocialForce>(
        "speed, tau, a, b, k, lambda, noise, bias, margin, give_way, keep_clear",
    );
}

/// The case CI once found, slow and slightly offset: neither walker arrived. Both now arrive at
/// tick 853 (743 for the straight trip at full speed); the budget is the property's.
#[test]
fn a_slow_nearly_head_on_pair_does_not_deadlock() {
    let (offset, speed, gap) = (-6.940137987631947, 0.6, 385.93343513040793);
    let r = checks::head_on::<SocialForce>(offset, speed, gap, (3.0 * (gap + 60.0) / speed + 300.0) as u64);
    assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
    assert!(r.arrived.iter().all(Option::is_some), "{:?}", r.arrived);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    // Walking speeds, 0.7 to 1.8 m/s at 50 px/m (the published mean is 1.34): the forces reach about 5 B
    // (20 px) beyond contact, too short to stop two people closing at 3 m/s or more (docs/DESIGN.md).
    fn head_on_in_open_space_never_touches(offset in -8.0..8.0f64, speed in 0.6..1.5f64, gap in 200.0..400.0f64) {
        // Negotiating a near-symmetric head-on slows both walkers (at 0.6 px/tick and a 386 px gap
        // they arrive after 853 ticks against 743 at full speed), so the budget scales with the trip:
        // the claim here is arrival without contact, not a time.
        let budget = (3.0 * (gap + 60.0) / speed + 300.0) as u64;
        let r = checks::head_on::<SocialForce>(offset, speed, gap, budget);
        prop_assert!(r.actions_ok);
        prop_assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
        prop_assert!(r.arrived.iter().all(Option::is_some), "{:?}", r.arrived);
    }

    #[test]
    /// Keeping clear, nobody in the crowd touches anyone either (without it `orca` walkers
    /// touched in 45 of 1500 such crowds when this was written).
    #[test]
    fn a_crowd_never_ends_a_tick_in_a_wall_or_in_someone(seed in 0u64..1000, n in 2usize..7) {
        let r = checks::crowd::<SocialForce>(seed, n, &[]);
        prop_assert!(r.actions_ok);
        prop_assert!(r.min_wall_gap >= 0.0, "wall gap {}", r.min_wall_gap);
        prop_assert!(r.min_pair >= 20.0, "closest approach {}", r.min_pair);
    }
}

/// Counterflow through a 50 px passage, one to three walkers from each side, 20 draws of spots and
/// headings each: giving way at the door, everyone arrives within 30 s without touching anyone.
#[test]
fn counterflow_through_a_door_never_jams() {
    checks::counterflow_through_a_door_never_jams::<SocialForce>(1800, true);
}

/// The same scenes without giving way: the circular forces of two people face to face in the
/// passage balance and hold them there, so most three-a-side draws never finish (17 of 20 when
/// this was written). This is what `give_way` is for.
#[test]
fn without_giving_way_the_door_jams() {
    let jammed = (0..20)
        .filter(|&seed| {
            let r = checks::door_counterflow::<SocialForce>(seed, 3, &[("give_way", "false")], 1800);
            r.arrived.iter().any(Option::is_none)
        })
        .count();
    assert!(jammed >= 10, "only {jammed} of 20 jammed");
}

/// A map that is not the three rooms: two walkers meet in a corridor between two open halves of
/// the world. Giving way, both arrive from every draw in corridors 40-55 px wide and 100-300 px
/// long, without touching; without it 8 of the 10 draws through 100 x 55 px jammed when this was
/// written. The two narrow corridors also check the route margin that shrinks for narrow doors:
/// with 8 px everywhere, one walker of the pair never got into the 40 px one in 7 of 10 draws.
#[test]
fn counterflow_through_a_corridor_never_jams() {
    let stuck = checks::corridors_never_jam::<SocialForce>(true, (100.0, 55.0));
    assert!(stuck >= 5, "only {stuck} of 10 jammed without giving way");
}

/// The route margin: 8 px where the narrowest door leaves a 14 px band with it (the three rooms),
/// less in narrower doors, never below 0, and 8 px on a map with no doors.
#[test]
fn the_route_margin_shrinks_only_for_narrow_doors() {
    use sds_sdk::{Rect, StaticMap, Vec2};
    let corridor = |width: f64| StaticMap {
        width: 600.0,
        height: 600.0,
        walls: vec![
            Rect { min: Vec2::new(200.0, 0.0), max: Vec2::new(400.0, 300.0 - width / 2.0) },
            Rect { min: Vec2::new(200.0, 300.0 + width / 2.0), max: Vec2::new(400.0, 600.0) },
        ],
        gems: vec![],
        rooms: vec![],
    };
    assert_eq!(sds_social_force::route_margin(&sds_walker::testing::three_rooms(), 10.0), 8.0);
    assert_eq!(sds_social_force::route_margin(&sds_walker::testing::open(), 10.0), 8.0);
    assert_eq!(sds_social_force::route_margin(&corridor(40.0), 10.0), 3.0);
    assert_eq!(sds_social_force::route_margin(&corridor(45.0), 10.0), 5.5);
    assert_eq!(sds_social_force::route_margin(&corridor(25.0), 10.0), 0.0);
}

/// Someone stands beside the west passage's mouth (as the robot does while it waits) and one to
/// three walkers a side cross through it, 20 draws each: keeping clear, no walker ever touches
/// anyone, and no fewer arrive (social force keeps off a standing body by itself here: none of the 60 draws touched without it when this was written).
#[test]
fn never_walks_into_someone_standing_by_a_door() {
    let touched = checks::never_walks_into_someone_standing_by_a_door::<SocialForce>();
    println!("without keeping clear, {touched} of 60 draws touch");
}

/// A map of many walls (`checks::forest`, 121 pillars): four walkers cross it corner to corner at
/// once and arrive within a minute (about 42 s when this was written), never touching a pillar or
/// each other. Routing there used to run out of fuel on the first tick inside wasm.
#[test]
fn walkers_cross_a_forest_of_pillars() {
    checks::walkers_cross_a_forest::<SocialForce>();
}
