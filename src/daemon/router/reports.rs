//! Telemetry checked into [`Report`]s, pure: positions, global positions, origins and home,
//! heartbeats, each dropped and counted when a number is non-finite or implausible; and what
//! the autopilot says that the journal should show. Imports only [`super::effects`].

use mavlink::dialects::ardupilotmega::{
    ATTITUDE_DATA, EXTENDED_SYS_STATE_DATA, EkfStatusFlags, GLOBAL_POSITION_INT_DATA,
    LOCAL_POSITION_NED_DATA, MavCmd, MavMessage, MavModeFlag, MavResult, MavSeverity,
    WIND_COV_DATA, WIND_DATA,
};
use skylane_model::geo::GeoPoint;
use std::f64::consts::PI;

use super::effects::{Count, Effects, Report, Slot};
use crate::config::MavlinkConfig;
use crate::control::Attitude;
use crate::daemon::messages::SENT_COMMANDS;
use crate::geometry::Vec3;
use crate::vehicle::State;

/// Largest plausible position magnitude (m) and speed (m/s) in telemetry.
const MAX_POS: f64 = 1.0e6;
const MAX_SPEED: f64 = 300.0;

/// Largest plausible bank or pitch in ATTITUDE, radians.
const MAX_ROLL: f64 = std::f64::consts::FRAC_PI_2;

/// What the autopilot tells us that the journal should show: a COMMAND_ACK refusing one of
/// our commands (any of [`SENT_COMMANDS`], addressed to us or to nobody in particular), with
/// the command and the stack's result, and a STATUSTEXT of WARNING or worse (PX4's "Arming
/// denied: ...", ArduPilot's "PreArm: ..." come as CRITICAL). A refused carrot
/// (`DO_REPOSITION`, sent five times a second) is not journalled here but handed on as
/// [`Effects::refused`]: the goto control loop says it once per burst and holds (`goto`; a
/// surveil fleet's refused carrot is journalled here, as the router's refusals are, and its
/// slot's carrots held by the fleet loop). `sysid` is the sender's system id, named in the line.
pub(super) fn autopilot_says(
    id: &MavlinkConfig,
    msg: &MavMessage,
    goto: bool,
    sysid: u32,
) -> Effects {
    let mut refused = None;
    let warn = match msg {
        MavMessage::COMMAND_ACK(a)
            if SENT_COMMANDS.contains(&a.command)
                && (a.target_system == 0 || a.target_system == id.autopilot_system)
                && (a.target_component == 0 || a.target_component == id.component)
                && !matches!(
                    a.result,
                    MavResult::MAV_RESULT_ACCEPTED | MavResult::MAV_RESULT_IN_PROGRESS
                ) =>
        {
            refused = Some((a.command, a.result));
            (!goto || a.command != MavCmd::MAV_CMD_DO_REPOSITION).then(|| {
                format!(
                    "autopilot (system {sysid}) refused {:?} with {:?}",
                    a.command, a.result
                )
            })
        }
        MavMessage::STATUSTEXT(t)
            if (t.severity as u32) <= MavSeverity::MAV_SEVERITY_WARNING as u32 =>
        {
            let text = String::from_utf8_lossy(t.text.as_ref());
            Some(format!("autopilot says: {}", text.trim_end_matches('\0')))
        }
        _ => None,
    };
    Effects {
        warn,
        refused,
        ..Effects::default()
    }
}

