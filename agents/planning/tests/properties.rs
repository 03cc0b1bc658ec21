//! Property tests of the planners: collision-free RRT* paths, monotone path length in the
//! iteration count, MPC actions inside the bounds, an MPC that never steers into a wall, a
//! social preset that never ends a tick inside a wall nor starts a contact with walkers whose
//! constant velocity it forecasts exactly, a warm start shifted by one tick that keeps the
//! plan's motion and its bits, and a tick that keeps to its budget of QP rows.

use proptest::prelude::*;
use sds_planning::geometry::{path_length, three_rooms};
use sds_planning::mpc::{reference_along, shift_one_tick, unicycle_tick};
use sds_planning::{
    Mpc, MpcConfig, MpcProblem, Obstacles, P2, Prediction, Rect, RrtConfig, State, rrt_star, visibility,
};

fn rooms(clearance: f64) -> Obstacles {
    let (w, h, walls) = three_rooms();
    Obstacles::new(w, h, walls, clearance)
}

/// Independent of `segment_free`: samples the segment every 0.5 px against the raw walls.
fn check_clear(map: &Obstacles, a: P2, b: P2) -> Result<(), TestCaseError> {
    let n = (a.distance(b) / 0.5).ceil().max(1.0) as usize;
    for k in 0..=n {
        let p = a + (b - a) * (k as f64 / n as f64);
        let gap = map.nearest_wall(p).0;
        prop_assert!(gap >= map.clearance - 1e-6, "{p:?} is {gap} px from a wall on {a:?} -> {b:?}");
    }
    Ok(())
}

