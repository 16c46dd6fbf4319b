//! QGroundControl's `.plan` writer (the reader is `qgc.rs`).

use serde_json::{Map, Value, json};

use super::{FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, MissionFileItem, PlanFile, is_global_frame};

/// The plan as QGroundControl writes it (`MissionController::save`, `GeoFenceController::save`,
/// `RallyPointController::save`); both `geoFence` and `rallyPoints` are always present, since
/// MAVSDK's `import_qgroundcontrol_mission` refuses a plan without them.
pub(super) fn to_text(plan: &PlanFile) -> String {
    let items: Vec<Value> = plan
        .items
        .iter()
        .enumerate()
        .map(|(i, it)| item_value(it, i + 1))
        .collect();
    let mut mission = Map::new();
    mission.insert("version".into(), json!(2));
    mission.insert("firmwareType".into(), json!(plan.firmware_type));
    mission.insert("vehicleType".into(), json!(plan.vehicle_type));
    if let Some(s) = plan.cruise_speed {
        mission.insert("cruiseSpeed".into(), json!(s));
    }
    if let Some(s) = plan.hover_speed {
        mission.insert("hoverSpeed".into(), json!(s));
    }
    // QGroundControl requires a planned home; without one the first global item stands in.
    let home = plan.home.map(|h| [h.lat, h.lon, h.alt]).or_else(|| {
        plan.items
            .iter()
            .find(|it| is_global_frame(it.frame))
            .map(|it| [it.params[4], it.params[5], 0.0])
    });
    mission.insert(
        "plannedHomePosition".into(),
        json!(home.unwrap_or([0.0, 0.0, 0.0])),
    );
    mission.insert("items".into(), Value::Array(items));
    let polygons: Vec<Value> = plan
        .polygons
        .iter()
        .map(|p| json!({"inclusion": p.inclusion, "polygon": p.vertices, "version": 1}))
        .collect();
    let circles: Vec<Value> = plan
        .circles
        .iter()
        .map(|c| json!({"inclusion": c.inclusion, "circle": {"center": c.center, "radius": c.radius}, "version": 1}))
        .collect();
    let root = json!({
        "fileType": "Plan",
        "groundStation": "skylane",
        "version": 1,
        "mission": Value::Object(mission),
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "rallyPoints": {"version": 2, "points": plan.rally_points},
    });
    let mut text = serde_json::to_string_pretty(&root).unwrap_or_default();
    text.push('\n');
    text
}

fn item_value(it: &MissionFileItem, jump_id: usize) -> Value {
    // NaN becomes null, as QGroundControl saves it (serde_json writes no non-finite number).
    let params: Vec<Value> = it.params.iter().map(|&p| json!(p)).collect();
    let mut o = Map::new();
    o.insert("type".into(), json!("SimpleItem"));
    o.insert("command".into(), json!(it.command));
    o.insert("frame".into(), json!(it.frame));
    o.insert("params".into(), Value::Array(params));
    o.insert("autoContinue".into(), json!(it.autocontinue));
    o.insert("doJumpId".into(), json!(jump_id));
    // SimpleMissionItem::save's altitude keys; AltitudeMode 1 relative, 2 absolute.
    let mode = match it.frame {
        FRAME_GLOBAL_RELATIVE_ALT => Some(1),
        FRAME_GLOBAL => Some(2),
        _ => None,
    };
    if let Some(mode) = mode {
        o.insert("AltitudeMode".into(), json!(mode));
        o.insert("Altitude".into(), json!(it.params[6]));
        o.insert("AMSLAltAboveTerrain".into(), Value::Null);
    }
    Value::Object(o)
}
