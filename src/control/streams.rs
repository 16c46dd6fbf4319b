//! Telemetry we ask for, not assume. PX4 sends `LOCAL_POSITION_NED` at 1 Hz on a MAVLink
//! instance in Normal mode (`Mavlink::configure_streams_to_default`), ArduPilot nothing on a
//! port whose `SRn_POSITION` is 0; at 1 Hz the 0.5 s staleness rule would stop every other
//! setpoint. So the core measures the rate ([`RateMeter`]), asks for [`WANTED_RATE_HZ`] while
//! the rate is short of it ([`StreamRequests`]: `MAV_CMD_SET_MESSAGE_INTERVAL`, and on
//! ArduPilot `REQUEST_DATA_STREAM` as well), and does not engage below [`MIN_ENGAGE_RATE_HZ`].
//! A PX4 VTOL is flown only while its `EXTENDED_SYS_STATE.vtol_state` is fresh
//! ([`super::vtol`]), and PX4 may not send it often enough or at all (0.1 Hz in MINIMAL mode,
//! nothing in CUSTOM, MAGIC, IRIDIUM: `Mavlink::configure_streams_to_default`), so for a VTOL
//! the request asks for EXTENDED_SYS_STATE at [`VTOL_STATE_RATE_HZ`] too, and is repeated
//! every [`REQUEST_EVERY_S`] while the state is not known. A multicopter's hold on an
//! uncertain estimate ([`super::uncertain`]) reads the stack's estimator report, which neither
//! stack sends unasked on a ground-station link: PX4 streams ODOMETRY only in the Onboard,
//! ExtVision and Config modes (`Mavlink::configure_streams_to_default`), ArduPilot
//! EKF_STATUS_REPORT only in its `SRn_EXTRA3` group (`GCS_Mavlink.cpp`, `STREAM_EXTRA3_msgs`).
//! So while none is fresh the request asks for it at [`ESTIMATOR_RATE_HZ`] (a rate it already
//! sends is not touched), every [`ESTIMATOR_REQUEST_EVERY_S`] when that is all it lacks.
//! Likewise a multicopter's ATTITUDE, whose lean tells the air's push while the autopilot flies
//! itself ([`super::lean`]): PX4 streams it at 15 Hz in Normal mode
//! (`Mavlink::configure_streams_to_default`), ArduPilot only in its `SRn_EXTRA1` group
//! (`STREAM_EXTRA1_msgs`), so while none is fresh it is asked for at [`LEAN_RATE_HZ`] by
//! SET_MESSAGE_INTERVAL alone (the group's other messages at the position's rate would flood
//! a serial link). And a multicopter's EXTENDED_SYS_STATE, whose `landed_state` keeps the lean
//! unread on the ground above home (a roof): PX4 streams it at 1 Hz in Normal mode, ArduCopter
//! in none of its `SRn_` groups (`GCS_Mavlink.cpp`), so while none is fresh it is asked for at
//! [`VTOL_STATE_RATE_HZ`].

use super::dialect::{Airframe, Dialect, Stack};

/// The position rate asked for, Hz.
pub const WANTED_RATE_HZ: f64 = 50.0;
/// Below this position rate (Hz) the core does not engage.
pub const MIN_ENGAGE_RATE_HZ: f64 = 10.0;
/// The EXTENDED_SYS_STATE rate asked of a VTOL or a multicopter, Hz: several reports in the
/// [`super::vtol::VTOL_STATE_MAX_AGE_S`] a state stays known.
pub const VTOL_STATE_RATE_HZ: f64 = 2.0;
/// The estimator report's rate asked for, Hz: several reports in the
/// [`super::tick_io::SIGMA_MAX_AGE_S`] a report is judged by, and little of a telemetry radio.
pub const ESTIMATOR_RATE_HZ: f64 = 2.0;
/// When only a multicopter's estimator report, lean or landed state is missing, ask again this
/// often, seconds (a stack that cannot send one is not asked every [`REQUEST_EVERY_S`] for a
/// whole flight).
pub const ESTIMATOR_REQUEST_EVERY_S: f64 = 10.0;

