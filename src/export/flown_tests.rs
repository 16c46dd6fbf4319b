//! The review's defects of `plan --mission` and the written-file check, each a test named
//! after it.

use skylane_model::plan_file::{
    self, DO_JUMP, FRAME_MISSION, FencePolygon, MissionFileItem, PlanFile,
};

use super::tests::{ZURICH, city};
use super::*;
use crate::planner::PlannerConfig;

fn geo(f: &GeoFrame, x: f64, y: f64) -> GeoPoint {
    f.to_global(&Vec3::new(x, y, 0.0)).unwrap()
}

fn item(f: &GeoFrame, command: u16, x: f64, y: f64, z: f64) -> MissionFileItem {
    let g = geo(f, x, y);
    MissionFileItem {
        command,
        ..MissionFileItem::waypoint(g.lat, g.lon, z)
    }
}

fn wp(f: &GeoFrame, x: f64, y: f64, z: f64) -> MissionFileItem {
    item(f, 16, x, y, z)
}

fn command(command: u16, p1: f64) -> MissionFileItem {
    MissionFileItem {
        command,
        frame: FRAME_MISSION,
        params: [p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        autocontinue: true,
    }
}

/// A take-off over a home at (0, 50) on the ground, then `items`.
fn plan(f: &GeoFrame, items: Vec<MissionFileItem>) -> PlanFile {
    let mut all = vec![item(f, 22, 0.0, 50.0, 50.0)];
    all.extend(items);
    PlanFile {
        items: all,
        home: Some(GeoPoint {
            alt: ZURICH.alt,
            ..geo(f, 0.0, 50.0)
        }),
        ..PlanFile::default()
    }
}

/// `plan --mission` on `p` in `w`, written as a `.plan`.
fn run(
    w: &World,
    f: &GeoFrame,
    p: &PlanFile,
) -> Result<mission::MissionReport, mission::MakeSafeError> {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.plan");
    plan_file::write(&input, p).unwrap();
    let out = dir.path().join("out.plan");
    mission::run(
        w,
        f,
        PlannerConfig::default(),
        &input,
        &out,
        ExportFormat::Plan,
    )
}

#[test]
fn a_landing_is_judged_level_over_its_spot_not_as_a_slope_to_it() {
    let (w, f) = city();
    // Over the building at 130 m (30 m above its roof), then land beyond it: flown level at
    // 130 m to over the spot, then down; a slope from (50, 50, 130) to the ground at 250 m
    // would cut the building.
    let p = plan(
        &f,
        vec![wp(&f, 50.0, 50.0, 130.0), item(&f, 21, 250.0, 50.0, 0.0)],
    );
    let r = run(&w, &f, &p);
    assert!(r.is_ok(), "{r:?}");
}

#[test]
fn a_nav_roi_is_not_judged_as_a_point_flown_to() {
    let (w, f) = city();
    // The ROI is the building's middle; the leg flown is 1 -> 3, 50 m west of it.
    let p = plan(
        &f,
        vec![
            wp(&f, 50.0, -50.0, 50.0),
            item(&f, 80, 150.0, 50.0, 50.0),
            wp(&f, 250.0, -50.0, 50.0),
        ],
    );
    let r = run(&w, &f, &p);
    assert!(r.is_ok(), "{r:?}");
}

#[test]
fn an_rtl_leg_is_rechecked_as_written() {
    let (w, f) = city();
    // Around the building's west side to (300, 50, 50), then home to over (0, 50): straight
    // through the building.
    let p = plan(
        &f,
        vec![
            wp(&f, 0.0, -50.0, 50.0),
            wp(&f, 300.0, -50.0, 50.0),
            wp(&f, 300.0, 50.0, 50.0),
            command(20, 0.0),
        ],
    );
    let e = clearance::check_written(&w, &f, &p, ExportFormat::Plan, None).unwrap_err();
    assert!(
        e.to_string().contains("the leg from item 4 to item 5"),
        "{e}"
    );
}

#[test]
fn a_do_jump_leg_is_rechecked_as_written() {
    let (w, f) = city();
    let mut p = plan(
        &f,
        vec![
            wp(&f, 50.0, 50.0, 50.0),
            wp(&f, 50.0, -50.0, 50.0),
            wp(&f, 250.0, -50.0, 50.0),
            command(DO_JUMP, 2.0),
        ],
    );
    p.items.remove(0);
    p.items[3].params[0] = 1.0;
    let e = clearance::check_written(&w, &f, &p, ExportFormat::Plan, None).unwrap_err();
    assert!(e.to_string().contains("DO_JUMP leg (item 4)"), "{e}");
}

#[test]
fn a_plan_home_altitude_unlike_the_world_ground_is_refused_naming_both() {
    let (w, f) = city();
    let mut p = plan(&f, vec![wp(&f, 50.0, -50.0, 50.0)]);
    p.home = p.home.map(|h| GeoPoint { alt: 520.0, ..h });
    let e = run(&w, &f, &p).unwrap_err().to_string();
    assert!(
        e.contains(
            "planned home is at 520.0 m AMSL but the world's origin (its ground) at 488.0 m"
        ),
        "{e}"
    );
    // 0 is "unknown" (QGroundControl offline): taken as the ground, said in a note.
    p.home = p.home.map(|h| GeoPoint { alt: 0.0, ..h });
    let r = run(&w, &f, &p).unwrap();
    assert!(
        r.notes.iter().any(|n| n.contains("home altitude is 0")),
        "{r:?}"
    );
}

#[test]
fn a_rally_point_inside_a_building_is_refused() {
    let (w, f) = city();
    let mut p = plan(&f, vec![wp(&f, 50.0, -50.0, 50.0)]);
    let g = geo(&f, 150.0, 50.0);
    p.rally_points = vec![[g.lat, g.lon, 30.0]];
    let e = run(&w, &f, &p).unwrap_err().to_string();
    assert!(e.contains("rally point 1"), "{e}");
    // Outside: kept, with the note that the autopilot's path to it is not judged.
    let g = geo(&f, 50.0, -60.0);
    p.rally_points = vec![[g.lat, g.lon, 30.0]];
    let r = run(&w, &f, &p).unwrap();
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("RTL path to a rally point is not judged"))
    );
}

