//! Seeded street-grid cities, like an imported downtown: square blocks of varied sizes between
//! streets of varied widths, each block cut into 2 x 3 lots of varied sizes, one building a
//! lot (a few lots left empty, as parks and car parks are), heights 8-120 m, mostly low-rise
//! with some towers. For benchmarks and tests at city scale.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::World;
use crate::geometry::Aabb;

/// How to draw a street-grid city. Sizes in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct StreetGrid {
    /// About how many buildings (the grid is the smallest square of blocks that holds them).
    pub buildings: usize,
    /// Block side range (each row and column of blocks draws its own).
    pub block: (f64, f64),
    /// Street widths drawn from (each street between two rows or columns of blocks draws one).
    pub streets: [f64; 3],
    /// Building height range.
    pub height: (f64, f64),
    /// Buffer written into the world.
    pub buffer: f64,
}

impl StreetGrid {
    /// About `buildings` buildings on ~100 m blocks between 15-30 m streets, buffer 5 m.
    pub fn with_buildings(buildings: usize) -> Self {
        StreetGrid {
            buildings,
            block: (80.0, 120.0),
            streets: [15.0, 20.0, 30.0],
            height: (8.0, 120.0),
            buffer: 5.0,
        }
    }

    /// Blocks along each side of the square grid.
    fn blocks_per_side(&self) -> usize {
        let blocks = self.buildings.div_ceil(LOTS_PER_BLOCK) as f64 / (1.0 - EMPTY_LOT);
        (blocks.sqrt().ceil() as usize).max(1)
    }
}

/// Lots a block is cut into: 2 along x, 3 along y.
const LOTS: (usize, usize) = (2, 3);
const LOTS_PER_BLOCK: usize = LOTS.0 * LOTS.1;
/// Share of lots without a building.
const EMPTY_LOT: f64 = 0.04;

/// Draws the city of `spec` with `seed`: the same seed always gives the same city. The first
/// block's corner is at (0, 0); the city extends in +x and +y.
pub fn street_grid(seed: u64, spec: &StreetGrid) -> World {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = spec.blocks_per_side();
    let xs = block_edges(&mut rng, spec, n);
    let ys = block_edges(&mut rng, spec, n);
    let mut boxes = Vec::with_capacity(spec.buildings + n);
    for &(x0, x1) in &xs {
        for &(y0, y1) in &ys {
            let cut_x = cuts(&mut rng, x0, x1, LOTS.0);
            let cut_y = cuts(&mut rng, y0, y1, LOTS.1);
            for wx in cut_x.windows(2) {
                for wy in cut_y.windows(2) {
                    if rng.gen_bool(EMPTY_LOT) {
                        continue;
                    }
                    // Setbacks from the lot's sides: 0-4 m, so neighbours stand apart or abut.
                    let mut set = || rng.gen_range(0.0..4.0);
                    let (bx0, bx1) = (wx[0] + set(), wx[1] - set());
                    let (by0, by1) = (wy[0] + set(), wy[1] - set());
                    let h = height(&mut rng, spec.height);
                    boxes.push(Aabb::from_row([bx0, by0, 0.0, bx1, by1, h]));
                }
            }
        }
    }
    World::from_boxes(spec.buffer, boxes)
}

/// The `n` blocks' spans along one axis, from 0, with a street after each.
fn block_edges(rng: &mut ChaCha8Rng, spec: &StreetGrid, n: usize) -> Vec<(f64, f64)> {
    let mut at = 0.0;
    (0..n)
        .map(|_| {
            let side = rng.gen_range(spec.block.0..=spec.block.1);
            let span = (at, at + side);
            at += side + spec.streets[rng.gen_range(0..spec.streets.len())];
            span
        })
        .collect()
}

/// `parts + 1` cut positions from `lo` to `hi`, each part 60-140 % of an even share.
fn cuts(rng: &mut ChaCha8Rng, lo: f64, hi: f64, parts: usize) -> Vec<f64> {
    let weights: Vec<f64> = (0..parts).map(|_| rng.gen_range(0.6..1.4)).collect();
    let total: f64 = weights.iter().sum();
    let mut at = lo;
    let mut out = vec![lo];
    for w in &weights {
        at += (hi - lo) * w / total;
        out.push(at);
    }
    out[parts] = hi;
    out
}

/// Mostly low-rise, some mid-rise, a few towers: the cube of a uniform draw over the range.
fn height(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    let u: f64 = rng.gen_range(0.0..1.0);
    lo + (hi - lo) * u * u * u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_has_about_the_buildings_asked_for_and_is_seeded() {
        for n in [500, 2000, 8000] {
            let w = street_grid(1, &StreetGrid::with_buildings(n));
            let got = w.obstacles.len();
            assert!(
                got as f64 > 0.95 * n as f64 && (got as f64) < 1.2 * n as f64,
                "{n}: {got}"
            );
        }
        let spec = StreetGrid::with_buildings(300);
        assert_eq!(street_grid(4, &spec), street_grid(4, &spec));
        assert_ne!(street_grid(4, &spec), street_grid(5, &spec));
    }

    #[test]
    fn buildings_stay_in_their_lots_within_the_height_range() {
        let spec = StreetGrid::with_buildings(600);
        let w = street_grid(2, &spec);
        for o in &w.obstacles {
            let b = o.bounds;
            assert!(b.min.x < b.max.x && b.min.y < b.max.y, "{b:?}");
            assert!(b.min.z == 0.0 && (8.0..=120.0).contains(&b.max.z), "{b:?}");
            assert!(b.min.x >= 0.0 && b.min.y >= 0.0, "{b:?}");
        }
        let tall = w
            .obstacles
            .iter()
            .map(|o| o.bounds.max.y)
            .fold(0.0, f64::max);
        assert!(tall > 1000.0, "{tall}");
        let lows: Vec<f64> = w.obstacles.iter().map(|o| o.bounds.max.z).collect();
        let low = lows.iter().filter(|&&h| h < 30.0).count();
        assert!(
            low * 2 > lows.len(),
            "mostly low-rise: {low} of {}",
            lows.len()
        );
        assert!(lows.iter().any(|&h| h > 90.0), "some towers");
    }
}
