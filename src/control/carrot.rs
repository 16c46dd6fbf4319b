//! ArduPlane's carrot: the point ahead on the reference that a `DO_REPOSITION` flies to,
//! far enough ahead that the plane never reaches it (and starts circling) between two.

use super::VehicleControl;
use crate::geometry::Vec3;
use crate::mpc::Horizon;
use crate::vehicle::Profile;

/// An ArduPlane carrot is this far ahead on the reference, seconds: further than the plane
/// covers between two carrots, so it never arrives and starts circling.
pub const CARROT_AHEAD_S: f64 = 4.0;

/// ... and at least this far ahead, metres: twice ArduPlane's default `WP_LOITER_RAD` (60 m),
/// as its navigation turns onto the loiter circle before it reaches a point.
pub const CARROT_MIN_M: f64 = 120.0;

/// ArduPlane's default `WP_LOITER_RAD`, metres: GUIDED circles the point it was sent at this
/// radius (`Plane::update_loiter`, `AP_L1_Control::update_loiter`).
pub const LOITER_RADIUS_M: f64 = 60.0;

/// Room kept between a carrot's loiter circle and the fence, metres (the plane's overshoot as
/// it turns onto the circle).
pub const CARROT_EDGE_BUFFER_M: f64 = 15.0;

/// How far inside the fence a carrot must be, metres: the loiter circle the plane flies
/// around it (ArduPlane's default radius, or the profile's tightest turn at cruise if wider),
/// and [`CARROT_EDGE_BUFFER_M`].
pub fn carrot_margin(profile: &Profile) -> f64 {
    let turn = profile.turn_radius(profile.cruise, 1.0);
    let turn = if turn.is_finite() { turn } else { 0.0 };
    LOITER_RADIUS_M.max(turn) + CARROT_EDGE_BUFFER_M
}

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

/// The carrot hold after a refusal.
impl VehicleControl {
    /// The autopilot refused a carrot (ArduPlane's DENIED for a point outside its fence,
    /// FAILED outside GUIDED, or a frame it does not take): no more carrots, so the plane
    /// circles the last one it took, until a new plan ([`VehicleControl::resume_carrots`]),
    /// a new goal or the pilot hands control back. True (say it) if this refusal at `now`
    /// started the hold and none was said in the last [`CARROT_REFUSAL_SAID_S`]: once per
    /// burst, not once per carrot, nor once per replan.
    pub fn carrot_refused(&mut self, now: f64) -> bool {
        let new = !std::mem::replace(&mut self.carrots_held, true);
        let due = self
            .carrot_refusal_said
            .is_none_or(|at| now - at >= CARROT_REFUSAL_SAID_S);
        if new && due {
            self.carrot_refusal_said = Some(now);
        }
        new && due
    }

    /// A new plan (the planner replanned: a new world, a stray from the plan): carrots held
    /// after a refusal are tried again on it.
    pub fn resume_carrots(&mut self) {
        self.carrots_held = false;
    }

    /// True while carrots are held after a refusal ([`VehicleControl::carrot_refused`]).
    pub fn carrots_held(&self) -> bool {
        self.carrots_held
    }
}
