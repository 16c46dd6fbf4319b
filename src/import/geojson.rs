//! Reading a GeoJSON FeatureCollection (RFC 7946) of building footprints, untrusted: every
//! field is checked, nothing panics, and each feature that cannot be a building comes back as a
//! [`Skip`] with its reason instead of failing the whole file. Only the exterior ring and holes
//! of Polygon and MultiPolygon geometries are read; positions are [lon, lat(, alt)] degrees.

use serde_json::{Map, Value};

/// A ring of [lon, lat] positions (closed: GeoJSON repeats the first position last).
pub type Ring = Vec<[f64; 2]>;

/// One polygon: the exterior ring first, then holes.
pub type Polygon = Vec<Ring>;

/// Why a feature is not imported.
#[derive(Debug, Clone, PartialEq)]
pub enum Skip {
    /// Not an object with `"type": "Feature"`.
    NotAFeature,
    /// `geometry` missing or null.
    NoGeometry,
    /// A geometry other than Polygon or MultiPolygon (its type).
    NonPolygon(String),
    /// Coordinates of the wrong shape or type.
    Malformed(String),
    /// A position off the globe, or projected beyond the world file's ±1e6 m.
    OutOfRange(String),
    /// A position farther than [`super::MAX_DISTANCE_M`] from the origin.
    TooFar(String),
    /// A ring whose last position is not its first (RFC 7946 §3.1.6 requires it).
    Unclosed(String),
    /// A ring with fewer than 4 positions, or a footprint with (nearly) no area or extent.
    Degenerate(String),
    /// Heights that cannot be a building.
    AbsurdHeight(String),
}

impl Skip {
    /// The reason's short name, for the report's counts.
    pub fn kind(&self) -> &'static str {
        match self {
            Skip::NotAFeature => "not a feature",
            Skip::NoGeometry => "no geometry",
            Skip::NonPolygon(_) => "non-polygon geometry",
            Skip::Malformed(_) => "malformed coordinates",
            Skip::OutOfRange(_) => "non-finite or out-of-range coordinates",
            Skip::TooFar(_) => "farther than 50 km from the origin (is --origin right?)",
            Skip::Unclosed(_) => "unclosed ring (RFC 7946: the last position repeats the first)",
            Skip::Degenerate(_) => "degenerate footprint",
            Skip::AbsurdHeight(_) => "absurd height",
        }
    }

    /// The detail, if any.
    pub fn detail(&self) -> &str {
        match self {
            Skip::NotAFeature | Skip::NoGeometry => "",
            Skip::NonPolygon(s)
            | Skip::Malformed(s)
            | Skip::OutOfRange(s)
            | Skip::TooFar(s)
            | Skip::Unclosed(s)
            | Skip::Degenerate(s)
            | Skip::AbsurdHeight(s) => s,
        }
    }
}

/// A feature whose geometry is a (multi)polygon.
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint<'a> {
    /// The polygons (one for a Polygon).
    pub polygons: Vec<Polygon>,
    /// The feature's `properties` object, if any.
    pub properties: Option<&'a Map<String, Value>>,
    /// A safe label from the feature's `id` (or `@id`, `osm_id`, `id` property), if any.
    pub id: Option<String>,
}

/// Why a document is not a FeatureCollection.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CollectionError {
    /// A FeatureCollection without a `features` array.
    #[error("'features' is missing or not an array")]
    NoFeatures,
    /// Another GeoJSON type.
    #[error("top level is a GeoJSON {kind}, expected a FeatureCollection")]
    WrongType {
        /// The document's `type`.
        kind: String,
    },
    /// Not an object with a string `type`.
    #[error("top level is not a GeoJSON object with a \"type\"; expected a FeatureCollection")]
    NoType,
}

