//! The stacks' fence limits, which are parameters, not fence items, read with the parameter
//! protocol (pure; time is the daemon's clock, passed in):
//!
//! - PX4: `GF_MAX_VER_DIST` (metres above home) and `GF_MAX_HOR_DIST` (metres from home), each
//!   off at 0 (`Geofence::isBelowMaxAltitude`, `Geofence::isCloserThanMaxDistToHome`).
//! - ArduPilot: `FENCE_ALT_MAX` (above home) when `FENCE_TYPE` has bit 0, `FENCE_RADIUS` (from
//!   home) when it has bit 1, both only with the fence on (`AC_Fence::check_fence_alt_max`,
//!   `AC_Fence::check_fence_circle`). On is what the parameters say (`FENCE_ENABLE`, or
//!   `FENCE_AUTOENABLE`: it turns itself on in flight) **or** what the stack publishes of its
//!   run-time switch, which `MAV_CMD_DO_FENCE_ENABLE` and an RC switch change without touching
//!   the parameters (`AC_Fence::enable`): SYS_STATUS's `MAV_SYS_STATUS_GEOFENCE` enabled bit
//!   (`AC_Fence::sys_status_enabled`), or a FENCE_STATUS heard in the last
//!   [`FENCE_STATUS_QUIET_S`] (`GCS_MAVLINK::send_fence_status` sends it only while the fence
//!   is on, also under `FENCE_ACTION` 0, report only, when the SYS_STATUS bit stays clear):
//!   on at once, off only after a quiet time of three [`FENCE_STATUS_FRESH_S`] windows, so
//!   reports coming with gaps near one window do not flip the limits (each flip re-places,
//!   announces and replans the fence).
//!   Any one of the three is enough: the fail-safe side is to keep a limit that may be off,
//!   never to drop one that may be on. Neither message says which fences are on, so a fence
//!   on at run time counts every configured kind (`FENCE_TYPE`).
//!
//! - ArduPilot's `FENCE_OPTIONS` bit 1 (`INCLUSION_UNION`): inside any inclusion zone is
//!   enough (`AC_PolyFence_loader::breached`); absent on firmware without it (intersection).
//!
//! Each name is asked with PARAM_REQUEST_READ until its PARAM_VALUE comes, again after
//! [`TIMEOUT_S`], at most [`RETRIES`] times; a name never answered is taken as absent (an older
//! firmware without it). A PARAM_VALUE heard at any time counts (both stacks send one to every
//! peer after a ground station's PARAM_SET), and everything is read again every
//! [`REREAD_S`].

use crate::control::dialect::Stack;

/// Seconds before a name is asked again.
pub const TIMEOUT_S: f64 = 1.5;
/// Asks of one name before it is taken as absent.
pub const RETRIES: u32 = 5;
/// Seconds between readings of every name.
pub const REREAD_S: f64 = 30.0;
/// Seconds a FENCE_STATUS says the fence is on (ArduPilot streams it with EXTENDED_STATUS,
/// at 1 to 4 Hz as ground stations ask: five seconds is several reports lost).
pub const FENCE_STATUS_FRESH_S: f64 = 5.0;
/// Seconds without a FENCE_STATUS before the fence counts as off again (hysteresis: on at
/// once with the first report, off only after three [`FENCE_STATUS_FRESH_S`] windows).
pub const FENCE_STATUS_QUIET_S: f64 = 3.0 * FENCE_STATUS_FRESH_S;

const PX4: [&str; 2] = ["GF_MAX_VER_DIST", "GF_MAX_HOR_DIST"];
const ARDUPILOT: [&str; 6] = [
    "FENCE_ENABLE",
    "FENCE_AUTOENABLE",
    "FENCE_TYPE",
    "FENCE_ALT_MAX",
    "FENCE_RADIUS",
    "FENCE_OPTIONS",
];
/// ArduPilot's FENCE_OPTIONS bit 1, `INCLUSION_UNION`.
const OPTION_INCLUSION_UNION: u32 = 2;
/// ArduPilot's FENCE_TYPE bits.
const TYPE_ALT_MAX: u32 = 1;
const TYPE_CIRCLE: u32 = 2;

