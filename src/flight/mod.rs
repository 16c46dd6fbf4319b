//! Flight plans: what to fly ([`Scenario`]), the plan made for it ([`FlightPlan`], by
//! [`prepare`]), and when a vehicle has arrived ([`arrived`]). Pure: no clock, no I/O. The
//! offline closed loop (`sim`), the daemon's planner task and the vehicle-control core all take
//! their plans and their arrival rule from here.
//!
//! May import: `mpc` (the reference), `planner` and the model crate.

mod plan;

pub use plan::{
    FlightError, FlightPlan, Prepared, check_goal, fixed_wing_clearance, planning_buffer, prepare,
};

use crate::geometry::Vec3;
use crate::vehicle::{ProfileKind, State};
use crate::world::World;

/// What to fly.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The world (raw buildings; the planner adds the buffer).
    pub world: World,
    /// Start, metres, z up.
    pub start: Vec3,
    /// Goal, metres, z up.
    pub goal: Vec3,
    /// Initial velocity; `None` = rest (multicopter) or cruise along the first leg (fixed-wing).
    pub initial_velocity: Option<Vec3>,
}

/// Distance within which a multicopter counts as arrived (and slower than [`ARRIVE_SPEED`]).
pub const ARRIVE_RADIUS_MULTICOPTER: f64 = 1.0;
/// Distance within which a fixed-wing counts as arrived (it loiters on through the goal).
pub const ARRIVE_RADIUS_FIXED_WING: f64 = 10.0;
/// A multicopter has arrived only once slower than this, m/s.
pub const ARRIVE_SPEED: f64 = 0.3;

/// The one arrival rule: a multicopter within [`ARRIVE_RADIUS_MULTICOPTER`] of the goal and
/// slower than [`ARRIVE_SPEED`]; a fixed-wing within [`ARRIVE_RADIUS_FIXED_WING`].
pub fn arrived(kind: ProfileKind, state: &State, goal: &Vec3) -> bool {
    let to_goal = (state.pos - goal).norm();
    match kind {
        ProfileKind::Multicopter => {
            to_goal < ARRIVE_RADIUS_MULTICOPTER && state.vel.norm() < ARRIVE_SPEED
        }
        ProfileKind::FixedWing => to_goal < ARRIVE_RADIUS_FIXED_WING,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, v: f64) -> State {
        State {
            pos: Vec3::new(x, 0.0, 30.0),
            vel: Vec3::new(v, 0.0, 0.0),
        }
    }

    #[test]
    fn a_multicopter_arrives_near_and_slow_a_fixed_wing_near() {
        let goal = Vec3::new(0.0, 0.0, 30.0);
        assert!(arrived(ProfileKind::Multicopter, &at(0.9, 0.2), &goal));
        assert!(!arrived(ProfileKind::Multicopter, &at(0.9, 0.4), &goal));
        assert!(!arrived(ProfileKind::Multicopter, &at(1.1, 0.0), &goal));
        assert!(arrived(ProfileKind::FixedWing, &at(9.0, 20.0), &goal));
        assert!(!arrived(ProfileKind::FixedWing, &at(11.0, 20.0), &goal));
    }
}
