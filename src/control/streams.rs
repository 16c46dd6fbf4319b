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
//! every [`REQUEST_EVERY_S`] while the state is not known.

use super::dialect::{Airframe, Dialect, Stack};

/// The position rate asked for, Hz.
pub const WANTED_RATE_HZ: f64 = 50.0;
/// Below this position rate (Hz) the core does not engage.
pub const MIN_ENGAGE_RATE_HZ: f64 = 10.0;
/// The EXTENDED_SYS_STATE rate asked of a VTOL, Hz: several reports in the
/// [`super::vtol::VTOL_STATE_MAX_AGE_S`] a state stays known.
pub const VTOL_STATE_RATE_HZ: f64 = 2.0;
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
    /// `EXTENDED_SYS_STATE` too, at [`VTOL_STATE_RATE_HZ`] (a VTOL's `vtol_state`).
    pub vtol_state: bool,
}

/// When to ask: at once on the first heartbeat, then every [`REQUEST_EVERY_S`] while the
/// position rate is short of [`WANTED_RATE_HZ`] or (a VTOL) its `vtol_state` is not known.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StreamRequests {
    next: Option<f64>,
}

impl StreamRequests {
    /// The request due at `now` for a vehicle of `dialect` whose position rate is `rate` and
    /// (a VTOL) whose `vtol_state` is fresh if `vtol_known`.
    pub fn due(
        &mut self,
        now: f64,
        dialect: &Dialect,
        rate: Option<f64>,
        vtol_known: bool,
    ) -> Option<StreamRequest> {
        let position_good = rate.is_some_and(|r| r >= GOOD_ENOUGH * WANTED_RATE_HZ);
        if position_good && (!dialect.vtol || vtol_known) {
            return None;
        }
        if self.next.is_some_and(|next| now < next) {
            return None;
        }
        self.next = Some(now + REQUEST_EVERY_S);
        Some(StreamRequest {
            stack: dialect.stack,
            attitude: dialect.airframe == Airframe::Plane,
            vtol_state: dialect.vtol,
        })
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
            vtol_state: false,
        });
        assert_eq!(r.due(0.0, &px4, None, false), want);
        assert_eq!(r.due(1.9, &px4, Some(1.0), false), None);
        assert_eq!(r.due(2.0, &px4, Some(1.0), false), want);
        assert_eq!(r.due(10.0, &px4, Some(49.0), false), None, "good enough");
        let plane = Dialect {
            stack: Stack::ArduPilot,
            airframe: Airframe::Plane,
            vtol: false,
        };
        let asked = StreamRequests::default().due(0.0, &plane, Some(0.0), false);
        assert_eq!(
            asked.map(|a| (a.stack, a.attitude)),
            Some((Stack::ArduPilot, true))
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
            vtol_state: true,
        });
        assert_eq!(r.due(0.0, &vtol, None, false), want, "at once");
        // The positions come at 50 Hz, but no vtol_state (PX4 in MINIMAL or CUSTOM mode):
        // asked again.
        assert_eq!(r.due(1.0, &vtol, Some(50.0), false), None, "not yet");
        assert_eq!(r.due(2.0, &vtol, Some(50.0), false), want);
        assert_eq!(r.due(10.0, &vtol, Some(50.0), true), None, "known and good");
        // Lost again (the stream's rate cut): asked again.
        assert_eq!(r.due(11.0, &vtol, Some(50.0), false), want);
    }
}