/// The limits in force, relative to home.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Limits {
    /// Highest altitude above home, metres.
    pub ceiling: Option<f64>,
    /// Farthest horizontal distance from home, metres.
    pub radius: Option<f64>,
    /// Whether being inside any one inclusion zone is enough (ArduPilot's `FENCE_OPTIONS`
    /// bit 1); else inside every one ([`super::volumes`] says whose rule is which).
    pub inclusion_union: bool,
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    name: &'static str,
    value: Option<f64>,
    absent: bool,
    asks: u32,
    asked_at: f64,
}

/// The reading of one stack's fence parameters.
#[derive(Debug, Clone)]
pub struct LimitReader {
    stack: Stack,
    slots: Vec<Slot>,
    next_reread: f64,
    /// SYS_STATUS's geofence `enabled` bit, last heard.
    sys_enabled: bool,
    /// When a FENCE_STATUS was last heard.
    status_at: f64,
}

impl LimitReader {
    /// A reader for `stack`'s names, nothing asked yet.
    pub fn new(stack: Stack) -> Self {
        let names: &[&'static str] = match stack {
            Stack::Px4 => &PX4,
            Stack::ArduPilot => &ARDUPILOT,
        };
        let slots = names
            .iter()
            .map(|&name| Slot {
                name,
                value: None,
                absent: false,
                asks: 0,
                asked_at: f64::NEG_INFINITY,
            })
            .collect();
        LimitReader {
            stack,
            slots,
            next_reread: REREAD_S,
            sys_enabled: false,
            status_at: f64::NEG_INFINITY,
        }
    }

    /// The stack read.
    pub fn stack(&self) -> Stack {
        self.stack
    }