fn free_point() -> impl Strategy<Value = P2> {
    (0f64..600.0, 0f64..600.0).prop_map(|(x, y)| P2::new(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn rrt_star_paths_are_collision_free(seed in any::<u64>(), start in free_point(), goal in free_point(), clearance in 5f64..16.0) {
        let map = rooms(clearance);
        prop_assume!(map.point_free(start) && map.point_free(goal));
        let cfg = RrtConfig { iterations: 800, seed, ..RrtConfig::default() };
        if let Some(path) = rrt_star::plan(&map, start, goal, &cfg) {
            prop_assert_eq!(path.waypoints.first().copied(), Some(start));
            prop_assert_eq!(path.waypoints.last().copied(), Some(goal));
            for w in path.waypoints.windows(2) {
                prop_assert!(map.segment_free(w[0], w[1]));
                check_clear(&map, w[0], w[1])?;
            }
            for w in path.tree_path.windows(2) {
                check_clear(&map, w[0], w[1])?;
            }
            let best = path_length(&visibility::shortest_path(&map, start, goal).expect("rrt* found one"));
            prop_assert!(path.length >= best - 1e-6, "shorter than the shortest path: {} < {best}", path.length);
        }
    }

    #[test]
    fn more_iterations_never_give_a_longer_path(seed in any::<u64>(), n1 in 50usize..1500, extra in 0usize..1500) {
        let map = rooms(10.0);
        let (start, goal) = (P2::new(100.0, 150.0), P2::new(150.0, 500.0));
        let short = rrt_star::plan(&map, start, goal, &RrtConfig { iterations: n1, seed, ..RrtConfig::default() });
        let long = rrt_star::plan(&map, start, goal, &RrtConfig { iterations: n1 + extra, seed, ..RrtConfig::default() });
        if let Some(short) = short {
            let long = long.expect("a longer run keeps the shorter run's path");
            prop_assert!(long.length <= short.length, "{} iterations: {}, {} iterations: {}", n1, short.length, n1 + extra, long.length);
        }
    }

    #[test]
    fn mpc_actions_stay_inside_the_bounds(
        x in 20f64..580.0, y in 20f64..580.0, theta in -180f64..180.0,
        refs in prop::collection::vec((-100f64..700.0, -100f64..700.0), 1..6),
        others in prop::collection::vec((0f64..600.0, 0f64..600.0, -180f64..180.0, -2f64..2.0, -2f64..2.0), 0..12),
        step in 1usize..20, q_c in 0f64..50.0, kappa in 0.1f64..3.0, w_track in 0f64..0.1,
        last in (-2f64..2.0, -2f64..2.0),
    ) {
        let map = rooms(15.0);
        let reference: Vec<P2> = refs.into_iter().map(|(a, b)| P2::new(a, b)).collect();
        let horizon = 5 * step;
        let predictions: Vec<Prediction> = others.iter().enumerate().map(|(i, &(ox, oy, ot, v, w))| {
            let actions = vec![(v, w); horizon];
            let positions = sds_planning::predict::rollout(State { x: ox, y: oy, theta: ot }, &actions);
            Prediction { id: i as u32, radius: 10.0, actions, positions }
        }).collect();
        let mut mpc = Mpc::new(MpcConfig { step, q_c, kappa, w_track, ..MpcConfig::default() });
        let problem = MpcProblem { state: State { x, y, theta }, last_action: last, radius: 10.0, reference: &reference, map: &map, others: &predictions };
        for _ in 0..2 {
            let out = mpc.solve(&problem);
            let inside = |(v, w): (f64, f64)| v.abs() <= 2.0 && w.abs() <= 2.0;
            prop_assert!(inside(out.action), "{:?}", out.action);
            prop_assert!(out.plan.iter().all(|&a| inside(a)), "{:?}", out.plan);
        }
    }

    #[test]
    fn a_tick_solves_no_more_constraint_rows_than_its_budget(
        x in 255f64..275.0, y in 270f64..330.0, theta in -180f64..180.0,
        others in prop::collection::vec((230f64..300.0, 250f64..370.0, -180f64..180.0, 0f64..1.0), 3..12),
        budget in 40usize..400,
    ) {
        let map = rooms(15.0);
        let crowd = jam(&others);
        let s = State { x, y, theta };
        let reference = jam_reference(s);
        let problem = jam_problem(s, &reference, &map, &crowd);
        let out = Mpc::new(MpcConfig { row_budget: budget, ..MpcConfig::social() }).solve(&problem);
        prop_assert!(out.qps.0 <= 1 || out.qps.1 <= budget, "{} QPs with {} rows in all, budget {budget}", out.qps.0, out.qps.1);
        // A budget that never binds changes nothing, to the bit.
        let free = Mpc::new(MpcConfig { row_budget: 0, ..MpcConfig::social() }).solve(&problem);
        let roomy = Mpc::new(MpcConfig { row_budget: usize::MAX, ..MpcConfig::social() }).solve(&problem);
        prop_assert_eq!(free.action.0.to_bits(), roomy.action.0.to_bits());
        prop_assert_eq!(free.action.1.to_bits(), roomy.action.1.to_bits());
        prop_assert_eq!(free.qps, roomy.qps);
    }

    #[test]
    fn mpc_never_steers_into_a_corridor_wall(
        x in 100f64..400.0, y in 288f64..312.0, theta in -180f64..180.0,
        target in (-200f64..800.0, -200f64..800.0),
        oncoming in prop::option::of((0f64..600.0, 280f64..320.0, -2f64..2.0)),
    ) {
        // A 50 px corridor along x, between two solid blocks.
        let walls = vec![Rect::from_xywh(0.0, 0.0, 600.0, 275.0), Rect::from_xywh(0.0, 325.0, 600.0, 275.0)];
        let map = Obstacles::new(600.0, 600.0, walls, 15.0);
        let path = vec![P2::new(x, y), P2::new(target.0, target.1)];
        let mut mpc = Mpc::new(MpcConfig::default());
        let mut s = State { x, y, theta };
        let mut last = (0.0, 0.0);
        let mut cursor = 0;
        let mut other = oncoming.map(|(ox, oy, v)| State { x: ox, y: oy, theta: if v > 0.0 { 0.0 } else { 180.0 } });
        for tick in 0..90 {
            let reference = reference_along(&path, P2::new(s.x, s.y), &mut cursor, 24.0, 5);
            let predictions: Vec<Prediction> = other.iter().map(|o| {
                let v = oncoming.map_or(0.0, |c| c.2.abs());
                let actions = vec![(v, 0.0); 60];
                Prediction { id: 1, radius: 10.0, positions: sds_planning::predict::rollout(*o, &actions), actions }
            }).collect();
            let problem = MpcProblem { state: s, last_action: last, radius: 10.0, reference: &reference, map: &map, others: &predictions };
            let out = mpc.solve(&problem);
            last = out.action;
            s = unicycle_tick(s, out.action.0, out.action.1);
            let gap = map.nearest_wall(P2::new(s.x, s.y)).0;
            prop_assert!(gap >= 10.0, "tick {tick}: {gap} px from a wall at {s:?} (action {:?})", out.action);
            other = other.map(|o| unicycle_tick(o, oncoming.map_or(0.0, |c| c.2.abs()), 0.0));
        }
    }
}

/// Neighbours at (x, y, heading) walking straight at the given speed for the social preset's horizon.
fn jam(others: &[(f64, f64, f64, f64)]) -> Vec<Prediction> {
    let states: Vec<(State, f64)> = others.iter().map(|&(x, y, theta, v)| (State { x, y, theta }, v)).collect();
    walkers_at(&states, MpcConfig::social().horizon_ticks())
}

/// The social preset's references for a disc at `s` heading through the west passage to the
/// green gem.
fn jam_reference(s: State) -> Vec<P2> {
    let path = [P2::new(s.x, s.y), P2::new(265.0, 350.0), P2::new(150.0, 500.0)];
    reference_along(&path, P2::new(s.x, s.y), &mut 0, 12.0, MpcConfig::social().horizon)
}

/// One tick of a disc at `s` following `reference` among `crowd`.
fn jam_problem<'a>(s: State, reference: &'a [P2], map: &'a Obstacles, crowd: &'a [Prediction]) -> MpcProblem<'a> {
    MpcProblem { state: s, last_action: (0.0, 0.0), radius: 10.0, reference, map, others: crowd }
}

