//! The segment-versus-box test (slab method) and the ground test.
//!
//! Invariant: a segment is blocked by a box only when some stretch of positive length lies
//! strictly inside the box shrunk by [`TOL`] on every face. Segments along a face, along an edge
//! or through a vertex on the surface are therefore free; a segment through the interior is not.

use super::{Aabb, TOL, Vec3};

/// True when the segment `a`–`b` passes through the interior of `bx` (see the module invariant).
/// A zero-length segment is blocked only when its point is inside.
pub fn segment_hits_box(a: &Vec3, b: &Vec3, bx: &Aabb) -> bool {
    Segment::new(a, b).enters(&Interior::of(bx))
}

/// The open interior of a box: the box shrunk by [`TOL`] on every face, made once for the
/// many segments tested against it. A box thinner than `2 TOL` on some axis has none: its
/// bounds are NaN, which every test reads as empty.
#[derive(Debug, Clone, Copy)]
pub struct Interior {
    lo: Vec3,
    hi: Vec3,
}

impl Interior {
    /// The interior of `bx`.
    pub fn of(bx: &Aabb) -> Self {
        let (lo, hi) = (bx.min.add_scalar(TOL), bx.max.add_scalar(-TOL));
        if (0..3).all(|k| lo[k] < hi[k]) {
            Interior { lo, hi }
        } else {
            Interior::empty()
        }
    }

    /// No interior at all: no segment enters it.
    pub fn empty() -> Self {
        let nan = Vec3::repeat(f64::NAN);
        Interior { lo: nan, hi: nan }
    }

    /// Whether there is no interior.
    fn is_empty(&self) -> bool {
        self.lo.x.is_nan()
    }
}

/// A segment prepared for many box tests (its direction's inverse computed once).
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    a: Vec3,
    d: Vec3,
    inv: Vec3,
    /// Every coordinate of `a` and `d` is finite: [`Segment::enters`] may take the
    /// branch-free test (see [`Segment::enters_finite`]).
    finite: bool,
}

impl Segment {
    /// The segment from `a` to `b`.
    #[inline(always)]
    pub fn new(a: &Vec3, b: &Vec3) -> Self {
        let d = b - a;
        Segment {
            a: *a,
            d,
            inv: Vec3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z),
            // `c * 0` is 0 for a finite c and NaN otherwise, and `d` is finite only when
            // both ends are (an infinite or NaN coordinate makes that of `d` one too).
            finite: d.x * 0.0 + d.y * 0.0 + d.z * 0.0 == 0.0,
        }
    }

    /// `b - a`.
    pub fn direction(&self) -> &Vec3 {
        &self.d
    }

    /// `1 / (b - a)` per axis (infinite where the segment does not move).
    pub fn inverse_direction(&self) -> &Vec3 {
        &self.inv
    }

    /// See [`segment_hits_box`]; `inside` is the box's [`Interior`]. Always inlined: the
    /// planner calls it millions of times from its grid walk, whose loop then keeps its
    /// floating-point state in registers, where a call (which may clobber every vector
    /// register) made it spill and reload that state around each box test.
    #[inline(always)]
    pub fn enters(&self, inside: &Interior) -> bool {
        if self.finite {
            self.enters_finite(inside)
        } else {
            self.enters_by_slabs(inside)
        }
    }

    /// [`Segment::enters`] for a finite segment, without a data-dependent branch: the three
    /// slabs' intervals are all computed and intersected with `(0, 1)` by `min`/`max`
    /// selections, so the outcome costs no mispredicted jump (the early exits of
    /// [`Segment::enters_by_slabs`] cost about a third of a plan's time in mispredictions).
    ///
    /// The same answer: with finite coordinates a product is NaN only as `0 * inf`, on an
    /// axis where `d` is zero (or subnormal) and the point lies on the shrunk face, which is
    /// not strictly inside, so NaN answers false as the slab-by-slab test does (and NaN
    /// bounds, an empty interior, do the same). A zero `d` axis otherwise gives
    /// `(-inf, inf)` when the point is strictly between the bounds and an empty interval
    /// when it is not: the strict test of that axis.
    #[inline(always)]
    fn enters_finite(&self, inside: &Interior) -> bool {
        let (a, inv) = (&self.a, &self.inv);
        let (mut t0, mut t1, mut nan) = (0.0f64, 1.0f64, false);
        for k in 0..3 {
            let ta = (inside.lo[k] - a[k]) * inv[k];
            let tb = (inside.hi[k] - a[k]) * inv[k];
            nan |= ta.is_nan() | tb.is_nan();
            let (near, far) = if ta < tb { (ta, tb) } else { (tb, ta) };
            t0 = if near > t0 { near } else { t0 };
            t1 = if far < t1 { far } else { t1 };
        }
        !nan & (t0 < t1)
    }

    /// The slab test one axis at a time with early exits; any coordinates.
    #[inline(always)]
    fn enters_by_slabs(&self, inside: &Interior) -> bool {
        let (a, d, inv) = (&self.a, &self.d, &self.inv);
        let (lo, hi) = (&inside.lo, &inside.hi);
        let mut t = (0.0f64, 1.0f64);
        !inside.is_empty()
            && slab(a.x, d.x, inv.x, lo.x, hi.x, &mut t)
            && slab(a.y, d.y, inv.y, lo.y, hi.y, &mut t)
            && slab(a.z, d.z, inv.z, lo.z, hi.z, &mut t)
            // A zero-length segment got here only with its point inside on every axis.
            && (*d == Vec3::zeros() || t.0 < t.1)
    }
}