/// The features of a FeatureCollection, or what the top level is instead.
pub fn features(doc: &Value) -> Result<&Vec<Value>, CollectionError> {
    let kind = doc.get("type").and_then(Value::as_str);
    match (kind, doc.get("features")) {
        (Some("FeatureCollection"), Some(Value::Array(list))) => Ok(list),
        (Some("FeatureCollection"), _) => Err(CollectionError::NoFeatures),
        (Some(other), _) => Err(CollectionError::WrongType { kind: other.into() }),
        (None, _) => Err(CollectionError::NoType),
    }
}

/// A safe label from a feature's `id`, else its `@id`, `osm_id` or `id` property, if any.
pub fn feature_id(feature: &Value) -> Option<String> {
    let properties = feature.get("properties").and_then(Value::as_object);
    feature
        .get("id")
        .or_else(|| {
            ["@id", "osm_id", "id"]
                .iter()
                .find_map(|k| properties?.get(*k))
        })
        .and_then(safe_label)
}

/// One feature's footprint, or why it has none.
pub fn footprint(feature: &Value) -> Result<Footprint<'_>, Skip> {
    let Some(obj) = feature.as_object() else {
        return Err(Skip::NotAFeature);
    };
    if obj.get("type").and_then(Value::as_str) != Some("Feature") {
        return Err(Skip::NotAFeature);
    }
    let properties = obj.get("properties").and_then(Value::as_object);
    let id = feature_id(feature);
    let geometry = match obj.get("geometry") {
        None | Some(Value::Null) => return Err(Skip::NoGeometry),
        Some(g) => g,
    };
    let kind = geometry.get("type").and_then(Value::as_str);
    let coords = geometry.get("coordinates");
    let polygons = match (kind, coords) {
        (Some("Polygon"), Some(c)) => vec![polygon(c)?],
        (Some("MultiPolygon"), Some(Value::Array(list))) => {
            list.iter().map(polygon).collect::<Result<Vec<_>, _>>()?
        }
        (Some("Polygon" | "MultiPolygon"), _) => {
            return Err(Skip::Malformed(
                "'coordinates' missing or not an array".into(),
            ));
        }
        (Some(other), _) => return Err(Skip::NonPolygon(truncate(other))),
        (None, _) => return Err(Skip::Malformed("geometry has no \"type\"".into())),
    };
    if polygons.is_empty() {
        return Err(Skip::Degenerate("MultiPolygon with no polygons".into()));
    }
    Ok(Footprint {
        polygons,
        properties,
        id,
    })
}

fn polygon(v: &Value) -> Result<Polygon, Skip> {
    let Some(rings) = v.as_array() else {
        return Err(Skip::Malformed("a polygon is not an array of rings".into()));
    };
    if rings.is_empty() {
        return Err(Skip::Degenerate("polygon with no rings".into()));
    }
    rings.iter().map(ring).collect()
}

/// `[lon, lat]` with bounded, readable numbers.
pub fn position(p: [f64; 2]) -> String {
    use skylane_model::show::degrees;
    format!("[{}, {}]", degrees(p[0]), degrees(p[1]))
}

fn ring(v: &Value) -> Result<Ring, Skip> {
    let Some(points) = v.as_array() else {
        return Err(Skip::Malformed(
            "a ring is not an array of positions".into(),
        ));
    };
    if points.len() < 4 {
        return Err(Skip::Degenerate(format!(
            "ring of {} positions (a closed ring needs at least 4)",
            points.len()
        )));
    }
    let r: Ring = points
        .iter()
        .map(|p| match p.as_array().map(Vec::as_slice) {
            Some([lon, lat, ..]) => match (lon.as_f64(), lat.as_f64()) {
                (Some(lon), Some(lat)) => Ok([lon, lat]),
                _ => Err(Skip::Malformed("a position holds a non-number".into())),
            },
            _ => Err(Skip::Malformed(
                "a position is not an array [lon, lat]".into(),
            )),
        })
        .collect::<Result<_, _>>()?;
    match (r.first(), r.last()) {
        (Some(&first), Some(&last)) if first != last => Err(Skip::Unclosed(format!(
            "a ring starts at {} and ends at {}",
            position(first),
            position(last)
        ))),
        _ => Ok(r),
    }
}

