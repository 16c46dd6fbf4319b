//! Mission plan files as the ground stations write them: QGroundControl's JSON `.plan` and the
//! `QGC WPL 110` text that Mission Planner, MAVProxy and pymavlink's `mavwp` load. One
//! [`PlanFile`] for both: the mission items (each a MAV_CMD, a MAV_FRAME, seven params and
//! `autocontinue`), the planned home, the geofence polygons and circles with their inclusion
//! flags, the rally points, the cruise and hover speeds and the firmware and vehicle types.
//! [`read`] picks the format by extension; [`write`] writes either; [`raw`] turns items into
//! the MISSION_ITEM_INT wire layout and back. The readers and their sources are in
//! `docs/research-issue-26-files.md`.
//!
//! Invariants of a [`PlanFile`] that [`read`] returns: at most [`MAX_ITEMS`] items, at most
//! [`MAX_FILE_BYTES`] read; no infinity anywhere; NaN only where MAVLink means "unset"
//! (params 1 to 4, and params 5 to 7 of an item in `MAV_FRAME_MISSION`), never as the latitude,
//! longitude or altitude of an item in a global or local frame; latitudes in [-90, 90] and
//! longitudes in [-180, 180] for global frames; a `DO_JUMP`'s param1 is the 1-based number of
//! its target in [`PlanFile::items`] (the home is item 0, as in a WPL file and in
//! QGroundControl's `doJumpId`s). A file is untrusted: every refusal is a [`PlanFileError`]
//! naming the file, the line or item, and why.
//!
//! May import: `geo`, `transport` (the MISSION_ITEM_INT layout) and `show` only.

mod error;
mod json;
mod qgc;
mod qgc_save;
pub mod raw;
mod wpl;

#[cfg(test)]
mod tests;

use std::io::Read;
use std::path::Path;

pub use error::{Fault, PlanFileError};

use crate::geo::GeoPoint;

/// Largest plan file read, bytes (a 5000-item `.plan` is about 2 MB).
pub const MAX_FILE_BYTES: u64 = 8 * 1024 * 1024;
/// Most mission items accepted (more than PX4's dataman or ArduPilot's storage holds).
pub const MAX_ITEMS: usize = 5000;
/// Most fence vertices, circles and rally points accepted, each.
pub const MAX_FENCE_ITEMS: usize = 5000;

/// MAV_CMD_NAV_WAYPOINT.
pub const NAV_WAYPOINT: u16 = 16;
/// MAV_CMD_DO_JUMP (param1: the item jumped to).
pub const DO_JUMP: u16 = 177;
/// MAV_FRAME_GLOBAL (altitude above mean sea level).
pub const FRAME_GLOBAL: u8 = 0;
/// MAV_FRAME_MISSION (no position: params 5 to 7 are not coordinates).
pub const FRAME_MISSION: u8 = 2;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT (altitude above home).
pub const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
/// MAV_AUTOPILOT_ARDUPILOTMEGA.
pub const FIRMWARE_ARDUPILOT: u8 = 3;
/// MAV_AUTOPILOT_PX4.
pub const FIRMWARE_PX4: u8 = 12;
/// MAV_TYPE_QUADROTOR.
pub const VEHICLE_QUADROTOR: u8 = 2;

/// The frames whose params 5 and 6 are latitude and longitude in degrees: GLOBAL,
/// GLOBAL_RELATIVE_ALT, their _INT forms and the two terrain frames.
pub fn is_global_frame(frame: u8) -> bool {
    matches!(frame, 0 | 3 | 5 | 6 | 10 | 11)
}

/// The frames whose params 5 to 7 are a position (every frame but MAV_FRAME_MISSION).
pub fn is_positional_frame(frame: u8) -> bool {
    frame != FRAME_MISSION
}

/// One mission item as a file holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionFileItem {
    /// The MAV_CMD, as a number.
    pub command: u16,
    /// The MAV_FRAME, as a number.
    pub frame: u8,
    /// param1 to param7; for a positional frame params 5 to 7 are latitude (degrees, or
    /// local x metres), longitude (or y) and altitude (metres, as the frame says).
    pub params: [f64; 7],
    /// Go on to the next item when this one is done.
    pub autocontinue: bool,
}

impl MissionFileItem {
    /// A NAV_WAYPOINT at (`lat`, `lon`) degrees, `alt` metres above home, no hold.
    pub fn waypoint(lat: f64, lon: f64, alt: f64) -> MissionFileItem {
        MissionFileItem {
            command: NAV_WAYPOINT,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, f64::NAN, lat, lon, alt],
            autocontinue: true,
        }
    }
}

/// A geofence polygon: its vertices (latitude, longitude degrees) in order.
#[derive(Debug, Clone, PartialEq)]
pub struct FencePolygon {
    /// True: the vehicle must stay inside; false: it must stay out.
    pub inclusion: bool,
    /// (latitude, longitude) degrees.
    pub vertices: Vec<[f64; 2]>,
}

/// A geofence circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceCircle {
    /// True: the vehicle must stay inside; false: it must stay out.
    pub inclusion: bool,
    /// (latitude, longitude) degrees of the centre.
    pub center: [f64; 2],
    /// Metres.
    pub radius: f64,
}