    /// The names to ask now.
    pub fn due(&mut self, now: f64) -> Vec<&'static str> {
        if now >= self.next_reread {
            self.next_reread = now + REREAD_S;
            for s in &mut self.slots {
                (s.asks, s.absent) = (0, false);
            }
        }
        let mut out = Vec::new();
        for s in &mut self.slots {
            let waiting = s.value.is_none() || s.asks == 0;
            if !waiting || s.absent || now - s.asked_at < TIMEOUT_S {
                continue;
            }
            if s.asks >= RETRIES {
                s.absent = true;
                continue;
            }
            s.asks += 1;
            s.asked_at = now;
            out.push(s.name);
        }
        out
    }

    /// Takes a PARAM_VALUE; true when it is one of ours and the limits may have changed.
    pub fn on_value(&mut self, name: &str, value: f64) -> bool {
        let Some(s) = self.slots.iter_mut().find(|s| s.name == name) else {
            return false;
        };
        // Answered: not asked again until the next reading.
        s.asks = s.asks.max(1);
        s.absent = false;
        let changed = s.value != Some(value);
        s.value = Some(value);
        changed
    }

    /// Takes SYS_STATUS's geofence `enabled` bit (`MAV_SYS_STATUS_GEOFENCE` in
    /// `onboard_control_sensors_enabled`).
    pub fn on_sys_status(&mut self, geofence_enabled: bool) {
        self.sys_enabled = geofence_enabled;
    }

    /// Takes a FENCE_STATUS heard at `now` (sent only while the fence is on).
    pub fn on_fence_status(&mut self, now: f64) {
        self.status_at = now;
    }

    /// Whether the stack publishes its fence as on at `now` (ArduPilot's run-time switch).
    fn switched_on(&self, now: f64) -> bool {
        self.sys_enabled || now - self.status_at <= FENCE_STATUS_QUIET_S
    }

    /// The limits at `now`, once every name is answered or absent (`None` before).
    pub fn limits(&self, now: f64) -> Option<Limits> {
        if self.slots.iter().any(|s| s.value.is_none() && !s.absent) {
            return None;
        }
        let get = |name: &str| {
            self.slots
                .iter()
                .find(|s| s.name == name)
                .and_then(|s| s.value)
                .filter(|v| v.is_finite())
        };
        let positive = |name: &str| get(name).filter(|&v| v > 0.0);
        Some(match self.stack {
            Stack::Px4 => Limits {
                ceiling: positive("GF_MAX_VER_DIST"),
                radius: positive("GF_MAX_HOR_DIST"),
                inclusion_union: false,
            },
            Stack::ArduPilot => {
                let on = [get("FENCE_ENABLE"), get("FENCE_AUTOENABLE")]
                    .iter()
                    .any(|v| v.is_some_and(|v| v != 0.0))
                    || self.switched_on(now);
                let kinds = get("FENCE_TYPE").map_or(0, |t| t.clamp(0.0, 255.0) as u32);
                let with = |bit: u32, name: &str| {
                    (on && kinds & bit != 0).then(|| positive(name)).flatten()
                };
                let options = get("FENCE_OPTIONS").map_or(0, |o| o.clamp(0.0, 65535.0) as u32);
                Limits {
                    ceiling: with(TYPE_ALT_MAX, "FENCE_ALT_MAX"),
                    radius: with(TYPE_CIRCLE, "FENCE_RADIUS"),
                    inclusion_union: options & OPTION_INCLUSION_UNION != 0,
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(r: &mut LimitReader, values: &[(&str, f64)]) {
        for (n, v) in values {
            r.on_value(n, *v);
        }
    }

    #[test]
    fn px4_limits_are_its_two_distances_off_at_zero() {
        let mut r = LimitReader::new(Stack::Px4);
        assert_eq!(r.due(0.0), PX4.to_vec());
        assert_eq!(r.limits(0.0), None, "nothing answered yet");
        answer(
            &mut r,
            &[("GF_MAX_VER_DIST", 120.0), ("GF_MAX_HOR_DIST", 0.0)],
        );
        let l = r.limits(0.0).unwrap();
        assert_eq!((l.ceiling, l.radius), (Some(120.0), None));
        assert!(r.due(1.0).is_empty() && r.due(10.0).is_empty(), "answered");
    }

    #[test]
    fn ardupilot_limits_need_the_fence_on_and_their_type_bit() {
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        let mut all = ARDUPILOT_OFF.to_vec();
        answer(&mut r, &all);
        assert_eq!(r.limits(0.0), Some(Limits::default()), "fence off");
        all[0].1 = 1.0;
        answer(&mut r, &all);
        let l = r.limits(0.0).unwrap();
        assert_eq!((l.ceiling, l.radius), (Some(100.0), Some(300.0)));
        answer(&mut r, &[("FENCE_TYPE", 4.0)]);
        assert_eq!(r.limits(0.0), Some(Limits::default()), "polygons only");
        answer(&mut r, &[("FENCE_ENABLE", 0.0), ("FENCE_AUTOENABLE", 1.0)]);
        answer(&mut r, &[("FENCE_TYPE", 1.0)]);
        assert_eq!(r.limits(0.0).unwrap().ceiling, Some(100.0), "auto-enabled");
    }

    const ARDUPILOT_OFF: [(&str, f64); 6] = [
        ("FENCE_ENABLE", 0.0),
        ("FENCE_AUTOENABLE", 0.0),
        ("FENCE_TYPE", 7.0),
        ("FENCE_ALT_MAX", 100.0),
        ("FENCE_RADIUS", 300.0),
        ("FENCE_OPTIONS", 0.0),
    ];

    #[test]
    fn ardupilot_fence_options_bit_1_is_the_union_of_inclusion_zones() {
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        answer(&mut r, &ARDUPILOT_OFF);
        assert!(
            !r.limits(0.0).unwrap().inclusion_union,
            "default: intersection"
        );
        answer(&mut r, &[("FENCE_OPTIONS", 3.0)]);
        assert!(r.limits(0.0).unwrap().inclusion_union);
        answer(&mut r, &[("FENCE_OPTIONS", 1.0)]);
        assert!(
            !r.limits(0.0).unwrap().inclusion_union,
            "ArduPlane's default, bit 0"
        );
    }

    #[test]
    fn a_fence_enabled_at_run_time_is_treated_as_on() {
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        answer(&mut r, &ARDUPILOT_OFF);
        assert_eq!(
            r.limits(1.0),
            Some(Limits::default()),
            "off by its parameters"
        );
        // MAV_CMD_DO_FENCE_ENABLE from a ground station: SYS_STATUS says enabled.
        r.on_sys_status(true);
        let l = r.limits(2.0).unwrap();
        assert_eq!((l.ceiling, l.radius), (Some(100.0), Some(300.0)));
        // Switched off again: the bit clears and no FENCE_STATUS comes; the limits drop.
        r.on_sys_status(false);
        assert_eq!(r.limits(3.0), Some(Limits::default()));
    }

    #[test]
    fn a_report_only_fence_is_on_while_its_fence_status_comes() {
        // FENCE_ACTION 0: SYS_STATUS's enabled bit stays clear; FENCE_STATUS still comes.
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        answer(&mut r, &ARDUPILOT_OFF);
        r.on_sys_status(false);
        r.on_fence_status(10.0);
        assert_eq!(
            r.limits(10.0 + FENCE_STATUS_QUIET_S).unwrap().radius,
            Some(300.0)
        );
        assert_eq!(
            r.limits(10.1 + FENCE_STATUS_QUIET_S),
            Some(Limits::default()),
            "no FENCE_STATUS for 15 s: off"
        );
    }

    #[test]
    fn fence_status_gaps_near_the_window_do_not_flip_the_limits() {
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        answer(&mut r, &ARDUPILOT_OFF);
        // Reports a little more than one window apart (lost or slow EXTENDED_STATUS).
        let gap = FENCE_STATUS_FRESH_S + 0.5;
        let mut next = 0.0;
        let mut t = 0.0;
        while t < 60.0 {
            if t >= next {
                r.on_fence_status(t);
                next += gap;
            }
            assert_eq!(
                r.limits(t).unwrap().radius,
                Some(300.0),
                "flipped off at {t}"
            );
            t += 0.25;
        }
        // The reports stop: off only after the quiet time.
        let last = next - gap;
        assert_eq!(
            r.limits(last + FENCE_STATUS_QUIET_S).unwrap().radius,
            Some(300.0)
        );
        assert_eq!(
            r.limits(last + FENCE_STATUS_QUIET_S + 0.1),
            Some(Limits::default())
        );
    }

    #[test]
    fn a_fence_on_by_its_parameters_stays_on_whatever_is_published() {
        let mut r = LimitReader::new(Stack::ArduPilot);
        r.due(0.0);
        let mut on = ARDUPILOT_OFF;
        on[0].1 = 1.0;
        answer(&mut r, &on);
        r.on_sys_status(false);
        assert_eq!(
            r.limits(100.0).unwrap().ceiling,
            Some(100.0),
            "fail safe: kept"
        );
        // PX4 has no run-time switch: its parameters alone.
        let mut p = LimitReader::new(Stack::Px4);
        p.due(0.0);
        answer(
            &mut p,
            &[("GF_MAX_VER_DIST", 0.0), ("GF_MAX_HOR_DIST", 0.0)],
        );
        p.on_sys_status(true);
        assert_eq!(p.limits(1.0), Some(Limits::default()));
    }

    #[test]
    fn a_name_never_answered_is_asked_five_times_then_taken_as_absent() {
        let mut r = LimitReader::new(Stack::Px4);
        let mut asks = 0;
        let mut t = 0.0;
        while t < 20.0 {
            asks += r.due(t).iter().filter(|n| **n == "GF_MAX_HOR_DIST").count();
            if t == 0.0 {
                answer(&mut r, &[("GF_MAX_VER_DIST", 50.0)]);
            }
            t += 0.25;
        }
        assert_eq!(asks, RETRIES as usize);
        let l = r.limits(0.0).unwrap();
        assert_eq!((l.ceiling, l.radius), (Some(50.0), None));
    }

    #[test]
    fn a_change_heard_later_counts_and_everything_is_read_again() {
        let mut r = LimitReader::new(Stack::Px4);
        r.due(0.0);
        answer(
            &mut r,
            &[("GF_MAX_VER_DIST", 50.0), ("GF_MAX_HOR_DIST", 0.0)],
        );
        assert!(
            r.on_value("GF_MAX_VER_DIST", 40.0),
            "a GCS's PARAM_SET echoed"
        );
        assert!(!r.on_value("GF_MAX_VER_DIST", 40.0), "the same again");
        assert!(!r.on_value("MPC_XY_VEL_MAX", 12.0), "not ours");
        assert_eq!(r.limits(0.0).unwrap().ceiling, Some(40.0));
        assert_eq!(r.due(REREAD_S).len(), 2);
        assert_eq!(
            r.limits(0.0).unwrap().ceiling,
            Some(40.0),
            "kept while re-read"
        );
    }
}
