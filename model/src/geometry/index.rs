//! A uniform 2-D grid over the buffered boxes' footprints, walked cell by cell along a segment
//! (Amanatides–Woo), so that a visibility test costs the boxes near the segment, not all of
//! them. Each cell also keeps the highest box top in it: a segment above that is skipped.
//! An optional ceiling (the autopilot's fence altitude, less the buffer) blocks everything
//! above it: a segment is under it when both ends are.
//!
//! Invariant: `segment_free` answers exactly what testing every box with
//! [`segment_hits_box`] plus the ground and ceiling tests would; the grid only skips boxes
//! that cannot hit.

use super::{Aabb, Interior, Segment, TOL, Vec3, segment_below_ground};

/// Why a segment is not free.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blocker {
    /// Below the ground or above the ceiling.
    Bounds,
    /// Through the interior of the box with this id (its index in [`BoxIndex::boxes`]).
    Box(u32),
}

/// Boxes plus the grid over them.
#[derive(Debug, Clone)]
pub struct BoxIndex {
    boxes: Vec<Aabb>,
    /// Each box's [`Interior`], in the same order (what the segment tests read), then an
    /// empty one that ids past the end (such as [`NO_BOX`]) read.
    interiors: Vec<Interior>,
    origin: (f64, f64),
    cell: f64,
    /// `1 / cell`: a cell index is a product, not a division.
    per_cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Cell>,
    ceiling: f64,
}

/// No box: an id that names nothing ([`BoxIndex::hits_box`] answers false).
pub const NO_BOX: u32 = u32::MAX;

const MAX_CELLS_PER_AXIS: usize = 512;

impl BoxIndex {
    /// Indexes `boxes` (already buffered).
    pub fn new(boxes: Vec<Aabb>) -> Self {
        let mut idx = BoxIndex {
            boxes: Vec::new(),
            interiors: vec![Interior::empty()],
            origin: (0.0, 0.0),
            cell: 1.0,
            per_cell: 1.0,
            nx: 1,
            ny: 1,
            cells: vec![Cell::default()],
            ceiling: f64::INFINITY,
        };
        if boxes.is_empty() {
            return idx;
        }
        let (mut lo, mut hi) = (boxes[0].min, boxes[0].max);
        for b in &boxes {
            lo = lo.inf(&b.min);
            hi = hi.sup(&b.max);
        }
        let (w, h) = ((hi.x - lo.x).max(1.0), (hi.y - lo.y).max(1.0));
        // About two cells per box, but never below the typical footprint size.
        let mean_side = boxes
            .iter()
            .map(|b| ((b.max.x - b.min.x) + (b.max.y - b.min.y)) * 0.5)
            .sum::<f64>()
            / boxes.len() as f64;
        let by_count = (w * h / (2.0 * boxes.len() as f64)).sqrt();
        let cell = by_count
            .max(mean_side)
            .max(w.max(h) / MAX_CELLS_PER_AXIS as f64);
        idx.origin = (lo.x, lo.y);
        idx.cell = cell;
        idx.per_cell = 1.0 / cell;
        idx.nx = ((w / cell).ceil() as usize).max(1);
        idx.ny = ((h / cell).ceil() as usize).max(1);
        idx.cells = vec![Cell::default(); idx.nx * idx.ny];
        for b in boxes {
            idx.insert(b);
        }
        idx
    }

    /// The same index with nothing allowed above `z` (infinity: no ceiling).
    pub fn with_ceiling(mut self, z: f64) -> Self {
        self.ceiling = z;
        self
    }

    /// Whether `p` is above the ceiling.
    pub fn above_ceiling(&self, p: &Vec3) -> bool {
        p.z > self.ceiling + TOL
    }

    /// The indexed boxes.
    pub fn boxes(&self) -> &[Aabb] {
        &self.boxes
    }