/// One axis of the slab test: narrows `t` to where `a + s d` is strictly between `lo` and `hi`;
/// false when nothing is left (or, for `d = 0`, when `a` is not strictly between them).
///
/// `t` is never NaN (it starts at `(0, 1)` and `f64::max`/`min` keep the non-NaN side), so
/// when neither `ta` nor `tb` is NaN, plain comparisons give the same numbers as
/// `f64::max`/`min` (up to the sign of a zero, which no comparison sees) in one instruction
/// each instead of a NaN-aware sequence; a NaN (`inv` infinite for a subnormal `d`, or
/// non-finite coordinates) takes the `f64::max`/`min` path.
#[inline(always)]
fn slab(a: f64, d: f64, inv: f64, lo: f64, hi: f64, t: &mut (f64, f64)) -> bool {
    if d == 0.0 {
        return !(a <= lo || a >= hi);
    }
    let (ta, tb) = ((lo - a) * inv, (hi - a) * inv);
    if ta.is_nan() || tb.is_nan() {
        t.0 = t.0.max(ta.min(tb));
        t.1 = t.1.min(ta.max(tb));
    } else {
        let (near, far) = if ta < tb { (ta, tb) } else { (tb, ta) };
        if near > t.0 {
            t.0 = near;
        }
        if far < t.1 {
            t.1 = far;
        }
    }
    t.0 < t.1
}

/// True when any part of the segment is below the ground (z < -TOL). The segment is straight,
/// so its lowest point is an endpoint.
pub fn segment_below_ground(a: &Vec3, b: &Vec3) -> bool {
    a.z < -TOL || b.z < -TOL
}

