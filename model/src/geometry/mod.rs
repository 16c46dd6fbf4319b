//! Pure 3-D geometry: points, axis-aligned boxes and the one segment-versus-box test that the
//! whole planner relies on. Frame: x north, y east, z up (metres); the ground is z = 0.
//!
//! May import: nothing else of the crate (the bottom layer).

mod aabb;
pub mod index;
mod segment;

pub use aabb::Aabb;
pub use index::BoxIndex;
pub use segment::{
    Interior, Segment, point_segment_distance, segment_below_ground, segment_hits_box,
};

/// A point or vector in the local frame (x north, y east, z up), metres.
pub type Vec3 = nalgebra::Vector3<f64>;

/// The one geometric tolerance (metres). A point counts as inside a box only when it is more
/// than `TOL` inside every face, so segments along a face, or through a vertex on it, are free.
pub const TOL: f64 = 1e-6;
