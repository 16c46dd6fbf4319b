//! The autopilot's stored geofence: the items as the MAVLink mission protocol carries them
//! (`mission_type` FENCE), checked as an upload is checked, and the shapes they make on the
//! world plane (x north, y east). Fences here stand from the ground up: only x and y count.
//! Pure: no I/O, no clock. Invariant: a [`Fence`] holds only items [`Fence::new`] accepted,
//! at most 65,535 of them (mission counts are u16), and its [`Fence::id`] is 0 exactly when
//! it holds none.
//!
//! Commands are numbers, not the dialect's enum: ArduPilot's home circle
//! ([`HOME_CIRCLE_INCLUSION`], 5005) is not in the crate's common dialect, and a command the
//! dialect lacks at all is kept as it came (only a fence file's `unknown_items`, a test aid,
//! can give one: an upload's items are decoded by the dialect). The home circle is a circle
//! around home, the EKF origin (the SITL's home never moves), as `AC_PolyFence_loader::breached`
//! centres it on the AHRS home; an unknown item makes no shape.
//!
//! May import: `codec` (which commands the dialect knows), `earth`, `telemetry` (its `Home`),
//! `stack` (whose inclusion rule it judges by). Never `mission`, `config` or `core`, which
//! hold fences.

use mavlink::dialects::common::{MavCmd, MavFrame, MavMissionResult};
use skylane_model::geometry::Vec3;

use crate::codec::dialect_knows;
use crate::earth::Earth;
use crate::stack::{Inclusions, Stack};
use crate::telemetry::Home;

pub mod file;
pub mod switch;

/// `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION` (development.xml; ArduPilot's
/// `MissionItemProtocol_Fence`): an inclusion circle of radius param1 around home, x = y = 0.
pub const HOME_CIRCLE_INCLUSION: u16 = 5005;

/// The most items a fence can have: MISSION_COUNT's `count` is a u16.
pub const MAX_ITEMS: usize = u16::MAX as usize;

/// The MAV_CMD number of `c`.
pub fn cmd(c: MavCmd) -> u16 {
    c as u16
}

/// One fence item as MISSION_ITEM_INT carries it (`param1`: a polygon's vertex count or a
/// circle's radius, metres; `x`/`y`: latitude/longitude, degE7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceItem {
    /// MAV_CMD_NAV_FENCE_* (or [`HOME_CIRCLE_INCLUSION`], or a number the dialect lacks), as
    /// a number.
    pub command: u16,
    /// A global frame ([`frame_ok`]).
    pub frame: MavFrame,
    /// Vertex count (polygon vertex) or radius, metres (circle).
    pub param1: f32,
    /// Latitude, degE7.
    pub x: i32,
    /// Longitude, degE7.
    pub y: i32,
    /// Altitude (stored, unused: the fence has no floor or ceiling here).
    pub z: f32,
}

/// An item refused: its index, the MAV_MISSION_RESULT to answer and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("fence item {seq}: {why}")]
pub struct FenceError {
    /// Index of the item in the upload.
    pub seq: usize,
    /// The MISSION_ACK type to send.
    pub result: MavMissionResult,
    /// What is wrong, lowercase.
    pub why: String,
}

/// A shape on the world plane.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    Polygon {
        inclusion: bool,
        corners: Vec<[f64; 2]>,
    },
    Circle {
        inclusion: bool,
        centre: [f64; 2],
        radius: f64,
    },
}

/// The fence of one vehicle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fence {
    items: Vec<FenceItem>,
    shapes: Vec<Shape>,
    id: u32,
}

/// Whether `frame` is one a fence item may be in (PX4 and ArduPilot take the global ones;
/// the `_INT` names are deprecated synonyms that older ground stations still send).
#[allow(deprecated)]
pub fn frame_ok(frame: MavFrame) -> bool {
    matches!(
        frame,
        MavFrame::MAV_FRAME_GLOBAL
            | MavFrame::MAV_FRAME_GLOBAL_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    )
}

