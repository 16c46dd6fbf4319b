//! Building heights from OpenStreetMap-style properties: `height` (metres; numbers or strings
//! such as "12", "12.5", "12 m", "40 ft"), else `building:levels` x [`LEVEL_HEIGHT_M`], else the
//! default; raised parts from `min_height`, else `building:min_level` x [`LEVEL_HEIGHT_M`].
//! Following Simple 3D Buildings, `height` and `building:levels` count from the ground to the
//! top, including what lies below `min_height` / `building:min_level`.

use serde_json::{Map, Value};

/// Metres per storey for `building:levels` and `building:min_level`.
pub const LEVEL_HEIGHT_M: f64 = 3.0;

/// Tallest building accepted (m); the tallest standing one is 828 m, so more is a typo or junk.
pub const MAX_HEIGHT_M: f64 = 1000.0;

/// Where a building's top came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightSource {
    /// The `height` property.
    Height,
    /// `building:levels` x 3 m.
    Levels,
    /// The `--default-height`.
    Default,
}

/// A building's vertical extent, checked: `0 <= zmin < zmax <= MAX_HEIGHT_M`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heights {
    /// Bottom (m above ground).
    pub zmin: f64,
    /// Top (m above ground).
    pub zmax: f64,
    /// Where `zmax` came from.
    pub source: HeightSource,
    /// Number of height-like properties present but unreadable (ignored, the next rule used).
    pub unreadable: usize,
}

/// Why a building's heights are absurd.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum HeightError {
    /// A top at or below the ground, or above [`MAX_HEIGHT_M`].
    #[error("height {zmax} m is not in (0, {}] m", MAX_HEIGHT_M)]
    Top {
        /// The top, metres.
        zmax: f64,
    },
    /// A bottom below the ground or not below the top.
    #[error("bottom {zmin} m is not in [0, height {zmax} m)")]
    Bottom {
        /// The bottom, metres.
        zmin: f64,
        /// The top, metres.
        zmax: f64,
    },
}

/// The heights of a feature with these properties (`None` = no properties), or why they are
/// absurd (negative, zero-thickness, taller than [`MAX_HEIGHT_M`]).
pub fn heights(props: Option<&Map<String, Value>>, default_m: f64) -> Result<Heights, HeightError> {
    let mut unreadable = 0;
    let mut read = |key: &str, levels: bool| -> Option<f64> {
        let v = props?.get(key)?;
        let parsed = if levels {
            parse_levels(v)
        } else {
            parse_length(v)
        };
        if parsed.is_none() && !v.is_null() {
            unreadable += 1;
        }
        parsed
    };
    let (zmax, source) = match (read("height", false), read("building:levels", true)) {
        (Some(h), _) => (h, HeightSource::Height),
        (None, Some(l)) => (l * LEVEL_HEIGHT_M, HeightSource::Levels),
        (None, None) => (default_m, HeightSource::Default),
    };
    let zmin = match (read("min_height", false), read("building:min_level", true)) {
        (Some(h), _) => h,
        (None, Some(l)) => l * LEVEL_HEIGHT_M,
        (None, None) => 0.0,
    };
    if !(zmax > 0.0 && zmax <= MAX_HEIGHT_M) {
        return Err(HeightError::Top { zmax });
    }
    if !(zmin >= 0.0 && zmin < zmax) {
        return Err(HeightError::Bottom { zmin, zmax });
    }
    Ok(Heights {
        zmin,
        zmax,
        source,
        unreadable,
    })
}

