//! Reading and validating world files. serde_yaml stays behind this file (it is archived
//! upstream; swapping it is a change to this file only).

use crate::files::{MIB, ReadError, read_text};
use std::path::Path;

use serde::Deserialize;
use serde_yaml::Value;

use super::{GeoOrigin, MAX_COORD, Obstacle, World};

pub use crate::geo::origin::MAX_ORIGIN_ALT;
use crate::geo::origin::check_origin;
use crate::geometry::Aabb;
use crate::show::{num, serde_message};

/// The largest world file read: 64 MiB, twenty times a 32,000-building city's YAML.
pub const MAX_WORLD_BYTES: u64 = 64 * MIB;

/// The thinnest a box may be on any axis once buffered (its extent plus twice `buffer`),
/// metres. The planner's one collision test ([`crate::geometry::TOL`]) blocks a segment only
/// where it runs strictly inside the box shrunk by 1 µm on every face: a wall 2 µm thin (a
/// zero-thickness footprint with `buffer: 0`) blocks nothing and would be flown through.
/// Refused, not thickened: such a box is a mistake in the data, and guessing its thickness
/// would put a wall where the map does not say.
pub const MIN_BOX_M: f64 = 0.01;

/// What can be wrong with a world file; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The file could not be read.
    #[error("cannot read world file '{path}': {cause}")]
    Io {
        /// The file.
        path: String,
        /// Why: the OS error, not a regular file, or over [`MAX_WORLD_BYTES`]; in the
        /// message, not a `source()`, so that a chain prints it once.
        cause: ReadError,
    },
    /// Not YAML, or not the world file's shape (unknown key, wrong type).
    #[error("world file '{path}': {message}")]
    Syntax {
        /// The file.
        path: String,
        /// What serde_yaml said, with line and column.
        message: String,
    },
    /// Well-formed but out of range.
    #[error("world file '{path}': {key}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The key path, e.g. `obstacles[3]`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// An obstacle or no-fly-zone row that is malformed or out of range.
    #[error("world file '{path}': {key}: {cause}")]
    Row {
        /// The file.
        path: String,
        /// The row's key path, e.g. `obstacles[3]`.
        key: String,
        /// What is wrong with the row; in the message, not a `source()`, so that a chain
        /// prints it once.
        cause: RowError,
    },
}

/// What is wrong with one row of `obstacles` or `no_fly_zones`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowError {
    /// `name` is not a string.
    #[error("name must be a string")]
    NameNotString,
    /// A mapping key other than `name` and `box`, as the user wrote it (`'extra'`).
    #[error("unknown key {key} (allowed: name, box); expected {}", ROW_FORM)]
    UnknownKey {
        /// The key.
        key: String,
    },
    /// A mapping without `box`.
    #[error("missing 'box'; expected {}", ROW_FORM)]
    MissingBox,
    /// Neither a sequence nor a mapping (or a `box` that is not a sequence).
    #[error("expected {}", ROW_FORM)]
    NotARow,
    /// A box without exactly six values.
    #[error("expected 6 numbers {}, got {got}", ROW_FORM)]
    WrongCount {
        /// How many values the box has.
        got: usize,
    },
    /// A value that is not a number (1-based `index`).
    #[error("value {index} is not a number")]
    NotANumber {
        /// Its position, from 1.
        index: usize,
    },
    /// A value not finite or beyond [`MAX_COORD`].
    #[error("value {index} is {}; coordinates must be finite and within ±{} m", num(*.value), MAX_COORD)]
    OutOfRange {
        /// Its position, from 1.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A minimum not below its maximum.
    #[error("{axis}min {} is not less than {axis}max {}", num(*.min), num(*.max))]
    Inverted {
        /// `x`, `y` or `z`.
        axis: &'static str,
        /// The minimum.
        min: f64,
        /// The maximum.
        max: f64,
    },
    /// A box whose bottom is below the ground.
    #[error("zmin {} is below the ground (z >= 0)", num(*.zmin))]
    BelowGround {
        /// The bottom.
        zmin: f64,
    },
}

#[derive(Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a mapping with `buffer`, `obstacles`, `no_fly_zones`, `origin`"
)]
struct WorldFile {
    buffer: f64,
    #[serde(default)]
    origin: Option<OriginFile>,
    #[serde(default)]
    obstacles: Vec<Value>,
    #[serde(default)]
    no_fly_zones: Vec<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, expecting = "a mapping with `lat`, `lon`, `alt`")]
