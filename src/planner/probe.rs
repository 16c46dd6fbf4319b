//! [`Probe`]: a segment prepared for many box tests, with the slab test of
//! [`crate::geometry::Segment`] operation for operation (so the same answer, bit for bit), but
//! always inlined: the grid walk's loop then keeps its floating-point state in registers, where
//! a call (which may clobber every vector register) made it spill and reload that state around
//! each box test.

use crate::geometry::{Aabb, TOL, Vec3};

/// A segment prepared for many box tests (its direction's inverse computed once).
#[derive(Debug, Clone, Copy)]
pub struct Probe {
    a: Vec3,
    d: Vec3,
    inv: Vec3,
}

impl Probe {
    /// The segment from `a` to `b`.
    #[inline(always)]
    pub fn new(a: &Vec3, b: &Vec3) -> Self {
        let d = b - a;
        Probe {
            a: *a,
            d,
            inv: Vec3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z),
        }
    }

    /// Whether the segment passes through the interior of `bx`: exactly
    /// [`crate::geometry::segment_hits_box`] (the slabs x, y, z in turn, each narrowing the
    /// parameter interval from `(0, 1)`).
    #[inline(always)]
    pub fn hits(&self, bx: &Aabb) -> bool {
        let (a, d, inv) = (&self.a, &self.d, &self.inv);
        let mut t = (0.0f64, 1.0f64);
        slab(a.x, d.x, inv.x, bx.min.x + TOL, bx.max.x - TOL, &mut t)
            && slab(a.y, d.y, inv.y, bx.min.y + TOL, bx.max.y - TOL, &mut t)
            && slab(a.z, d.z, inv.z, bx.min.z + TOL, bx.max.z - TOL, &mut t)
            // A zero-length segment got here only with its point inside on every axis.
            && (*d == Vec3::zeros() || t.0 < t.1)
    }
}

/// One axis: narrows `t` to where `a + s d` is strictly between `lo` and `hi`; false when
/// nothing is left (or, for `d = 0`, when `a` is not strictly between them).
#[inline(always)]
fn slab(a: f64, d: f64, inv: f64, lo: f64, hi: f64, t: &mut (f64, f64)) -> bool {
    if d == 0.0 {
        return !(a <= lo || a >= hi);
    }
    let (ta, tb) = ((lo - a) * inv, (hi - a) * inv);
    t.0 = t.0.max(ta.min(tb));
    t.1 = t.1.min(ta.max(tb));
    t.0 < t.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::segment_hits_box;

    #[test]
    fn the_probe_answers_as_the_geometry_test() {
        // A coarse lattice, so that faces, edges, vertices, axis-parallel and zero-length
        // segments all occur, plus tiny, huge and non-finite directions.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n) as f64
        };
        let boxes = [
            Aabb::from_row([0.0, 0.0, 0.0, 10.0, 10.0, 10.0]),
            Aabb::from_row([2.5, 0.0, -5.0, 5.0, 7.5, 2.5]),
        ];
        let specials = [1e-310, -1e-310, 1e-7, 1e300, f64::NAN, f64::INFINITY];
        for n in 0..100_000 {
            let mut p = || {
                Vec3::new(
                    next(9) * 2.5 - 5.0,
                    next(9) * 2.5 - 5.0,
                    next(9) * 2.5 - 5.0,
                )
            };
            let a = p();
            let mut b = if n % 3 == 0 { a } else { p() };
            if n % 5 == 0 {
                b[(n / 5) % 3] = a[(n / 5) % 3] + specials[(n / 15) % specials.len()];
            }
            let probe = Probe::new(&a, &b);
            for bx in &boxes {
                assert_eq!(probe.hits(bx), segment_hits_box(&a, &b, bx), "{a:?} {b:?}");
            }
        }
    }
}
