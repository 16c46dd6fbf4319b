//! QGroundControl's `.plan` (JSON): `fileType` "Plan", `version` 1, a `mission` (version 2:
//! `firmwareType`, `vehicleType`, `cruiseSpeed`, `hoverSpeed`, `plannedHomePosition`
//! [lat, lon, alt AMSL], `items` of `SimpleItem`s), a `geoFence` (version 2: `polygons`,
//! `circles`) and `rallyPoints` (version 2: `points`). An item is `command`, `frame`,
//! `params` (seven, NaN saved as null), `autoContinue` and `doJumpId`; the writer adds
//! QGroundControl's `Altitude`/`AltitudeMode`/`AMSLAltAboveTerrain` for items with a global
//! position, which its editor shows. Keys skylane does not use are ignored on reading; a
//! `ComplexItem` (survey, corridor or structure scan) is refused, since its flown items exist
//! only once QGroundControl has generated them.

use serde_json::{Map, Value};

use super::json::{
    At, array, inclusion, integer, integer_signed, missing, object, pair, speed, triple,
    unsupported, version,
};
use super::{
    DO_JUMP, Fault, FenceCircle, FencePolygon, MAX_FENCE_ITEMS, MAX_ITEMS, MissionFileItem,
    PlanFile, PlanFileError, check_item, check_lat_lon,
};
use crate::geo::GeoPoint;

pub(super) fn parse(text: &str, source: &str) -> Result<PlanFile, PlanFileError> {
    let root: Value = serde_json::from_str(text).map_err(|e| PlanFileError::Json {
        path: source.to_string(),
        reason: e.to_string(),
    })?;
    from_value(&root).map_err(|(at, fault)| PlanFileError::Invalid {
        path: source.to_string(),
        at,
        fault,
    })
}

fn from_value(root: &Value) -> Result<PlanFile, At> {
    let top = object(root, "the file", "(top level)")?;
    match top.get("fileType") {
        Some(Value::String(s)) if s == "Plan" => {}
        Some(_) => {
            return Err(unsupported(
                "fileType",
                "fileType must be \"Plan\" (a QGroundControl plan)",
            ));
        }
        None => return Err(missing("the file", "fileType")),
    }
    version(top, "the file", 1)?;
    let mission = object(
        top.get("mission")
            .ok_or_else(|| missing("the file", "mission"))?,
        "mission",
        "mission",
    )?;
    version(mission, "mission", 2)?;
    let firmware_type = integer(mission, "mission", "firmwareType", 255)?
        .ok_or_else(|| missing("mission", "firmwareType"))? as u8;
    let vehicle_type = integer(mission, "mission", "vehicleType", 255)?
        .map_or(super::VEHICLE_QUADROTOR, |v| v as u8);
    let cruise_speed = speed(mission, "cruiseSpeed")?;
    let hover_speed = speed(mission, "hoverSpeed")?;
    let home = match mission.get("plannedHomePosition") {
        None | Some(Value::Null) => None,
        Some(v) => {
            let [lat, lon, alt] = triple(v, "mission.plannedHomePosition")?;
            check_lat_lon(lat, lon).map_err(|f| ("mission.plannedHomePosition".into(), f))?;
            if !alt.is_finite() {
                return Err((
                    "mission.plannedHomePosition".into(),
                    Fault::NotFinite { key: "altitude" },
                ));
            }
            Some(GeoPoint { lat, lon, alt })
        }
    };
    let items = items(mission)?;
    let (polygons, circles) = match top.get("geoFence") {
        None | Some(Value::Null) => (Vec::new(), Vec::new()),
        Some(v) => fence(object(v, "geoFence", "geoFence")?)?,
    };
    let rally_points = match top.get("rallyPoints") {
        None | Some(Value::Null) => Vec::new(),
        Some(v) => rally(object(v, "rallyPoints", "rallyPoints")?)?,
    };
    Ok(PlanFile {
        items,
        home,
        polygons,
        circles,
        rally_points,
        cruise_speed,
        hover_speed,
        firmware_type,
        vehicle_type,
    })
}