/// A length in metres from a JSON number or a string "12", "12.5", "12,5", "12 m", "12m",
/// "40 ft", "40'"; `None` for anything else (including non-finite values).
pub fn parse_length(v: &Value) -> Option<f64> {
    let x = match v {
        Value::Number(n) => n.as_f64()?,
        Value::String(s) => {
            let s = s.trim();
            let (num, scale) =
                if let Some(n) = s.strip_suffix("ft").or_else(|| s.strip_suffix('\'')) {
                    (n, 0.3048)
                } else if let Some(n) = s.strip_suffix('m') {
                    (n, 1.0)
                } else {
                    (s, 1.0)
                };
            let num = num.trim();
            let num = if num.contains('.') {
                num.to_string()
            } else {
                num.replacen(',', ".", 1)
            };
            // Rust's parser also takes "inf" and "nan"; the finiteness check below drops them.
            num.parse::<f64>().ok()? * scale
        }
        _ => return None,
    };
    x.is_finite().then_some(x)
}

/// A storey count from a JSON number or a numeric string ("3", "3.5").
fn parse_levels(v: &Value) -> Option<f64> {
    let x = match v {
        Value::Number(n) => n.as_f64()?,
        Value::String(s) => s.trim().parse::<f64>().ok()?,
        _ => return None,
    };
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn h(props: Value) -> Result<Heights, HeightError> {
        heights(props.as_object(), 10.0)
    }

    #[test]
    fn parses_osm_height_strings() {
        assert_eq!(parse_length(&json!(12)), Some(12.0));
        assert_eq!(parse_length(&json!("12.5")), Some(12.5));
        assert_eq!(parse_length(&json!(" 12 m")), Some(12.0));
        assert_eq!(parse_length(&json!("12m")), Some(12.0));
        assert_eq!(parse_length(&json!("12,5")), Some(12.5));
        assert!((parse_length(&json!("40 ft")).unwrap() - 12.192).abs() < 1e-9);
        assert_eq!(parse_length(&json!("approx 10")), None);
        assert_eq!(parse_length(&json!("inf")), None);
        assert_eq!(parse_length(&json!("NaN")), None);
        assert_eq!(parse_length(&json!([12])), None);
        assert_eq!(parse_length(&json!(true)), None);
    }

    #[test]
    fn height_beats_levels_beats_default() {
        let a = h(json!({"height": "21 m", "building:levels": 3})).unwrap();
        assert_eq!((a.zmax, a.source), (21.0, HeightSource::Height));
        let b = h(json!({"building:levels": "4"})).unwrap();
        assert_eq!((b.zmax, b.source), (12.0, HeightSource::Levels));
        let c = h(json!({"name": "shed"})).unwrap();
        assert_eq!((c.zmax, c.source), (10.0, HeightSource::Default));
        let d = heights(None, 7.0).unwrap();
        assert_eq!(
            (d.zmin, d.zmax, d.source),
            (0.0, 7.0, HeightSource::Default)
        );
    }

    #[test]
    fn unreadable_height_falls_back_and_is_counted() {
        let a = h(json!({"height": "tall", "building:levels": 2})).unwrap();
        assert_eq!(
            (a.zmax, a.source, a.unreadable),
            (6.0, HeightSource::Levels, 1)
        );
    }

    #[test]
    fn raised_parts_use_min_height_or_min_level() {
        let a = h(json!({"height": 15, "min_height": "6"})).unwrap();
        assert_eq!((a.zmin, a.zmax), (6.0, 15.0));
        let b = h(json!({"building:levels": 5, "building:min_level": 2})).unwrap();
        assert_eq!((b.zmin, b.zmax), (6.0, 15.0));
    }

    #[test]
    fn rejects_absurd_heights() {
        assert_eq!(
            h(json!({"height": 0})).unwrap_err().to_string(),
            "height 0 m is not in (0, 1000] m"
        );
        assert!(h(json!({"height": -4})).is_err());
        assert_eq!(
            h(json!({"height": 5000})),
            Err(HeightError::Top { zmax: 5000.0 })
        );
        assert_eq!(
            h(json!({"height": 10, "min_height": 10})),
            Err(HeightError::Bottom {
                zmin: 10.0,
                zmax: 10.0
            })
        );
        assert!(h(json!({"height": 10, "min_height": -1})).is_err());
    }
}
