//! The planned path for other tools, by the output file's extension: QGroundControl's `.plan`
//! and the `.waypoints` of Mission Planner and MAVProxy (a mission of NAV_WAYPOINTs in
//! GLOBAL_RELATIVE_ALT, flown by the autopilot in AUTO with straight legs), `.geojson` (the
//! path as a LineString with altitudes and the buildings as footprints with heights, for QGIS
//! or geojson.io) and `.kml` (the path with altitude, the buildings extruded, for Google
//! Earth). Every format holds latitudes and longitudes, so the world needs an `origin`. The
//! mission formats are checked as written: each straight leg, read back from the text at the
//! precision the file and MISSION_ITEM_INT keep (1e-7 degrees), must clear every raw building
//! by the world's buffer ([`clearance`]); a path that does not is refused, never written.
//!
//! May import: `planner` (the `plan --mission` legs), `mission` (its item model), `daemon`
//! (the fence's volumes, the anchor) and the model crate.

pub mod clearance;
pub mod flown;
mod geojson;
mod kml;
pub mod mission;
mod path_mission;

use std::path::Path;

use skylane_model::geo::{GeoFrame, GeoPoint, Plane};
use skylane_model::plan_file::{self, PlanFileError};

use crate::geometry::Vec3;
use crate::world::World;

pub use kml::KmlAltitude;
pub use path_mission::{MissionSettings, path_mission};

/// Metres added to the buffer when planning legs written as a mission, so that they, rounded
/// to the file's and MISSION_ITEM_INT's precision (1e-7 degrees, about 1 cm), still clear
/// every building by the buffer itself.
pub const ROUNDING_MARGIN_M: f64 = 0.1;

/// The formats `plan --out` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// QGroundControl's JSON plan.
    Plan,
    /// QGC WPL 110 (Mission Planner, MAVProxy).
    Waypoints,
    /// GeoJSON FeatureCollection.
    GeoJson,
    /// KML 2.2.
    Kml,
}

/// The extensions, in the order an error lists them.
pub const EXTENSIONS: &str = ".plan, .waypoints, .geojson, .kml";

impl ExportFormat {
    /// The format of `path`'s extension.
    pub fn of(path: &Path) -> Result<ExportFormat, ExportError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("plan") => Ok(ExportFormat::Plan),
            Some("waypoints") => Ok(ExportFormat::Waypoints),
            Some("geojson") => Ok(ExportFormat::GeoJson),
            Some("kml") => Ok(ExportFormat::Kml),
            _ => Err(ExportError::Extension {
                path: path.display().to_string(),
            }),
        }
    }
}

/// Why a path or mission was not exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// An extension none of the four.
    #[error("--out '{path}': unknown extension; write one of {EXTENSIONS}")]
    Extension {
        /// The file.
        path: String,
    },
    /// The world has no `origin`, so no latitude or longitude can be written.
    #[error(
        "world file '{world}' has no `origin` (origin: {{lat, lon, alt}}): {what} holds latitudes and longitudes"
    )]
    NoOrigin {
        /// The world file.
        world: String,
        /// What needs it.
        what: String,
    },
    /// A point the world's origin cannot place (too far from it).
    #[error(
        "{what} ({x:.1}, {y:.1}, {z:.1}) cannot be placed on the globe from the world's origin"
    )]
    OffTheGlobe {
        /// Which point.
        what: String,
        /// North, metres.
        x: f64,
        /// East, metres.
        y: f64,
        /// Up, metres.
        z: f64,
    },
    /// A written leg that does not clear a building by the buffer.
    #[error(
        "{leg} as written passes {clearance:.2} m from {building}, less than the buffer {buffer} m; nothing written"
    )]
    LegTooClose {
        /// Which leg.
        leg: String,
        /// Its distance to the nearest raw building, metres.
        clearance: f64,
        /// That building.
        building: String,
        /// The world's buffer.
        buffer: f64,
    },
    /// A written leg that leaves the geofence.
    #[error("{leg} as written breaches the geofence: {why}; nothing written")]
    LegInFence {
        /// Which leg.
        leg: String,
        /// The fence's words.
        why: String,
    },
    /// The written mission's flight cannot be read back.
    #[error(transparent)]
    Flown(#[from] flown::FlownError),
    /// The plan file could not be written or read.
    #[error(transparent)]
    File(#[from] PlanFileError),
    /// Writing a GeoJSON or KML file failed.
    #[error("cannot write '{path}': {source}")]
    Io {
        /// The file.
        path: String,
        /// The system's reason.
        source: std::io::Error,
    },
}

/// The world's frame on the Earth, or [`ExportError::NoOrigin`] naming `what` needs it.
pub fn world_frame(world: &World, world_file: &Path, what: &str) -> Result<GeoFrame, ExportError> {
    let no_origin = || ExportError::NoOrigin {
        world: world_file.display().to_string(),
        what: what.to_string(),
    };
    let origin = world.origin.ok_or_else(no_origin)?;
    GeoFrame::new(origin, Plane::World).ok_or_else(no_origin)
}

/// `v` on the globe, or [`ExportError::OffTheGlobe`].
fn to_global(
    frame: &GeoFrame,
    v: &Vec3,
    what: impl Fn() -> String,
) -> Result<GeoPoint, ExportError> {
    frame.to_global(v).ok_or_else(|| ExportError::OffTheGlobe {
        what: what(),
        x: v.x,
        y: v.y,
        z: v.z,
    })
}

/// Writes the planned `path` (world metres) to `out` in the format its extension says.
pub fn write_path(
    out: &Path,
    world: &World,
    frame: &GeoFrame,
    path: &[Vec3],
    settings: &MissionSettings,
    kml_altitude: KmlAltitude,
) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: out.display().to_string(),
        source,
    };
    match ExportFormat::of(out)? {
        f @ (ExportFormat::Plan | ExportFormat::Waypoints) => {
            let plan = path_mission(frame, path, settings, f)?;
            clearance::check_written(world, frame, &plan, f, None)?;
            plan_file::write(out, &plan)?;
        }
        ExportFormat::GeoJson => {
            std::fs::write(out, geojson::to_text(world, frame, path)?).map_err(io)?;
        }
        ExportFormat::Kml => {
            std::fs::write(out, kml::to_text(world, frame, path, kml_altitude)?).map_err(io)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod flown_tests;
#[cfg(test)]
mod tests;
