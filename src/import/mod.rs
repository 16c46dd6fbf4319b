//! `skylane import-geojson`: building footprints from a GeoJSON FeatureCollection (lon/lat
//! WGS84, e.g. an OpenStreetMap export) to a world file. Each polygon becomes its axis-aligned
//! bounding box in the local frame (x north, y east, z up) around an origin, rounded outwards
//! to the centimetre, so the boxes always cover the footprints; what that over-covering and the
//! projection cost is measured in the [`Report`]. The input is untrusted: the file size is
//! capped, every field is checked and a feature that cannot be a building is skipped with its
//! reason; the result satisfies the world loader's invariants (checked by a round trip).
//!
//! May import: the model crate (geometry, world, geodesy) only.

mod geojson;
mod height;
mod report;

pub use geojson::Skip;
pub use height::{HeightSource, LEVEL_HEIGHT_M, MAX_HEIGHT_M};
pub use report::Report;
pub use skylane_model::geo::equirect::{EARTH_RADIUS_M, Equirect as Projection, MAX_ORIGIN_LAT};

use skylane_model::files::{ReadError, read_text};
use std::path::Path;

use crate::geometry::Aabb;
use crate::world::{MAX_COORD, Obstacle, World};

/// Largest GeoJSON file read (bytes): parsed, a file takes several times its size in memory.
pub const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Farthest a footprint's vertex may be from the origin, metres: a world is a city around the
/// autopilot's home, and a building hundreds of km away means a wrong `--origin` or a wrong
/// file. Such a feature is skipped, counted and named in the report.
pub const MAX_DISTANCE_M: f64 = 50_000.0;

/// Smallest footprint extent (m) and area (m²) taken as a building.
const MIN_EXTENT_M: f64 = 0.01;
const MIN_AREA_M2: f64 = 0.01;

/// What can go wrong with the file as a whole (single features are skipped instead).
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("cannot read GeoJSON file '{path}': {cause}")]
    Io {
        /// The file.
        path: String,
        /// The OS error or not a regular file; in the message, not a `source()`, so that a
        /// chain prints it once.
        cause: ReadError,
    },
    /// Larger than [`MAX_FILE_BYTES`].
    #[error("GeoJSON file '{path}' is larger than {max} MiB; crop or split it", max = MAX_FILE_BYTES >> 20)]
    TooLarge {
        /// The file.
        path: String,
    },
    /// Not JSON, or not a FeatureCollection.
    #[error("GeoJSON file '{path}': {message}")]
    Syntax {
        /// The file.
        path: String,
        /// What is wrong (serde_json's message has line and column).
        message: String,
    },
    /// Nothing importable.
    #[error("GeoJSON file '{path}': no building could be imported\n{report}")]
    Empty {
        /// The file.
        path: String,
        /// What was read and skipped.
        report: Box<Report>,
    },
}

/// Import settings, checked by the caller (the CLI).
#[derive(Debug, Clone, Copy)]
pub struct ImportOptions {
    /// The local frame's origin.
    pub projection: Projection,
    /// Height (m) of buildings with neither `height` nor `building:levels`, in (0, 1000].
    pub default_height: f64,
    /// The world file's buffer (m).
    pub buffer: f64,
}

/// An imported world and its report.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The world (buildings only, no no-fly zones).
    pub world: World,
    /// What was read, skipped and approximated.
    pub report: Report,
}

/// Reads and imports a GeoJSON file (at most [`MAX_FILE_BYTES`]).
pub fn import_file(path: &Path, opts: &ImportOptions) -> Result<Imported, ImportError> {
    let name = path.display().to_string();
    let text = read_text(path, MAX_FILE_BYTES).map_err(|cause| match cause {
        ReadError::TooLarge { .. } => ImportError::TooLarge { path: name.clone() },
        cause => ImportError::Io {
            path: name.clone(),
            cause,
        },
    })?;
    import_str(&text, &name, opts)
}