struct OriginFile {
    lat: f64,
    lon: f64,
    alt: f64,
}

impl World {
    /// Loads and validates a world file.
    pub fn load(path: &Path) -> Result<World, WorldError> {
        let name = path.display().to_string();
        let text = read_text(path, MAX_WORLD_BYTES).map_err(|cause| WorldError::Io {
            path: name.clone(),
            cause,
        })?;
        World::from_yaml(&text, &name)
    }

    /// Parses and validates world YAML; `source` names it in errors.
    pub fn from_yaml(text: &str, source: &str) -> Result<World, WorldError> {
        let raw: WorldFile = serde_yaml::from_str(text).map_err(|e| WorldError::Syntax {
            path: source.to_string(),
            message: serde_message(&e.to_string()),
        })?;
        let invalid = |key: String, message: String| WorldError::Invalid {
            path: source.to_string(),
            key,
            message,
        };
        if !raw.buffer.is_finite() || !(0.0..=1000.0).contains(&raw.buffer) {
            return Err(invalid(
                "buffer".into(),
                format!("{} is not a distance in 0..=1000 m", num(raw.buffer)),
            ));
        }
        let rows = |list: &[Value], key: &str| -> Result<Vec<Obstacle>, WorldError> {
            list.iter()
                .enumerate()
                .map(|(i, v)| {
                    parse_row(v).map_err(|cause| WorldError::Row {
                        path: source.to_string(),
                        key: format!("{key}[{i}]"),
                        cause,
                    })
                })
                .collect()
        };
        let origin = match raw.origin {
            None => None,
            Some(o) => {
                check_origin(o.lat, o.lon, o.alt)
                    .map_err(|p| invalid(format!("origin.{}", p.key()), p.to_string()))?;
                Some(GeoOrigin {
                    lat: o.lat,
                    lon: o.lon,
                    alt: o.alt,
                })
            }
        };
        let obstacles = rows(&raw.obstacles, "obstacles")?;
        let no_fly_zones = rows(&raw.no_fly_zones, "no_fly_zones")?;
        for (key, list) in [("obstacles", &obstacles), ("no_fly_zones", &no_fly_zones)] {
            for (i, o) in list.iter().enumerate() {
                let (lo, hi) = (o.bounds.min, o.bounds.max);
                if let Some(k) = (0..3).find(|&k| hi[k] - lo[k] + 2.0 * raw.buffer < MIN_BOX_M) {
                    return Err(invalid(
                        format!("{key}[{i}]"),
                        format!(
                            "is {} m thick along {} with buffer {} m: a box must be at least \
                             {MIN_BOX_M} m thick on every axis once buffered, or the planner \
                             flies through it",
                            num(hi[k] - lo[k]),
                            ["x", "y", "z"][k],
                            num(raw.buffer)
                        ),
                    ));
                }
            }
        }
        Ok(World {
            buffer: raw.buffer,
            obstacles,
            no_fly_zones,
            origin,
            ceiling: None,
        })
    }

    /// The world as YAML in the file format (row form, names kept).
    pub fn to_yaml(&self) -> String {
        let row = |o: &Obstacle| {
            let b = o.bounds.to_row().map(|x| format!("{x}")).join(", ");
            match &o.name {
                Some(n) => format!("  - {{name: {n:?}, box: [{b}]}}\n"),
                None => format!("  - [{b}]\n"),
            }
        };
        let mut s = format!("buffer: {}\n", self.buffer);
        if let Some(o) = self.origin {
            s.push_str(&format!(
                "origin: {{lat: {}, lon: {}, alt: {}}}\n",
                o.lat, o.lon, o.alt
            ));
        }
        s.push_str("obstacles:\n");
        self.obstacles.iter().for_each(|o| s.push_str(&row(o)));
        s.push_str("no_fly_zones:");
        if self.no_fly_zones.is_empty() {
            s.push_str(" []\n");
        } else {
            s.push('\n');
            self.no_fly_zones.iter().for_each(|o| s.push_str(&row(o)));
        }
        s
    }
}

const ROW_FORM: &str = "[xmin, ymin, zmin, xmax, ymax, zmax] or {name, box: [...]}";