/// A position for `slot`, if every number is finite and plausible.
pub(super) fn position(slot: Slot, p: &LOCAL_POSITION_NED_DATA) -> Effects {
    let state = State {
        pos: Vec3::new(f64::from(p.x), f64::from(p.y), -f64::from(p.z)),
        vel: Vec3::new(f64::from(p.vx), f64::from(p.vy), -f64::from(p.vz)),
    };
    if state.is_finite() && state.pos.norm() <= MAX_POS && state.vel.norm() <= MAX_SPEED {
        Effects {
            report: Some((slot, Report::Position(state))),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// A global position for `slot`, if it is on the Earth (a 0, 0 fix means none yet).
pub(super) fn global(slot: Slot, g: &GLOBAL_POSITION_INT_DATA) -> Effects {
    let (lat, lon, alt) = (
        f64::from(g.lat) * 1e-7,
        f64::from(g.lon) * 1e-7,
        f64::from(g.alt) * 1e-3,
    );
    let none = g.lat == 0 && g.lon == 0;
    if lat.abs() <= 89.0 && lon.abs() <= 180.0 && alt.abs() <= 20_000.0 && !none {
        Effects {
            report: Some((slot, Report::Global { lat, lon, alt })),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// A position on the Earth (degrees × 1e7, millimetres AMSL) as `report`, if it is on the
/// Earth and not the 0, 0 of "none yet".
pub(super) fn located(
    slot: Slot,
    lat: i32,
    lon: i32,
    alt_mm: i32,
    report: fn(GeoPoint) -> Report,
) -> Effects {
    let p = GeoPoint {
        lat: f64::from(lat) * 1e-7,
        lon: f64::from(lon) * 1e-7,
        alt: f64::from(alt_mm) * 1e-3,
    };
    let none = lat == 0 && lon == 0;
    if p.is_valid() && p.lat.abs() <= 89.0 && p.alt.abs() <= 20_000.0 && !none {
        Effects {
            report: Some((slot, report(p))),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// Largest plausible wind, m/s.
const MAX_WIND: f64 = 80.0;

/// The wind for `slot`, if every part is finite and plausible.
/// ATTITUDE checked: roll and pitch within [`MAX_ROLL`], yaw within two turns, all finite.
pub(super) fn attitude(slot: Slot, a: &ATTITUDE_DATA) -> Effects {
    let (roll, pitch, yaw) = (f64::from(a.roll), f64::from(a.pitch), f64::from(a.yaw));
    let bounded = |x: f64, limit: f64| x.is_finite() && x.abs() <= limit;
    if !(bounded(roll, MAX_ROLL) && bounded(pitch, MAX_ROLL) && bounded(yaw, 2.0 * PI)) {
        return Effects {
            count: Some(Count::BadTelemetry),
            ..Effects::default()
        };
    }
    Effects {
        report: Some((slot, Report::Attitude(Attitude { roll, pitch, yaw }))),
        ..Effects::default()
    }
}

fn wind(slot: Slot, w: Vec3) -> Effects {
    if w.iter().all(|c| c.is_finite()) && w.norm() <= MAX_WIND {
        Effects {
            report: Some((slot, Report::Wind(w))),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// PX4's WIND_COV (`MavlinkStreamWindCov::send`): north, east and down, m/s.
pub(super) fn wind_cov(slot: Slot, w: &WIND_COV_DATA) -> Effects {
    let (n, e, d) = (
        f64::from(w.wind_x),
        f64::from(w.wind_y),
        f64::from(w.wind_z),
    );
    wind(slot, Vec3::new(n, e, -d))
}

/// ArduPilot's WIND (`GCS_MAVLINK_Plane::send_wind`): the bearing the wind blows from
/// (degrees), its 3-D speed, its vertical part (down), m/s.
pub(super) fn ardupilot_wind(slot: Slot, w: &WIND_DATA) -> Effects {
    let (from, speed, down) = (
        f64::from(w.direction).to_radians(),
        f64::from(w.speed),
        f64::from(w.speed_z),
    );
    let level = (speed * speed - down * down).max(0.0).sqrt();
    wind(
        slot,
        Vec3::new(-level * from.cos(), -level * from.sin(), -down),
    )
}

/// The horizontal standard deviation in ODOMETRY's pose covariance (PX4's
/// `MavlinkStreamOdometry::send` puts the position's variances at entries 0 and 6 of the
/// upper triangle; MAVLink: NaN in the first entry when unknown): the larger of north and
/// east, metres; `None` when either is not a finite variance (>= 0).
pub(super) fn horizontal_sigma(cov: &[f32; 21]) -> Option<f64> {
    let (n, e) = (f64::from(cov[0]), f64::from(cov[6]));
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    (ok(n) && ok(e)).then(|| n.max(e).sqrt())
}

/// Whether ArduPilot's EKF_STATUS_REPORT flags give a horizontal position: relative or
/// absolute (`NavEKF2_core::updateFilterStatus` clears both on `posTimeout`, EKF3's alike),
/// and not the constant-position mode of an EKF without aiding.
pub(super) fn has_horizontal_position(flags: EkfStatusFlags) -> bool {
    flags.intersects(EkfStatusFlags::EKF_POS_HORIZ_REL | EkfStatusFlags::EKF_POS_HORIZ_ABS)
        && !flags.contains(EkfStatusFlags::EKF_CONST_POS_MODE)
}

#[cfg(test)]
#[test]
fn the_ekf_has_a_horizontal_position_while_it_says_so_and_is_not_in_constant_position_mode() {
    use EkfStatusFlags as F;
    let healthy = F::EKF_ATTITUDE | F::EKF_POS_HORIZ_REL | F::EKF_POS_HORIZ_ABS;
    assert!(has_horizontal_position(healthy));
    assert!(has_horizontal_position(F::EKF_POS_HORIZ_REL));
    assert!(!has_horizontal_position(
        F::EKF_ATTITUDE | F::EKF_POS_VERT_ABS
    ));
    assert!(!has_horizontal_position(healthy | F::EKF_CONST_POS_MODE));
}

#[cfg(test)]
#[test]
fn the_horizontal_sigma_is_read_from_the_covariance_or_not_at_all() {
    let mut cov = [f32::NAN; 21];
    assert_eq!(horizontal_sigma(&cov), None);
    cov[0] = 4.0;
    cov[6] = 9.0;
    assert_eq!(horizontal_sigma(&cov), Some(3.0));
    cov[6] = -1.0;
    assert_eq!(horizontal_sigma(&cov), None);
    cov[6] = f32::INFINITY;
    assert_eq!(horizontal_sigma(&cov), None);
}

/// EXTENDED_SYS_STATE as it is: both fields are enums the codec has checked.
pub(super) fn extended(e: &EXTENDED_SYS_STATE_DATA) -> Report {
    Report::Extended {
        vtol: e.vtol_state,
        landed: e.landed_state,
    }
}

/// HEARTBEAT's armed flag and custom mode.
pub(super) fn heartbeat(hb: &mavlink::dialects::ardupilotmega::HEARTBEAT_DATA) -> Report {
    Report::Heartbeat {
        armed: hb
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        custom_mode: hb.custom_mode,
        mav_type: hb.mavtype,
        autopilot: hb.autopilot,
    }
}
