//! Planning at city scale: the corridors against the full roadmap on street-grid cities.

use super::path::{SETTLE_WINDOW_M, greedy_walk, network_walk};
use super::visibility::{Roadmap, VertexSpec};
use super::*;
use crate::geometry::{Aabb, segment_hits_box};
use crate::world::{StreetGrid, street_grid};
use corridor::{CORRIDOR_HALF_WIDTH, CORRIDOR_MAX_EDGE, Corridor};

/// A street-grid city of about `n` buildings and the far corner of its grid.
fn city(n: usize) -> (World, Vec3) {
    let w = street_grid(1, &StreetGrid::with_buildings(n));
    let far = w
        .obstacles
        .iter()
        .fold(Vec3::zeros(), |m, o| m.sup(&o.bounds.max));
    (w, far)
}

fn full(world: &World) -> Planner {
    let config = PlannerConfig {
        corridor: false,
        ..PlannerConfig::default()
    };
    Planner::new(world.clone(), config)
}

/// Every leg clear of every buffered box (by brute force) and above the ground.
fn assert_clear(world: &World, path: &[Vec3]) {
    let boxes = world.buffered();
    for leg in path.windows(2) {
        assert!(leg[0].z >= 0.0 && leg[1].z >= 0.0, "{leg:?}");
        assert!(
            !boxes.iter().any(|b| segment_hits_box(&leg[0], &leg[1], b)),
            "{leg:?}"
        );
    }
}

#[test]
fn a_flight_across_a_city_is_planned_in_a_corridor_no_longer_than_the_full_roadmaps() {
    let (world, far) = city(2000);
    let (s, t) = (
        Vec3::new(-10., -10., 30.),
        Vec3::new(far.x + 10., far.y + 10., 30.),
    );
    let planner = Planner::new(world.clone(), PlannerConfig::default());
    let plan = planner.plan(s, t).unwrap();
    let reference = full(&world).plan(s, t).unwrap();
    assert_eq!(plan.stats.corridor, CORRIDOR_HALF_WIDTH);
    assert_eq!(reference.stats.corridor, 0.0);
    assert_clear(&world, &plan.path);
    assert!(
        plan.stats.edges * 4 < reference.stats.edges,
        "{} edges against {}",
        plan.stats.edges,
        reference.stats.edges
    );
    assert!(
        plan.length <= 1.02 * reference.length,
        "{} against {}",
        plan.length,
        reference.length
    );
    // Dijkstra, the exact reference, is never planned in a corridor.
    let dijkstra = PlannerConfig {
        algorithm: Algorithm::Dijkstra,
        ..PlannerConfig::default()
    };
    let exact = Planner::new(world.clone(), dijkstra).plan(s, t).unwrap();
    assert_eq!(exact.stats.corridor, 0.0);
    assert!(exact.length <= plan.length + 1e-6);
    // Every vertex of the corridor's roadmap lies in it.
    let axis = corridor::Axis::new(&s, &t);
    assert!(
        plan.roadmap_vertices
            .iter()
            .all(|v| axis.distance(v) <= CORRIDOR_HALF_WIDTH)
    );
}

#[test]
fn a_corridor_without_a_way_through_widens_until_it_has_one() {
    // A grid city cut by a wall 300 m tall under a 200 m ceiling, with a gap only 600 m off
    // the straight line.
    let (mut world, far) = city(2000);
    let mid = far.x * 0.5;
    let gap = far.y * 0.5 + 600.0;
    world
        .obstacles
        .retain(|o| o.bounds.max.x < mid - 30. || o.bounds.min.x > mid + 30.);
    for (y0, y1) in [(-2000.0, gap - 40.0), (gap + 40.0, far.y + 2000.0)] {
        world.obstacles.push(crate::world::Obstacle {
            name: Some("wall".into()),
            bounds: Aabb::from_row([mid - 5.0, y0, 0.0, mid + 5.0, y1, 300.0]),
        });
    }
    world.ceiling = Some(200.0);
    let (s, t) = (
        Vec3::new(-10., far.y * 0.5, 30.),
        Vec3::new(far.x + 10., far.y * 0.5, 30.),
    );
    let plan = Planner::new(world.clone(), PlannerConfig::default())
        .plan(s, t)
        .unwrap();
    assert!(plan.stats.roadmaps >= 2, "{:?}", plan.stats);
    assert!(plan.stats.corridor >= 600.0, "{:?}", plan.stats);
    assert_clear(&world, &plan.path);
    let through = plan.path.windows(2).any(|w| {
        let (a, b) = (w[0], w[1]);
        (a.x - mid) * (b.x - mid) <= 0.0 && (a.y.min(b.y) - gap).abs() < 200.0
    });
    assert!(through, "crosses the wall at its gap: {:?}", plan.path);
}

#[test]
fn a_free_straight_line_across_a_city_is_the_plan() {
    let (world, far) = city(2000);
    let (s, t) = (
        Vec3::new(-10., -10., 130.),
        Vec3::new(far.x + 10., far.y + 10., 130.),
    );
    let plan = Planner::new(world.clone(), PlannerConfig::default())
        .plan(s, t)
        .unwrap();
    assert_eq!(plan.raw_path, vec![s, t]);
    assert_eq!(plan.stats.roadmaps, 0);
    // The walk on the full roadmap goes straight to the goal too.
    let reference = full(&world).plan(s, t).unwrap();
    assert_eq!(reference.raw_path, vec![s, t]);
    assert!(reference.stats.roadmaps > 0);
}