fn is_polygon(c: u16) -> bool {
    c == cmd(MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
        || c == cmd(MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
}

fn is_circle(c: u16) -> bool {
    c == cmd(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
        || c == cmd(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
        || c == HOME_CIRCLE_INCLUSION
}

/// Whether `c` is a command no client of the dialect can read: neither in the dialect nor
/// the home circle.
pub fn unknown_command(c: u16) -> bool {
    c != HOME_CIRCLE_INCLUSION && !dialect_knows(c)
}

/// Whether `items` hold an item `stack` refuses on upload: PX4's
/// `MavlinkMissionManager::parse_mavlink_mission_item` has no case for the home circle
/// (5005) and answers MAV_MISSION_UNSUPPORTED. The refusal's words, if so.
pub fn refused_by(items: &[FenceItem], stack: Stack) -> Option<String> {
    let k = items
        .iter()
        .position(|it| it.command == HOME_CIRCLE_INCLUSION)?;
    (stack == Stack::Px4).then(|| {
        format!(
            "item {k}: a home circle (command 5005) is ArduPilot's; PX4 refuses it on upload \
             (MAV_MISSION_UNSUPPORTED): use --autopilot ardupilot or an inclusion circle"
        )
    })
}

fn refuse<T>(seq: usize, result: MavMissionResult, why: String) -> Result<T, FenceError> {
    Err(FenceError { seq, result, why })
}

/// The checks one item passes on its own, as it arrives (PX4's
/// `MavlinkMissionManager::parse_mavlink_mission_item`): a fence command (or one the dialect
/// lacks, kept as it is), a global frame, latitude/longitude on the globe, a polygon of at
/// least 3 vertices, a circle radius (the home circle's too) finite above 0.
pub fn check_item(seq: usize, it: &FenceItem) -> Result<(), FenceError> {
    use MavMissionResult::*;
    if !frame_ok(it.frame) {
        let why = format!("frame {} is not a global frame", it.frame as u32);
        return refuse(seq, MAV_MISSION_UNSUPPORTED_FRAME, why);
    }
    match it.command {
        c if is_polygon(c) => {
            let n = it.param1;
            if !(n.is_finite() && n >= 3.0 && n.fract() == 0.0 && n <= f32::from(u16::MAX)) {
                let why = format!("polygon vertex count {n} must be a whole number, 3 or more");
                return refuse(seq, MAV_MISSION_INVALID_PARAM1, why);
            }
        }
        c if is_circle(c) => {
            if !(it.param1.is_finite() && it.param1 > 0.0) {
                let why = format!("circle radius {} must be finite and above 0 m", it.param1);
                return refuse(seq, MAV_MISSION_INVALID_PARAM1, why);
            }
        }
        c if c == cmd(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT) => {}
        c if !dialect_knows(c) => {}
        c => {
            let why = format!("command {c} is not a fence item");
            return refuse(seq, MAV_MISSION_UNSUPPORTED, why);
        }
    }
    if it.x.unsigned_abs() > 900_000_000 {
        let why = format!("latitude {} degE7 is off the globe", it.x);
        return refuse(seq, MAV_MISSION_INVALID_PARAM5_X, why);
    }
    if it.y.unsigned_abs() > 1_800_000_000 {
        let why = format!("longitude {} degE7 is off the globe", it.y);
        return refuse(seq, MAV_MISSION_INVALID_PARAM6_Y, why);
    }
    Ok(())
}

/// CRC-32 (IEEE, reflected) of `bytes` continuing from `crc`.
fn crc32(mut crc: u32, bytes: &[u8]) -> u32 {
    crc = !crc;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

impl Fence {
    /// The fence of `items` on `earth`'s world plane: every item passes [`check_item`], and
    /// the vertices come in runs of `param1` consecutive vertices of one command with that
    /// same `param1` (PX4's and ArduPilot's polygon encoding).
    pub fn new(items: Vec<FenceItem>, earth: &Earth) -> Result<Fence, FenceError> {
        use MavMissionResult::*;
        if items.len() > MAX_ITEMS {
            let why = format!(
                "{} items are more than the mission protocol's {MAX_ITEMS}",
                items.len()
            );
            return refuse(MAX_ITEMS, MAV_MISSION_NO_SPACE, why);
        }
        let home = earth.to_world(&Vec3::zeros());
        let mut shapes = Vec::new();
        let mut k = 0;
        while k < items.len() {
            let it = items[k];
            check_item(k, &it)?;
            let world = |seq: usize, it: &FenceItem| {
                let g = Home {
                    lat: f64::from(it.x) * 1e-7,
                    lon: f64::from(it.y) * 1e-7,
                    alt: 0.0,
                };
                match earth.world_of(&g) {
                    Some(p) => Ok([p.x, p.y]),
                    None => refuse(
                        seq,
                        MAV_MISSION_INVALID_PARAM5_X,
                        format!("{}, {} has no place on the world's plane", g.lat, g.lon),
                    ),
                }
            };
            let inclusion = it.command == cmd(MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
                || it.command == cmd(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
                || it.command == HOME_CIRCLE_INCLUSION;
            if is_polygon(it.command) {
                let n = it.param1 as usize;
                let mut corners = Vec::with_capacity(n);
                for j in k..k + n {
                    let Some(v) = items.get(j) else {
                        let why =
                            format!("polygon from item {k} has {} of its {n} vertices", j - k);
                        return refuse(j.min(items.len() - 1), MAV_MISSION_INVALID_PARAM1, why);
                    };
                    check_item(j, v)?;
                    if v.command != it.command || v.param1 != it.param1 {
                        let why = format!(
                            "vertex {} of the {n}-vertex polygon from item {k} is a \
                             different item (command {}, count {})",
                            j - k,
                            v.command,
                            v.param1
                        );
                        return refuse(j, MAV_MISSION_INVALID_PARAM1, why);
                    }
                    corners.push(world(j, v)?);
                }
                shapes.push(Shape::Polygon { inclusion, corners });
                k += n;
            } else {
                if it.command == HOME_CIRCLE_INCLUSION {
                    shapes.push(Shape::Circle {
                        inclusion,
                        centre: [home.x, home.y],
                        radius: f64::from(it.param1),
                    });
                } else if is_circle(it.command) {
                    shapes.push(Shape::Circle {
                        inclusion,
                        centre: world(k, &it)?,
                        radius: f64::from(it.param1),
                    });
                }
                k += 1;
            }
        }
        let id = if items.is_empty() {
            0
        } else {
            let crc = items.iter().fold(0, |crc, it| {
                let mut b = Vec::with_capacity(24);
                b.extend_from_slice(&u32::from(it.command).to_le_bytes());
                b.extend_from_slice(&(it.frame as u32).to_le_bytes());
                b.extend_from_slice(&it.param1.to_le_bytes());
                b.extend_from_slice(&it.x.to_le_bytes());
                b.extend_from_slice(&it.y.to_le_bytes());
                b.extend_from_slice(&it.z.to_le_bytes());
                crc32(crc, &b)
            });
            crc.max(1)
        };
        Ok(Fence { items, shapes, id })
    }

    /// The items, as uploaded.
    pub fn items(&self) -> &[FenceItem] {
        &self.items
    }

    /// The fence id: a CRC-32 of the items (as PX4's `MavlinkMissionManager` computes one),
    /// never 0 with items, 0 without.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Whether there is no fence.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Whether world point `p` (at any height) breaches the fence: inside an exclusion
    /// shape, or outside the inclusion shapes as `stack` judges them (PX4: inside at least
    /// one, ArduPilot: every one; [`Inclusions`]).
    pub fn breached(&self, p: &Vec3, stack: Stack) -> bool {
        let q = [p.x, p.y];
        let mut inclusions = 0;
        let mut inside_inclusions = 0;
        for s in &self.shapes {
            let (inclusion, inside) = match s {
                Shape::Polygon { inclusion, corners } => (*inclusion, inside_polygon(q, corners)),
                Shape::Circle {
                    inclusion,
                    centre,
                    radius,
                } => (
                    *inclusion,
                    (q[0] - centre[0]).hypot(q[1] - centre[1]) <= *radius,
                ),
            };
            match (inclusion, inside) {
                (false, true) => return true,
                (false, false) => {}
                (true, inside) => {
                    inclusions += 1;
                    inside_inclusions += usize::from(inside);
                }
            }
        }
        match stack.personality().inclusions() {
            _ if inclusions == 0 => false,
            Inclusions::Any => inside_inclusions == 0,
            Inclusions::Every => inside_inclusions < inclusions,
        }
    }
}

/// Point in polygon by the even-odd rule (a ray toward +y crossing the edges).
pub fn inside_polygon(q: [f64; 2], corners: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let n = corners.len();
    for i in 0..n {
        let a = corners[i];
        let b = corners[(i + n - 1) % n];
        if (a[0] > q[0]) != (b[0] > q[0]) {
            let y = a[1] + (q[0] - a[0]) * (b[1] - a[1]) / (b[0] - a[0]);
            if q[1] < y {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
pub(crate) mod tests;