/// Distance from `p` to the segment `a`-`b` (to `a` when the segment is a point).
pub fn point_segment_distance(p: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
    let d = b - a;
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + d * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Aabb {
        Aabb::from_row([0.0, 0.0, 0.0, 10.0, 10.0, 10.0])
    }

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z)
    }

    #[test]
    fn through_the_interior_is_blocked() {
        assert!(segment_hits_box(
            &v(-5.0, 5.0, 5.0),
            &v(15.0, 5.0, 5.0),
            &cube()
        ));
        assert!(segment_hits_box(
            &v(-1.0, -1.0, -1.0),
            &v(11.0, 11.0, 11.0),
            &cube()
        ));
    }

    #[test]
    fn along_a_face_is_free() {
        assert!(!segment_hits_box(
            &v(-5.0, 0.0, 5.0),
            &v(15.0, 0.0, 5.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(-5.0, 3.0, 10.0),
            &v(15.0, 7.0, 10.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(2.0, 2.0, 10.0),
            &v(8.0, 8.0, 10.0),
            &cube()
        ));
    }

    #[test]
    fn along_or_through_an_edge_is_free() {
        assert!(!segment_hits_box(
            &v(-5.0, 0.0, 10.0),
            &v(15.0, 0.0, 10.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(-5.0, 5.0, 10.0),
            &v(5.0, -5.0, 10.0),
            &cube()
        ));
    }

    #[test]
    fn through_a_vertex_is_free() {
        assert!(!segment_hits_box(
            &v(-5.0, -5.0, -5.0),
            &v(0.0, 0.0, 0.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(-5.0, 5.0, 15.0),
            &v(5.0, -5.0, 5.0),
            &cube()
        ));
    }

    #[test]
    fn axis_parallel_segments() {
        assert!(segment_hits_box(
            &v(5.0, 5.0, -1.0),
            &v(5.0, 5.0, 20.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(12.0, 5.0, -1.0),
            &v(12.0, 5.0, 20.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(5.0, 5.0, 11.0),
            &v(5.0, 5.0, 20.0),
            &cube()
        ));
        // ends on the face: touching is not entering
        assert!(!segment_hits_box(
            &v(5.0, 5.0, 20.0),
            &v(5.0, 5.0, 10.0),
            &cube()
        ));
    }

    #[test]
    fn ending_inside_is_blocked() {
        assert!(segment_hits_box(
            &v(5.0, 5.0, 20.0),
            &v(5.0, 5.0, 9.0),
            &cube()
        ));
    }

    #[test]
    fn zero_length_segment() {
        assert!(segment_hits_box(
            &v(5.0, 5.0, 5.0),
            &v(5.0, 5.0, 5.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(10.0, 5.0, 5.0),
            &v(10.0, 5.0, 5.0),
            &cube()
        ));
        assert!(!segment_hits_box(
            &v(50.0, 5.0, 5.0),
            &v(50.0, 5.0, 5.0),
            &cube()
        ));
    }

    #[test]
    fn ground_test_uses_the_endpoints() {
        assert!(!segment_below_ground(&v(0.0, 0.0, 0.0), &v(1.0, 1.0, 5.0)));
        assert!(segment_below_ground(&v(0.0, 0.0, -0.1), &v(1.0, 1.0, 5.0)));
    }

    #[test]
    fn the_slab_shortcut_answers_as_the_nan_aware_min_and_max() {
        // The slab test as it was, with `f64::max`/`min` throughout.
        let reference = |a: &Vec3, b: &Vec3, bx: &Aabb| {
            let d = b - a;
            let inv = Vec3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
            let mut t = (0.0f64, 1.0f64);
            for k in 0..3 {
                let (lo, hi) = (bx.min[k] + TOL, bx.max[k] - TOL);
                if d[k] == 0.0 {
                    if a[k] <= lo || a[k] >= hi {
                        return false;
                    }
                    continue;
                }
                let (ta, tb) = ((lo - a[k]) * inv[k], (hi - a[k]) * inv[k]);
                t.0 = t.0.max(ta.min(tb));
                t.1 = t.1.min(ta.max(tb));
                if t.0 >= t.1 {
                    return false;
                }
            }
            d == Vec3::zeros() || t.0 < t.1
        };
        // Ordinary, on-face (of the box and of the box shrunk by TOL), subnormal-direction
        // (infinite inverse) and non-finite values: the finite ones take the branch-free test.
        let vals = [
            -5.0,
            0.0,
            TOL,
            10.0 - TOL,
            1e-310,
            2e-310,
            5.0,
            10.0,
            15.0,
            f64::INFINITY,
            f64::NAN,
        ];
        let bx = cube();
        let mut n = 0;
        for &x0 in &vals {
            for &x1 in &vals {
                for &y in &[5.0, 1e-310, 10.0] {
                    for (a, b) in [
                        (v(x0, y, 5.0), v(x1, 5.0, 5.0)),
                        (v(5.0, x0, y), v(y, x1, 5.0)),
                        (v(y, 5.0, x0), v(5.0, 1e-310, x1)),
                    ] {
                        assert_eq!(segment_hits_box(&a, &b, &bx), reference(&a, &b, &bx));
                        n += 1;
                    }
                }
            }
        }
        assert_eq!(n, 1089);
    }

    #[test]
    fn a_box_thinner_than_twice_the_tolerance_has_no_interior() {
        let sliver = Aabb::from_row([0.0, 0.0, 0.0, 10.0, 1e-6, 10.0]);
        assert!(!segment_hits_box(
            &v(5.0, -5.0, 5.0),
            &v(5.0, 5.0, 5.0),
            &sliver
        ));
        assert!(!segment_hits_box(
            &v(-5.0, 5e-7, 5.0),
            &v(15.0, 5e-7, 5.0),
            &sliver
        ));
    }

    #[test]
    fn a_point_is_measured_to_the_nearest_point_of_the_segment() {
        let (a, b) = (Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0));
        let d = |x, y| point_segment_distance(&Vec3::new(x, y, 0.0), &a, &b);
        assert!((d(5.0, 3.0) - 3.0).abs() < 1e-12);
        assert!((d(-3.0, 4.0) - 5.0).abs() < 1e-12);
        assert!((d(13.0, 4.0) - 5.0).abs() < 1e-12);
        let on_a_point = point_segment_distance(&Vec3::new(0.0, 2.0, 0.0), &a, &a);
        assert!((on_a_point - 2.0).abs() < 1e-12);
    }
}