#[test]
fn the_windowed_settles_walk_as_settling_the_whole_network_does() {
    let (world, far) = city(2000);
    let index = BoxIndex::new(world.buffered());
    let p = NetworkParams::default();
    let flights = [
        (
            Vec3::new(-10., -10., 30.),
            Vec3::new(far.x + 10., far.y + 10., 30.),
        ),
        (
            Vec3::new(far.x + 10., -10., 60.),
            Vec3::new(-10., far.y + 10., 60.),
        ),
    ];
    for (s, t) in flights {
        let spec = VertexSpec {
            mode: VertexMode::Sections,
            spacing: 0.0,
            bound: f64::INFINITY,
            corridor: Some(Corridor {
                half_width: CORRIDOR_HALF_WIDTH,
                max_edge: CORRIDOR_MAX_EDGE,
            }),
        };
        let map = Roadmap::build(&index, s, t, spec);
        // The window is a real part of the corridor, not all of it.
        let w = map.window(2, SETTLE_WINDOW_M);
        assert!(
            w.len() * 2 < map.points().len(),
            "{w:?} of {}",
            map.points().len()
        );
        let weights = grossberg::Weights::new(&map, &p);
        let mut x = vec![0.0; map.points().len()];
        weights.settle_into(&map, &p, &s, &mut x);
        let whole = greedy_walk(&map, &x, true, |at, x| {
            weights.settle_into(&map, &p, &map.points()[at], x);
        });
        let walk = network_walk(&map, &p, true, true);
        assert!(whole.as_ref().is_some_and(|q| q.len() > 10), "{whole:?}");
        assert_eq!(walk.seq, whole);
    }
}

#[test]
fn a_corridors_edges_are_exactly_its_free_pairs_within_the_edge_bound() {
    let (world, far) = city(600);
    let boxes = world.buffered();
    let index = BoxIndex::new(boxes.clone());
    let (s, t) = (
        Vec3::new(-10., 30., 40.),
        Vec3::new(far.x + 10., far.y - 30., 25.),
    );
    let corridor = Corridor {
        half_width: 80.0,
        max_edge: 250.0,
    };
    let spec = VertexSpec {
        mode: VertexMode::Sections,
        spacing: 0.0,
        bound: f64::INFINITY,
        corridor: Some(corridor),
    };
    let map = Roadmap::build(&index, s, t, spec);
    let pts = map.points();
    assert!(pts.len() > 100, "{}", pts.len());
    // The vertices are exactly every box's that is free and in the corridor.
    let planes = super::vertices::SectionPlanes::new(&s, &t);
    let axis = corridor::Axis::new(&s, &t);
    let key = |p: &Vec3| format!("{:.6},{:.6},{:.6}", p.x, p.y, p.z);
    let mut want: Vec<String> = boxes
        .iter()
        .flat_map(|b| super::vertices::box_vertices(b, VertexMode::Sections, &planes, 0.0))
        .filter(|v| !index.point_blocked(v) && axis.distance(v) <= corridor.half_width)
        .map(|v| key(&v))
        .collect();
    let mut got: Vec<String> = pts[2..].iter().map(key).collect();
    want.sort();
    got.sort();
    assert_eq!(got, want);
    assert!(map.excluded > 0);
    for i in 0..pts.len() {
        for j in (i + 1)..pts.len() {
            let near = i < 2 || (pts[i] - pts[j]).norm() <= corridor.max_edge;
            let free = pts[i].z >= 0.0
                && pts[j].z >= 0.0
                && !boxes.iter().any(|b| segment_hits_box(&pts[i], &pts[j], b));
            assert_eq!(map.has_edge(i, j), near && free, "{i}-{j}");
        }
    }
}

#[test]
fn a_walk_much_longer_than_the_corridors_shortest_path_gives_way_to_it() {
    let (world, far) = city(2000);
    let planner = Planner::new(world.clone(), PlannerConfig::default());
    let reference = full(&world);
    let corners = [
        (
            Vec3::new(-10., -10., 30.),
            Vec3::new(far.x + 10., far.y + 10., 30.),
        ),
        (
            Vec3::new(far.x + 10., -10., 30.),
            Vec3::new(-10., far.y + 10., 30.),
        ),
        (
            Vec3::new(-10., far.y * 0.5, 60.),
            Vec3::new(far.x + 10., far.y * 0.4, 60.),
        ),
    ];
    let mut kept = [0, 0];
    for (s, t) in corners.into_iter().flat_map(|(a, b)| [(a, b), (b, a)]) {
        let plan = planner.plan(s, t).unwrap();
        let d = plan.stats.walk_detour;
        assert!(d > 0.0 && plan.stats.corridor > 0.0, "{:?}", plan.stats);
        let over = d > 1.0 + detour::CORRIDOR_DETOUR_LIMIT;
        assert_eq!(plan.stats.detour_fallback, over, "{:?}", plan.stats);
        kept[usize::from(over)] += 1;
        assert_clear(&world, &plan.path);
        let full_plan = reference.plan(s, t).unwrap();
        assert!(
            plan.length <= 1.02 * full_plan.length,
            "{} against {} ({:?})",
            plan.length,
            full_plan.length,
            plan.stats
        );
    }
    // Both ways out of the check are taken on these flights.
    assert!(kept[0] > 0 && kept[1] > 0, "{kept:?}");
}
