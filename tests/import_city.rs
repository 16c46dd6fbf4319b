//! Issue 27 (city scale): an OSM-shaped GeoJSON of 10,000 footprints, generated here, through
//! `skylane import-geojson` and a long `skylane plan` across the imported city.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;

use skylane::world::World;

/// An OSM-shaped city around Munich (48.137 N, 11.575 E), generated: street-grid blocks of
/// 60-140 m between 12-25 m streets, each cut into 2-3 x 2-4 lots of varied sizes; one
/// footprint a lot (a few lots empty), mostly rectangles, some L-shapes, rotated quads,
/// courtyards (a polygon with a hole) and two-part MultiPolygons; heights as OSM writes them
/// ("12", "12.5 m", numbers, `building:levels`) or none at all.
mod osm_city {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde_json::{Value, json};
    use skylane::import::Projection;

    /// The generated file's text and its extent in the local frame: ((xmin, ymin), (xmax, ymax)).
    pub struct City {
        pub geojson: String,
        pub extent: ((f64, f64), (f64, f64)),
    }

    pub const ORIGIN: (f64, f64) = (48.137, 11.575);

    /// A city of exactly `footprints` features, the same for the same seed.
    pub fn generate(seed: u64, footprints: usize) -> City {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = Projection::new(ORIGIN.0, ORIGIN.1).unwrap();
        // ~7.1 footprints a block: the smallest square of blocks that holds them, centred.
        let side = ((footprints as f64 / 7.1).sqrt().ceil() as usize).max(1);
        let xs = spans(&mut rng, side);
        let ys = spans(&mut rng, side);
        let (cx, cy) = (xs[side - 1].1 / 2.0, ys[side - 1].1 / 2.0);
        let mut features = Vec::with_capacity(footprints);
        let mut extent = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        'blocks: for &(x0, x1) in &xs {
            for &(y0, y1) in &ys {
                let (nx, ny) = (rng.gen_range(2..=3), rng.gen_range(2..=4));
                let cut_x = cuts(&mut rng, x0 - cx, x1 - cx, nx);
                let cut_y = cuts(&mut rng, y0 - cy, y1 - cy, ny);
                for wx in cut_x.windows(2) {
                    for wy in cut_y.windows(2) {
                        if features.len() == footprints {
                            break 'blocks;
                        }
                        if rng.gen_bool(0.04) {
                            continue; // a park or a car park
                        }
                        let mut set = || rng.gen_range(1.0..4.0);
                        let lot = [wx[0] + set(), wy[0] + set(), wx[1] - set(), wy[1] - set()];
                        extent.0 = (extent.0.0.min(lot[0]), extent.0.1.min(lot[1]));
                        extent.1 = (extent.1.0.max(lot[2]), extent.1.1.max(lot[3]));
                        let polygons = shape(&mut rng, lot);
                        features.push(feature(&mut rng, &p, features.len(), polygons));
                    }
                }
            }
        }
        assert_eq!(features.len(), footprints, "the grid holds them");
        let doc = json!({"type": "FeatureCollection", "features": features});
        City {
            geojson: doc.to_string(),
            extent,
        }
    }

    /// The blocks' spans along one axis from 0, a street after each.
    fn spans(rng: &mut ChaCha8Rng, n: usize) -> Vec<(f64, f64)> {
        let mut at = 0.0;
        (0..n)
            .map(|_| {
                let span = (at, at + rng.gen_range(60.0..140.0));
                at = span.1 + [12.0, 18.0, 25.0][rng.gen_range(0..3)];
                span
            })
            .collect()
    }

    /// `parts + 1` cut positions from `lo` to `hi`, each part 60-140 % of an even share.
    fn cuts(rng: &mut ChaCha8Rng, lo: f64, hi: f64, parts: usize) -> Vec<f64> {
        let w: Vec<f64> = (0..parts).map(|_| rng.gen_range(0.6..1.4)).collect();
        let total: f64 = w.iter().sum();
        let mut out = vec![lo];
        for k in 0..parts {
            out.push(out[k] + (hi - lo) * w[k] / total);
        }
        out
    }

    /// A footprint inside the lot [x0, y0, x1, y1]: polygons of rings of (x, y), closed.
    fn shape(rng: &mut ChaCha8Rng, [x0, y0, x1, y1]: [f64; 4]) -> Vec<Vec<Vec<(f64, f64)>>> {
        let rect = |a: f64, b: f64, c: f64, d: f64| vec![(a, b), (c, b), (c, d), (a, d), (a, b)];
        let (w, h) = (x1 - x0, y1 - y0);
        match rng.gen_range(0..100) {
            // An L: the lot without one corner.
            0..15 => {
                let (cx, cy) = (
                    x0 + w * rng.gen_range(0.4..0.7),
                    y0 + h * rng.gen_range(0.4..0.7),
                );
                vec![vec![vec![
                    (x0, y0),
                    (x1, y0),
                    (x1, cy),
                    (cx, cy),
                    (cx, y1),
                    (x0, y1),
                    (x0, y0),
                ]]]
            }
            // A quad rotated 5-25 degrees, scaled to stay in the lot.
            15..25 => {
                let t = rng.gen_range(5f64..25.0).to_radians()
                    * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let (c, s) = (t.cos(), t.sin().abs());
                let (a, b) = (0.45 * w, 0.45 * h);
                let k = (w / 2.0 / (a * c + b * s))
                    .min(h / 2.0 / (a * s + b * c))
                    .min(1.0);
                let (a, b, m) = (a * k, b * k, ((x0 + x1) / 2.0, (y0 + y1) / 2.0));
                let corner = |u: f64, v: f64| {
                    (
                        m.0 + u * t.cos() - v * t.sin(),
                        m.1 + u * t.sin() + v * t.cos(),
                    )
                };
                let ring = vec![
                    corner(-a, -b),
                    corner(a, -b),
                    corner(a, b),
                    corner(-a, b),
                    corner(-a, -b),
                ];
                vec![vec![ring]]
            }
            // A courtyard block: a polygon with a hole.
            25..30 if w > 25.0 && h > 25.0 => {
                let (ix, iy) = (w * 0.3, h * 0.3);
                let hole = rect(x0 + ix, y0 + iy, x1 - ix, y1 - iy)
                    .into_iter()
                    .rev()
                    .collect();
                vec![vec![rect(x0, y0, x1, y1), hole]]
            }
            // A MultiPolygon: the main building and an annex 2 m apart.
            30..40 if w > 12.0 => {
                let cut = x0 + w * rng.gen_range(0.55..0.7);
                vec![
                    vec![rect(x0, y0, cut, y1)],
                    vec![rect(cut + 2.0, y0, x1, y1)],
                ]
            }
            _ => vec![vec![rect(x0, y0, x1, y1)]],
        }
    }

    /// The feature: ids `way/N` (`relation/N` for MultiPolygons), heights as OSM writes them.
    fn feature(
        rng: &mut ChaCha8Rng,
        p: &Projection,
        n: usize,
        polygons: Vec<Vec<Vec<(f64, f64)>>>,
    ) -> Value {
        let u: f64 = rng.gen_range(0.0..1.0);
        let h = 8.0 + 112.0 * u * u * u; // mostly low-rise, some towers
        let mut props = {
            let kind = ["yes", "apartments", "office", "retail"][rng.gen_range(0..4)];
            json!({ "building": kind })
        };
        match rng.gen_range(0..100) {
            0..25 => props["height"] = json!(format!("{:.0}", h)),
            25..40 => props["height"] = json!(format!("{:.1} m", h)),
            40..60 => props["height"] = json!((h * 10.0).round() / 10.0),
            60..75 => props["building:levels"] = json!(format!("{}", (h / 3.0).ceil())),
            75..85 => props["building:levels"] = json!((h / 3.0).ceil()),
            _ => {} // neither: the default height
        }
        let lonlat = |&(x, y): &(f64, f64)| {
            let (lat, lon) = p.reproject(x, y).unwrap();
            json!([(lon * 1e7).round() / 1e7, (lat * 1e7).round() / 1e7])
        };
        let coords: Vec<Vec<Vec<Value>>> = polygons
            .iter()
            .map(|poly| {
                poly.iter()
                    .map(|r| r.iter().map(lonlat).collect())
                    .collect()
            })
            .collect();
        let (id, geometry) = match coords.len() {
            1 => (
                format!("way/{}", 100_000 + n),
                json!({"type": "Polygon", "coordinates": coords[0]}),
            ),
            _ => (
                format!("relation/{}", 100_000 + n),
                json!({"type": "MultiPolygon", "coordinates": coords}),
            ),
        };
        json!({"type": "Feature", "id": id, "properties": props, "geometry": geometry})
    }
}

