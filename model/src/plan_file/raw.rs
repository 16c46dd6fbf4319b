//! Plan items to and from MISSION_ITEM_INT's numbers ([`RawMissionItem`]), as QGroundControl
//! (`PlanManager::_handleMissionRequest`) and MAVSDK (`MissionImport::set_int32`) convert
//! them: x and y are params 5 and 6 × 1e7, rounded, in every frame but MAV_FRAME_MISSION,
//! where they are the params as whole numbers (NaN as 0); z is param 7. A value that does
//! not fit (an i32 after scaling, or an f32) is refused, never wrapped. [`RawMissionItem`]
//! carries no `autocontinue` (its payload writes 0): the caller keeps it.

use super::{DO_JUMP, FRAME_GLOBAL, FRAME_MISSION, MissionFileItem, NAV_WAYPOINT, PlanFile};
use crate::transport::mission_item::RawMissionItem;

/// MAV_MISSION_TYPE_FENCE.
pub const MISSION_TYPE_FENCE: u8 = 1;
/// MAV_MISSION_TYPE_RALLY.
pub const MISSION_TYPE_RALLY: u8 = 2;

/// An item whose numbers do not fit MISSION_ITEM_INT.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("item {item}: {key} {value} does not fit MISSION_ITEM_INT")]
pub struct ToRawError {
    /// The item's sequence number.
    pub item: u16,
    /// Which number.
    pub key: &'static str,
    /// Its value.
    pub value: f64,
}

/// `item` as MISSION_ITEM_INT numbers at sequence `seq` (targets 0, mission_type 0).
pub fn item_to_raw(item: &MissionFileItem, seq: u16) -> Result<RawMissionItem, ToRawError> {
    let err = |key, value| ToRawError {
        item: seq,
        key,
        value,
    };
    let f32_of = |k: usize| -> Result<f32, ToRawError> {
        let v = item.params[k];
        if v.is_finite() && v.abs() > f32::MAX as f64 {
            return Err(err(PARAM_KEYS[k], v));
        }
        Ok(v as f32)
    };
    let int_of = |k: usize| -> Result<i32, ToRawError> {
        let v = item.params[k];
        let scaled = if item.frame == FRAME_MISSION {
            if v.is_nan() { 0.0 } else { v.trunc() }
        } else {
            (v * 1e7).round()
        };
        if !(scaled.is_finite() && scaled >= i32::MIN as f64 && scaled <= i32::MAX as f64) {
            return Err(err(PARAM_KEYS[k], v));
        }
        Ok(scaled as i32)
    };
    Ok(RawMissionItem {
        params: [f32_of(0)?, f32_of(1)?, f32_of(2)?, f32_of(3)?],
        x: int_of(4)?,
        y: int_of(5)?,
        z: f32_of(6)?,
        seq,
        command: item.command,
        target_system: 0,
        target_component: 0,
        frame: item.frame,
        mission_type: 0,
    })
}

/// The plan item of MISSION_ITEM_INT numbers (the inverse of [`item_to_raw`] up to its
/// rounding).
pub fn item_from_raw(raw: &RawMissionItem, autocontinue: bool) -> MissionFileItem {
    let xy = |v: i32| {
        if raw.frame == FRAME_MISSION {
            f64::from(v)
        } else {
            f64::from(v) / 1e7
        }
    };
    let p = raw.params;
    MissionFileItem {
        command: raw.command,
        frame: raw.frame,
        params: [
            f64::from(p[0]),
            f64::from(p[1]),
            f64::from(p[2]),
            f64::from(p[3]),
            xy(raw.x),
            xy(raw.y),
            f64::from(raw.z),
        ],
        autocontinue,
    }
}

impl PlanFile {
    /// The mission as MISSION_ITEM_INTs, numbered from 0. `with_home` (ArduPilot): item 0 is
    /// the planned home (NAV_WAYPOINT, GLOBAL; as MAVSDK's importer adds it for ArduPilot),
    /// the plan's items follow from 1 and a DO_JUMP's target is unchanged; without it (PX4)
    /// the items start at 0 and a DO_JUMP's target is one less.
    pub fn mission_raw(&self, with_home: bool) -> Result<Vec<RawMissionItem>, ToRawError> {
        let mut out = Vec::with_capacity(self.items.len() + 1);
        if with_home {
            let h = self.home.unwrap_or(crate::geo::GeoPoint {
                lat: 0.0,
                lon: 0.0,
                alt: 0.0,
            });
            let home = MissionFileItem {
                command: NAV_WAYPOINT,
                frame: FRAME_GLOBAL,
                params: [0.0, 0.0, 0.0, 0.0, h.lat, h.lon, h.alt],
                autocontinue: true,
            };
            out.push(item_to_raw(&home, 0)?);
        }
        for it in &self.items {
            let seq = out.len();
            let seq = u16::try_from(seq).map_err(|_| ToRawError {
                item: u16::MAX,
                key: "sequence number",
                value: seq as f64,
            })?;
            let mut it = *it;
            if it.command == DO_JUMP && !with_home {
                it.params[0] -= 1.0;
            }
            out.push(item_to_raw(&it, seq)?);
        }
        Ok(out)
    }

    /// The geofence as fence items (mission_type FENCE, frame GLOBAL): each polygon's
    /// vertices (param1 the vertex count), then each circle (param1 the radius), as MAVSDK's
    /// `import_polygon_geofences` and `import_circular_geofences` write them.
    pub fn fence_raw(&self) -> Result<Vec<RawMissionItem>, ToRawError> {
        let mut items = Vec::new();
        for p in &self.polygons {
            let command = if p.inclusion { 5001 } else { 5002 };
            for v in &p.vertices {
                items.push((command, p.vertices.len() as f64, *v));
            }
        }
        for c in &self.circles {
            let command = if c.inclusion { 5003 } else { 5004 };
            items.push((command, c.radius, c.center));
        }
        items
            .into_iter()
            .enumerate()
            .map(|(i, (command, param1, [lat, lon]))| {
                let it = MissionFileItem {
                    command,
                    frame: FRAME_GLOBAL,
                    params: [param1, 0.0, 0.0, 0.0, lat, lon, 0.0],
                    autocontinue: true,
                };
                let seq = u16::try_from(i).unwrap_or(u16::MAX);
                let mut raw = item_to_raw(&it, seq)?;
                raw.mission_type = MISSION_TYPE_FENCE;
                Ok(raw)
            })
            .collect()
    }
}

const PARAM_KEYS: [&str; 7] = ["param1", "param2", "param3", "param4", "x", "y", "z"];