/// The rate at which a multicopter's ATTITUDE is asked for, Hz: the lean changes with the
/// air, at the disturbance estimate's bandwidth, not with the position.
pub const LEAN_RATE_HZ: f64 = 10.0;
/// The estimator report not come this long after it was first asked for (seconds), the
/// request says so, once ([`StreamRequests::estimator_unheard`]).
pub const ESTIMATOR_UNHEARD_S: f64 = 10.0;
/// A rate this share of [`WANTED_RATE_HZ`] or more is not asked for again.
const GOOD_ENOUGH: f64 = 0.8;
/// The rate is measured over windows of this many seconds.
const WINDOW_S: f64 = 1.0;
/// While the rate is short, ask again this often, seconds.
pub const REQUEST_EVERY_S: f64 = 2.0;

/// Samples per second, measured over whole windows of [`WINDOW_S`] (pure, fixed-size).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RateMeter {
    window_start: Option<f64>,
    count: u32,
    last: Option<f64>,
    rate: Option<f64>,
}

impl RateMeter {
    /// Counts a sample that arrived at `at`.
    pub fn sample(&mut self, at: f64) {
        let start = *self.window_start.get_or_insert(at);
        self.count += 1;
        self.last = Some(at);
        if at - start >= WINDOW_S {
            self.rate = Some(f64::from(self.count - 1) / (at - start));
            self.window_start = Some(at);
            self.count = 1;
        }
    }

    /// The rate at `now` (Hz): the last whole window's, or lower if the samples have since
    /// stopped (one sample in the time since the last); `None` before a first window.
    pub fn rate(&self, now: f64) -> Option<f64> {
        let rate = self.rate?;
        let since = self.last.map_or(0.0, |l| now - l);
        Some(if since > WINDOW_S {
            rate.min(1.0 / since)
        } else {
            rate
        })
    }
}

/// What to ask the autopilot for this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamRequest {
    /// The stack (ArduPilot also gets `REQUEST_DATA_STREAM`).
    pub stack: Stack,
    /// `ATTITUDE` too (a plane's heading and bank).
    pub attitude: bool,
    /// `EXTENDED_SYS_STATE` too, at [`VTOL_STATE_RATE_HZ`]: a VTOL's `vtol_state`, and a
    /// multicopter's `landed_state` while none is fresh.
    pub extended_state: bool,
    /// The stack's estimator report too, at [`ESTIMATOR_RATE_HZ`] (PX4 ODOMETRY, ArduPilot
    /// EKF_STATUS_REPORT): a multicopter's, while none is fresh.
    pub estimator: bool,
    /// `ATTITUDE` at [`LEAN_RATE_HZ`]: a multicopter's lean ([`super::lean`]), while none is
    /// fresh.
    pub lean: bool,
}

/// Which of the asked-for reports are fresh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Known {
    /// A VTOL's `vtol_state`.
    pub vtol_state: bool,
    /// The stack's estimator report (a deviation or the EKF's flags).
    pub estimator: bool,
    /// ATTITUDE.
    pub attitude: bool,
    /// The autopilot's `landed_state`.
    pub landed: bool,
}

/// When to ask: at once on the first heartbeat, then every [`REQUEST_EVERY_S`] while the
/// position rate is short of [`WANTED_RATE_HZ`] or (a VTOL) its `vtol_state` is not known,
/// and every [`ESTIMATOR_REQUEST_EVERY_S`] while (a multicopter) only its estimator report,
/// its attitude or its landed state is.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StreamRequests {
    next: Option<f64>,
    estimator_asked: Option<f64>,
    unheard_said: bool,
}