/// Imports GeoJSON text; `source` names it in errors.
pub fn import_str(text: &str, source: &str, opts: &ImportOptions) -> Result<Imported, ImportError> {
    let syntax = |message: String| ImportError::Syntax {
        path: source.to_string(),
        message,
    };
    // RFC 8259 §8.1: a parser MAY ignore a byte order mark (editors on Windows write one).
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let doc: serde_json::Value =
        serde_json::from_str(text).map_err(|e| syntax(format!("not valid JSON: {e}")))?;
    let features = geojson::features(&doc).map_err(|e| syntax(e.to_string()))?;
    let mut report = Report {
        features: features.len(),
        ..Report::default()
    };
    let mut obstacles = Vec::new();
    for (i, f) in features.iter().enumerate() {
        match building(i, f, opts, &mut report) {
            Ok(mut boxes) => obstacles.append(&mut boxes),
            Err((skip, id)) => {
                let label = label(i, id.as_deref());
                let example = match skip.detail() {
                    "" => label,
                    d => format!("{label}: {d}"),
                };
                report.skip(skip.kind(), example);
            }
        }
    }
    if obstacles.is_empty() {
        return Err(ImportError::Empty {
            path: source.to_string(),
            report: Box::new(report),
        });
    }
    Ok(Imported {
        world: World {
            buffer: opts.buffer,
            obstacles,
            no_fly_zones: Vec::new(),
            origin: None,
            ceiling: None,
        },
        report,
    })
}

fn label(i: usize, id: Option<&str>) -> String {
    match id {
        Some(id) => format!("features[{i}] ({id})"),
        None => format!("features[{i}]"),
    }
}

