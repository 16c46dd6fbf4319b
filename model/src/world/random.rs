//! Seeded random cities for tests and benchmarks: non-overlapping buffered footprints of mixed
//! heights (mostly low-rise, some mid-rise, a few towers), like a downtown grid without streets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::World;
use crate::geometry::{Aabb, Vec3};

/// How to draw a random city. Sizes in metres.
#[derive(Debug, Clone)]
pub struct RandomCity {
    /// Number of buildings wanted (fewer when they do not fit).
    pub buildings: usize,
    /// Side of the square the city fills, from (0, 0).
    pub extent: f64,
    /// Buffer written into the world.
    pub buffer: f64,
    /// Footprint side range.
    pub footprint: (f64, f64),
    /// Free gap between buffered footprints (a street a vehicle can fly along).
    pub street: f64,
}

impl RandomCity {
    /// A city of `buildings` at the density of the default demo city scaled up
    /// (100 buildings per 2 km x 2 km).
    pub fn with_density(buildings: usize) -> Self {
        let extent = 2000.0 * (buildings as f64 / 100.0).sqrt();
        RandomCity {
            buildings,
            extent: extent.max(300.0),
            buffer: 10.0,
            footprint: (30.0, 120.0),
            street: 10.0,
        }
    }

    /// A point at a random position in the city, at height `z_range`, outside every buffered
    /// building (rejection sampling; `None` if nothing free was found).
    pub fn free_point(&self, world: &World, rng: &mut ChaCha8Rng, z: (f64, f64)) -> Option<Vec3> {
        let buffered = world.buffered();
        (0..10_000).find_map(|_| {
            let p = Vec3::new(
                rng.gen_range(0.0..self.extent),
                rng.gen_range(0.0..self.extent),
                rng.gen_range(z.0..=z.1),
            );
            (!buffered.iter().any(|b| b.grown(1.0).contains_interior(&p))).then_some(p)
        })
    }
}

/// Draws a city from `spec` with the given seed; the same seed always gives the same city.
pub fn random_city(seed: u64, spec: &RandomCity) -> World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut boxes: Vec<Aabb> = Vec::with_capacity(spec.buildings);
    let keep_out = spec.buffer * 2.0 + spec.street;
    let mut attempts = 0;
    while boxes.len() < spec.buildings && attempts < spec.buildings * 200 {
        attempts += 1;
        let (lo, hi) = spec.footprint;
        let (sx, sy) = (rng.gen_range(lo..hi), rng.gen_range(lo..hi));
        let x = rng.gen_range(0.0..(spec.extent - sx).max(1.0));
        let y = rng.gen_range(0.0..(spec.extent - sy).max(1.0));
        let h = match rng.gen_range(0.0..1.0) {
            r if r < 0.7 => rng.gen_range(15.0..60.0),
            r if r < 0.95 => rng.gen_range(60.0..150.0),
            _ => rng.gen_range(150.0..300.0),
        };
        let b = Aabb::from_row([x, y, 0.0, x + sx, y + sy, h]);
        let probe = b.grown(keep_out);
        let clash = boxes.iter().any(|o| {
            probe.min.x < o.max.x
                && probe.max.x > o.min.x
                && probe.min.y < o.max.y
                && probe.max.y > o.min.y
        });
        if !clash {
            boxes.push(b);
        }
    }
    World::from_boxes(spec.buffer, boxes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_city() {
        let spec = RandomCity::with_density(50);
        assert_eq!(random_city(7, &spec), random_city(7, &spec));
        assert_ne!(random_city(7, &spec), random_city(8, &spec));
    }

    #[test]
    fn buffered_footprints_do_not_overlap() {
        let w = random_city(3, &RandomCity::with_density(100));
        assert!(w.obstacles.len() >= 90, "only {} placed", w.obstacles.len());
        let b = w.buffered();
        for i in 0..b.len() {
            for j in 0..i {
                let overlap =
                    (0..2).all(|k| b[i].min[k] < b[j].max[k] && b[i].max[k] > b[j].min[k]);
                assert!(!overlap, "{i} and {j} overlap");
            }
        }
    }

    #[test]
    fn free_points_are_outside_every_buffered_building() {
        let spec = RandomCity::with_density(100);
        let w = random_city(1, &spec);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..50 {
            let p = spec.free_point(&w, &mut rng, (5.0, 80.0)).unwrap();
            assert!(w.buffered().iter().all(|b| !b.contains_interior(&p)));
        }
    }
}
