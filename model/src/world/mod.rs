//! The world: buildings (the paper's `E` rows) and no-fly zones, loaded from the YAML world file
//! (DESIGN.md contract) and validated. Every number is finite, every box has `min < max` on each
//! axis and `zmin >= 0`, and the buffer is non-negative; nothing unchecked leaves this module.
//!
//! May import: `geo`, `geometry`, `show`.

mod file;
mod random;
mod street_grid;

pub use file::{MAX_ORIGIN_ALT, RowError, WorldError};
pub use random::{RandomCity, random_city};
pub use street_grid::{StreetGrid, street_grid};

use crate::geometry::{Aabb, Vec3};

/// Largest coordinate magnitude accepted from a file (metres); anything beyond is a typo.
pub const MAX_COORD: f64 = 1.0e6;

/// One named or anonymous box from the world file.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Optional name from the `{name, box}` row form.
    pub name: Option<String>,
    /// The raw (unbuffered) box.
    pub bounds: Aabb,
}

/// Where the world's x = y = z = 0 is on the Earth (WGS84): x north and y east are metres on
/// the world's plane there ([`crate::geo::Plane::World`]), z metres up from `alt` (AMSL).
pub type GeoOrigin = crate::geo::GeoPoint;

/// A validated world.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Metres added to every face of every building before planning.
    pub buffer: f64,
    /// Buildings, raw (the SITL judges collisions against these).
    pub obstacles: Vec<Obstacle>,
    /// No-fly zones (used by the surveillance planner).
    pub no_fly_zones: Vec<Obstacle>,
    /// Where the world is on the Earth; `None`: in the autopilot's local frame, as it is.
    pub origin: Option<GeoOrigin>,
    /// Highest world z that may be flown (the autopilot's fence altitude limit; never from the
    /// world file); the planner keeps the buffer below it. `None`: no ceiling.
    pub ceiling: Option<f64>,
}

impl World {
    /// A world with the given buffer and raw building boxes.
    pub fn from_boxes(buffer: f64, boxes: impl IntoIterator<Item = Aabb>) -> Self {
        World {
            buffer,
            obstacles: boxes
                .into_iter()
                .map(|bounds| Obstacle { name: None, bounds })
                .collect(),
            no_fly_zones: Vec::new(),
            origin: None,
            ceiling: None,
        }
    }

    /// The buildings grown by the buffer zone, in file order.
    pub fn buffered(&self) -> Vec<Aabb> {
        self.obstacles
            .iter()
            .map(|o| o.bounds.grown(self.buffer))
            .collect()
    }

    /// Distance from `p` to the nearest raw building or the ground, and that building's index
    /// (`None` when the ground is nearest). A scan of every building: for one-off questions
    /// (nothing in the daemon or the SITL calls it per step or per message; their
    /// inside-a-building checks go through a [`crate::geometry::BoxIndex`]).
    pub fn clearance(&self, p: &Vec3) -> (f64, Option<usize>) {
        let mut best = (p.z.max(0.0), None);
        for (i, o) in self.obstacles.iter().enumerate() {
            let d = o.bounds.distance(p);
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best
    }

    /// A short label for building `i` in messages: its name, or `obstacles[i]`.
    pub fn label(&self, i: usize) -> String {
        match self.obstacles.get(i).and_then(|o| o.name.clone()) {
            Some(n) => format!("obstacles[{i}] ({n})"),
            None => format!("obstacles[{i}]"),
        }
    }
}