/// People in and round the west passage's north mouth: (x, y, heading, speed).
const JAM: [(f64, f64, f64, f64); 11] = [
    (265.0, 323.0, -90.0, 0.3),
    (243.0, 318.0, -60.0, 0.2),
    (287.0, 320.0, -120.0, 0.2),
    (262.0, 343.0, -90.0, 0.5),
    (240.0, 340.0, -45.0, 0.4),
    (290.0, 345.0, -135.0, 0.3),
    (270.0, 277.0, 90.0, 0.3),
    (255.0, 255.0, 80.0, 0.5),
    (230.0, 360.0, -30.0, 0.2),
    (300.0, 365.0, -150.0, 0.2),
    (265.0, 370.0, -90.0, 0.5),
];

#[test]
fn in_a_jam_the_row_budget_cuts_the_ticks_qps() {
    // Eleven people in and round the west passage's north mouth, the disc inside it.
    let map = rooms(15.0);
    let crowd = jam(&JAM);
    let s = State { x: 265.0, y: 300.0, theta: 90.0 };
    let reference = jam_reference(s);
    let problem = jam_problem(s, &reference, &map, &crowd);
    let free = Mpc::new(MpcConfig { row_budget: 0, ..MpcConfig::social() }).solve(&problem);
    let budget = MpcConfig::social().row_budget.max(1);
    let bounded = Mpc::new(MpcConfig { row_budget: budget, ..MpcConfig::social() }).solve(&problem);
    assert!(free.qps.1 > budget, "the jam is no jam: {:?}", free.qps);
    assert!(bounded.qps.0 < free.qps.0 && bounded.qps.1 <= budget, "bounded {:?}, free {:?}", bounded.qps, free.qps);
}

/// Walkers that really keep a constant action, so the constant-velocity forecast is exact.
fn walkers_at(states: &[(State, f64)], horizon: usize) -> Vec<Prediction> {
    states
        .iter()
        .enumerate()
        .map(|(i, &(s, v))| {
            let actions = vec![(v, 0.0); horizon];
            Prediction { id: i as u32, radius: 10.0, positions: sds_planning::predict::rollout(s, &actions), actions }
        })
        .collect()
}

