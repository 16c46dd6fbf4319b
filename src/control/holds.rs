//! The vehicle-control core's holds: the headway judge's view of each tick ([`super::headway`]),
//! the watch for steps in the position estimate ([`super::jump`]), which pins the hold, and
//! the watch on the margin the buffer leaves ([`super::off_path`]).
//! Part of the core: imports as the core does.

use super::headway::{Headway, HeadwayChange, Sample};
use super::jump::{PositionStep, STEADY_S, StepHold};
use super::off_path::OffPathChange;
use super::uncertain::UncertainChange;
use super::{Events, Observation, VehicleControl};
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

    /// The position estimate's watches on a fresh sample: a step ([`Self::watch_jumps`]), the
    /// stack's reset report, and its reported accuracy. While the estimate is uncertain
    /// ([`super::uncertain`]) a multicopter holds where it is said to be, until
    /// [`STEADY_S`] after its deviation is back within what the buffer holds.
    pub(super) fn watch_estimate(&mut self, obs: &Observation, ev: &mut Events) {
        (ev.position_jump, ev.estimator_reset) = self.watch_jumps(obs);
        let sigmas = self.settings.mpc.estimate_sigmas;
        let (sigma, lost) = (obs.position_sigma, obs.position_lost);
        ev.uncertain = self.uncertain.judge(sigma, lost, self.buffer_m, sigmas);
        // Held through the sample that finds it accurate again, so the wait starts there.
        let ended = matches!(ev.uncertain, UncertainChange::Ended { .. });
        let held = self.uncertain.uncertain() || ended;
        if let (true, Some(h), Some(at)) = (held, self.headway.as_mut(), obs.at) {
            h.hold_steady(obs.state.pos, at + STEADY_S);
        }
    }

    /// A new telemetry sample that stepped more than [`super::jump::JUMP_M`] from where its
    /// velocity put it: the step (said by the daemon), and how the vehicle holds (a
    /// multicopter where it is now said to be, [`StepHold`]; a fixed-wing cannot stop).
    /// Also true when the stack's reset counter (ODOMETRY's) just changed. A reported reset
    /// does not make the new estimate the right one (an EKF resets to a glitching GPS too):
    /// it names the step, the hold is by its size all the same.
    fn watch_jumps(&mut self, obs: &Observation) -> (Option<PositionStep>, bool) {
        let Some(at) = obs.at else {
            return (None, false);
        };
        let reported = self.jumps.resets(at, obs.resets);
        let step = self.jumps.sample(at, &obs.state);
        let Some(step) = step else {
            return (None, reported);
        };
        let hold = match self.headway.as_mut() {
            Some(h) => {
                let hold = StepHold::for_step(step.norm(), self.buffer_m);
                let steady_at = (hold == StepHold::UntilSteady).then_some(at + STEADY_S);
                h.pin(obs.state.pos, steady_at);
                hold
            }
            None => StepHold::NotHeld,
        };
        let reported_near = self.jumps.reported_near(at);
        let step = PositionStep {
            step,
            hold,
            reported: reported_near,
        };
        (Some(step), reported)
    }

    /// The margin's watch on a tick at `now` that found the vehicle `off_m` from its path,
    /// while the autopilot flies the setpoints (`flown`; otherwise it starts afresh)
    /// ([`super::off_path`]): an excursion beyond the margin carries the air's push.
    pub(super) fn watch_margin(&mut self, now: f64, off_m: f64, flown: bool) -> OffPathChange {
        let air = self.disturbance();
        let Some(w) = self.off_path.as_mut() else {
            return OffPathChange::None;
        };
        if !flown {
            w.reset();
            return OffPathChange::None;
        }
        match w.judge(now, off_m, self.buffer_m) {
            OffPathChange::Beyond {
                off_m, margin_m, ..
            } => OffPathChange::Beyond {
                off_m,
                margin_m,
                push: air,
            },
            change => change,
        }
    }

    /// The planning buffer of the plan flown (metres): steps of the position estimate up to
    /// [`super::jump::FLY_ON_SHARE`] of it are flown on from once the estimate is steady.
    pub fn set_planning_buffer(&mut self, buffer_m: f64) {
        self.buffer_m = if buffer_m.is_finite() {
            buffer_m.max(0.0)
        } else {
            0.0
        };
    }

    /// Whether the vehicle holds for want of headway or after a position step.
    pub(super) fn holding(&self) -> bool {
        self.headway.as_ref().and_then(Headway::hold).is_some()
    }
}
