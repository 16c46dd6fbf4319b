//! The vehicle-control core's tracking: the MPC on the horizon already filled in, the air's
//! push carried in its command, then a fixed-wing fleet's airframe split. Part of the core:
//! imports as the core does.

use super::{Events, VehicleControl};
use crate::geometry::Vec3;
use crate::mpc::Source;
use crate::surveil::airframe_limit;
use crate::vehicle::State;

impl VehicleControl {
    /// The MPC on the horizon already filled in, then the airframe split (if any).
    pub(super) fn track(&mut self, state: &State, heading: f64, ev: &mut Events) -> Vec3 {
        // The MPC flies its own model; the command it answers carries the air's push
        // against it, within the limit, and its acceleration limit is on that command.
        let push = self.disturbance();
        self.mpc.set_push(push.unwrap_or_else(Vec3::zeros));
        let cmd = self.mpc.control(state, &self.horizon);
        ev.fallback = cmd.source == Source::Fallback;
        if push.is_some() {
            return cmd.acc;
        }
        match &self.settings.airframe {
            Some(lim) => {
                // Split along the heading: the velocity through the air.
                let acc = airframe_limit(&cmd.acc, &(state.vel - self.mpc.wind()), heading, lim);
                // The MPC's next increment starts from what is actually flown.
                self.mpc.reset(acc);
                acc
            }
            None => cmd.acc,
        }
    }
}
