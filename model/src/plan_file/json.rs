//! The JSON reading helpers of the `.plan` reader: typed values by key, each refusal a
//! [`Fault`] at a key path.

use serde_json::{Map, Value};

use super::{Fault, check_lat_lon};

/// A fault at a place, before the file name is added.
pub(super) type At = (String, Fault);

pub(super) fn inclusion(o: &Map<String, Value>, at: &str) -> Result<bool, At> {
    match o.get("inclusion") {
        // MAVSDK's import_polygon_geofences takes a missing flag as an inclusion.
        None | Some(Value::Null) => Ok(true),
        Some(Value::Bool(b)) => Ok(*b),
        Some(_) => Err((
            at.to_string(),
            Fault::WrongType {
                key: "inclusion",
                expected: "true or false",
            },
        )),
    }
}

pub(super) fn pair(v: &Value, at: &str) -> Result<[f64; 2], At> {
    let a = numbers(v, at, 2)?;
    check_lat_lon(a[0], a[1]).map_err(|f| (at.to_string(), f))?;
    Ok([a[0], a[1]])
}

pub(super) fn triple(v: &Value, at: &str) -> Result<[f64; 3], At> {
    let a = numbers(v, at, 3)?;
    check_lat_lon(a[0], a[1]).map_err(|f| (at.to_string(), f))?;
    if !a[2].is_finite() {
        return Err((at.to_string(), Fault::NotFinite { key: "altitude" }));
    }
    Ok([a[0], a[1], a[2]])
}

/// The first `n` numbers of an array of `n` (a coordinate may carry an altitude after them).
pub(super) fn numbers(v: &Value, at: &str, n: usize) -> Result<Vec<f64>, At> {
    let expected = if n == 2 {
        "[latitude, longitude]"
    } else {
        "[latitude, longitude, altitude]"
    };
    let wrong = || {
        (
            at.to_string(),
            Fault::WrongType {
                key: "coordinate",
                expected,
            },
        )
    };
    let a = v.as_array().ok_or_else(wrong)?;
    if a.len() < n || a.len() > 3 {
        return Err(wrong());
    }
    a.iter()
        .take(n)
        .map(|x| x.as_f64().ok_or_else(wrong))
        .collect()
}

pub(super) fn speed(m: &Map<String, Value>, key: &'static str) -> Result<Option<f64>, At> {
    match m.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Number(n)) => {
            let v = n.as_f64().unwrap_or(f64::NAN);
            if v.is_finite() && (0.0..=1000.0).contains(&v) {
                Ok(Some(v))
            } else {
                Err((
                    "mission".into(),
                    Fault::OutOfRange {
                        key,
                        value: v,
                        range: "0..=1000 m/s",
                    },
                ))
            }
        }
        Some(_) => Err((
            "mission".into(),
            Fault::WrongType {
                key,
                expected: "a number",
            },
        )),
    }
}

pub(super) fn version(o: &Map<String, Value>, at: &str, want: u64) -> Result<(), At> {
    match o.get("version").and_then(Value::as_f64) {
        Some(v) if v == want as f64 => Ok(()),
        Some(v) => Err((
            at.to_string(),
            Fault::Unsupported {
                what: format!(
                    "version {v} is not read (skylane reads version {want}, as QGroundControl writes since 2017)"
                ),
            },
        )),
        None => Err(missing(at, "version")),
    }
}

pub(super) fn integer(
    o: &Map<String, Value>,
    at: &str,
    key: &'static str,
    max: u64,
) -> Result<Option<u64>, At> {
    match o.get(key) {
        None => Ok(None),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(v) if v.fract() == 0.0 && v >= 0.0 && v <= max as f64 => Ok(Some(v as u64)),
            Some(v) => Err((
                at.to_string(),
                Fault::OutOfRange {
                    key,
                    value: v,
                    range: if max == 255 {
                        "0..=255 (a whole number)"
                    } else {
                        "0..=65535 (a whole number)"
                    },
                },
            )),
            None => Err((
                at.to_string(),
                Fault::WrongType {
                    key,
                    expected: "a whole number",
                },
            )),
        },
        Some(_) => Err((
            at.to_string(),
            Fault::WrongType {
                key,
                expected: "a whole number",
            },
        )),
    }
}

pub(super) fn integer_signed(
    o: &Map<String, Value>,
    at: &str,
    key: &'static str,
) -> Result<Option<i64>, At> {
    match o.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(v) if v.fract() == 0.0 && v.abs() <= 1.0e9 => Ok(Some(v as i64)),
            _ => Err((
                at.to_string(),
                Fault::WrongType {
                    key,
                    expected: "a whole number",
                },
            )),
        },
        Some(_) => Err((
            at.to_string(),
            Fault::WrongType {
                key,
                expected: "a whole number",
            },
        )),
    }
}

pub(super) fn object<'a>(
    v: &'a Value,
    at: &str,
    key: &'static str,
) -> Result<&'a Map<String, Value>, At> {
    v.as_object().ok_or_else(|| {
        (
            at.to_string(),
            Fault::WrongType {
                key,
                expected: "a JSON object",
            },
        )
    })
}

pub(super) fn array<'a>(v: &'a Value, at: &str, key: &'static str) -> Result<&'a Vec<Value>, At> {
    v.as_array().ok_or_else(|| {
        (
            at.to_string(),
            Fault::WrongType {
                key,
                expected: "a JSON array",
            },
        )
    })
}

pub(super) fn missing(at: &str, key: &'static str) -> At {
    (at.to_string(), Fault::Missing { key })
}

pub(super) fn unsupported(at: &str, what: &str) -> At {
    (
        at.to_string(),
        Fault::Unsupported {
            what: what.to_string(),
        },
    )
}
