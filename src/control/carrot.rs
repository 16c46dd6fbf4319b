//! ArduPlane's carrot: the point ahead on the reference that a `DO_REPOSITION` flies to,
//! far enough ahead that the plane never reaches it (and starts circling) between two.

use crate::geometry::Vec3;
use crate::mpc::Horizon;

/// An ArduPlane carrot is this far ahead on the reference, seconds: further than the plane
/// covers between two carrots, so it never arrives and starts circling.
pub const CARROT_AHEAD_S: f64 = 4.0;

/// ... and at least this far ahead, metres: twice ArduPlane's default `WP_LOITER_RAD` (60 m),
/// as its navigation turns onto the loiter circle before it reaches a point.
pub const CARROT_MIN_M: f64 = 120.0;

/// The shortest time between two carrots, seconds (each restarts ArduPlane's altitude slope).
pub const CARROT_PERIOD_S: f64 = 0.2;

/// A refused carrot's hold is said at most this often, seconds (a replan tries the carrots
/// again, and the autopilot may refuse them again).
pub const CARROT_REFUSAL_SAID_S: f64 = 10.0;

/// The carrot of `horizon` (model step `dt`): its last point, carried on along its velocity
/// to [`CARROT_AHEAD_S`] or [`CARROT_MIN_M`], whichever is further (`None`: an empty one).
pub fn ahead(horizon: &Horizon, dt: f64) -> Option<Vec3> {
    let (end, vel) = (*horizon.pos.last()?, *horizon.vel.last()?);
    let n = horizon.pos.len();
    let speed = vel.norm();
    let ahead_s = if speed > 1.0 {
        CARROT_AHEAD_S.max(CARROT_MIN_M / speed)
    } else {
        CARROT_AHEAD_S
    };
    Some(end + vel * (ahead_s - n as f64 * dt).max(0.0))
}
