//! The corridor a city-scale roadmap is built in: the vertices within a horizontal distance of
//! the straight start–goal line, and visibility edges between building vertices no longer
//! than a bound (the start's and the goal's edges are unbounded). A long flight through a big
//! city then costs the buildings near its line, not the whole city: the full roadmap's size
//! grows with the square of the city's vertices, the corridor's with its length.

use super::visibility::{Roadmap, VertexSpec};
use super::{PlanStats, Planner, VertexMode};
use crate::geometry::{Aabb, Vec3};

/// A flight whose first ellipsoid holds more buildings than this is planned in a corridor.
pub const CORRIDOR_MIN_BOXES: usize = 400;
/// The first corridor's half-width (metres); each next one is [`CORRIDOR_GROWTH`] times wider.
pub const CORRIDOR_HALF_WIDTH: f64 = 150.0;
/// How much wider each next corridor is.
pub const CORRIDOR_GROWTH: f64 = 3.0;
/// The longest edge between two building vertices in a corridor (metres).
pub const CORRIDOR_MAX_EDGE: f64 = 1000.0;

/// The corridor around the start–goal line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corridor {
    /// Largest horizontal distance of a vertex from the start–goal segment (metres).
    pub half_width: f64,
    /// Longest edge between two building vertices (metres).
    pub max_edge: f64,
}

/// The start–goal segment's footprint, for distances to it.
#[derive(Debug, Clone, Copy)]
pub struct Axis {
    from: (f64, f64),
    /// Unit horizontal direction (x north, y east); zero when the goal is straight above or
    /// below the start.
    dir: (f64, f64),
    len: f64,
}

impl Axis {
    /// The footprint of the segment from `s` to `t`.
    pub fn new(s: &Vec3, t: &Vec3) -> Self {
        let (dx, dy) = (t.x - s.x, t.y - s.y);
        let len = dx.hypot(dy);
        let dir = if len > 1e-9 {
            (dx / len, dy / len)
        } else {
            (0.0, 0.0)
        };
        Axis {
            from: (s.x, s.y),
            dir,
            len,
        }
    }

    /// How far along the axis `p`'s footprint lies (metres from the start, unclamped).
    pub fn along(&self, p: &Vec3) -> f64 {
        (p.x - self.from.0) * self.dir.0 + (p.y - self.from.1) * self.dir.1
    }

    /// Horizontal distance from `(x, y)` to the segment.
    fn distance_xy(&self, x: f64, y: f64) -> f64 {
        let (px, py) = (x - self.from.0, y - self.from.1);
        let t = (px * self.dir.0 + py * self.dir.1).clamp(0.0, self.len);
        (px - t * self.dir.0).hypot(py - t * self.dir.1)
    }

    /// Horizontal distance from `p` to the segment.
    pub fn distance(&self, p: &Vec3) -> f64 {
        self.distance_xy(p.x, p.y)
    }

    /// A lower bound of the horizontal distance from any point of `b`'s footprint to the
    /// segment: 0 when the segment's footprint crosses it, else the least of the corners' and
    /// the segment ends' distances (exact for a rectangle and a segment apart).
    pub fn box_distance(&self, b: &Aabb) -> f64 {
        let end = (
            self.from.0 + self.dir.0 * self.len,
            self.from.1 + self.dir.1 * self.len,
        );
        if crosses_rect(self.from, end, b) {
            return 0.0;
        }
        let to_rect = |(x, y): (f64, f64)| {
            let dx = (b.min.x - x).max(x - b.max.x).max(0.0);
            let dy = (b.min.y - y).max(y - b.max.y).max(0.0);
            dx.hypot(dy)
        };
        let corners = [
            (b.min.x, b.min.y),
            (b.max.x, b.min.y),
            (b.max.x, b.max.y),
            (b.min.x, b.max.y),
        ];
        corners
            .iter()
            .map(|&(x, y)| self.distance_xy(x, y))
            .chain([to_rect(self.from), to_rect(end)])
            .fold(f64::INFINITY, f64::min)
    }
}

/// Whether the 2-D segment `a`–`b` meets the closed footprint of `r` (slab clipping).
fn crosses_rect(a: (f64, f64), b: (f64, f64), r: &Aabb) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, d, lo, hi) in [
        (a.0, b.0 - a.0, r.min.x, r.max.x),
        (a.1, b.1 - a.1, r.min.y, r.max.y),
    ] {
        if d.abs() < 1e-12 {
            if p < lo || p > hi {
                return false;
            }
        } else {
            let (u, v) = ((lo - p) / d, (hi - p) / d);
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
        }
    }
    t0 <= t1
}

