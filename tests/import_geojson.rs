//! `skylane import-geojson` end to end on tests/data/buildings.geojson: the report's counts,
//! the written world through `World::load`, and `skylane plan` on it.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;

use skylane::world::World;

#[test]
fn imports_the_sample_city_and_plans_through_it() {
    let out = std::env::temp_dir().join(format!("skylane-import-{}.yaml", std::process::id()));
    let out_s = out.to_str().unwrap();
    let r = skylane(&[
        "import-geojson",
        "tests/data/buildings.geojson",
        "--origin",
        "48.1370,11.5750",
        "--out",
        out_s,
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    for line in [
        "features read: 13; buildings imported: 6; skipped: 7",
        "skipped 1: absurd height",
        "skipped 1: degenerate footprint",
        "skipped 1: malformed coordinates",
        "skipped 1: no geometry",
        "skipped 1: non-finite or out-of-range coordinates",
        "skipped 1: non-polygon geometry",
        "skipped 1: not a feature",
        "boxes written: 7 (one per polygon); heights from 'height': 3, from 'building:levels' x 3 m: 2, default: 1",
        "1 unreadable height/level properties ignored",
        "worst building: features[0] (way/1001), box 2.00 x its footprint",
    ] {
        assert!(stderr.contains(line), "missing '{line}' in:\n{stderr}");
    }
    let world = World::load(&out).unwrap();
    assert_eq!(world.obstacles.len(), 7);
    let names: Vec<_> = world.obstacles.iter().map(|o| o.name.as_deref()).collect();
    assert!(names.contains(&Some("relation/2001#2")) && names.contains(&None));
    let part = world
        .obstacles
        .iter()
        .find(|o| o.name.as_deref() == Some("way/1005"))
        .unwrap();
    assert_eq!((part.bounds.min.z, part.bounds.max.z), (6.0, 15.0));
    let levels = world
        .obstacles
        .iter()
        .find(|o| o.name.as_deref() == Some("way/1002"))
        .unwrap();
    assert_eq!(levels.bounds.max.z, 12.0);
    // The planner takes it: from south-west of the block to north-east of it, low.
    let plan = skylane(&[
        "plan",
        "--world",
        out_s,
        "--from",
        "-150,-150,8",
        "--to",
        "150,200,8",
        "--json",
    ]);
    std::fs::remove_file(&out).ok();
    assert!(
        plan.status.success(),
        "{}",
        String::from_utf8_lossy(&plan.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    assert_eq!(json["collision_free"], true);
}

#[test]
fn bad_input_is_one_clear_error() {
    let r = skylane(&["import-geojson", "Cargo.toml", "--origin", "48,11"]);
    assert_eq!(r.status.code(), Some(1));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.starts_with("error: GeoJSON file 'Cargo.toml': not valid JSON"),
        "{e}"
    );
    let r = skylane(&["import-geojson", "x.geojson", "--origin", "95,11"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("latitude within"));
}

#[test]
fn the_origin_with_its_altitude_is_written_into_the_world() {
    let out = std::env::temp_dir().join(format!("skylane-origin-{}.yaml", std::process::id()));
    let out_s = out.to_str().unwrap();
    let args = [
        "import-geojson",
        "tests/data/buildings.geojson",
        "--origin",
        "48.1370,11.5750",
        "--out",
        out_s,
    ];
    let r = skylane(&[&args[..], &["--origin-alt", "519.5"]].concat());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let o = World::load(&out).unwrap().origin.unwrap();
    assert_eq!((o.lat, o.lon, o.alt), (48.137, 11.575, 519.5));
    let r = skylane(&args);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success() && stderr.contains("no --origin-alt"),
        "{stderr}"
    );
    assert_eq!(World::load(&out).unwrap().origin, None);
    let r = skylane(&[&args[..], &["--origin-alt", "nan"]].concat());
    assert!(!r.status.success());
    std::fs::remove_file(&out).ok();
}
