//! The kernel's three-rooms numbers (used by guests' tests and benchmarks, which cannot read
//! files) against `scenarios/maps/three_rooms.toml`, the map the simulator plays.

use sds_core::map::Rect;
use sds_core::scenario::parse_map;
use sds_kernel::world;

#[test]
fn the_kernels_three_rooms_is_the_bundled_map() {
    let map = parse_map(include_str!("../../../scenarios/maps/three_rooms.toml"), "three_rooms.toml").unwrap();
    assert_eq!((map.width, map.height), (world::WIDTH, world::HEIGHT));
    let walls: Vec<Rect> = world::WALLS.iter().map(|&[x, y, w, h]| Rect::from_xywh(x, y, w, h)).collect();
    assert_eq!(map.walls, walls);
    let gems: Vec<_> = map.gems.iter().map(|g| (g.color, [g.position.x, g.position.y])).collect();
    assert_eq!(gems, world::GEMS);
    let rooms: Vec<_> = map
        .rooms
        .iter()
        .map(|r| (r.name.as_str(), [r.area.min.x, r.area.min.y, r.area.width(), r.area.height()]))
        .collect();
    assert_eq!(rooms, world::ROOMS);
}
