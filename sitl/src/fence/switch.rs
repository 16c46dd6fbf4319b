//! ArduPilot's run-time fence switch: `AC_Fence`'s `_enabled_fences` mask, which the
//! parameters set (`AC_Fence::update`: a change of `FENCE_ENABLE` or `FENCE_AUTOENABLE` sets
//! it to `FENCE_TYPE` without the floor, or clears it) and `MAV_CMD_DO_FENCE_ENABLE` (or an RC
//! switch) changes without touching the parameters (`AC_Fence::enable`). What the stack
//! publishes of it: the SYS_STATUS `MAV_SYS_STATUS_GEOFENCE` bits
//! (`GCS::update_sensor_status_flags`: present = `AC_Fence::sys_status_present`, enabled =
//! `sys_status_enabled`, false under `FENCE_ACTION` 0 "report only", healthy unless
//! breached) and FENCE_STATUS, sent only while `AC_Fence::enabled()`
//! (`GCS_MAVLINK::send_fence_status`). `FENCE_AUTOENABLE` is taken as on at once (the SITL has
//! no take-off event that ArduPilot's `auto_enable_fence_after_takeoff` would wait for). Pure.
//! Part of `fence`: imports as it does (`telemetry`'s [`SysStatusFence`]).

use mavlink::dialects::common::MavResult;

use crate::telemetry::SysStatusFence;

/// `AC_FENCE_TYPE_ALT_MAX`.
pub const ALT_MAX: u8 = 1;
/// `AC_FENCE_TYPE_CIRCLE` (`FENCE_RADIUS` around home).
pub const CIRCLE: u8 = 2;
/// `AC_FENCE_TYPE_POLYGON` (the fence items).
pub const POLYGON: u8 = 4;
/// `AC_FENCE_TYPE_ALT_MIN`.
pub const ALT_MIN: u8 = 8;
/// `AC_FENCE_ALL_FENCES`.
pub const ALL: u8 = ALT_MAX | CIRCLE | POLYGON | ALT_MIN;

/// The fence parameters the switch follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceParams {
    /// `FENCE_ENABLE` set.
    pub enable: bool,
    /// `FENCE_AUTOENABLE` set.
    pub auto_enable: bool,
    /// `FENCE_TYPE`, the configured fences.
    pub configured: u8,
    /// `FENCE_ACTION` 0: report only.
    pub report_only: bool,
}

impl FenceParams {
    /// The parameters as `value` gives them (0 for a name not held).
    pub fn from_values(value: &dyn Fn(&str) -> f64) -> FenceParams {
        FenceParams {
            enable: value("FENCE_ENABLE") != 0.0,
            auto_enable: value("FENCE_AUTOENABLE") != 0.0,
            configured: value("FENCE_TYPE").clamp(0.0, 255.0) as u8,
            report_only: value("FENCE_ACTION") == 0.0,
        }
    }
}

/// One vehicle's run-time fence mask, and the breaches FENCE_STATUS reports.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FenceSwitch {
    enabled: u8,
    last: Option<(bool, bool)>,
    /// Breaches judged (FENCE_STATUS `breach_count`).
    pub breach_count: u16,
    /// Milliseconds since boot of the last (`breach_time`).
    pub breach_time: u32,
}

/// `AC_Fence::present`: the configured fences that can act (the polygon only with items).
pub fn present(configured: u8, has_items: bool) -> u8 {
    let mask = CIRCLE | ALT_MIN | ALT_MAX | if has_items { POLYGON } else { 0 };
    configured & mask
}

impl FenceSwitch {
    /// `AC_Fence::update`: a change of `FENCE_ENABLE` or `FENCE_AUTOENABLE` (and the first
    /// look) sets the mask to the configured fences without the floor, or clears it.
    pub fn follow(&mut self, p: FenceParams) {
        let now = (p.enable, p.auto_enable);
        if self.last != Some(now) {
            self.last = Some(now);
            self.enabled = if p.enable || p.auto_enable {
                p.configured & !ALT_MIN
            } else {
                0
            };
        }
    }

    /// `GCS_MAVLINK::handle_command_do_fence_enable`: param1 0 disables, 1 enables (FAILED if
    /// none of the fences is present), 2 disables the floor only, anything else FAILED;
    /// param2 a `FENCE_TYPE` mask, 0 for all. Only configured fences change
    /// (`AC_Fence::enable`).
    pub fn command(&mut self, p1: f32, p2: f32, p: FenceParams, has_items: bool) -> MavResult {
        if !(p1.is_finite() && p2.is_finite()) {
            return MavResult::MAV_RESULT_FAILED;
        }
        let fences = match p2 as u8 {
            0 => ALL,
            f => f,
        };
        match p1 as i64 {
            0 => self.enable(false, fences, p.configured),
            1 if present(p.configured, has_items) & fences == 0 => {
                return MavResult::MAV_RESULT_FAILED;
            }
            1 => self.enable(true, fences, p.configured),
            2 => self.enable(false, ALT_MIN, p.configured),
            _ => return MavResult::MAV_RESULT_FAILED,
        }
        MavResult::MAV_RESULT_ACCEPTED
    }