fn items(mission: &Map<String, Value>) -> Result<Vec<MissionFileItem>, At> {
    let list = array(
        mission
            .get("items")
            .ok_or_else(|| missing("mission", "items"))?,
        "mission.items",
        "items",
    )?;
    if list.len() > MAX_ITEMS {
        return Err((
            "mission.items".into(),
            Fault::TooMany {
                count: list.len(),
                limit: MAX_ITEMS,
            },
        ));
    }
    let mut items = Vec::with_capacity(list.len());
    let mut jump_ids = Vec::with_capacity(list.len());
    for (i, v) in list.iter().enumerate() {
        let at = format!("mission.items[{i}]");
        let o = object(v, &at, "item")?;
        match o.get("type") {
            Some(Value::String(s)) if s == "SimpleItem" => {}
            Some(Value::String(s)) if s == "ComplexItem" => {
                return Err((at, Fault::Unsupported {
                    what: "a ComplexItem (survey, corridor or structure scan) is not read: upload it from QGroundControl and download the mission, or save it as .waypoints".into(),
                }));
            }
            Some(_) => {
                return Err((
                    at,
                    Fault::WrongType {
                        key: "type",
                        expected: "\"SimpleItem\"",
                    },
                ));
            }
            None => return Err(missing(&at, "type")),
        }
        let command = integer(o, &at, "command", u16::MAX as u64)?
            .ok_or_else(|| missing(&at, "command"))? as u16;
        let frame =
            integer(o, &at, "frame", u8::MAX as u64)?.ok_or_else(|| missing(&at, "frame"))? as u8;
        let autocontinue = match o.get("autoContinue") {
            Some(Value::Bool(b)) => *b,
            Some(_) => {
                return Err((
                    at,
                    Fault::WrongType {
                        key: "autoContinue",
                        expected: "true or false",
                    },
                ));
            }
            None => return Err(missing(&at, "autoContinue")),
        };
        let raw = array(
            o.get("params").ok_or_else(|| missing(&at, "params"))?,
            &at,
            "params",
        )?;
        if raw.len() != 7 {
            return Err((
                at,
                Fault::WrongType {
                    key: "params",
                    expected: "an array of 7 numbers or nulls",
                },
            ));
        }
        let mut params = [0.0; 7];
        for (k, p) in raw.iter().enumerate() {
            params[k] = match p {
                Value::Null => f64::NAN,
                Value::Number(n) => n.as_f64().unwrap_or(f64::INFINITY),
                _ => {
                    return Err((
                        at,
                        Fault::WrongType {
                            key: "params",
                            expected: "an array of 7 numbers or nulls",
                        },
                    ));
                }
            };
        }
        let item = MissionFileItem {
            command,
            frame,
            params,
            autocontinue,
        };
        check_item(&item).map_err(|f| (at.clone(), f))?;
        jump_ids.push(integer_signed(o, &at, "doJumpId")?);
        items.push(item);
    }
    // A DO_JUMP's param1 is its target's doJumpId (MissionController::_loadJsonMissionFileV2
    // looks it up); here it becomes the target's 1-based place. A file without doJumpIds
    // (written by hand) keeps param1 as the place.
    if jump_ids.iter().any(Option::is_some) {
        for (i, item) in items.iter_mut().enumerate() {
            if item.command != DO_JUMP {
                continue;
            }
            let id = item.params[0];
            let place = jump_ids
                .iter()
                .position(|j| j.is_some_and(|j| j as f64 == id));
            match place {
                Some(p) => item.params[0] = (p + 1) as f64,
                None => {
                    return Err((
                        format!("mission.items[{i}]"),
                        Fault::JumpTarget { target: id },
                    ));
                }
            }
        }
    }
    for (i, it) in items.iter().enumerate() {
        let t = it.params[0];
        if it.command == DO_JUMP && !(t >= 1.0 && t <= items.len() as f64 && t.fract() == 0.0) {
            return Err((
                format!("mission.items[{i}]"),
                Fault::JumpTarget { target: t },
            ));
        }
    }
    Ok(items)
}