/// A whole plan: mission, planned home, geofence, rally points and the mission settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFile {
    /// The mission, in order (the home is not an item).
    pub items: Vec<MissionFileItem>,
    /// The planned home (altitude AMSL); a WPL file's line 0.
    pub home: Option<GeoPoint>,
    /// Geofence polygons.
    pub polygons: Vec<FencePolygon>,
    /// Geofence circles.
    pub circles: Vec<FenceCircle>,
    /// Rally points (latitude, longitude degrees, altitude metres above home).
    pub rally_points: Vec<[f64; 3]>,
    /// Planned cruise speed, m/s (fixed wing).
    pub cruise_speed: Option<f64>,
    /// Planned hover speed, m/s (multicopter).
    pub hover_speed: Option<f64>,
    /// MAV_AUTOPILOT the plan is for.
    pub firmware_type: u8,
    /// MAV_TYPE the plan is for.
    pub vehicle_type: u8,
}

impl Default for PlanFile {
    fn default() -> Self {
        PlanFile {
            items: Vec::new(),
            home: None,
            polygons: Vec::new(),
            circles: Vec::new(),
            rally_points: Vec::new(),
            cruise_speed: None,
            hover_speed: None,
            firmware_type: FIRMWARE_PX4,
            vehicle_type: VEHICLE_QUADROTOR,
        }
    }
}

/// The two plan formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// QGroundControl's JSON `.plan`.
    Qgc,
    /// `QGC WPL 110` text (`.waypoints`, `.txt`, `.mission`).
    Wpl,
}

impl Format {
    /// The format a file name's extension says; `None` for any other.
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "plan" => Some(Format::Qgc),
            "waypoints" | "txt" | "mission" => Some(Format::Wpl),
            _ => None,
        }
    }
}

/// Reads a plan file by its extension (`.plan`: QGroundControl JSON; `.waypoints`, `.txt`,
/// `.mission`: QGC WPL 110), refusing more than [`MAX_FILE_BYTES`]; a WPL-named file whose
/// text is JSON (QGroundControl's old `.mission`) is refused as such.
pub fn read(path: &Path) -> Result<PlanFile, PlanFileError> {
    let name = path.display().to_string();
    let format = Format::of(path).ok_or_else(|| PlanFileError::Extension { path: name.clone() })?;
    let io = |source| PlanFileError::Io {
        path: name.clone(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(PlanFileError::TooLarge {
            path: name,
            limit: MAX_FILE_BYTES,
        });
    }
    let text =
        String::from_utf8(bytes).map_err(|_| PlanFileError::NotUtf8 { path: name.clone() })?;
    // `.mission` is WPL text for Mission Planner but QGroundControl's old JSON for QGC.
    if format == Format::Wpl && text.trim_start().starts_with('{') {
        return Err(PlanFileError::OldQgcMission { path: name });
    }
    parse(&text, format, &name)
}

/// Parses a plan's text in `format`; `source` names it in errors.
pub fn parse(text: &str, format: Format, source: &str) -> Result<PlanFile, PlanFileError> {
    match format {
        Format::Qgc => qgc::parse(text, source),
        Format::Wpl => wpl::parse(text, source),
    }
}

/// The plan as text in `format`.
pub fn to_text(plan: &PlanFile, format: Format) -> String {
    match format {
        Format::Qgc => qgc_save::to_text(plan),
        Format::Wpl => wpl::to_text(plan),
    }
}

/// Writes the plan to `path` in the format its extension says.
pub fn write(path: &Path, plan: &PlanFile) -> Result<(), PlanFileError> {
    let name = path.display().to_string();
    let format = Format::of(path).ok_or_else(|| PlanFileError::Extension { path: name.clone() })?;
    std::fs::write(path, to_text(plan, format))
        .map_err(|source| PlanFileError::Io { path: name, source })
}

/// Checks one item's numbers against the module's invariants (see the module comment).
fn check_item(item: &MissionFileItem) -> Result<(), Fault> {
    for (k, v) in item.params.iter().enumerate() {
        let nan_ok = k < 4 || !is_positional_frame(item.frame);
        if v.is_infinite() || (v.is_nan() && !nan_ok) {
            return Err(Fault::NotFinite {
                key: PARAM_NAMES[k],
            });
        }
    }
    if is_global_frame(item.frame) {
        let [lat, lon] = [item.params[4], item.params[5]];
        if lat.abs() > 90.0 {
            return Err(Fault::OutOfRange {
                key: "param5 (latitude)",
                value: lat,
                range: "-90..=90",
            });
        }
        if lon.abs() > 180.0 {
            return Err(Fault::OutOfRange {
                key: "param6 (longitude)",
                value: lon,
                range: "-180..=180",
            });
        }
    }
    Ok(())
}

/// Checks a latitude/longitude pair of a fence vertex, circle centre, rally point or home.
fn check_lat_lon(lat: f64, lon: f64) -> Result<(), Fault> {
    if !lat.is_finite() || !lon.is_finite() {
        return Err(Fault::NotFinite { key: "coordinate" });
    }
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        return Err(Fault::OffTheGlobe { lat, lon });
    }
    Ok(())
}

/// The params' names in errors.
const PARAM_NAMES: [&str; 7] = [
    "param1",
    "param2",
    "param3",
    "param4",
    "param5 (latitude / x)",
    "param6 (longitude / y)",
    "param7 (altitude / z)",
];