    /// A breach judged at `ms` since boot.
    pub fn note_breach(&mut self, ms: u32) {
        self.breach_count = self.breach_count.saturating_add(1);
        self.breach_time = ms;
    }

    fn enable(&mut self, value: bool, fence_types: u8, configured: u8) {
        let f = configured & fence_types;
        if value {
            self.enabled |= f;
        } else {
            self.enabled &= !f;
        }
    }

    /// `AC_Fence::enabled`: any fence switched on (FENCE_STATUS is sent only then).
    pub fn enabled(&self) -> bool {
        self.enabled != 0
    }

    /// `AC_Fence::get_enabled_fences`: the fences switched on that are present.
    pub fn enabled_fences(&self, p: FenceParams, has_items: bool) -> u8 {
        self.enabled & present(p.configured, has_items)
    }

    /// The SYS_STATUS geofence bits (`AC_Fence::sys_status_present`, `sys_status_enabled`,
    /// `sys_status_failed`), `breached` now.
    pub fn sys_status(&self, p: FenceParams, has_items: bool, breached: bool) -> SysStatusFence {
        let present = present(p.configured, has_items) != 0;
        SysStatusFence {
            present,
            enabled: present && !p.report_only && self.enabled(),
            healthy: !(present && breached),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OFF: FenceParams = FenceParams {
        enable: false,
        auto_enable: false,
        configured: ALT_MAX | CIRCLE | POLYGON,
        report_only: false,
    };

    #[test]
    fn a_fence_enabled_at_run_time_is_on_without_its_parameter() {
        let mut s = FenceSwitch::default();
        s.follow(OFF);
        assert!(!s.enabled());
        assert_eq!(
            s.command(1.0, 0.0, OFF, false),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(
            s.enabled_fences(OFF, false),
            ALT_MAX | CIRCLE,
            "no items: no polygon"
        );
        assert_eq!(s.enabled_fences(OFF, true), ALT_MAX | CIRCLE | POLYGON);
        s.follow(OFF);
        assert!(
            s.enabled(),
            "the parameters did not change: the switch stays"
        );
        let st = s.sys_status(OFF, false, false);
        assert!(st.present && st.enabled && st.healthy);
        assert!(!s.sys_status(OFF, false, true).healthy, "breached");
        let report_only = FenceParams {
            report_only: true,
            ..OFF
        };
        assert!(
            !s.sys_status(report_only, false, false).enabled,
            "FENCE_ACTION 0"
        );
        assert!(s.enabled(), "but FENCE_STATUS is still sent");
        // Only the circle off (param2 a type mask), then everything off.
        assert_eq!(
            s.command(0.0, 2.0, OFF, false),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(s.enabled_fences(OFF, false), ALT_MAX);
        assert_eq!(
            s.command(0.0, 0.0, OFF, false),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert!(!s.enabled() && !s.sys_status(OFF, false, false).enabled);
    }

    #[test]
    fn do_fence_enable_refuses_what_ardupilot_refuses() {
        let mut s = FenceSwitch::default();
        let none = FenceParams {
            configured: POLYGON,
            ..OFF
        };
        s.follow(none);
        assert_eq!(
            s.command(1.0, 0.0, none, false),
            MavResult::MAV_RESULT_FAILED,
            "nothing present"
        );
        assert_eq!(
            s.command(3.0, 0.0, OFF, false),
            MavResult::MAV_RESULT_FAILED
        );
        assert_eq!(
            s.command(f32::NAN, 0.0, OFF, false),
            MavResult::MAV_RESULT_FAILED
        );
        assert_eq!(
            s.command(2.0, 0.0, OFF, false),
            MavResult::MAV_RESULT_ACCEPTED
        );
    }

    #[test]
    fn a_change_of_fence_enable_resets_the_switch() {
        let mut s = FenceSwitch::default();
        s.follow(OFF);
        s.command(1.0, 0.0, OFF, false);
        let on = FenceParams {
            enable: true,
            configured: ALT_MAX | CIRCLE | POLYGON | ALT_MIN,
            ..OFF
        };
        s.follow(on);
        assert_eq!(
            s.enabled_fences(on, true),
            ALT_MAX | CIRCLE | POLYGON,
            "not the floor"
        );
        s.follow(OFF);
        assert!(!s.enabled());
    }
}
