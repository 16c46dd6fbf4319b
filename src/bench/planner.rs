//! Planner benchmarks: planning time on seeded random cities, path quality against a
//! near-optimal reference.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Summary, summarize};
use crate::geometry::Vec3;
use crate::planner::{Algorithm, Planner, PlannerConfig, VertexMode};
use crate::world::{RandomCity, World, random_city};

/// One random planning problem: a city and a start/goal pair across it.
pub struct Case {
    /// The city.
    pub world: World,
    /// Start.
    pub start: Vec3,
    /// Goal.
    pub goal: Vec3,
}

/// `count` cases on cities of `buildings`, from `seed`: start and goal at heights in `z`, at
/// least half the city's side apart.
pub fn cases(seed: u64, buildings: usize, count: usize, z: (f64, f64)) -> Vec<Case> {
    let spec = RandomCity::with_density(buildings);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut k = 0;
    while out.len() < count && k < count * 20 {
        let world = random_city(seed.wrapping_mul(1000).wrapping_add(k as u64), &spec);
        k += 1;
        let (Some(start), Some(goal)) = (
            spec.free_point(&world, &mut rng, z),
            spec.free_point(&world, &mut rng, z),
        ) else {
            continue;
        };
        if (goal - start).norm() >= 0.5 * spec.extent {
            out.push(Case { world, start, goal });
        }
    }
    out
}

fn config(algorithm: Algorithm, vertices: VertexMode, spacing: f64) -> PlannerConfig {
    PlannerConfig {
        algorithm,
        vertices,
        corner_spacing: spacing,
        ..PlannerConfig::default()
    }
}

/// Planning time (microseconds) of the default planner (Grossberg, sections) over `cases`;
/// index construction included, as a replan after a world change pays it.
pub fn plan_times(cases: &[Case]) -> Summary {
    let mut t: Vec<f64> = cases
        .iter()
        .filter_map(|c| {
            let started = Instant::now();
            let planner = Planner::new(c.world.clone(), PlannerConfig::default());
            let ok = planner.plan(c.start, c.goal).is_ok();
            ok.then(|| started.elapsed().as_secs_f64() * 1e6)
        })
        .collect();
    summarize(&mut t)
}

/// Path length of each configuration relative to the near-optimal reference (Dijkstra on
/// corners with 10 m edge points, shortcut).
pub fn quality(cases: &[Case]) -> serde_json::Value {
    let reference = config(Algorithm::Dijkstra, VertexMode::Corners, 10.0);
    let variants = [
        (
            "grossberg_sections",
            config(Algorithm::Grossberg, VertexMode::Sections, 50.0),
        ),
        (
            "grossberg_corners",
            config(Algorithm::Grossberg, VertexMode::Corners, 50.0),
        ),
        (
            "dijkstra_sections",
            config(Algorithm::Dijkstra, VertexMode::Sections, 50.0),
        ),
        (
            "dijkstra_corners",
            config(Algorithm::Dijkstra, VertexMode::Corners, 50.0),
        ),
    ];
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); variants.len()];
    let mut fallbacks = vec![0usize; variants.len()];
    for c in cases {
        let Ok(best) = Planner::new(c.world.clone(), reference.clone()).plan(c.start, c.goal)
        else {
            continue;
        };
        for (k, (_, cfg)) in variants.iter().enumerate() {
            if let Ok(p) = Planner::new(c.world.clone(), cfg.clone()).plan(c.start, c.goal) {
                ratios[k].push(p.length / best.length);
                fallbacks[k] += usize::from(p.stats.fallback || p.stats.vertex_fallback);
            }
        }
    }
    let mut out = serde_json::Map::new();
    for (k, (name, _)) in variants.iter().enumerate() {
        let s = summarize(&mut ratios[k]);
        out.insert(
            name.to_string(),
            serde_json::json!({"length_ratio": s, "fallbacks": fallbacks[k]}),
        );
    }
    out.insert(
        "reference".into(),
        serde_json::json!("dijkstra/corners, 10 m edge points, shortcut"),
    );
    serde_json::Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_reproducible_and_far_apart() {
        let a = cases(4, 30, 3, (10.0, 60.0));
        let b = cases(4, 30, 3, (10.0, 60.0));
        assert_eq!(a.len(), 3);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!((x.start, x.goal), (y.start, y.goal));
            assert!((x.goal - x.start).norm() > 500.0);
        }
    }
}
