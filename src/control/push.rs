//! The vehicle-control core's estimate of the air's push ([`super::disturbance`]) each tick:
//! from skylane's own command while the autopilot flies it, from the autopilot's lean while it
//! flies itself aloft ([`super::lean`]: its take-off, a hold, a pilot's position mode), and
//! afresh otherwise (on the ground, disarmed, without a fresh attitude or position).
//! Part of the core: imports as the core does.

use super::{Events, Observation, VehicleControl};
use crate::geometry::Vec3;

/// Height above home (metres) from which a multicopter's lean is read as thrust: below it
/// the vehicle may stand tilted on the ground. Above it too, where the autopilot's land
/// detector says it is on the ground (a roof higher than home): [`Observation::on_ground`].
pub const LEAN_MIN_HEIGHT_M: f64 = 2.0;

impl VehicleControl {
    /// What the vehicle does under the last command `sent`: that command and the air's push
    /// as estimated now (m/s²), the push counted only while the autopilot flies skylane's
    /// setpoints (`flown`). Taking over from the autopilot's own controller, `ev` gets the
    /// push its lean showed ([`Events::push_at_takeover`]).
    pub(super) fn observe_push(
        &mut self,
        obs: &Observation,
        flown: bool,
        sent: Vec3,
        ev: &mut Events,
    ) -> Vec3 {
        let Some(d) = self.disturbance.as_mut() else {
            return sent;
        };
        let Some(at) = obs.at else {
            d.reset();
            return sent;
        };
        if flown {
            let push = d.update(at, &obs.state.vel, &sent);
            ev.push_at_takeover = d.take_handover();
            return sent + push;
        }
        let aloft = obs.armed
            && obs.on_ground != Some(true)
            && obs
                .home_z
                .is_some_and(|home| obs.state.pos.z - home >= LEAN_MIN_HEIGHT_M);
        match obs.attitude.and_then(|a| a.hover_thrust()) {
            Some(thrust) if aloft => {
                d.update_leaning(at, &obs.state.vel, &thrust);
            }
            _ => d.reset(),
        }
        sent
    }
}
