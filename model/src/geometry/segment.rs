//! The segment-versus-box test (slab method) and the ground test.
//!
//! Invariant: a segment is blocked by a box only when some stretch of positive length lies
//! strictly inside the box shrunk by [`TOL`] on every face. Segments along a face, along an edge
//! or through a vertex on the surface are therefore free; a segment through the interior is not.

use super::{Aabb, TOL, Vec3};

/// True when the segment `a`–`b` passes through the interior of `bx` (see the module invariant).
/// A zero-length segment is blocked only when its point is inside.
pub fn segment_hits_box(a: &Vec3, b: &Vec3, bx: &Aabb) -> bool {
    Segment::new(a, b).hits(bx)
}

/// A segment prepared for many box tests (its direction's inverse computed once).
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    a: Vec3,
    d: Vec3,
    inv: Vec3,
}

impl Segment {
    /// The segment from `a` to `b`.
    pub fn new(a: &Vec3, b: &Vec3) -> Self {
        let d = b - a;
        Segment {
            a: *a,
            d,
            inv: d.map(|c| 1.0 / c),
        }
    }

    /// See [`segment_hits_box`].
    pub fn hits(&self, bx: &Aabb) -> bool {
        let (a, d) = (&self.a, &self.d);
        let mut t0 = 0.0f64;
        let mut t1 = 1.0f64;
        for k in 0..3 {
            let lo = bx.min[k] + TOL;
            let hi = bx.max[k] - TOL;
            if d[k] == 0.0 {
                if a[k] <= lo || a[k] >= hi {
                    return false;
                }
                continue;
            }
            let (ta, tb) = ((lo - a[k]) * self.inv[k], (hi - a[k]) * self.inv[k]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
            if t0 >= t1 {
                return false;
            }
        }
        // A zero-length segment got here only with its point inside on every axis.
        *d == Vec3::zeros() || t0 < t1
    }
}

/// True when any part of the segment is below the ground (z < -TOL). The segment is straight,
/// so its lowest point is an endpoint.
pub fn segment_below_ground(a: &Vec3, b: &Vec3) -> bool {
    a.z < -TOL || b.z < -TOL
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
}
