//! `--fence FILE`: the fence items in a readable YAML form, turned into the mission
//! encoding ([`FenceItem`]s in MAV_FRAME_GLOBAL), every value checked with the file and
//! the item named:
//!
//! ```yaml
//! exclusion_polygons: [[[47.3980, 8.5460], [47.3980, 8.5470], [47.3985, 8.5465]]]
//! inclusion_polygons: []
//! exclusion_circles: [{lat: 47.3990, lon: 8.5450, radius: 20}]
//! inclusion_circles: []
//! return_point: [47.3977, 8.5456]   # optional, stored, unused
//! home_circle: {radius: 150}          # optional, ArduPilot only (see below)
//! unknown_items: [{command: 5999}]    # a test aid (see below)
//! ```
//!
//! `home_circle` is ArduPilot's `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION` (5005): an inclusion
//! circle of that radius around home, served as current ArduPilot's
//! `MissionItemProtocol_Fence::get_item_as_mission_item` serves it (param1 the radius,
//! x = y = 0, z = 0); PX4 refuses it (`--autopilot px4` refuses such a file). `unknown_items`
//! is a test aid, not a firmware's behaviour: items of a command the MAVLink dialect lacks
//! (param1 and x, y, z 0), served as they are, to show how a client takes a fence it cannot
//! read; a command the dialect knows is refused. A file of more than 65,535 items (mission
//! counts are u16) is refused.
//!
//! serde_yaml stays behind this file.
//! It imports only its parent, `fence`.

use skylane_model::files::{MIB, ReadError, read_text};
use std::path::{Path, PathBuf};

use mavlink::dialects::common::{MavCmd, MavFrame};
use serde::Deserialize;

use super::{FenceItem, HOME_CIRCLE_INCLUSION, MAX_ITEMS, cmd, unknown_command};