/// One feature's boxes (one per polygon), its measures added to `report`; or why it is skipped
/// (with its id). The report is only touched once the whole feature is accepted.
fn building(
    index: usize,
    f: &serde_json::Value,
    opts: &ImportOptions,
    report: &mut Report,
) -> Result<Vec<Obstacle>, (Skip, Option<String>)> {
    let fp = geojson::footprint(f).map_err(|s| (s, geojson::feature_id(f)))?;
    let fail = |s: Skip| (s, fp.id.clone());
    let h = height::heights(fp.properties, opts.default_height)
        .map_err(|e| fail(Skip::AbsurdHeight(e.to_string())))?;
    let p = &opts.projection;
    let parts = fp.polygons.len();
    let mut boxes = Vec::with_capacity(parts);
    let (mut area_sum, mut box_sum, mut dist, mut err) = (0.0, 0.0, 0.0f64, 0.0f64);
    let mut worst: Option<(String, f64)> = None;
    for (k, poly) in fp.polygons.iter().enumerate() {
        let mut rings = Vec::with_capacity(poly.len());
        for ring in poly {
            let mut xy = Vec::with_capacity(ring.len());
            for &[lon, lat] in ring {
                let (x, y) = p.project(lon, lat).ok_or_else(|| {
                    fail(Skip::OutOfRange(format!(
                        "position {} is not on the globe",
                        geojson::position([lon, lat])
                    )))
                })?;
                if x.abs() > MAX_COORD || y.abs() > MAX_COORD || x.hypot(y) > MAX_DISTANCE_M {
                    return Err(fail(Skip::TooFar(format!(
                        "position {} is {} km from the origin",
                        geojson::position([lon, lat]),
                        skylane_model::show::num((x.hypot(y) / 1000.0).round())
                    ))));
                }
                dist = dist.max(x.hypot(y));
                err = err.max(p.error_m(lon, lat).unwrap_or(0.0));
                xy.push((x, y));
            }
            rings.push(xy);
        }
        let ext = &rings[0];
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for &(x, y) in ext {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let area = shoelace(ext) - rings[1..].iter().map(|r| shoelace(r)).sum::<f64>();
        if hi.0 - lo.0 < MIN_EXTENT_M || hi.1 - lo.1 < MIN_EXTENT_M || area < MIN_AREA_M2 {
            return Err(fail(Skip::Degenerate(format!(
                "polygon {} spans {:.3} m x {:.3} m, area {:.3} m²",
                k + 1,
                hi.0 - lo.0,
                hi.1 - lo.1,
                area.max(0.0)
            ))));
        }
        let row = [
            floor_cm(lo.0),
            floor_cm(lo.1),
            floor_cm(h.zmin),
            ceil_cm(hi.0),
            ceil_cm(hi.1),
            ceil_cm(h.zmax),
        ];
        let box_area = (row[3] - row[0]) * (row[4] - row[1]);
        let name = fp.id.as_ref().map(|id| match parts {
            1 => id.clone(),
            _ => format!("{id}#{}", k + 1),
        });
        let ratio = box_area / area;
        if worst.as_ref().is_none_or(|w| ratio > w.1) {
            let who = label(index, fp.id.as_deref());
            let who = if parts > 1 {
                format!("{who} polygon {}", k + 1)
            } else {
                who
            };
            worst = Some((who, ratio));
        }
        area_sum += area;
        box_sum += box_area;
        boxes.push(Obstacle {
            name,
            bounds: Aabb::from_row(row),
        });
    }
    report.buildings += 1;
    report.boxes += boxes.len();
    report.height_from(h.source);
    report.unreadable_heights += h.unreadable;
    report.footprint_m2 += area_sum;
    report.box_m2 += box_sum;
    report.max_distance_m = report.max_distance_m.max(dist);
    report.max_projection_error_m = report.max_projection_error_m.max(err);
    if let Some(w) = worst {
        if report.worst.as_ref().is_none_or(|r| w.1 > r.1) {
            report.worst = Some(w);
        }
    }
    Ok(boxes)
}

/// |area| of a ring (closed or not), m².
fn shoelace(r: &[(f64, f64)]) -> f64 {
    let n = r.len();
    let twice: f64 = (0..n)
        .map(|i| {
            let (a, b) = (r[i], r[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    twice.abs() / 2.0
}

fn floor_cm(x: f64) -> f64 {
    (x * 100.0).floor() / 100.0
}

fn ceil_cm(x: f64) -> f64 {
    (x * 100.0).ceil() / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> ImportOptions {
        ImportOptions {
            projection: Projection::new(48.137, 11.575).unwrap(),
            default_height: 10.0,
            buffer: 5.0,
        }
    }

    fn collection(features: &str) -> String {
        format!(r#"{{"type": "FeatureCollection", "features": [{features}]}}"#)
    }

    const SQUARE: &str = r#"{"type": "Feature", "id": "way/7", "properties": {"height": "12.5 m"},
        "geometry": {"type": "Polygon", "coordinates": [[[11.575, 48.137], [11.576, 48.137],
        [11.576, 48.138], [11.575, 48.138], [11.575, 48.137]]]}}"#;

    #[test]
    fn a_square_becomes_its_box_in_the_local_frame() {
        let r = import_str(&collection(SQUARE), "t", &opts()).unwrap();
        let b = r.world.obstacles[0].bounds.to_row();
        assert_eq!(r.world.obstacles[0].name.as_deref(), Some("way/7"));
        // 0.001° north = 111.195 m; 0.001° east at 48.137° = 74.206 m (both rounded up to the cm).
        assert_eq!([b[0], b[1], b[2]], [0.0, 0.0, 0.0]);
        assert!((b[3] - 111.2).abs() < 0.01 && b[4] == 74.21, "{b:?}");
        assert_eq!(b[5], 12.5);
        assert_eq!(
            (r.report.buildings, r.report.boxes, r.report.from_height),
            (1, 1, 1)
        );
        assert!(r.report.over_cover_percent().abs() < 0.1);
        assert!(r.report.max_distance_m > 133.0 && r.report.max_projection_error_m < 0.01);
    }

    #[test]
    fn boxes_round_outwards_and_cover_the_footprint() {
        let f = SQUARE
            .replace(
                "11.575, 48.137], [11.576",
                "11.5750003, 48.1370003], [11.576",
            )
            .replace("[11.575, 48.137]]]", "[11.5750003, 48.1370003]]]");
        let r = import_str(&collection(&f), "t", &opts()).unwrap();
        let b = r.world.obstacles[0].bounds.to_row();
        assert_eq!([b[0], b[1]], [0.0, 0.0], "{b:?}");
    }

    #[test]
    fn a_diamond_over_covers_by_its_rotation() {
        let f = r#"{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[
            [11.575, 48.1375], [11.5755, 48.138], [11.576, 48.1375], [11.5755, 48.137], [11.575, 48.1375]]]}}"#;
        let r = import_str(&collection(f), "t", &opts()).unwrap();
        assert!(
            (r.report.over_cover_percent() - 100.0).abs() < 1.0,
            "{}",
            r.report
        );
        let (who, ratio) = r.report.worst.clone().unwrap();
        assert_eq!(who, "features[0]");
        assert!((ratio - 2.0).abs() < 0.01);
        assert_eq!(r.report.from_default, 1);
    }

    #[test]
    fn skipped_features_are_counted_by_reason() {
        let point =
            r#"{"type": "Feature", "geometry": {"type": "Point", "coordinates": [11.5, 48.1]}}"#;
        let far = SQUARE.replace("48.137]", "-48.137]");
        let r = import_str(
            &collection(&format!("{SQUARE}, {point}, 3, {far}")),
            "t",
            &opts(),
        )
        .unwrap();
        assert_eq!(r.report.features, 4);
        assert_eq!(r.report.skipped_total(), 3);
        assert_eq!(r.report.skipped["non-polygon geometry"].0, 1);
        assert_eq!(r.report.skipped["not a feature"].0, 1);
        let (n, ex) = &r.report.skipped[Skip::TooFar(String::new()).kind()];
        assert!(
            *n == 1 && ex[0].contains("way/7") && ex[0].contains("km"),
            "{ex:?}"
        );
        assert!(
            r.report
                .to_string()
                .contains("skipped 1: non-polygon geometry")
        );
    }

    /// Issue 25, item 9: a building 333 km from the origin was imported without a word.
    #[test]
    fn buildings_hundreds_of_km_from_the_origin_are_skipped_counted_and_named() {
        let far = SQUARE
            .replace("48.137]", "51.137]")
            .replace("48.138]", "51.138]")
            .replace("way/7", "way/9");
        let r = import_str(&collection(&format!("{SQUARE}, {far}")), "t", &opts()).unwrap();
        assert_eq!((r.report.buildings, r.report.skipped_total()), (1, 1));
        let text = r.report.to_string();
        assert!(
            text.contains("skipped 1: farther than 50 km from the origin")
                && text.contains("way/9")
                && text.contains("334 km from the origin"),
            "{text}"
        );
        // 40 km out is still a city's edge.
        let near = SQUARE
            .replace("48.137]", "48.497]")
            .replace("48.138]", "48.498]");
        assert!(import_str(&collection(&near), "t", &opts()).is_ok());
    }

    /// Issue 25, item 9: a ring whose last position is not its first was imported.
    #[test]
    fn an_unclosed_ring_is_skipped_naming_the_feature() {
        let open = SQUARE.replace(", [11.575, 48.137]]]", "]]");
        assert_ne!(open, SQUARE);
        let open = open.replace(
            "[11.575, 48.138]]]",
            "[11.575, 48.138], [11.5751, 48.1371]]]",
        );
        let e = import_str(&collection(&open), "t", &opts())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unclosed ring")
                && e.contains("features[0] (way/7)")
                && e.contains("ends at [11.5751, 48.1371]"),
            "{e}"
        );
    }

    /// Issue 25, item 9: a file starting with a UTF-8 byte order mark (RFC 8259 §8.1: a
    /// parser MAY ignore it) was refused as "not valid JSON" at line 1, column 1.
    #[test]
    fn a_utf8_byte_order_mark_is_ignored() {
        let r = import_str(&format!("\u{feff}{}", collection(SQUARE)), "t", &opts()).unwrap();
        assert_eq!(r.report.buildings, 1);
    }

    #[test]
    fn whole_file_errors_are_clear() {
        let e = |t: &str| import_str(t, "b.geojson", &opts()).unwrap_err().to_string();
        assert!(e("{\"type\": ").contains("b.geojson': not valid JSON"));
        assert!(e("[]").contains("FeatureCollection"));
        assert!(e("{\"type\": \"FeatureCollection\", \"features\": 3}").contains("'features'"));
        let empty = e(&collection("{\"type\": \"Feature\", \"geometry\": null}"));
        assert!(empty.contains("no building could be imported") && empty.contains("no geometry"));
        // Deep nesting is refused by serde_json's recursion limit, not by a stack overflow.
        let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
        assert!(e(&deep).contains("recursion limit"));
    }

    #[test]
    fn refuses_files_over_the_size_cap() {
        let path = std::env::temp_dir().join(format!("skylane-big-{}.geojson", std::process::id()));
        let f = std::fs::File::create(&path).unwrap();
        f.set_len(MAX_FILE_BYTES + 1).unwrap();
        let e = import_file(&path, &opts()).unwrap_err().to_string();
        std::fs::remove_file(&path).ok();
        assert!(e.contains("larger than 64 MiB"), "{e}");
        let e = import_file(Path::new("/nonexistent.geojson"), &opts()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("cannot read GeoJSON file '/nonexistent.geojson'")
        );
    }

    #[test]
    fn the_world_round_trips_through_the_loader() {
        let r = import_str(&collection(SQUARE), "t", &opts()).unwrap();
        assert_eq!(
            World::from_yaml(&r.world.to_yaml(), "again").unwrap(),
            r.world
        );
    }
}