impl Planner {
    /// Plans in corridors around the start–goal line, each [`CORRIDOR_GROWTH`] times wider,
    /// until a path is found or the corridor holds every building; the first path found stands
    /// (the network's walk is a heuristic either way, and the corridor the place it walks).
    pub(super) fn plan_in_corridors(
        &self,
        mode: VertexMode,
        s: Vec3,
        t: Vec3,
        stats: &mut PlanStats,
    ) -> Option<(Vec<Vec3>, Vec<Vec3>)> {
        let mut half_width = CORRIDOR_HALF_WIDTH.max(10.0 * self.world.buffer);
        let mut nodes = 0;
        loop {
            let spec = VertexSpec {
                mode,
                spacing: self.config.corner_spacing,
                bound: f64::INFINITY,
                corridor: Some(Corridor {
                    half_width,
                    max_edge: CORRIDOR_MAX_EDGE,
                }),
            };
            let map = Roadmap::build(&self.index, s, t, spec);
            stats.roadmaps += 1;
            if let Some((seq, _)) = self.pick(&map, stats) {
                stats.corridor = half_width;
                let seq = self.bounded_detour(&map, seq, stats);
                return Some(Self::found(&map, &seq, stats));
            }
            // Every vertex in, or none added by the last widening: a wider corridor would
            // be the same graph.
            if map.excluded == 0 || map.points().len() == nodes {
                return None;
            }
            nodes = map.points().len();
            half_width *= CORRIDOR_GROWTH;
        }
    }

    /// A free straight line is the walk's first and only move when the goal's activity (E2)
    /// is above every other neuron's, as with the paper's parameters: with them (and only
    /// then) the straight line is the plan, without a roadmap.
    pub(super) fn straight_line(
        &self,
        s: Vec3,
        t: Vec3,
        stats: &mut PlanStats,
    ) -> Option<(Vec<Vec3>, Vec<Vec3>)> {
        let paper = self.config.network == super::NetworkParams::default();
        (paper && self.index.segment_free(&s, &t)).then(|| {
            (stats.vertices, stats.edges, stats.corridor) = (2, 1, 0.0);
            (vec![s, t], Vec::new())
        })
    }

    /// Whether a flight from `s` to `t` is planned in corridors: more than
    /// [`CORRIDOR_MIN_BOXES`] buildings' centres lie inside its first ellipsoid `bound`.
    pub(super) fn city_scale(&self, s: &Vec3, t: &Vec3, bound: f64) -> bool {
        let (mid, r) = ((s + t) * 0.5, bound * 0.5);
        let boxes = self.index.boxes();
        self.index
            .ids_near((mid.x - r, mid.y - r), (mid.x + r, mid.y + r))
            .iter()
            .map(|&k| (boxes[k as usize].min + boxes[k as usize].max) * 0.5)
            .filter(|c| (s - c).norm() + (c - t).norm() <= bound)
            .count()
            > CORRIDOR_MIN_BOXES
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_box_is_never_farther_than_its_nearest_point() {
        // Sampled points of each footprint: none nearer the segment than the box's bound.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2000 {
            let mut p = || {
                Vec3::new(
                    rng.gen_range(-500.0..500.0),
                    rng.gen_range(-500.0..500.0),
                    0.0,
                )
            };
            let (s, t, c) = (p(), p(), p());
            let axis = Axis::new(&s, &t);
            let b = Aabb::from_row([c.x, c.y, 0.0, c.x + 80.0, c.y + 40.0, 10.0]);
            let bound = axis.box_distance(&b);
            let nearest = (0..=40)
                .flat_map(|i| (0..=20).map(move |j| (i, j)))
                .map(|(i, j)| axis.distance_xy(c.x + 2.0 * i as f64, c.y + 2.0 * j as f64))
                .fold(f64::INFINITY, f64::min);
            assert!(bound <= nearest + 1e-9, "{bound} > {nearest}");
            // And the bound is reached within the sampling step.
            assert!(nearest - bound <= 2.0 * 2f64.sqrt(), "{bound} vs {nearest}");
        }
    }

    #[test]
    fn a_vertical_flight_measures_from_its_footprint_point() {
        let axis = Axis::new(&Vec3::new(10.0, 10.0, 0.0), &Vec3::new(10.0, 10.0, 90.0));
        assert!((axis.distance(&Vec3::new(13.0, 14.0, 50.0)) - 5.0).abs() < 1e-12);
        assert_eq!(axis.along(&Vec3::new(99.0, -5.0, 0.0)), 0.0);
    }
}