#[test]
fn a_condition_distance_before_a_replanned_leg_is_refused_with_its_number() {
    let (w, f) = city();
    // 2 -> 4 crosses the building: the waypoints added before 4 would be CONDITION_DISTANCE's
    // "next waypoint".
    for cmd in [command(114, 10.0), command(196, 0.0), command(201, 1.0)] {
        let p = plan(
            &f,
            vec![wp(&f, 30.0, 50.0, 50.0), cmd, wp(&f, 250.0, 50.0, 50.0)],
        );
        let e = run(&w, &f, &p).unwrap_err().to_string();
        assert!(e.contains("item 3 ("), "{e}");
        assert!(e.contains("refers to the next waypoint"), "{e}");
    }
}

#[test]
fn without_a_take_off_the_climb_to_the_first_waypoint_is_judged() {
    let (w, f) = city();
    // Home at (0, 50); the first waypoint beyond the building: PX4 climbs over home to 50 m
    // and flies level through it.
    let mut p = plan(&f, vec![wp(&f, 250.0, 50.0, 50.0)]);
    p.items.remove(0);
    let e = run(&w, &f, &p).unwrap_err().to_string();
    assert!(e.contains("without a NAV_TAKEOFF"), "{e}");
    // Beside it: fine.
    let mut p = plan(&f, vec![wp(&f, 250.0, -50.0, 50.0)]);
    p.items.remove(0);
    p.home = Some(GeoPoint {
        alt: ZURICH.alt,
        ..geo(&f, 0.0, -50.0)
    });
    let r = run(&w, &f, &p);
    assert!(r.is_ok(), "{r:?}");
}

#[test]
fn a_do_jump_leg_is_checked_against_the_inclusion_fence_too() {
    let mut w = World::from_boxes(20.0, []);
    w.origin = Some(ZURICH);
    let f = world_frame(&w, Path::new("empty.yaml"), "the test").unwrap();
    // An L-shaped inclusion zone; the jump from the end of one arm back to the other cuts
    // across the missing corner.
    let corners = [
        (0.0, 0.0),
        (0.0, 300.0),
        (100.0, 300.0),
        (100.0, 100.0),
        (300.0, 100.0),
        (300.0, 0.0),
    ];
    let vertices = corners
        .iter()
        .map(|&(x, y)| {
            let g = geo(&f, x, y);
            [g.lat, g.lon]
        })
        .collect();
    let mut p = plan(
        &f,
        vec![
            wp(&f, 50.0, 250.0, 30.0),
            wp(&f, 50.0, 50.0, 30.0),
            wp(&f, 250.0, 50.0, 30.0),
            command(DO_JUMP, 2.0),
        ],
    );
    p.items[0] = item(&f, 22, 50.0, 250.0, 30.0);
    p.home = Some(GeoPoint {
        alt: ZURICH.alt,
        ..geo(&f, 50.0, 250.0)
    });
    p.polygons = vec![FencePolygon {
        inclusion: true,
        vertices,
    }];
    let e = run(&w, &f, &p).unwrap_err().to_string();
    assert!(e.contains("item 5 (MAV_CMD 177): jumps to item 2"), "{e}");
}

#[test]
fn a_local_frame_item_is_refused_before_its_x_y_are_scaled() {
    let (w, f) = city();
    let mut p = plan(&f, vec![wp(&f, 50.0, -50.0, 50.0)]);
    p.items[1].frame = 1;
    p.items[1].params[4] = 50.0;
    p.items[1].params[5] = -50.0;
    let e = run(&w, &f, &p).unwrap_err().to_string();
    assert!(e.contains("item 2 uses a local frame (1)"), "{e}");
}

#[test]
fn a_one_point_path_is_a_valid_geojson_point_and_kml_point() {
    let (w, f) = city();
    let one = [Vec3::new(10.0, 10.0, 30.0)];
    let text = geojson::to_text(&w, &f, &one).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let g = &v["features"][0]["geometry"];
    assert_eq!(g["type"], "Point", "{g}");
    assert_eq!(g["coordinates"].as_array().unwrap().len(), 3);
    let kml = kml::to_text(&w, &f, &one, KmlAltitude::Relative).unwrap();
    assert!(
        kml.contains("<Point><altitudeMode>") && !kml.contains("<LineString>"),
        "{kml}"
    );
    let none = geojson::to_text(&w, &f, &[]).unwrap();
    let v: serde_json::Value = serde_json::from_str(&none).unwrap();
    assert!(v["features"][0]["geometry"].is_null());
}
