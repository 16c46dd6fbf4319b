//! Axis-aligned boxes (the paper's obstacle rows `[xmin ymin zmin xmax ymax zmax]`).

use super::{TOL, Vec3};

/// An axis-aligned box with `min < max` on every axis (checked where boxes are made from input).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Corner with the smallest coordinates.
    pub min: Vec3,
    /// Corner with the largest coordinates.
    pub max: Vec3,
}

impl Aabb {
    /// Box from the paper's row form `[xmin, ymin, zmin, xmax, ymax, zmax]`.
    pub fn from_row(r: [f64; 6]) -> Self {
        Aabb {
            min: Vec3::new(r[0], r[1], r[2]),
            max: Vec3::new(r[3], r[4], r[5]),
        }
    }

    /// The row form `[xmin, ymin, zmin, xmax, ymax, zmax]`.
    pub fn to_row(&self) -> [f64; 6] {
        [
            self.min.x, self.min.y, self.min.z, self.max.x, self.max.y, self.max.z,
        ]
    }

    /// This box grown by `margin` on every face (the buffer zone).
    pub fn grown(&self, margin: f64) -> Self {
        let m = Vec3::repeat(margin);
        Aabb {
            min: self.min - m,
            max: self.max + m,
        }
    }

    /// True when `p` lies more than [`TOL`] inside every face.
    pub fn contains_interior(&self, p: &Vec3) -> bool {
        (0..3).all(|k| p[k] > self.min[k] + TOL && p[k] < self.max[k] - TOL)
    }

    /// Euclidean distance from `p` to the closed box (0 inside).
    pub fn distance(&self, p: &Vec3) -> f64 {
        let d = Vec3::from_fn(|k, _| (self.min[k] - p[k]).max(0.0).max(p[k] - self.max[k]));
        d.norm()
    }

    /// Moves `p` by `eps` away from every face it lies on (within `TOL`), so that a vertex
    /// placed on the surface ends up just outside it.
    pub fn push_out(&self, p: &Vec3, eps: f64) -> Vec3 {
        let mut q = *p;
        for k in 0..3 {
            if (p[k] - self.min[k]).abs() <= TOL {
                q[k] = self.min[k] - eps;
            } else if (p[k] - self.max[k]).abs() <= TOL {
                q[k] = self.max[k] + eps;
            }
        }
        q
    }

    /// The box centre.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::from_row([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    }

    #[test]
    fn interior_excludes_the_surface() {
        let b = unit();
        assert!(b.contains_interior(&Vec3::new(0.5, 0.5, 0.5)));
        assert!(!b.contains_interior(&Vec3::new(0.0, 0.5, 0.5)));
        assert!(!b.contains_interior(&Vec3::new(1.0, 1.0, 1.0)));
        assert!(!b.contains_interior(&Vec3::new(2.0, 0.5, 0.5)));
    }

    #[test]
    fn distance_is_zero_inside_and_euclidean_outside() {
        let b = unit();
        assert_eq!(b.distance(&Vec3::new(0.5, 0.5, 0.5)), 0.0);
        assert!((b.distance(&Vec3::new(2.0, 2.0, 0.5)) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn push_out_moves_a_corner_off_every_face() {
        let b = unit();
        let q = b.push_out(&Vec3::new(1.0, 0.0, 1.0), 0.01);
        assert_eq!(q, Vec3::new(1.01, -0.01, 1.01));
        let mid = b.push_out(&Vec3::new(0.5, 1.0, 0.3), 0.01);
        assert_eq!(mid, Vec3::new(0.5, 1.01, 0.3));
    }

    #[test]
    fn grown_adds_the_margin_to_every_face() {
        let g = unit().grown(2.0);
        assert_eq!(g.to_row(), [-2.0, -2.0, -2.0, 3.0, 3.0, 3.0]);
    }
}
