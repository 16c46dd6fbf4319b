//! The path and the city as GeoJSON (RFC 7946): a FeatureCollection of one LineString (the
//! path, positions [longitude, latitude, altitude AMSL]; a Point for a one-point path) and one Polygon per building and
//! no-fly zone (its footprint, counter-clockwise, with `height` and `min_height` metres above
//! the ground, the keys QGIS' 2.5D renderer and geojson.io's tools read).

use serde_json::{Value, json};
use skylane_model::geo::GeoFrame;

use super::{ExportError, to_global};
use crate::geometry::{Aabb, Vec3};
use crate::world::{Obstacle, World};

/// The FeatureCollection as text.
pub fn to_text(world: &World, frame: &GeoFrame, path: &[Vec3]) -> Result<String, ExportError> {
    let mut coords = Vec::with_capacity(path.len());
    for (i, p) in path.iter().enumerate() {
        let g = to_global(frame, p, || format!("path point {i}"))?;
        coords.push(json!([g.lon, g.lat, g.alt]));
    }
    let mut features = vec![json!({
        "type": "Feature",
        "properties": {"name": "skylane path", "kind": "path", "altitude": "metres above mean sea level"},
        "geometry": path_geometry(coords),
    })];
    let zones = world
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| ("building", world.label(i), o))
        .chain(
            world
                .no_fly_zones
                .iter()
                .enumerate()
                .map(|(i, o)| ("no_fly_zone", label(o, "no_fly_zones", i), o)),
        );
    for (kind, name, o) in zones {
        features.push(json!({
            "type": "Feature",
            "properties": {
                "name": name,
                "kind": kind,
                "height": o.bounds.max.z,
                "min_height": o.bounds.min.z,
                "buffer": world.buffer,
            },
            "geometry": {"type": "Polygon", "coordinates": [footprint(frame, &o.bounds, &name)?]},
        }));
    }
    let doc = json!({"type": "FeatureCollection", "features": features});
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    Ok(text)
}

/// The path's geometry: a LineString needs two positions or more (RFC 7946 3.1.4), so one is
/// a Point and none is a null geometry (3.2).
fn path_geometry(mut coords: Vec<Value>) -> Value {
    match coords.len() {
        0 => Value::Null,
        1 => json!({"type": "Point", "coordinates": coords.remove(0)}),
        _ => json!({"type": "LineString", "coordinates": coords}),
    }
}

fn label(o: &Obstacle, list: &str, i: usize) -> String {
    match &o.name {
        Some(n) => format!("{list}[{i}] ({n})"),
        None => format!("{list}[{i}]"),
    }
}

/// The box's footprint as a closed ring of [lon, lat], counter-clockwise seen from above.
pub(super) fn footprint_ring(
    frame: &GeoFrame,
    b: &Aabb,
    name: &str,
) -> Result<Vec<[f64; 2]>, ExportError> {
    // x north, y east: (min, min) south-west, then south-east, north-east, north-west.
    let corners = [
        (b.min.x, b.min.y),
        (b.min.x, b.max.y),
        (b.max.x, b.max.y),
        (b.max.x, b.min.y),
        (b.min.x, b.min.y),
    ];
    corners
        .iter()
        .map(|&(x, y)| {
            to_global(frame, &Vec3::new(x, y, 0.0), || name.to_string()).map(|g| [g.lon, g.lat])
        })
        .collect()
}

fn footprint(frame: &GeoFrame, b: &Aabb, name: &str) -> Result<Value, ExportError> {
    Ok(json!(footprint_ring(frame, b, name)?))
}
