//! The setpoint a vehicle flies, in the local frame (z up): what an offboard message becomes
//! once a personality has read it, and what the airframes (`fixed_wing`, the vehicle's double
//! integrator) turn into controls. A leaf: it imports nothing of the crate.

use skylane_model::geometry::Vec3;

/// The latest setpoint, in the local frame (z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Acceleration.
    Accel(Vec3),
    /// Velocity, with an optional acceleration feed-forward.
    Velocity(Vec3, Vec3),
    /// Position, with velocity and acceleration feed-forward.
    Position(Vec3, Vec3, Vec3),
}