/// An id usable as a world-file name: a string or number, kept to `[A-Za-z0-9_./:@#-]`
/// (others become `_`) and 64 characters, so it can never break the YAML it is written into.
fn safe_label(v: &Value) -> Option<String> {
    let s = match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        _ => return None,
    };
    let s: String = s
        .chars()
        .take(64)
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_./:@#-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    (!s.is_empty()).then_some(s)
}

fn truncate(s: &str) -> String {
    s.chars().take(32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const SQUARE: [[f64; 2]; 5] = [[0., 0.], [0., 1.], [1., 1.], [1., 0.], [0., 0.]];

    #[test]
    fn reads_polygon_and_multipolygon() {
        let f = json!({"type": "Feature", "id": "way/1", "properties": {"height": 3},
                       "geometry": {"type": "Polygon", "coordinates": [SQUARE]}});
        let fp = footprint(&f).unwrap();
        assert_eq!(fp.polygons.len(), 1);
        assert_eq!(fp.polygons[0][0].len(), 5);
        assert_eq!(fp.id.as_deref(), Some("way/1"));
        let m = json!({"type": "Feature", "properties": {"osm_id": 42},
                       "geometry": {"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE, SQUARE]]}});
        let fp = footprint(&m).unwrap();
        assert_eq!(fp.polygons.len(), 2);
        assert_eq!(fp.polygons[1].len(), 2);
        assert_eq!(fp.id.as_deref(), Some("42"));
    }

    #[test]
    fn skips_what_is_not_a_footprint() {
        let geom = |g: Value| footprint(&json!({"type": "Feature", "geometry": g})).unwrap_err();
        assert_eq!(footprint(&json!([1, 2])).unwrap_err(), Skip::NotAFeature);
        assert_eq!(
            footprint(&json!({"type": "Feature"})).unwrap_err(),
            Skip::NoGeometry
        );
        assert_eq!(geom(Value::Null), Skip::NoGeometry);
        assert_eq!(
            geom(json!({"type": "Point", "coordinates": [0, 0]})),
            Skip::NonPolygon("Point".into())
        );
        assert!(matches!(
            geom(json!({"type": "Polygon"})),
            Skip::Malformed(_)
        ));
        assert!(matches!(
            geom(json!({"type": "Polygon", "coordinates": [[[0, 0], [0, 1], [1, 1]]]})),
            Skip::Degenerate(_)
        ));
        assert!(matches!(
            geom(json!({"type": "Polygon", "coordinates": [[[0, 0], [0, "1"], [1, 1], [0, 0]]]})),
            Skip::Malformed(_)
        ));
        assert!(matches!(
            geom(json!({"type": "Polygon", "coordinates": [[0, 0, 1, 1]]})),
            Skip::Malformed(_)
        ));
        assert!(matches!(
            geom(json!({"type": "MultiPolygon", "coordinates": []})),
            Skip::Degenerate(_)
        ));
    }

    #[test]
    fn labels_are_yaml_safe() {
        let f = json!({"type": "Feature", "id": "a\"b\n: {c}",
                       "geometry": {"type": "Polygon", "coordinates": [SQUARE]}});
        assert_eq!(footprint(&f).unwrap().id.as_deref(), Some("a_b_:__c_"));
    }

    #[test]
    fn top_level_must_be_a_feature_collection() {
        assert!(features(&json!({"type": "FeatureCollection", "features": []})).is_ok());
        assert_eq!(
            features(&json!({"type": "Feature"})),
            Err(CollectionError::WrongType {
                kind: "Feature".into()
            })
        );
        assert!(
            features(&json!({"type": "Feature"}))
                .unwrap_err()
                .to_string()
                .contains("GeoJSON Feature")
        );
        assert_eq!(
            features(&json!({"type": "FeatureCollection"})),
            Err(CollectionError::NoFeatures)
        );
        assert_eq!(features(&json!([1])), Err(CollectionError::NoType));
    }
}