/// One closed-loop tick of the social preset following `path` among walkers who hold their
/// speed, predicted exactly at constant velocity.
fn social_tick(
    mpc: &mut Mpc,
    map: &Obstacles,
    path: &[P2],
    cursor: &mut usize,
    s: State,
    last: (f64, f64),
    others: &[(State, f64)],
) -> sds_planning::MpcOutput {
    let reference = reference_along(path, P2::new(s.x, s.y), cursor, 12.0, 10);
    let predictions = walkers_at(others, mpc.cfg.horizon_ticks());
    let problem =
        MpcProblem { state: s, last_action: last, radius: 10.0, reference: &reference, map, others: &predictions };
    mpc.solve(&problem)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn social_preset_never_ends_a_tick_inside_a_wall(
        start in free_point(), theta in -180f64..180.0, target in free_point(),
        walkers in prop::collection::vec((free_point(), -180f64..180.0, 0f64..2.0), 0..6),
    ) {
        let map = rooms(15.0);
        prop_assume!(map.point_free(start));
        let mut mpc = Mpc::new(MpcConfig::social());
        let path = vec![start, target];
        let (mut s, mut last, mut cursor) = (State { x: start.x, y: start.y, theta }, (0.0, 0.0), 0);
        let mut others: Vec<(State, f64)> = walkers.iter().map(|&(p, t, v)| (State { x: p.x, y: p.y, theta: t }, v)).collect();
        for tick in 0..90 {
            let out = social_tick(&mut mpc, &map, &path, &mut cursor, s, last, &others);
            last = out.action;
            s = unicycle_tick(s, out.action.0, out.action.1);
            let gap = map.nearest_wall(P2::new(s.x, s.y)).0;
            prop_assert!(gap >= 10.0 - 1e-9, "tick {tick}: {gap} px from a wall at {s:?} (action {:?})", out.action);
            for o in &mut others {
                o.0 = unicycle_tick(o.0, o.1, 0.0);
            }
        }
    }

    #[test]
    fn social_preset_never_starts_a_contact_in_open_space_among_constant_velocity_walkers(
        theta in -180f64..180.0, target in (0f64..360.0),
        walkers in prop::collection::vec((120f64..260.0, 0f64..360.0, -180f64..180.0, 0.5f64..2.0), 1..5),
    ) {
        let map = Obstacles::new(2000.0, 2000.0, Vec::new(), 15.0);
        let centre = P2::new(1000.0, 1000.0);
        let aim = centre + P2::new(target.to_radians().cos(), target.to_radians().sin()) * 400.0;
        let mut mpc = Mpc::new(MpcConfig::social());
        let path = vec![centre, aim];
        let (mut s, mut last, mut cursor) = (State { x: centre.x, y: centre.y, theta }, (0.0, 0.0), 0);
        let mut others: Vec<(State, f64)> = walkers
            .iter()
            .map(|&(r, bearing, t, v)| {
                let p = centre + P2::new(bearing.to_radians().cos(), bearing.to_radians().sin()) * r;
                (State { x: p.x, y: p.y, theta: t }, v)
            })
            .collect();
        for tick in 0..150 {
            let out = social_tick(&mut mpc, &map, &path, &mut cursor, s, last, &others);
            last = out.action;
            s = unicycle_tick(s, out.action.0, out.action.1);
            for o in &mut others {
                o.0 = unicycle_tick(o.0, o.1, 0.0);
                let d = P2::new(s.x, s.y).distance(P2::new(o.0.x, o.0.y));
                prop_assert!(d >= 20.0, "tick {tick}: a contact at {d:.2} px, robot {s:?}, walker {:?} (status {:?})", o, out.status);
            }
        }
    }
}

#[test]
fn reference_points_walk_along_the_path_and_stop_at_its_end() {
    let path = [P2::new(0.0, 0.0), P2::new(30.0, 0.0), P2::new(30.0, 40.0)];
    let mut cursor = 0;
    let refs = reference_along(&path, P2::new(5.0, 3.0), &mut cursor, 20.0, 4);
    let expected = [P2::new(25.0, 0.0), P2::new(30.0, 15.0), P2::new(30.0, 35.0), P2::new(30.0, 40.0)];
    for (r, e) in refs.iter().zip(expected) {
        assert!(r.distance(e) < 1e-9, "{refs:?}");
    }
}