fn parse_row(v: &Value) -> Result<Obstacle, RowError> {
    match v {
        Value::Sequence(_) => Ok(Obstacle {
            name: None,
            bounds: parse_box(v)?,
        }),
        Value::Mapping(m) => {
            let mut name = None;
            let mut bounds = None;
            for (k, val) in m {
                match k.as_str() {
                    Some("name") => match val.as_str() {
                        Some(s) => name = Some(s.to_string()),
                        None => return Err(RowError::NameNotString),
                    },
                    Some("box") => bounds = Some(parse_box(val)?),
                    _ => {
                        return Err(RowError::UnknownKey { key: key_name(k) });
                    }
                }
            }
            let bounds = bounds.ok_or(RowError::MissingBox)?;
            Ok(Obstacle { name, bounds })
        }
        _ => Err(RowError::NotARow),
    }
}

/// A mapping key as the user wrote it: `'extra'` for a string, else its YAML (`7`, `[1, 2]`).
fn key_name(k: &Value) -> String {
    match k {
        Value::String(s) => format!("'{s}'"),
        other => serde_yaml::to_string(other)
            .map(|s| format!("'{}'", s.trim()))
            .unwrap_or_else(|_| "(not a string)".into()),
    }
}

fn parse_box(v: &Value) -> Result<Aabb, RowError> {
    let Some(seq) = v.as_sequence() else {
        return Err(RowError::NotARow);
    };
    if seq.len() != 6 {
        return Err(RowError::WrongCount { got: seq.len() });
    }
    let mut r = [0.0; 6];
    for (k, x) in seq.iter().enumerate() {
        r[k] = x.as_f64().ok_or(RowError::NotANumber { index: k + 1 })?;
        if !r[k].is_finite() || r[k].abs() > MAX_COORD {
            return Err(RowError::OutOfRange {
                index: k + 1,
                value: r[k],
            });
        }
    }
    const AXES: [&str; 3] = ["x", "y", "z"];
    for k in 0..3 {
        if r[k] >= r[k + 3] {
            return Err(RowError::Inverted {
                axis: AXES[k],
                min: r[k],
                max: r[k + 3],
            });
        }
    }
    if r[2] < 0.0 {
        return Err(RowError::BelowGround { zmin: r[2] });
    }
    Ok(Aabb::from_row(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        World::from_yaml(text, "w.yaml").unwrap_err().to_string()
    }

    #[test]
    fn reads_both_row_forms() {
        let w = World::from_yaml(
            "buffer: 20\nobstacles:\n  - [500, 400, 0, 900, 900, 300]\n  - {name: tower, box: [1200, 1300, 0, 1600, 1800, 400]}\n",
            "w.yaml",
        )
        .unwrap();
        assert_eq!(w.obstacles.len(), 2);
        assert_eq!(w.obstacles[1].name.as_deref(), Some("tower"));
        assert_eq!(
            w.obstacles[0].bounds.to_row(),
            [500., 400., 0., 900., 900., 300.]
        );
        assert!(w.no_fly_zones.is_empty());
    }

    #[test]
    fn an_origin_is_read_checked_and_written_back() {
        let text =
            "buffer: 5\norigin: {lat: 47.397742, lon: 8.545594, alt: 488.5}\nobstacles: []\n";
        let w = World::from_yaml(text, "w.yaml").unwrap();
        let o = w.origin.unwrap();
        assert_eq!((o.lat, o.lon, o.alt), (47.397742, 8.545594, 488.5));
        assert_eq!(World::from_yaml(&w.to_yaml(), "again").unwrap(), w);
        assert_eq!(
            World::from_yaml("buffer: 5\n", "w.yaml").unwrap().origin,
            None
        );
        let e = err("buffer: 5\norigin: {lat: 91, lon: 8, alt: 0}\n");
        assert!(e.contains("origin.lat: 91 is not a latitude"), "{e}");
        let e = err("buffer: 5\norigin: {lat: 47, lon: 8, alt: .nan}\n");
        assert!(e.contains("origin.alt"), "{e}");
        let e = err("buffer: 5\norigin: {lat: 47, lon: 8}\n");
        assert!(e.contains("alt"), "{e}");
    }

    #[test]
    fn round_trips_through_to_yaml() {
        let w = World::from_yaml(
            "buffer: 5\nobstacles:\n  - [0, 0, 0, 1, 1, 1]\n  - {name: a, box: [2, 2, 0, 3, 3, 3]}\nno_fly_zones:\n  - [9, 9, 0, 10, 10, 100]\n",
            "w.yaml",
        )
        .unwrap();
        assert_eq!(World::from_yaml(&w.to_yaml(), "again").unwrap(), w);
    }

    #[test]
    fn rejects_unknown_keys() {
        assert!(err("buffer: 1\nobstacle: []\n").contains("unknown field `obstacle`"));
        assert!(
            err("buffer: 1\nobstacles:\n  - {name: a, bx: [0,0,0,1,1,1]}\n")
                .contains("obstacles[0]")
        );
    }

    #[test]
    fn rejects_nan_and_inverted_boxes() {
        let e = err("buffer: 1\nobstacles:\n  - [0, 0, 0, 1, 1, 1]\n  - [0, 0, 0, .nan, 1, 1]\n");
        assert!(e.contains("obstacles[1]") && e.contains("NaN"), "{e}");
        let e = err("buffer: 1\nobstacles:\n  - [5, 0, 0, 1, 1, 1]\n");
        assert!(e.contains("xmin 5 is not less than xmax 1"), "{e}");
        let e = err("buffer: 1\nobstacles:\n  - [0, 0, -3, 1, 1, 1]\n");
        assert!(e.contains("below the ground"), "{e}");
    }

    /// Issue 25, item 9: with `buffer: 0` a wall thinner than the planner's tolerance was
    /// loaded, then flown through.
    #[test]
    fn a_wall_thinner_than_the_tolerance_with_buffer_0_is_refused() {
        let e = err("buffer: 0\nobstacles:\n  - [0, 0, 0, 100, 0.000001, 50]\n");
        assert!(
            e.contains("obstacles[0]") && e.contains("thick along y") && e.contains("buffer 0 m"),
            "{e}"
        );
        let e = err("buffer: 0\nno_fly_zones:\n  - [0, 0, 0, 100, 100, 0.000002]\n");
        assert!(
            e.contains("no_fly_zones[0]") && e.contains("along z"),
            "{e}"
        );
        // The buffer makes it a wall: flown around, not refused.
        assert!(
            World::from_yaml(
                "buffer: 1\nobstacles:\n  - [0, 0, 0, 100, 0.000001, 50]\n",
                "w"
            )
            .is_ok()
        );
        assert!(
            World::from_yaml("buffer: 0\nobstacles:\n  - [0, 0, 0, 100, 0.01, 50]\n", "w").is_ok()
        );
    }

    #[test]
    fn rejects_bad_buffer_and_short_rows() {
        assert!(err("buffer: -1\n").contains("buffer"));
        assert!(err("buffer: .inf\n").contains("buffer"));
        assert!(err("buffer: 1\nobstacles:\n  - [0, 0, 0, 1, 1]\n").contains("got 5"));
        assert!(err("buffer: 1\nobstacles:\n  - [0, 0, 0, 1, 1, x]\n").contains("not a number"));
    }

    #[test]
    fn messages_name_what_the_user_wrote_not_rust_types() {
        let e = err("- 1\n- 2\n");
        assert!(
            e.contains("expected a mapping with `buffer`, `obstacles`, `no_fly_zones`"),
            "{e}"
        );
        assert!(!e.contains("struct"), "{e}");
        let e = err("buffer: 1\nobstacles:\n  - {name: a, extra: 1, box: [0,0,0,1,1,1]}\n");
        assert!(
            e.contains("unknown key 'extra' (allowed: name, box)"),
            "{e}"
        );
        assert!(!e.contains("String("), "{e}");
        let e = err("buffer: x\n");
        assert!(!e.contains("f64"), "{e}");
    }

    #[test]
    fn huge_values_print_compactly() {
        let e = err("buffer: 1e308\n");
        assert!(
            e.contains("buffer: 1e308 is not a distance in 0..=1000 m"),
            "{e}"
        );
        let e = err("buffer: 1\nobstacles:\n  - [0, 0, 0, 1e308, 1, 1]\n");
        assert!(e.contains("value 4 is 1e308"), "{e}");
        assert!(e.len() < 200, "{e}");
    }

    #[test]
    fn missing_file_names_the_os_error_once() {
        let e = World::load(Path::new("/nonexistent/w.yaml")).unwrap_err();
        assert!(std::error::Error::source(&e).is_none());
        let text = e.to_string();
        assert_eq!(text.matches("os error 2").count(), 1, "{text}");
        assert!(
            text.starts_with("cannot read world file '/nonexistent/w.yaml': "),
            "{text}"
        );
    }

    #[test]
    fn rejects_malformed_yaml() {
        assert!(err("buffer: [1\n").starts_with("world file 'w.yaml':"));
        assert!(err("").contains("w.yaml"));
    }
}
