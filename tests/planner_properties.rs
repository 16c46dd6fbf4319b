//! Property tests on seeded random cities: every planned path joins start and goal exactly
//! and clears every buffered building and the ground, in both vertex modes and with both
//! algorithms. Collisions are judged by brute force over the world's boxes, not by the
//! planner's own spatial index.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use skylane::geometry::{Vec3, segment_below_ground, segment_hits_box};
use skylane::planner::{Algorithm, Planner, PlannerConfig, VertexMode};
use skylane::world::{RandomCity, random_city};

fn clear_of_everything(world: &skylane::world::World, path: &[Vec3]) -> Result<(), String> {
    let boxes = world.buffered();
    for (k, w) in path.windows(2).enumerate() {
        if segment_below_ground(&w[0], &w[1]) {
            return Err(format!("segment {k} goes below ground"));
        }
        if let Some(i) = boxes.iter().position(|b| segment_hits_box(&w[0], &w[1], b)) {
            return Err(format!(
                "segment {k} {:?}->{:?} enters building {i}",
                w[0], w[1]
            ));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn paths_join_start_and_goal_and_clear_every_building(
        seed in any::<u64>(),
        buildings in 5usize..80,
        low in prop::bool::ANY,
    ) {
        let spec = RandomCity::with_density(buildings);
        let world = random_city(seed, &spec);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let z = if low { (0.0, 30.0) } else { (20.0, 200.0) };
        let (Some(s), Some(t)) = (spec.free_point(&world, &mut rng, z), spec.free_point(&world, &mut rng, z)) else {
            return Ok(());
        };
        for algorithm in [Algorithm::Grossberg, Algorithm::Dijkstra] {
            for vertices in [VertexMode::Sections, VertexMode::Corners] {
                let cfg = PlannerConfig { algorithm, vertices, ..PlannerConfig::default() };
                let plan = Planner::new(world.clone(), cfg).plan(s, t)
                    .map_err(|e| TestCaseError::fail(format!("{algorithm:?}/{vertices:?}: {e}")))?;
                prop_assert_eq!(plan.path.first(), Some(&s));
                prop_assert_eq!(plan.path.last(), Some(&t));
                prop_assert_eq!(plan.raw_path.first(), Some(&s));
                prop_assert_eq!(plan.raw_path.last(), Some(&t));
                clear_of_everything(&world, &plan.path).map_err(TestCaseError::fail)?;
                clear_of_everything(&world, &plan.raw_path).map_err(TestCaseError::fail)?;
                prop_assert!(plan.length >= (t - s).norm() - 1e-9);
            }
        }
    }

    #[test]
    fn dijkstra_is_never_longer_than_the_network_on_the_same_roadmap(seed in any::<u64>()) {
        let spec = RandomCity::with_density(40);
        let world = random_city(seed, &spec);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (Some(s), Some(t)) = (spec.free_point(&world, &mut rng, (5.0, 60.0)), spec.free_point(&world, &mut rng, (5.0, 60.0))) else {
            return Ok(());
        };
        let raw = |algorithm| {
            let cfg = PlannerConfig { algorithm, vertices: VertexMode::Corners, shortcut: false, ..PlannerConfig::default() };
            Planner::new(world.clone(), cfg).plan(s, t).map(|p| p.length)
        };
        let (d, g) = (raw(Algorithm::Dijkstra), raw(Algorithm::Grossberg));
        prop_assert!(d.is_ok() && g.is_ok());
        if let (Ok(d), Ok(g)) = (d, g) {
            prop_assert!(d <= g + 1e-6, "dijkstra {d} > grossberg {g}");
        }
    }
}