#[test]
fn at_a_waypoint_where_the_path_turns_back_the_references_lead_on() {
    // An RRT* path whose first leg runs 12 px behind the agent before turning north: projected
    // onto that leg, the first reference would be where the agent stands, and it would wait there.
    let path = [P2::new(264.0, 209.0), P2::new(265.0, 197.0), P2::new(255.0, 330.0)];
    let mut cursor = 0;
    let refs = reference_along(&path, P2::new(264.2, 204.0), &mut cursor, 12.0, 3);
    assert_eq!(cursor, 1, "{refs:?}");
    assert!(refs[0].y > 210.0 && refs[2].y > refs[1].y && refs[1].y > refs[0].y, "{refs:?}");
}

#[test]
fn rrt_star_2000_iterations_on_three_rooms_is_within_5_percent_of_the_shortest_path() {
    let map = rooms(10.0);
    let (start, goal) = (P2::new(100.0, 150.0), P2::new(150.0, 500.0));
    let best = path_length(&visibility::shortest_path(&map, start, goal).expect("connected"));
    let mut ratios: Vec<f64> = (0..15)
        .map(|seed| {
            rrt_star::plan(&map, start, goal, &RrtConfig { seed, ..RrtConfig::default() }).expect("found").length / best
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    assert!(ratios[7] <= 1.05, "median ratio {}: {ratios:?}", ratios[7]);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// A plan shifted by one tick moves as the old one does from its second tick on: summed over
    /// every tick but the last step's, the shifted plan's actions equal the old plan's one tick
    /// later (each step is the tick-weighted mean of what it covers).
    #[test]
    fn a_plan_shifted_by_one_tick_holds_the_same_actions_one_tick_later(
        plan in prop::collection::vec((-2f64..2.0, -2f64..2.0), 1..12), step in 1usize..13,
    ) {
        let shifted = shift_one_tick(&plan, step);
        prop_assert_eq!(shifted.len(), plan.len());
        let at = |u: &[(f64, f64)], j: usize| u[(j / step).min(u.len() - 1)];
        let ticks = (plan.len() - 1) * step;
        let (mut new, mut old) = ((0.0, 0.0), (0.0, 0.0));
        for j in 0..ticks {
            let (a, b) = (at(&shifted, j), at(&plan, j + 1));
            new = (new.0 + a.0, new.1 + a.1);
            old = (old.0 + b.0, old.1 + b.1);
        }
        prop_assert!((new.0 - old.0).abs() < 1e-9 && (new.1 - old.1).abs() < 1e-9, "{new:?} against {old:?}");
        prop_assert_eq!(shifted.last(), plan.last());
    }
}

#[test]
fn with_one_tick_per_step_the_shift_is_exact() {
    let plan = [(1.0, 0.5), (2.0, -1.0), (0.0, 2.0)];
    assert_eq!(shift_one_tick(&plan, 1), vec![(2.0, -1.0), (0.0, 2.0), (0.0, 2.0)]);
}

/// Runs the social preset with both warm starts for `ticks` closed-loop ticks among walkers and
/// returns every action, bit for bit.
fn warm_run(ticks: usize) -> Vec<(u64, u64)> {
    let map = rooms(15.0);
    let cfg = MpcConfig { warm_shift: true, warm_trust: true, ..MpcConfig::social() };
    let mut mpc = Mpc::new(cfg);
    let path = vec![P2::new(100.0, 150.0), P2::new(150.0, 500.0)];
    let (mut s, mut last, mut cursor) = (State { x: 100.0, y: 150.0, theta: 90.0 }, (0.0, 0.0), 0);
    let mut others =
        vec![(State { x: 110.0, y: 260.0, theta: -90.0 }, 1.0), (State { x: 60.0, y: 220.0, theta: 0.0 }, 1.2)];
    let mut out = Vec::new();
    for _ in 0..ticks {
        let o = social_tick(&mut mpc, &map, &path, &mut cursor, s, last, &others);
        last = o.action;
        s = unicycle_tick(s, o.action.0, o.action.1);
        for w in &mut others {
            w.0 = unicycle_tick(w.0, w.1, 0.0);
        }
        out.push((o.action.0.to_bits(), o.action.1.to_bits()));
    }
    out
}

#[test]
fn warm_starts_across_ticks_keep_the_planner_deterministic() {
    // The carried plan and trust region are state, not a clock: two runs agree to the bit.
    assert_eq!(warm_run(60), warm_run(60));
}

/// Six scenes of the jam for comparing two solver settings on the same problem: seven of its
/// people and two walking across the west room below the passage, the disc at six places.
fn each_jam_scene(mut check: impl FnMut(State, &MpcProblem<'_>)) {
    let mut spots = JAM[..7].to_vec();
    spots.extend([(200.0, 280.0, 0.0, 1.5), (330.0, 260.0, 180.0, 1.0)]);
    let map = rooms(15.0);
    let crowd = jam(&spots);
    for (i, (x, y)) in [(265.0, 300.0), (200.0, 250.0), (240.0, 230.0), (300.0, 240.0), (265.0, 200.0), (150.0, 260.0)]
        .into_iter()
        .enumerate()
    {
        let s = State { x, y, theta: 30.0 * i as f64 };
        let reference = jam_reference(s);
        check(s, &jam_problem(s, &reference, &map, &crowd));
    }
}

/// Refining each KKT solve (clarabel's iterative refinement) is off in the social preset to save
/// a quarter of the tail tick's fuel; the QPs it leaves unrefined still solve to the same plan.
#[test]
fn without_kkt_refinement_the_jams_qps_solve_to_the_same_plan() {
    let mut solved = 0;
    each_jam_scene(|s, problem| {
        let refined = Mpc::new(MpcConfig { qp_refine: true, ..MpcConfig::social() }).solve(problem);
        let plain = Mpc::new(MpcConfig { qp_refine: false, ..MpcConfig::social() }).solve(problem);
        assert_eq!((plain.status, plain.qps), (refined.status, refined.qps), "at {s:?}");
        let gap = (plain.action.0 - refined.action.0).abs().max((plain.action.1 - refined.action.1).abs());
        assert!(gap < 1e-3, "at {s:?}: {:?} unrefined against {:?} refined", plain.action, refined.action);
        solved += usize::from(matches!(plain.status, sds_planning::mpc::MpcStatus::Solved { .. }));
    });
    assert!(solved >= 3, "only {solved} of the scenes were solved by SCP, not filtered");
}

/// A looser QP tolerance (`qp_tolerance`, an option) stops clarabel's interior-point iterations
/// sooner; an SCP step needs no more, and the jam's scenes still end at nearly the same action.
#[test]
fn a_looser_qp_tolerance_solves_the_jams_qps_to_nearly_the_same_plan() {
    let (mut worst, mut moved): (f64, usize) = (0.0, 0);
    each_jam_scene(|s, problem| {
        let tight = Mpc::new(MpcConfig::social()).solve(problem);
        let loose = Mpc::new(MpcConfig { qp_tolerance: 1e-4, ..MpcConfig::social() }).solve(problem);
        assert_eq!(loose.status, tight.status, "at {s:?}");
        let gap = (loose.action.0 - tight.action.0).abs().max((loose.action.1 - tight.action.1).abs());
        worst = worst.max(gap);
        moved += usize::from(loose.action != tight.action);
    });
    assert!(worst < 0.01, "the looser tolerance moved an action by {worst}");
    // It stopped clarabel sooner, not nowhere: the actions differ in the last bits at least.
    assert!(moved >= 3, "the tolerance changed only {moved} of the actions");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Wherever a forecast puts someone, pushed out they overlap no wall and stay in the world.
    #[test]
    fn a_disc_pushed_out_of_the_walls_overlaps_none(p in free_point(), r in 1f64..20.0) {
        let map = rooms(10.0);
        let q = map.push_out(p, r);
        prop_assert!(map.nearest_wall(q).0 >= r - 1e-6, "{p:?} pushed to {q:?}, {} px from a wall", map.nearest_wall(q).0);
        // A disc already clear is left where it is.
        if map.nearest_wall(p).0 >= r {
            prop_assert_eq!(q, p);
        }
    }
}

/// A walker heading for the wall beside the west passage at 45° is forecast, straight, through
/// the wall; slid along it, the forecast keeps clear of it, keeps the move along the wall, and
/// turns into the passage where the wall ends, as the simulator would move them.
#[test]
fn a_forecast_into_the_wall_beside_a_door_slides_along_it_into_the_door() {
    let map = rooms(10.0);
    let positions: Vec<P2> = (1..=90).map(|k| P2::new(200.0 + f64::from(k), 250.0 + f64::from(k))).collect();
    let mut p = Prediction { id: 1, radius: 10.0, actions: vec![(1.4, 0.0); 90], positions: positions.clone() };
    assert!(positions.iter().any(|&q| map.nearest_wall(q).0 < 10.0), "the straight forecast runs into the wall");
    // Round the wall's end the push is radial, so the slid forecast lags the straight one a little.
    p.slide_along_walls(&map);
    for (k, q) in p.positions.iter().enumerate() {
        assert!(map.nearest_wall(*q).0 >= 10.0 - 1e-6, "tick {k}: {q:?} overlaps a wall");
        if positions[k].x < 240.0 {
            assert!((q.x - positions[k].x).abs() < 1e-9, "tick {k}: along the wall's face the move along it is kept");
        }
    }
    // Along the wall's top face at y = 290 - r, then down into the passage (x 240..290).
    assert!((p.positions[35].y - 280.0).abs() < 1e-9, "{:?}", p.positions[35]);
    let in_door = |q: &&P2| (240.0..290.0).contains(&q.x) && (290.0..310.0).contains(&q.y);
    assert!(p.positions.iter().any(|q| in_door(&q)), "through the door");
    assert!(p.positions[89].y > 310.0, "and out of it: {:?}", p.positions[89]);
}

/// A walker passing close by a robot that wants to stay put, over 90 ticks: the tick the robot
/// first moves, and the closest the walker comes.
fn close_pass(slow_margin: f64, slow_growth: f64) -> (usize, f64) {
    let map = Obstacles::new(2000.0, 2000.0, Vec::new(), 15.0);
    // Without the proxemic cost, which also moves the robot off, only the hard gap acts.
    let mut cfg = MpcConfig { proxemics: None, ..MpcConfig::social() };
    if let Some(s) = cfg.separation.as_mut() {
        (s.slow_margin, s.slow_growth) = (slow_margin, slow_growth);
    }
    let mut mpc = Mpc::new(cfg);
    let home = P2::new(1000.0, 1000.0);
    let path = vec![home, home];
    let (mut s, mut last, mut cursor) = (State { x: home.x, y: home.y, theta: 0.0 }, (0.0, 0.0), 0);
    // Walking east at 1.5 px/tick on a line 24.5 px north of the robot: alongside it in 60 ticks,
    // 4.5 px beyond contact, more than the 3 px growing to 4 px the preset keeps while moving.
    let mut others = vec![(State { x: home.x - 90.0, y: home.y + 24.5, theta: 0.0 }, 1.5)];
    let (mut first_move, mut closest) = (usize::MAX, f64::INFINITY);
    for tick in 0..90 {
        let out = social_tick(&mut mpc, &map, &path, &mut cursor, s, last, &others);
        if out.action.0.abs() > 0.05 {
            first_move = first_move.min(tick);
        }
        last = out.action;
        s = unicycle_tick(s, out.action.0, out.action.1);
        for o in &mut others {
            o.0 = unicycle_tick(o.0, o.1, 0.0);
            closest = closest.min(P2::new(s.x, s.y).distance(P2::new(o.0.x, o.0.y)));
        }
    }
    (first_move, closest)
}

#[test]
fn a_standing_robot_steps_off_a_walkers_line_sooner_with_the_slow_gap() {
    let plain = close_pass(0.0, 0.0);
    // 3 px more at the first tick and 3 px more growth: 10 px by the horizon's end, more than
    // the 4.5 px the walker will pass at, so the standing robot moves at once.
    let slow = close_pass(3.0, 3.0);
    assert!(plain.1 >= 20.0 && slow.1 >= 20.0, "a contact: {plain:?} without, {slow:?} with the slow gap");
    assert!(slow.0 + 20 <= plain.0, "the robot first moved at tick {} with the slow gap, {} without", slow.0, plain.0);
}