fn fence(f: &Map<String, Value>) -> Result<(Vec<FencePolygon>, Vec<FenceCircle>), At> {
    let mut polygons = Vec::new();
    let mut circles = Vec::new();
    let mut count = 0usize;
    if let Some(v) = f.get("polygons") {
        for (i, p) in array(v, "geoFence.polygons", "polygons")?
            .iter()
            .enumerate()
        {
            let at = format!("geoFence.polygons[{i}]");
            let o = object(p, &at, "polygon")?;
            let inclusion = inclusion(o, &at)?;
            let pts = array(
                o.get("polygon").ok_or_else(|| missing(&at, "polygon"))?,
                &at,
                "polygon",
            )?;
            if pts.len() < 3 {
                return Err((
                    at,
                    Fault::WrongType {
                        key: "polygon",
                        expected: "an array of 3 or more [lat, lon]",
                    },
                ));
            }
            count += pts.len();
            if count > MAX_FENCE_ITEMS {
                return Err((
                    at,
                    Fault::TooMany {
                        count,
                        limit: MAX_FENCE_ITEMS,
                    },
                ));
            }
            let mut vertices = Vec::with_capacity(pts.len());
            for (k, q) in pts.iter().enumerate() {
                let at = format!("{at}.polygon[{k}]");
                let [lat, lon] = pair(q, &at)?;
                vertices.push([lat, lon]);
            }
            polygons.push(FencePolygon {
                inclusion,
                vertices,
            });
        }
    }
    if let Some(v) = f.get("circles") {
        for (i, c) in array(v, "geoFence.circles", "circles")?.iter().enumerate() {
            let at = format!("geoFence.circles[{i}]");
            count += 1;
            if count > MAX_FENCE_ITEMS {
                return Err((
                    at,
                    Fault::TooMany {
                        count,
                        limit: MAX_FENCE_ITEMS,
                    },
                ));
            }
            let o = object(c, &at, "circle")?;
            let inclusion = inclusion(o, &at)?;
            let circle = object(
                o.get("circle").ok_or_else(|| missing(&at, "circle"))?,
                &at,
                "circle",
            )?;
            let center = pair(
                circle
                    .get("center")
                    .ok_or_else(|| missing(&at, "circle.center"))?,
                &format!("{at}.circle.center"),
            )?;
            let radius = match circle.get("radius") {
                Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
                Some(_) => {
                    return Err((
                        at,
                        Fault::WrongType {
                            key: "circle.radius",
                            expected: "a number",
                        },
                    ));
                }
                None => return Err(missing(&at, "circle.radius")),
            };
            if !(radius.is_finite() && radius > 0.0 && radius <= 1.0e6) {
                return Err((
                    at,
                    Fault::OutOfRange {
                        key: "radius",
                        value: radius,
                        range: "0 < radius <= 1000000 m",
                    },
                ));
            }
            circles.push(FenceCircle {
                inclusion,
                center,
                radius,
            });
        }
    }
    Ok((polygons, circles))
}

fn rally(r: &Map<String, Value>) -> Result<Vec<[f64; 3]>, At> {
    let Some(v) = r.get("points") else {
        return Ok(Vec::new());
    };
    let pts = array(v, "rallyPoints.points", "points")?;
    if pts.len() > MAX_FENCE_ITEMS {
        return Err((
            "rallyPoints.points".into(),
            Fault::TooMany {
                count: pts.len(),
                limit: MAX_FENCE_ITEMS,
            },
        ));
    }
    pts.iter()
        .enumerate()
        .map(|(i, p)| triple(p, &format!("rallyPoints.points[{i}]")))
        .collect()
}