impl StreamRequests {
    /// The request due at `now` for a vehicle of `dialect` whose position rate is `rate` and
    /// whose fresh reports are `known`.
    pub fn due(
        &mut self,
        now: f64,
        dialect: &Dialect,
        rate: Option<f64>,
        known: Known,
    ) -> Option<StreamRequest> {
        let position_good = rate.is_some_and(|r| r >= GOOD_ENOUGH * WANTED_RATE_HZ);
        let vtol_good = !dialect.vtol || known.vtol_state;
        let copter = dialect.airframe == Airframe::Copter;
        let estimator = copter && !known.estimator;
        let lean = copter && !known.attitude;
        let landed = copter && !known.landed;
        if !estimator {
            self.estimator_asked = None;
        }
        let missing = estimator || lean || landed;
        if (position_good && vtol_good && !missing) || self.next.is_some_and(|n| now < n) {
            return None;
        }
        let every = if position_good && vtol_good {
            ESTIMATOR_REQUEST_EVERY_S
        } else {
            REQUEST_EVERY_S
        };
        self.next = Some(now + every);
        if estimator {
            self.estimator_asked.get_or_insert(now);
        }
        Some(StreamRequest {
            stack: dialect.stack,
            attitude: dialect.airframe == Airframe::Plane,
            extended_state: dialect.vtol || landed,
            estimator,
            lean,
        })
    }