/// Issue 27: 10,000 OSM-shaped footprints through `import-geojson` and a long `plan` across
/// the city at 30 m, below many roofs: every waypoint outside every buffered building of the
/// imported world, every leg clear of all of them (checked here against every box, not by the
/// planner's own index), and every footprint vertex inside its box.
#[test]
fn ten_thousand_osm_footprints_import_and_plan_across_the_city() {
    use skylane::geometry::{Vec3, segment_hits_box};
    use std::time::Instant;
    let dir = tempfile::tempdir().unwrap();
    let city = osm_city::generate(27, 10_000);
    let (src, out) = (
        dir.path().join("city.geojson"),
        dir.path().join("city.yaml"),
    );
    std::fs::write(&src, &city.geojson).unwrap();
    let origin = format!("{},{}", osm_city::ORIGIN.0, osm_city::ORIGIN.1);
    let t = Instant::now();
    let r = skylane(&[
        "import-geojson",
        src.to_str().unwrap(),
        "--origin",
        &origin,
        "--buffer",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    let import_s = t.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("features read: 10000; buildings imported: 10000; skipped: 0"),
        "{stderr}"
    );
    // Every way of giving a height is met: `height`, `building:levels`, neither.
    let counts: Vec<usize> = stderr
        .lines()
        .find_map(|l| l.split_once("heights from 'height': "))
        .map(|(_, rest)| {
            rest.split(", ")
                .filter_map(|part| part.rsplit(": ").next()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    assert!(
        counts.len() == 3
            && counts.iter().all(|&n| n > 0)
            && counts.iter().sum::<usize>() == 10_000,
        "{counts:?} in {stderr}"
    );
    let world = World::load(&out).unwrap();
    assert!(world.obstacles.len() > 10_000, "MultiPolygons add boxes");
    // Every footprint vertex lies in its own box.
    let doc: serde_json::Value = serde_json::from_str(&city.geojson).unwrap();
    let p = skylane::import::Projection::new(osm_city::ORIGIN.0, osm_city::ORIGIN.1).unwrap();
    let by_name: std::collections::HashMap<_, _> = world
        .obstacles
        .iter()
        .map(|o| (o.name.clone().unwrap(), o.bounds))
        .collect();
    for f in doc["features"].as_array().unwrap() {
        let id = f["id"].as_str().unwrap();
        let g = &f["geometry"];
        let polys = match g["type"].as_str() {
            Some("Polygon") => vec![g["coordinates"].clone()],
            _ => g["coordinates"].as_array().unwrap().clone(),
        };
        for (k, poly) in polys.iter().enumerate() {
            let name = if polys.len() == 1 {
                id.to_string()
            } else {
                format!("{id}#{}", k + 1)
            };
            let b = by_name[&name];
            for v in poly[0].as_array().unwrap() {
                let (x, y) = p
                    .project(v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
                    .unwrap();
                assert!(
                    x >= b.min.x - 1e-6
                        && x <= b.max.x + 1e-6
                        && y >= b.min.y - 1e-6
                        && y <= b.max.y + 1e-6,
                    "{name}"
                );
            }
        }
    }
    // Corner to corner, 40 m outside the city, at 30 m.
    let ((x0, y0), (x1, y1)) = city.extent;
    let (from, to) = (
        format!("{},{},30", x0 - 40.0, y0 - 40.0),
        format!("{},{},30", x1 + 40.0, y1 + 40.0),
    );
    let t = Instant::now();
    let plan = skylane(&[
        "plan",
        "--world",
        out.to_str().unwrap(),
        "--from",
        &from,
        "--to",
        &to,
        "--json",
    ]);
    let plan_s = t.elapsed().as_secs_f64();
    assert!(
        plan.status.success(),
        "{}",
        String::from_utf8_lossy(&plan.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    assert_eq!(json["collision_free"], true);
    let path: Vec<Vec3> = json["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            Vec3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        })
        .collect();
    let boxes = world.buffered();
    for w in &path {
        assert!(w.iter().all(|c| c.is_finite()) && w.z >= 0.0, "{w:?}");
        assert!(
            !boxes.iter().any(|b| b.contains_interior(w)),
            "waypoint {w:?} in a building"
        );
    }
    for leg in path.windows(2) {
        assert!(
            !boxes.iter().any(|b| segment_hits_box(&leg[0], &leg[1], b)),
            "leg {leg:?} hits a building"
        );
    }
    // Below many roofs: the straight line at 30 m is blocked, the path is not far from it.
    let (a, b) = (path[0], path[path.len() - 1]);
    assert!(boxes.iter().any(|bx| segment_hits_box(&a, &b, bx)));
    let length = json["length_m"].as_f64().unwrap();
    assert!(
        length < 1.3 * (b - a).norm(),
        "{length} m for {} m",
        (b - a).norm()
    );
    eprintln!(
        "{} boxes; import {import_s:.2} s, plan {plan_s:.2} s ({} waypoints, {length:.0} m, {} vertices, {} edges)",
        world.obstacles.len(),
        path.len(),
        json["vertices"],
        json["edges"]
    );
}
