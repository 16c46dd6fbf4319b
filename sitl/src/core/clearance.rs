//! The true track's closest approach to a raw building, measured by the core every
//! [`EVERY_STEPS`] physics steps (50 Hz) from the buildings of the grid cells near the
//! vehicle, never a scan of every box: what a weather campaign judges margins by, since the
//! telemetry carries the estimator's error. Part of `core`: imports as the core does.

use skylane_model::geometry::{BoxIndex, Vec3};

use super::{Core, Counters};

/// The closest approach is measured every this many physics steps (250 Hz / 5 = 50 Hz).
pub const EVERY_STEPS: u64 = 5;
/// Buildings farther than this from the vehicle (metres, horizontally) are not looked at:
/// a closest approach beyond it is not recorded.
pub const NEAR_M: f64 = 50.0;

/// The distance from `p` to the nearest raw building within [`NEAR_M`], if any.
pub fn nearest(buildings: &BoxIndex, p: &Vec3) -> Option<f64> {
    let lo = (p.x - NEAR_M, p.y - NEAR_M);
    let hi = (p.x + NEAR_M, p.y + NEAR_M);
    buildings
        .ids_near(lo, hi)
        .iter()
        .filter_map(|&id| buildings.boxes().get(id as usize))
        .map(|b| b.distance(p))
        .filter(|d| *d <= NEAR_M)
        .reduce(f64::min)
}

impl Core {
    /// Every [`EVERY_STEPS`] physics steps: each vehicle's true distance to the nearest raw
    /// building, kept if it is the closest approach yet.
    pub(super) fn measure_clearance(&mut self, step: u64) {
        if step % EVERY_STEPS != 0 {
            return;
        }
        for v in &self.vehicles {
            let near = nearest(&self.buildings, &v.state.pos);
            self.counters.note_clearance(near);
        }
    }
}

impl Counters {
    /// Keeps `distance` (metres) if it is the closest approach yet.
    pub fn note_clearance(&mut self, distance: Option<f64>) {
        let Some(d) = distance.filter(|d| d.is_finite()) else {
            return;
        };
        let mm = (d * 1000.0).round() as u64;
        self.closest_approach_mm = Some(self.closest_approach_mm.map_or(mm, |c| c.min(mm)));
    }

    /// The true track's closest approach to a raw building, metres (`None`: never within
    /// [`NEAR_M`]).
    pub fn closest_approach_m(&self) -> Option<f64> {
        self.closest_approach_mm.map(|mm| mm as f64 / 1000.0)
    }
}

#[cfg(test)]
mod tests {
    use skylane_model::geometry::Aabb;

    use super::*;

    #[test]
    fn the_nearest_building_is_found_and_a_far_one_is_not_recorded() {
        let b = |x: f64| Aabb::from_row([x, 0.0, 0.0, x + 10.0, 10.0, 30.0]);
        let index = BoxIndex::new(vec![b(0.0), b(100.0), b(500.0)]);
        let d = nearest(&index, &Vec3::new(30.0, 5.0, 10.0));
        assert!(d.is_some_and(|d| (d - 20.0).abs() < 1e-9), "{d:?}");
        assert_eq!(nearest(&index, &Vec3::new(300.0, 5.0, 10.0)), None);
        let mut c = Counters::default();
        c.note_clearance(None);
        c.note_clearance(d);
        c.note_clearance(Some(35.0));
        assert_eq!(c.closest_approach_m(), Some(20.0));
    }
}