    /// True once, at `now`, when the estimator report has not come in the
    /// [`ESTIMATOR_UNHEARD_S`] since it was first asked for: the uncertain-estimate hold then
    /// has nothing to judge by.
    pub fn estimator_unheard(&mut self, now: f64) -> bool {
        let late = self
            .estimator_asked
            .is_some_and(|at| now - at >= ESTIMATOR_UNHEARD_S);
        let say = late && !self.unheard_said;
        self.unheard_said |= late;
        say
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_meter_measures_whole_windows_and_notices_silence() {
        let mut m = RateMeter::default();
        assert_eq!(m.rate(0.0), None);
        for k in 0..=50 {
            m.sample(f64::from(k) * 0.02);
        }
        assert!((m.rate(1.0).unwrap() - 50.0).abs() < 1e-6);
        let mut slow = RateMeter::default();
        for k in 0..=3 {
            slow.sample(f64::from(k));
        }
        assert!((slow.rate(3.0).unwrap() - 1.0).abs() < 1e-9);
        // Silence: the rate falls with the time since the last sample.
        assert!((m.rate(11.0).unwrap() - 0.1).abs() < 1e-9);
    }

    #[test]
    fn asks_at_once_then_every_two_seconds_until_the_rate_is_good() {
        let px4 = Dialect {
            stack: Stack::Px4,
            airframe: Airframe::Copter,
            vtol: false,
        };
        let mut r = StreamRequests::default();
        let want = Some(StreamRequest {
            stack: Stack::Px4,
            attitude: false,
            extended_state: false,
            estimator: false,
            lean: false,
        });
        let known = Known {
            vtol_state: false,
            estimator: true,
            attitude: true,
            landed: true,
        };
        assert_eq!(r.due(0.0, &px4, None, known), want);
        assert_eq!(r.due(1.9, &px4, Some(1.0), known), None);
        assert_eq!(r.due(2.0, &px4, Some(1.0), known), want);
        assert_eq!(r.due(10.0, &px4, Some(49.0), known), None, "good enough");
        let plane = Dialect {
            stack: Stack::ArduPilot,
            airframe: Airframe::Plane,
            vtol: false,
        };
        let asked = StreamRequests::default().due(0.0, &plane, Some(0.0), Known::default());
        assert_eq!(
            asked.map(|a| (a.stack, a.attitude, a.estimator)),
            Some((Stack::ArduPilot, true, false)),
            "a plane's estimator report is not asked for"
        );
    }

    #[test]
    fn a_px4_vtol_is_asked_for_extended_sys_state_until_its_state_is_known() {
        let vtol = Dialect {
            stack: Stack::Px4,
            airframe: Airframe::Copter,
            vtol: true,
        };
        let mut r = StreamRequests::default();
        let want = Some(StreamRequest {
            stack: Stack::Px4,
            attitude: false,
            extended_state: true,
            estimator: false,
            lean: false,
        });
        let (unknown, known) = (
            Known {
                vtol_state: false,
                estimator: true,
                attitude: true,
                landed: true,
            },
            Known {
                vtol_state: true,
                estimator: true,
                attitude: true,
                landed: true,
            },
        );
        assert_eq!(r.due(0.0, &vtol, None, unknown), want, "at once");
        // The positions come at 50 Hz, but no vtol_state (PX4 in MINIMAL or CUSTOM mode):
        // asked again.
        assert_eq!(r.due(1.0, &vtol, Some(50.0), unknown), None, "not yet");
        assert_eq!(r.due(2.0, &vtol, Some(50.0), unknown), want);
        assert_eq!(
            r.due(10.0, &vtol, Some(50.0), known),
            None,
            "known and good"
        );
        // Lost again (the stream's rate cut): asked again.
        assert_eq!(r.due(11.0, &vtol, Some(50.0), unknown), want);
    }

    #[test]
    fn a_multicopters_missing_estimator_report_is_asked_for_every_ten_seconds() {
        let copter = Dialect {
            stack: Stack::ArduPilot,
            airframe: Airframe::Copter,
            vtol: false,
        };
        let mut r = StreamRequests::default();
        let missing = Known::default();
        let first = r.due(0.0, &copter, None, missing);
        assert_eq!(first.map(|a| a.estimator), Some(true), "with the position");
        // The position is good from 1 s on: the report alone is asked for every 10 s.
        assert_eq!(r.due(2.0, &copter, Some(50.0), missing), first);
        assert_eq!(r.due(4.0, &copter, Some(50.0), missing), None);
        assert_eq!(r.due(11.9, &copter, Some(50.0), missing), None);
        assert_eq!(r.due(12.0, &copter, Some(50.0), missing), first);
        let fresh = Known {
            vtol_state: false,
            estimator: true,
            attitude: true,
            landed: true,
        };
        assert!(!r.estimator_unheard(9.9));
        assert!(r.estimator_unheard(10.0), "said at 10 s");
        assert!(!r.estimator_unheard(11.0), "once");
        assert_eq!(r.due(30.0, &copter, Some(50.0), fresh), None, "it comes");
        let mut heard = StreamRequests::default();
        let _ = heard.due(0.0, &copter, None, missing);
        let _ = heard.due(2.0, &copter, Some(50.0), fresh);
        assert!(!heard.estimator_unheard(20.0), "it came in time");
    }

    /// A multicopter missing only what `missing` lacks is asked for it (`asked` reads the
    /// request's flag) every 10 s until it comes, and a plane never.
    fn asked_of_a_multicopter_only(
        missing: Known,
        found: Known,
        asked: fn(&StreamRequest) -> bool,
    ) {
        let copter = Dialect {
            stack: Stack::ArduPilot,
            airframe: Airframe::Copter,
            vtol: false,
        };
        let mut r = StreamRequests::default();
        let first = r.due(0.0, &copter, Some(50.0), missing);
        assert!(first.as_ref().is_some_and(asked), "{first:?}");
        assert_eq!(first.map(|a| a.estimator), Some(false));
        assert_eq!(r.due(9.9, &copter, Some(50.0), missing), None);
        assert_eq!(
            r.due(10.0, &copter, Some(50.0), missing),
            first,
            "every 10 s"
        );
        assert_eq!(r.due(20.0, &copter, Some(50.0), found), None, "it comes");
        let plane = Dialect {
            airframe: Airframe::Plane,
            ..copter
        };
        let planes = StreamRequests::default().due(0.0, &plane, None, missing);
        assert!(planes.as_ref().is_some_and(|a| !asked(a)), "{planes:?}");
    }

    #[test]
    fn a_multicopters_missing_attitude_and_landed_state_are_asked_for_and_a_planes_are_not() {
        let found = Known {
            vtol_state: false,
            estimator: true,
            attitude: true,
            landed: true,
        };
        let no_attitude = Known {
            attitude: false,
            ..found
        };
        asked_of_a_multicopter_only(no_attitude, found, |a| a.lean);
        let no_landed = Known {
            landed: false,
            ..found
        };
        asked_of_a_multicopter_only(no_landed, found, |a| a.extended_state);
        // A plane's ATTITUDE is asked for, but at the position's rate, not for the lean.
        let plane = Dialect {
            stack: Stack::ArduPilot,
            airframe: Airframe::Plane,
            vtol: false,
        };
        let asked = StreamRequests::default().due(0.0, &plane, None, no_attitude);
        assert_eq!(asked.map(|a| (a.attitude, a.lean)), Some((true, false)));
    }
}