    /// Adds one box. A box outside the grid's area is clamped into the border cells' lists so
    /// that lookups stay exact (the walk clamps the same way).
    pub fn insert(&mut self, b: Aabb) -> usize {
        let id = self.boxes.len();
        self.boxes.push(b);
        self.interiors.insert(id, Interior::of(&b));
        let (i0, j0) = self.cell_of(b.min.x, b.min.y);
        let (i1, j1) = self.cell_of(b.max.x, b.max.y);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let cell = &mut self.cells[j * self.nx + i];
                cell.ids.push(id as u32);
                cell.inside.push(self.interiors[id]);
                cell.top = cell.top.max(b.max.z);
            }
        }
        id
    }

    /// True when any indexed box's interior contains `p`, or it is above the ceiling.
    pub fn point_blocked(&self, p: &Vec3) -> bool {
        if self.above_ceiling(p) {
            return true;
        }
        self.box_containing(p).is_some()
    }

    /// The id of a box whose interior contains `p` (the first inserted when several do); the
    /// ceiling is not looked at. Costs the boxes of one grid cell, not a scan of them all.
    pub fn box_containing(&self, p: &Vec3) -> Option<usize> {
        let (i, j) = self.cell_of(p.x, p.y);
        self.cells[j * self.nx + i]
            .ids
            .iter()
            .find(|&&k| self.boxes[k as usize].contains_interior(p))
            .map(|&k| k as usize)
    }

    /// The ids, ascending, of the boxes listed in the grid cells that the rectangle from `lo`
    /// to `hi` (x, y) covers: every box whose footprint meets the rectangle, and some near it.
    pub fn ids_near(&self, lo: (f64, f64), hi: (f64, f64)) -> Vec<u32> {
        let (i0, j0) = self.cell_of(lo.0, lo.1);
        let (i1, j1) = self.cell_of(hi.0, hi.1);
        let mut ids: Vec<u32> = (j0..=j1)
            .flat_map(|j| (i0..=i1).map(move |i| j * self.nx + i))
            .filter_map(|c| self.cells.get(c))
            .flat_map(|c| c.ids.iter().copied())
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// True when the segment stays above ground, below the ceiling and outside every box
    /// interior.
    pub fn segment_free(&self, a: &Vec3, b: &Vec3) -> bool {
        self.blocker(a, b, &Segment::new(a, b)).is_none()
    }

    /// What blocks the segment `a`–`b` (`seg` is the same segment, prepared): `None` exactly
    /// when [`BoxIndex::segment_free`] is true, else the bounds or the first box found.
    pub fn blocker(&self, a: &Vec3, b: &Vec3, seg: &Segment) -> Option<Blocker> {
        if segment_below_ground(a, b) || self.above_ceiling(a) || self.above_ceiling(b) {
            return Some(Blocker::Bounds);
        }
        let mut found = None;
        self.walk(a, b, seg, |cell| {
            found = cell
                .ids
                .iter()
                .zip(&cell.inside)
                .find(|(_, inside)| seg.enters(inside))
                .map(|(&k, _)| k);
            found.is_none()
        });
        found.map(Blocker::Box)
    }

    /// Whether `seg` passes through the interior of box `id` (false for an unknown id, such
    /// as [`NO_BOX`], without a jump: it reads the trailing empty interior).
    #[inline(always)]
    pub fn hits_box(&self, seg: &Segment, id: u32) -> bool {
        let last = self.interiors.len().saturating_sub(1);
        self.interiors
            .get((id as usize).min(last))
            .is_some_and(|inside| seg.enters(inside))
    }

    fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        // Truncation is the floor for q >= 0; below 0 (or NaN) it is cell 0, as the floor
        // would clamp it (and `floor` is a libm call on baseline x86-64). Clamping before the
        // truncation gives the same cell (n - 1 is a whole number), and a u32 (n <= 513) is
        // cheaper to convert to and from than a usize. The product by `1 / cell` may round
        // differently from the quotient by a few units in the last place: for coordinates
        // within `MAX_COORD` that moves a cell boundary by far less than `TOL`, and a box's
        // interior (shrunk by `TOL`) never reaches a cell it is not listed in.
        let f = |v: f64, o: f64, n: usize| -> usize {
            let q = (v - o) * self.per_cell;
            let last = f64::from(n as u32 - 1);
            if q >= 0.0 {
                (if q < last { q } else { last }) as u32 as usize
            } else {
                0
            }
        };
        (f(x, self.origin.0, self.nx), f(y, self.origin.1, self.ny))
    }

    /// Calls `visit` with the box ids of each cell the footprint of `seg` (from `a` to `b`)
    /// crosses, skipping cells whose tallest box is below the segment there; stops when
    /// `visit` returns false.
    fn walk(&self, a: &Vec3, b: &Vec3, seg: &Segment, mut visit: impl FnMut(&Cell) -> bool) {
        let (d, inv) = (seg.direction(), seg.inverse_direction());
        let (mut i, mut j) = self.cell_of(a.x, a.y);
        let (ie, je) = self.cell_of(b.x, b.y);
        let step = |dv: f64| if dv > 0.0 { 1i64 } else { -1 };
        let (si, sj) = (step(d.x), step(d.y));
        // Parameter t at which the walk crosses the next vertical cell boundary in x and in y
        // (not before 0; a NaN, which `f64::max` would also drop, is 0).
        let next_t = |pos: f64, dir: f64, inv: f64, idx: usize, o: f64| -> f64 {
            if dir == 0.0 {
                return f64::INFINITY;
            }
            let idx = f64::from(idx as u32);
            let edge = o + (idx + if dir > 0.0 { 1.0 } else { 0.0 }) * self.cell;
            let t = (edge - pos) * inv;
            if t > 0.0 { t } else { 0.0 }
        };
        let mut tx = next_t(a.x, d.x, inv.x, i, self.origin.0);
        let mut ty = next_t(a.y, d.y, inv.y, j, self.origin.1);
        // `inv` is infinite where `d` is zero, and so is the step.
        let (dtx, dty) = (self.cell * inv.x.abs(), self.cell * inv.y.abs());
        let mut t_in = 0.0f64;
        loop {
            // Neither is NaN: plain comparisons instead of the NaN-aware `min`.
            let t_next = if tx < ty { tx } else { ty };
            // The end's cell holds the rest of the segment: all of it when the end lies
            // outside the grid, clamped into a border cell with the boxes out there.
            let last = (i, j) == (ie, je);
            let t_out = if t_next < 1.0 && !last { t_next } else { 1.0 };
            let Some(cell) = self.cells.get(j * self.nx + i) else {
                return;
            };
            // The segment's lowest point over the cell is below the tallest top: the same test
            // as `min(z_in, z_out) < top - TOL`, NaN included (`min` returns the other one).
            let below = cell.top - TOL;
            let under = (a.z + d.z * t_in < below) | (a.z + d.z * t_out < below);
            if under && !cell.ids.is_empty() && !visit(cell) {
                return;
            }
            if last || t_out >= 1.0 {
                return;
            }
            // One step in x or in y, chosen by selections rather than a jump: which axis comes
            // next is data that the branch predictor cannot learn.
            let step_x = tx < ty;
            let (ni, nj) = (
                i as i64 + if step_x { si } else { 0 },
                j as i64 + if step_x { 0 } else { sj },
            );
            // Clamped border cells: stop stepping along an axis once the walk would leave
            // the grid that way, and visit the same cell again for the stretch beyond (it
            // holds the boxes clamped into it); with neither axis left that stretch runs to
            // the segment's end (t_out = 1), and the walk stops after it.
            if ni < 0 || ni >= self.nx as i64 || nj < 0 || nj >= self.ny as i64 {
                if step_x {
                    tx = f64::INFINITY;
                } else {
                    ty = f64::INFINITY;
                }
                continue;
            }
            (i, j) = (ni as usize, nj as usize);
            t_in = t_next;
            // The step added to the axis taken and +0 to the other, by masking the bits (a
            // float selection here compiled to a jump).
            let take_x = u64::from(step_x).wrapping_neg();
            tx += f64::from_bits(dtx.to_bits() & take_x);
            ty += f64::from_bits(dty.to_bits() & !take_x);
        }
    }
}

