//! A planned path as a ground station's mission: one NAV_WAYPOINT (GLOBAL_RELATIVE_ALT) per
//! path point, the start included, with the planned home on the ground below the start.
//! Altitudes relative to home are the path's z: the world's z = 0 is the ground at the
//! origin's altitude, where the vehicle arms (a flat city).

use skylane_model::geo::{GeoFrame, GeoPoint};
use skylane_model::plan_file::{FIRMWARE_PX4, MissionFileItem, PlanFile, VEHICLE_QUADROTOR};

use super::{ExportError, ExportFormat, to_global};
use crate::geometry::Vec3;

/// The mission settings a `.plan` carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionSettings {
    /// MAV_AUTOPILOT (12 PX4, 3 ArduPilot).
    pub firmware_type: u8,
    /// MAV_TYPE (2 quadrotor).
    pub vehicle_type: u8,
    /// Cruise speed, m/s (fixed wing).
    pub cruise_speed: f64,
    /// Hover speed, m/s (multicopter).
    pub hover_speed: f64,
}

impl Default for MissionSettings {
    fn default() -> Self {
        MissionSettings {
            firmware_type: FIRMWARE_PX4,
            vehicle_type: VEHICLE_QUADROTOR,
            cruise_speed: 15.0,
            hover_speed: 5.0,
        }
    }
}

/// The planned home for a path starting at `start`: on the ground below it.
pub fn home_below(frame: &GeoFrame, start: &Vec3) -> Result<GeoPoint, ExportError> {
    to_global(frame, &Vec3::new(start.x, start.y, 0.0), || {
        "the planned home".to_string()
    })
}

/// A waypoint item at world point `p`: param4 (yaw) NaN in a `.plan` (QGroundControl's
/// "unchanged"), 0 in a `.waypoints` (as Mission Planner writes it).
pub fn waypoint(
    frame: &GeoFrame,
    p: &Vec3,
    format: ExportFormat,
    what: impl Fn() -> String,
) -> Result<MissionFileItem, ExportError> {
    let g = to_global(frame, p, what)?;
    let mut it = MissionFileItem::waypoint(g.lat, g.lon, p.z);
    if format == ExportFormat::Waypoints {
        it.params[3] = 0.0;
    }
    Ok(it)
}

/// The path as a mission of waypoints (see the module comment).
pub fn path_mission(
    frame: &GeoFrame,
    path: &[Vec3],
    settings: &MissionSettings,
    format: ExportFormat,
) -> Result<PlanFile, ExportError> {
    let home = match path.first() {
        Some(s) => Some(home_below(frame, s)?),
        None => None,
    };
    let items = path
        .iter()
        .enumerate()
        .map(|(i, p)| waypoint(frame, p, format, || format!("path point {i}")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PlanFile {
        items,
        home,
        cruise_speed: Some(settings.cruise_speed),
        hover_speed: Some(settings.hover_speed),
        firmware_type: settings.firmware_type,
        vehicle_type: settings.vehicle_type,
        ..PlanFile::default()
    })
}
