//! Engaging the companion's control, once per request, never against the pilot and never
//! without a plan. A request (`--auto-engage` at start, or a new goal or target) starts
//! [`Phase::Engaging`], which waits (no command on any stack) until there is a plan; then the
//! stack's control mode (PX4 OFFBOARD, ArduPilot GUIDED), then arm, then (ArduCopter, when
//! skylane armed it on the ground) `MAV_CMD_NAV_TAKEOFF` to the plan's first altitude, each
//! retried with a doubling backoff (1, 2, 4, 8, 8 ... s) until the heartbeat (and, for the
//! take-off, the altitude) shows it done. A mode change or a disarm skylane did not command
//! latches [`Phase::Overridden`]: no more mode or arm commands until the pilot selects the
//! control mode again (armed) or a new request comes. Pure: the caller passes the time, the
//! dialect and what the vehicle last said.

use mavlink::dialects::ardupilotmega::MavCmd;

use super::dialect::{Dialect, Refusal};

/// The longest wait between two attempts, seconds.
pub const MAX_BACKOFF_S: f64 = 8.0;

/// A command to send to the autopilot: the command and its params 1-7.
pub type EngageCommand = (MavCmd, [f32; 7]);

/// An ArduCopter take-off counts as done this close (metres) below its altitude.
pub const TAKEOFF_REACHED_M: f64 = 0.5;

/// A lifted vehicle climbing slower than this (m/s) has ended its take-off.
const TAKEOFF_STOPPED_MPS: f64 = 0.1;

/// A take-off that has not lifted the vehicle this far (metres) when its retry is due is sent
/// again (the autopilot refused it).
const TAKEOFF_LIFTED_M: f64 = 0.5;

/// What the vehicle last said, as engaging needs it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Heard {
    /// Armed, from the heartbeat.
    pub armed: bool,
    /// The custom mode, from the heartbeat.
    pub mode: u32,
    /// Height in the local frame (z up), metres.
    pub altitude: f64,
    /// Climb rate (z up), m/s.
    pub climb_rate: f64,
    /// The autopilot's home (HOME_POSITION) in the same frame as `altitude`, z up (`None`:
    /// not heard). ArduCopter measures a take-off's param7 above it.
    pub home_z: Option<f64>,
}

/// An ArduCopter take-off of ours.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
enum Takeoff {
    /// None needed (airborne when engaged, or a stack that takes off from setpoints).
    #[default]
    None,
    /// We armed it on the ground: a take-off is due once armed.
    Due,
    /// Sent: climbing from `from` to `to` (local z, metres).
    Climbing { from: f64, to: f64 },
}

/// Where engaging stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Phase {
    /// Nothing requested: no commands (the pilot engages, or nobody).
    #[default]
    Idle,
    /// Requested: commanding the control mode, then arming.
    Engaging,
    /// Armed in the control mode.
    Engaged,
    /// Someone else changed the mode or disarmed: hands off.
    Overridden,
}

/// What a step found, for the journal and the ground station.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Change {
    /// Nothing new.
    #[default]
    None,
    /// The heartbeat just showed armed in the control mode after our commands.
    Engaged,
    /// The pilot (or a failsafe, or a ground station) changed the mode away: `(from, to)`.
    ModeOverride(u32, u32),
    /// The vehicle was disarmed by someone else.
    Disarmed,
    /// The pilot selected the control mode again, armed: control is ours again.
    Resumed,
    /// The request was dropped: skylane does not fly this vehicle (why).
    Refused(Refusal),
    /// Waiting to engage: LOCAL_POSITION_NED arrives at this rate (Hz), below
    /// [`super::MIN_ENGAGE_RATE_HZ`].
    LowRate(f64),
}

/// The engage state machine.
#[derive(Debug, Default, Clone)]
pub struct Engage {
    phase: Phase,
    next_try: f64,
    backoff: f64,
    seen: Option<(bool, u32)>,
    takeoff: Takeoff,
}

impl Engage {
    /// Where it stands.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// A new request: engage (again), clearing an override. A take-off of ours that is due
    /// or climbing goes on (the vehicle is still on its way up).
    pub fn request(&mut self) {
        self.phase = Phase::Engaging;
        self.backoff = 0.0;
        self.next_try = f64::NEG_INFINITY;
    }

    /// True while the autopilot flies our take-off: setpoints would end it (ArduCopter's
    /// GUIDED leaves its take-off for the first SET_POSITION_TARGET), so none are sent.
    pub fn taking_off(&self) -> bool {
        self.phase == Phase::Engaging && matches!(self.takeoff, Takeoff::Climbing { .. })
    }

    /// The next retry time, with the backoff doubled.
    fn backoff(&mut self, now: f64) {
        self.backoff = if self.backoff == 0.0 {
            1.0
        } else {
            (self.backoff * 2.0).min(MAX_BACKOFF_S)
        };
        self.next_try = now + self.backoff;
    }

