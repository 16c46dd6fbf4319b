//! The vehicle-control core's holds: the headway judge's view of each tick ([`super::headway`])
//! and the watch for steps in the position estimate ([`super::jump`]), which pins the hold.
//! Part of the core: imports as the core does.

use super::headway::{HeadwayChange, Sample};
use super::{Observation, VehicleControl};
use crate::geometry::Vec3;

impl VehicleControl {
    /// The headway judge's view of a tick that sent `acc`, while the autopilot flies the
    /// setpoints (`flown`; otherwise it starts afresh); leaving a hold, the MPC starts from
    /// the hold's command.
    pub(super) fn judge_headway(
        &mut self,
        flown: bool,
        sample: &Sample,
        acc: Vec3,
    ) -> HeadwayChange {
        let Some(h) = self.headway.as_mut() else {
            return HeadwayChange::None;
        };
        if !flown {
            h.reset();
            return HeadwayChange::None;
        }
        let holding = h.hold().is_some();
        let change = h.tick(sample);
        if holding {
            // Whenever the hold ends (room again, a new goal, a hand-over), the MPC's next
            // increment starts from what the hold sent, not from a command before it.
            self.mpc.reset(acc);
        }
        change
    }

    /// A tick without a path (no plan, a fence not understood): nothing to judge headway on;
    /// a hold after a position step stays (only a new goal or a hand-over ends it).
    pub(super) fn no_path(&mut self) {
        if let Some(h) = self.headway.as_mut() {
            h.no_path();
        }
    }

    /// A new telemetry sample that stepped more than [`super::jump::JUMP_M`] from where its
    /// velocity put it: the step (said by the daemon), and whether the vehicle holds (a
    /// multicopter, where it is now said to be, until a new goal or a hand-over; a fixed-wing
    /// cannot stop).
    pub(super) fn watch_jumps(&mut self, obs: &Observation) -> Option<(Vec3, bool)> {
        let step = self.jumps.sample(obs.at?, &obs.state)?;
        let held = match self.headway.as_mut() {
            Some(h) => {
                h.pin(obs.state.pos);
                true
            }
            None => false,
        };
        Some((step, held))
    }
}