/// A fence file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FenceFileError {
    /// The file could not be read.
    #[error("cannot read fence file {}: {cause}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why: the OS error, not a regular file, or over [`MAX_FENCE_FILE_BYTES`] (in the
        /// message, not a `source()`: printed once).
        cause: ReadError,
    },
    /// Not YAML of the expected shape.
    #[error("fence file {}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// What serde_yaml said, with line and column.
        message: String,
    },
    /// An item with a value out of range.
    #[error("fence file {}: {item} {problem}", path.display())]
    Item {
        /// The file.
        path: PathBuf,
        /// The item, as a path into the file (`exclusion_polygons[0][2]`).
        item: String,
        /// What is wrong with it.
        problem: String,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Circle {
    lat: f64,
    lon: f64,
    radius: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HomeCircle {
    radius: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Unknown {
    command: u16,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct FenceFile {
    home_circle: Option<HomeCircle>,
    unknown_items: Vec<Unknown>,
    exclusion_polygons: Vec<Vec<[f64; 2]>>,
    inclusion_polygons: Vec<Vec<[f64; 2]>>,
    exclusion_circles: Vec<Circle>,
    inclusion_circles: Vec<Circle>,
    return_point: Option<[f64; 2]>,
}

/// The largest fence file read: 16 MiB (the mission protocol's 65,535 items are about 4 MiB
/// of YAML).
pub const MAX_FENCE_FILE_BYTES: u64 = 16 * MIB;

/// Reads and checks the fence file at `path`.
pub fn load(path: &Path) -> Result<Vec<FenceItem>, FenceFileError> {
    let text = read_text(path, MAX_FENCE_FILE_BYTES).map_err(|cause| FenceFileError::Read {
        path: path.to_path_buf(),
        cause,
    })?;
    parse(&text).map_err(|e| match e {
        Problem::Syntax(message) => FenceFileError::Syntax {
            path: path.to_path_buf(),
            message,
        },
        Problem::Item(item, problem) => FenceFileError::Item {
            path: path.to_path_buf(),
            item,
            problem,
        },
    })
}

/// What is wrong with a file's text.
#[derive(Debug, PartialEq)]
pub enum Problem {
    /// Not YAML of the expected shape.
    Syntax(String),
    /// The item named and what is wrong with it.
    Item(String, String),
}

/// degE7 of a checked coordinate.
fn e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

fn place(item: &str, [lat, lon]: [f64; 2]) -> Result<(i32, i32), Problem> {
    if !(lat.is_finite() && lat.abs() <= 90.0) {
        return Err(Problem::Item(
            item.into(),
            format!("latitude {lat} must be in [-90, 90] degrees"),
        ));
    }
    if !(lon.is_finite() && lon.abs() <= 180.0) {
        return Err(Problem::Item(
            item.into(),
            format!("longitude {lon} must be in [-180, 180] degrees"),
        ));
    }
    Ok((e7(lat), e7(lon)))
}

/// The items of a fence file's text, in the order polygons (exclusion, inclusion), circles
/// (exclusion, inclusion), return point.
pub fn parse(text: &str) -> Result<Vec<FenceItem>, Problem> {
    let f: FenceFile = serde_yaml::from_str(text).map_err(|e| Problem::Syntax(e.to_string()))?;
    let mut items = Vec::new();
    let item = |command: MavCmd, param1, (x, y)| FenceItem {
        command: cmd(command),
        frame: MavFrame::MAV_FRAME_GLOBAL,
        param1,
        x,
        y,
        z: 0.0,
    };
    for (key, polygons, command) in [
        (
            "exclusion_polygons",
            &f.exclusion_polygons,
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        ),
        (
            "inclusion_polygons",
            &f.inclusion_polygons,
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        ),
    ] {
        for (i, poly) in polygons.iter().enumerate() {
            if poly.len() < 3 || poly.len() > usize::from(u16::MAX) {
                return Err(Problem::Item(
                    format!("{key}[{i}]"),
                    format!("has {} vertices; a polygon needs 3 or more", poly.len()),
                ));
            }
            for (j, v) in poly.iter().enumerate() {
                let p = place(&format!("{key}[{i}][{j}]"), *v)?;
                items.push(item(command, poly.len() as f32, p));
            }
        }
    }
    for (key, circles, command) in [
        (
            "exclusion_circles",
            &f.exclusion_circles,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
        ),
        (
            "inclusion_circles",
            &f.inclusion_circles,
            MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        ),
    ] {
        for (i, c) in circles.iter().enumerate() {
            let name = format!("{key}[{i}]");
            let r = radius(&name, c.radius)?;
            items.push(item(command, r, place(&name, [c.lat, c.lon])?));
        }
    }
    let numbered = |command, param1| FenceItem {
        command,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        param1,
        x: 0,
        y: 0,
        z: 0.0,
    };
    if let Some(c) = &f.home_circle {
        let r = radius("home_circle", c.radius)?;
        items.push(numbered(HOME_CIRCLE_INCLUSION, r));
    }
    for (i, u) in f.unknown_items.iter().enumerate() {
        if !unknown_command(u.command) {
            return Err(Problem::Item(
                format!("unknown_items[{i}]"),
                format!(
                    "command {} is one the dialect knows; a test item needs one it lacks",
                    u.command
                ),
            ));
        }
        items.push(numbered(u.command, 0.0));
    }
    if let Some(p) = f.return_point {
        let p = place("return_point", p)?;
        items.push(item(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, p));
    }
    if items.len() > MAX_ITEMS {
        return Err(Problem::Item(
            "file".into(),
            format!(
                "has {} items; the mission protocol counts at most {MAX_ITEMS}",
                items.len()
            ),
        ));
    }
    Ok(items)
}

/// A circle's radius in metres, finite above 0 as an f32.
fn radius(name: &str, r: f64) -> Result<f32, Problem> {
    let f = r as f32;
    if r.is_finite() && f.is_finite() && f > 0.0 {
        return Ok(f);
    }
    Err(Problem::Item(
        name.into(),
        format!("radius {r} must be a finite number of metres above 0"),
    ))
}