    /// Notes what the vehicle said at `now`; returns the command due, if any, and what
    /// changed. `dialect`: `None` before the first heartbeat (wait), `Err` for a vehicle
    /// skylane does not fly (a request is dropped, once, with the reason). `plan_alt`: the
    /// plan's first altitude (local z, an ArduCopter's take-off), if there is a plan; without
    /// one no mode, arm or take-off command is sent (the request waits: an armed vehicle with
    /// nothing to fly would spin its motors until the autopilot disarms it, and that disarm
    /// would latch an override).
    pub fn step(
        &mut self,
        now: f64,
        dialect: Option<Result<Dialect, Refusal>>,
        heard: Heard,
        plan_alt: Option<f64>,
    ) -> (Option<EngageCommand>, Change) {
        let Heard {
            armed,
            mode,
            altitude,
            climb_rate,
            home_z,
        } = heard;
        let seen = self.seen.replace((armed, mode));
        let mode_changed = seen.is_some_and(|(_, m)| m != mode);
        let disarmed = seen.is_some_and(|(a, _)| a && !armed);
        let d = match dialect {
            Some(Ok(d)) => d,
            Some(Err(why)) if self.phase == Phase::Engaging => {
                self.phase = Phase::Idle;
                return (None, Change::Refused(why));
            }
            _ => return (None, Change::None),
        };
        let ours = d.in_control(mode);
        let overridden = |phase: &mut Phase, takeoff: &mut Takeoff| {
            *phase = Phase::Overridden;
            *takeoff = Takeoff::None;
            if disarmed {
                Change::Disarmed
            } else {
                Change::ModeOverride(seen.map_or(mode, |s| s.1), mode)
            }
        };
        match self.phase {
            Phase::Idle => (None, Change::None),
            Phase::Engaged if disarmed || !ours => {
                (None, overridden(&mut self.phase, &mut self.takeoff))
            }
            Phase::Engaged => (None, Change::None),
            Phase::Overridden if armed && ours && (mode_changed || !seen.is_some_and(|s| s.0)) => {
                self.phase = Phase::Engaged;
                (None, Change::Resumed)
            }
            Phase::Overridden => (None, Change::None),
            // We command only the control mode, arming and the take-off: any other change is
            // someone else's.
            Phase::Engaging if disarmed || (mode_changed && !ours) => {
                (None, overridden(&mut self.phase, &mut self.takeoff))
            }
            Phase::Engaging if armed && ours => {
                self.climb(now, (altitude, climb_rate, home_z), plan_alt)
            }
            Phase::Engaging if !armed && d.must_be_flying() => {
                self.phase = Phase::Idle;
                (None, Change::Refused(Refusal::NotFlying(d)))
            }
            // No plan: nothing to fly, so no command; the request waits for one.
            Phase::Engaging if plan_alt.is_none() => (None, Change::None),
            Phase::Engaging if now < self.next_try => (None, Change::None),
            Phase::Engaging if !ours => {
                self.backoff(now);
                (Some(mode_command(d.set_mode_params())), Change::None)
            }
            Phase::Engaging => {
                if d.takes_off_by_command() {
                    self.takeoff = Takeoff::Due;
                }
                self.backoff(now);
                let arm = (
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0., 0., 0., 0., 0., 0.],
                );
                (Some(arm), Change::None)
            }
        }
    }

    /// Armed in the control mode while engaging: engaged, unless our take-off is due or
    /// still climbing. The climb is over near its altitude, or once the vehicle has lifted
    /// and stopped climbing (the autopilot ended its take-off where it saw fit). `heard`:
    /// altitude, climb rate and home's altitude (as [`Heard`]).
    fn climb(
        &mut self,
        now: f64,
        (altitude, climb_rate, home_z): (f64, f64, Option<f64>),
        takeoff_alt: Option<f64>,
    ) -> (Option<EngageCommand>, Change) {
        match self.takeoff {
            Takeoff::Climbing { from, to }
                if altitude < to - TAKEOFF_REACHED_M
                    && !(altitude >= from + TAKEOFF_LIFTED_M
                        && climb_rate.abs() < TAKEOFF_STOPPED_MPS) => {}
            Takeoff::None | Takeoff::Climbing { .. } => {
                self.phase = Phase::Engaged;
                self.backoff = 0.0;
                self.takeoff = Takeoff::None;
                return (None, Change::Engaged);
            }
            Takeoff::Due => {}
        }
        let retry = match self.takeoff {
            Takeoff::Climbing { from, .. } => {
                now >= self.next_try && altitude < from + TAKEOFF_LIFTED_M
            }
            _ => true,
        };
        match takeoff_alt {
            Some(to) if retry => {
                // ArduCopter takes off only upwards (`Mode::do_user_takeoff`: param7 above
                // its current altitude above home): anything less is refused here, with a
                // reason, rather than retried until the autopilot disarms it.
                let home = home_z.unwrap_or(altitude);
                let climb = (to - home) - (altitude - home);
                if !(climb.is_finite() && climb >= super::MIN_TAKEOFF_M - 1e-6) {
                    self.phase = Phase::Idle;
                    self.takeoff = Takeoff::None;
                    return (None, Change::Refused(Refusal::TakeoffTooLow));
                }
                self.takeoff = Takeoff::Climbing { from: altitude, to };
                self.backoff(now);
                // param7 is metres above home (`Mode::do_user_takeoff_U_m` compares it with
                // `current_loc.alt`, above home; GUIDED's target is ABOVE_HOME), and home is
                // where the autopilot says it is: `AP_Arming_Copter::arm` moves it to the
                // arming point only when it is not locked (DO_SET_HOME locks it). Without a
                // HOME_POSITION yet, the arming point (where an unset home is put).
                let above_home = (to - home_z.unwrap_or(altitude)) as f32;
                let cmd = (
                    MavCmd::MAV_CMD_NAV_TAKEOFF,
                    [0., 0., 0., 0., 0., 0., above_home],
                );
                (Some(cmd), Change::None)
            }
            _ => (None, Change::None),
        }
    }
}

fn mode_command(p: [f32; 3]) -> EngageCommand {
    (
        MavCmd::MAV_CMD_DO_SET_MODE,
        [p[0], p[1], p[2], 0., 0., 0., 0.],
    )
}

#[cfg(test)]
mod tests;
