//! Engaging the companion's control, once per request, and never against the pilot. A request
//! (`--auto-engage` at start, or a new goal or target) starts [`Phase::Engaging`]: the
//! stack's control mode (PX4 OFFBOARD, ArduPilot GUIDED), then arm, each retried with a
//! doubling backoff (1, 2, 4, 8, 8 ... s) until the heartbeat shows both. A mode change or a
//! disarm skylane did not command latches [`Phase::Overridden`]: no more mode or arm commands
//! until the pilot selects the control mode again (armed) or a new request comes. Pure: the
//! caller passes the time, the dialect and the vehicle's last heartbeat.

use mavlink::dialects::common::MavCmd;

use super::dialect::{Dialect, Refusal};

/// The longest wait between two attempts, seconds.
pub const MAX_BACKOFF_S: f64 = 8.0;

/// A command to send to the autopilot: the command and its params 1-3.
pub type EngageCommand = (MavCmd, [f32; 3]);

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
}

impl Engage {
    /// Where it stands.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// A new request: engage (again), clearing an override.
    pub fn request(&mut self) {
        self.phase = Phase::Engaging;
        self.backoff = 0.0;
        self.next_try = f64::NEG_INFINITY;
    }

    /// Notes the heartbeat (`armed`, `mode`) at `now`; returns the command due, if any, and
    /// what changed. `dialect`: `None` before the first heartbeat (wait), `Err` for a vehicle
    /// skylane does not fly (a request is dropped, once, with the reason).
    pub fn step(
        &mut self,
        now: f64,
        dialect: Option<Result<Dialect, Refusal>>,
        armed: bool,
        mode: u32,
    ) -> (Option<EngageCommand>, Change) {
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
        let overridden = |phase: &mut Phase| {
            *phase = Phase::Overridden;
            if disarmed {
                Change::Disarmed
            } else {
                Change::ModeOverride(seen.map_or(mode, |s| s.1), mode)
            }
        };
        match self.phase {
            Phase::Idle => (None, Change::None),
            Phase::Engaged if disarmed || !ours => (None, overridden(&mut self.phase)),
            Phase::Engaged => (None, Change::None),
            Phase::Overridden if armed && ours && (mode_changed || !seen.is_some_and(|s| s.0)) => {
                self.phase = Phase::Engaged;
                (None, Change::Resumed)
            }
            Phase::Overridden => (None, Change::None),
            Phase::Engaging if armed && ours => {
                self.phase = Phase::Engaged;
                self.backoff = 0.0;
                (None, Change::Engaged)
            }
            // We command only the control mode and arming: any other change is someone else's.
            Phase::Engaging if disarmed || (mode_changed && !ours) => {
                (None, overridden(&mut self.phase))
            }
            Phase::Engaging if now < self.next_try => (None, Change::None),
            Phase::Engaging => {
                self.backoff = if self.backoff == 0.0 {
                    1.0
                } else {
                    (self.backoff * 2.0).min(MAX_BACKOFF_S)
                };
                self.next_try = now + self.backoff;
                let cmd = if !ours {
                    (MavCmd::MAV_CMD_DO_SET_MODE, d.set_mode_params())
                } else {
                    (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0])
                };
                (Some(cmd), Change::None)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::dialect::{AutopilotChoice, Identity, flyable};
    use mavlink::dialects::common::{MavAutopilot, MavType};
    use skylane_model::px4;

    const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
    const MODE: MavCmd = MavCmd::MAV_CMD_DO_SET_MODE;

    fn dialect(autopilot: MavAutopilot, mav_type: MavType) -> Option<Result<Dialect, Refusal>> {
        Some(flyable(
            AutopilotChoice::Auto,
            Identity {
                autopilot,
                mav_type,
            },
        ))
    }

    fn px4() -> Option<Result<Dialect, Refusal>> {
        dialect(MavAutopilot::MAV_AUTOPILOT_PX4, MavType::MAV_TYPE_QUADROTOR)
    }

    const POSCTL: u32 = px4::custom_mode(px4::MAIN_POSCTL, 0);

    #[test]
    fn mode_first_then_arm_with_a_doubling_backoff() {
        let d = px4();
        let mut e = Engage::default();
        assert_eq!(e.step(0.0, d, false, POSCTL), (None, Change::None), "idle");
        e.request();
        let cmd = |r: (Option<EngageCommand>, Change)| r.0.map(|c| c.0);
        assert_eq!(
            e.step(10.0, d, false, POSCTL).0,
            Some((MODE, [1.0, 6.0, 0.0]))
        );
        assert_eq!(cmd(e.step(10.9, d, false, POSCTL)), None);
        assert_eq!(cmd(e.step(11.0, d, false, POSCTL)), Some(MODE), "after 1 s");
        assert_eq!(cmd(e.step(12.9, d, false, px4::OFFBOARD)), None);
        assert_eq!(
            cmd(e.step(13.0, d, false, px4::OFFBOARD)),
            Some(ARM),
            "after 2 s"
        );
        let mut t = 13.0;
        for wait in [4.0, 8.0, 8.0] {
            assert_eq!(cmd(e.step(t + wait - 0.01, d, false, px4::OFFBOARD)), None);
            t += wait;
            assert_eq!(
                cmd(e.step(t, d, false, px4::OFFBOARD)),
                Some(ARM),
                "{wait} s"
            );
        }
        assert_eq!(
            e.step(t + 0.1, d, true, px4::OFFBOARD),
            (None, Change::Engaged)
        );
        assert_eq!(
            e.step(t + 100.0, d, true, px4::OFFBOARD),
            (None, Change::None)
        );
        assert_eq!(e.phase(), Phase::Engaged);
    }

    #[test]
    fn a_pilots_mode_change_or_disarm_is_never_fought() {
        let d = px4();
        let mut e = Engage::default();
        e.request();
        e.step(0.0, d, true, px4::OFFBOARD);
        assert_eq!(e.phase(), Phase::Engaged);
        // The pilot switches to Position mode: override, and no command for ever after.
        let r = e.step(1.0, d, true, POSCTL);
        assert_eq!(r, (None, Change::ModeOverride(px4::OFFBOARD, POSCTL)));
        for t in 2..200 {
            assert_eq!(e.step(f64::from(t), d, true, POSCTL).0, None);
        }
        // The pilot selects OFFBOARD again: ours again, without a command.
        assert_eq!(
            e.step(201.0, d, true, px4::OFFBOARD),
            (None, Change::Resumed)
        );
        // A disarm: override; a disarmed vehicle is never re-armed.
        assert_eq!(
            e.step(202.0, d, false, px4::OFFBOARD),
            (None, Change::Disarmed)
        );
        for t in 203..300 {
            assert_eq!(e.step(f64::from(t), d, false, px4::OFFBOARD).0, None);
        }
        // Only a new request engages again.
        e.request();
        assert_eq!(
            e.step(301.0, d, false, px4::OFFBOARD).0.map(|c| c.0),
            Some(ARM)
        );
    }

    #[test]
    fn a_mode_change_while_engaging_is_an_override_too() {
        let d = px4();
        let mut e = Engage::default();
        e.request();
        assert!(e.step(0.0, d, false, POSCTL).0.is_some());
        let hold = px4::HOLD;
        assert_eq!(
            e.step(0.5, d, false, hold),
            (None, Change::ModeOverride(POSCTL, hold))
        );
        assert_eq!(e.step(9.0, d, false, hold).0, None);
    }

    #[test]
    fn ardupilot_gets_guided_never_a_px4_number() {
        let copter = dialect(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_QUADROTOR,
        );
        let mut e = Engage::default();
        e.request();
        let loiter = 5;
        assert_eq!(
            e.step(0.0, copter, false, loiter).0,
            Some((MODE, [1.0, 4.0, 0.0]))
        );
        assert_eq!(e.step(1.0, copter, false, 4).0.map(|c| c.0), Some(ARM));
        assert_eq!(e.step(1.5, copter, true, 4).1, Change::Engaged);
        // RTL (6) is not GUIDED: an override, not ours.
        assert_eq!(e.step(2.0, copter, true, 6).1, Change::ModeOverride(4, 6));
    }

    #[test]
    fn an_unknown_or_unsupported_vehicle_is_not_engaged() {
        let mut e = Engage::default();
        e.request();
        assert_eq!(
            e.step(0.0, None, false, 0),
            (None, Change::None),
            "no heartbeat yet"
        );
        assert_eq!(e.phase(), Phase::Engaging, "keeps listening");
        let plane = dialect(
            MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            MavType::MAV_TYPE_FIXED_WING,
        );
        let (cmd, change) = e.step(1.0, plane, false, 12);
        assert!(cmd.is_none() && matches!(change, Change::Refused(Refusal::Unsupported(_))));
        assert_eq!(e.phase(), Phase::Idle, "said once, then nothing");
        assert_eq!(e.step(2.0, plane, false, 12), (None, Change::None));
    }
}