/// One grid cell: its boxes' ids and interiors (copies side by side, read without an index
/// into the box list) and the highest top among them.
#[derive(Debug, Clone)]
struct Cell {
    ids: Vec<u32>,
    inside: Vec<Interior>,
    top: f64,
}

impl Default for Cell {
    fn default() -> Self {
        Cell {
            ids: Vec::new(),
            inside: Vec::new(),
            top: f64::NEG_INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::segment_hits_box;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random point over `xy` in x and y, 0-250 m up.
    fn random_point(rng: &mut ChaCha8Rng, xy: std::ops::Range<f64>) -> Vec3 {
        Vec3::new(
            rng.gen_range(xy.clone()),
            rng.gen_range(xy),
            rng.gen_range(0.0..250.0),
        )
    }

    fn brute(boxes: &[Aabb], a: &Vec3, b: &Vec3) -> bool {
        !segment_below_ground(a, b) && !boxes.iter().any(|x| segment_hits_box(a, b, x))
    }

    #[test]
    fn grid_agrees_with_brute_force_on_random_segments() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let boxes: Vec<Aabb> = (0..120)
            .map(|_| {
                let (x, y) = (rng.gen_range(0.0..1500.0), rng.gen_range(0.0..1500.0));
                let (w, h) = (rng.gen_range(10.0..150.0), rng.gen_range(10.0..150.0));
                let z0 = if rng.gen_bool(0.2) {
                    rng.gen_range(0.0..50.0)
                } else {
                    0.0
                };
                Aabb::from_row([x, y, z0, x + w, y + h, z0 + rng.gen_range(5.0..200.0)])
            })
            .collect();
        let idx = BoxIndex::new(boxes.clone());
        let mut disagreements = 0;
        for n in 0..20_000 {
            let a = random_point(&mut rng, -300.0..1800.0);
            // Some axis-parallel and vertical segments too.
            let b = match n % 4 {
                0 => Vec3::new(a.x, rng.gen_range(-300.0..1800.0), a.z),
                1 => Vec3::new(a.x, a.y, rng.gen_range(0.0..250.0)),
                _ => random_point(&mut rng, -300.0..1800.0),
            };
            let free = brute(&boxes, &a, &b);
            if idx.segment_free(&a, &b) != free {
                disagreements += 1;
            }
            // The blocker named is one that really blocks.
            match idx.blocker(&a, &b, &Segment::new(&a, &b)) {
                None => assert!(free),
                Some(Blocker::Bounds) => assert!(segment_below_ground(&a, &b)),
                Some(Blocker::Box(k)) => {
                    assert!(segment_hits_box(&a, &b, &boxes[k as usize]));
                    assert!(idx.hits_box(&Segment::new(&a, &b), k));
                }
            }
        }
        assert_eq!(disagreements, 0);
        // Boxes added later outside the grid's area (clamped into its border cells), with
        // segments that leave the grid on one side or both.
        let (mut idx, mut boxes) = (idx, boxes);
        for k in 0..12 {
            let (x, y) = match k % 3 {
                0 => (rng.gen_range(1700.0..2100.0), rng.gen_range(-400.0..1900.0)),
                1 => (rng.gen_range(-400.0..1900.0), rng.gen_range(-500.0..-150.0)),
                _ => (rng.gen_range(-500.0..-150.0), rng.gen_range(1700.0..2100.0)),
            };
            let b = Aabb::from_row([x, y, 0.0, x + 100.0, y + 100.0, rng.gen_range(5.0..120.0)]);
            idx.insert(b);
            boxes.push(b);
        }
        for _ in 0..20_000 {
            let (a, b) = (
                random_point(&mut rng, -600.0..2300.0),
                random_point(&mut rng, -600.0..2300.0),
            );
            assert_eq!(
                idx.segment_free(&a, &b),
                brute(&boxes, &a, &b),
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn the_boxes_near_a_rectangle_include_every_box_meeting_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let boxes: Vec<Aabb> = (0..300)
            .map(|_| {
                let (x, y) = (rng.gen_range(0.0..2000.0), rng.gen_range(0.0..2000.0));
                Aabb::from_row([x, y, 0.0, x + rng.gen_range(5.0..90.0), y + 30.0, 20.0])
            })
            .collect();
        let mut idx = BoxIndex::new(boxes.clone());
        // One outside the grid, clamped into a border cell.
        idx.insert(Aabb::from_row([2500., 2500., 0., 2510., 2510., 5.]));
        let all = idx.boxes().to_vec();
        for _ in 0..200 {
            let (x, y) = (rng.gen_range(-300.0..2600.0), rng.gen_range(-300.0..2600.0));
            let (lo, hi) = (
                (x, y),
                (x + rng.gen_range(0.0..600.0), y + rng.gen_range(0.0..600.0)),
            );
            let near = idx.ids_near(lo, hi);
            assert!(near.windows(2).all(|w| w[0] < w[1]));
            for (k, b) in all.iter().enumerate() {
                let meets =
                    b.min.x <= hi.0 && b.max.x >= lo.0 && b.min.y <= hi.1 && b.max.y >= lo.1;
                if meets {
                    assert!(near.contains(&(k as u32)), "box {k} {b:?} in {lo:?}-{hi:?}");
                }
            }
        }
    }

    #[test]
    fn empty_index_only_checks_the_ground() {
        let idx = BoxIndex::new(Vec::new());
        assert!(idx.segment_free(&Vec3::new(0., 0., 1.), &Vec3::new(5., 5., 1.)));
        assert!(!idx.segment_free(&Vec3::new(0., 0., -1.), &Vec3::new(5., 5., 1.)));
    }

    #[test]
    fn a_box_clamped_into_a_border_cell_blocks_beyond_the_grid() {
        // One cell; the second box lies outside it, clamped into it. The segment is above
        // the cell's tallest top until well past the grid's edge, where it is low enough.
        let mut idx = BoxIndex::new(vec![Aabb::from_row([0., 0., 0., 100., 100., 10.])]);
        idx.insert(Aabb::from_row([200., 0., 0., 300., 100., 50.]));
        let (a, b) = (Vec3::new(50., 50., 100.), Vec3::new(250., 50., 0.));
        assert!(segment_hits_box(&a, &b, &idx.boxes()[1]));
        assert!(!idx.segment_free(&a, &b));
        assert!(!idx.segment_free(&b, &a));
        // Diagonally out of the grid too, past both edges.
        idx.insert(Aabb::from_row([200., 200., 0., 300., 300., 50.]));
        let b = Vec3::new(250., 250., 0.);
        assert!(!idx.segment_free(&a, &b));
    }

    #[test]
    fn an_unknown_id_never_hits() {
        let mut idx = BoxIndex::new(vec![Aabb::from_row([0., 0., 0., 10., 10., 10.])]);
        let seg = Segment::new(&Vec3::new(-5., 5., 5.), &Vec3::new(15., 5., 5.));
        assert!(idx.hits_box(&seg, 0));
        assert!(!idx.hits_box(&seg, 1) && !idx.hits_box(&seg, NO_BOX));
        idx.insert(Aabb::from_row([20., 0., 0., 30., 10., 10.]));
        let seg = Segment::new(&Vec3::new(15., 5., 5.), &Vec3::new(35., 5., 5.));
        assert!(idx.hits_box(&seg, 1));
        assert!(!idx.hits_box(&seg, 0) && !idx.hits_box(&seg, 2) && !idx.hits_box(&seg, NO_BOX));
    }

    #[test]
    fn inserted_boxes_are_found() {
        let mut idx = BoxIndex::new(vec![Aabb::from_row([0., 0., 0., 10., 10., 10.])]);
        let (a, b) = (Vec3::new(40., -5., 5.), Vec3::new(40., 60., 5.));
        assert!(idx.segment_free(&a, &b));
        idx.insert(Aabb::from_row([30., 20., 0., 50., 30., 20.]));
        assert!(!idx.segment_free(&a, &b));
        assert!(idx.point_blocked(&Vec3::new(40., 25., 5.)));
        assert_eq!(idx.box_containing(&Vec3::new(40., 25., 5.)), Some(1));
        assert_eq!(idx.box_containing(&Vec3::new(40., 35., 5.)), None);
        // Outside the grid, a box clamped into a border cell is still found.
        idx.insert(Aabb::from_row([500., 500., 0., 510., 510., 10.]));
        assert_eq!(idx.box_containing(&Vec3::new(505., 505., 5.)), Some(2));
    }

    #[test]
    fn a_ceiling_blocks_points_and_segments_above_it() {
        let idx = BoxIndex::new(Vec::new()).with_ceiling(20.0);
        assert!(idx.point_blocked(&Vec3::new(0.0, 0.0, 20.5)));
        assert!(!idx.point_blocked(&Vec3::new(0.0, 0.0, 20.0)));
        let (a, b) = (Vec3::new(0.0, 0.0, 10.0), Vec3::new(100.0, 0.0, 19.0));
        assert!(idx.segment_free(&a, &b));
        assert!(!idx.segment_free(&a, &Vec3::new(100.0, 0.0, 21.0)));
    }
}
