use skylane_model::plan_file::{self, DO_JUMP, FRAME_MISSION, MissionFileItem, PlanFile};

use super::*;
use crate::geometry::Aabb;
use crate::planner::{Planner, PlannerConfig};

pub(super) const ZURICH: GeoPoint = GeoPoint {
    lat: 47.397742,
    lon: 8.545594,
    alt: 488.0,
};

/// One 100 m cube at (100..200, 0..100), buffer 20, placed at Zurich.
pub(super) fn city() -> (World, GeoFrame) {
    let mut w = World::from_boxes(
        20.0,
        [Aabb::from_row([100.0, 0.0, 0.0, 200.0, 100.0, 100.0])],
    );
    w.origin = Some(ZURICH);
    let f = world_frame(&w, Path::new("city.yaml"), "the test").unwrap();
    (w, f)
}

#[test]
fn a_world_without_an_origin_is_refused_naming_the_key() {
    let (mut w, _) = city();
    w.origin = None;
    let e = world_frame(&w, Path::new("w.yaml"), "--out 'p.plan'").unwrap_err();
    assert_eq!(
        e.to_string(),
        "world file 'w.yaml' has no `origin` (origin: {lat, lon, alt}): --out 'p.plan' holds latitudes and longitudes"
    );
}

#[test]
fn a_written_leg_closer_to_a_building_than_the_buffer_is_refused() {
    let (w, f) = city();
    // Along the building's west face, 19.99 m from it.
    let path = [
        Vec3::new(50.0, -19.99, 50.0),
        Vec3::new(250.0, -19.99, 50.0),
    ];
    for format in [ExportFormat::Plan, ExportFormat::Waypoints] {
        let plan = path_mission(&f, &path, &MissionSettings::default(), format).unwrap();
        let e = clearance::check_written(&w, &f, &plan, format, None).unwrap_err();
        assert!(
            e.to_string().starts_with("the leg from item 1 to item 2 as written passes 19.99 m from obstacles[0], less than the buffer 20 m"),
            "{e}"
        );
    }
}

#[test]
fn a_path_planned_with_the_margin_clears_the_buffer_once_rounded() {
    let (w, f) = city();
    let mut wide = w.clone();
    wide.buffer += ROUNDING_MARGIN_M;
    let planner = Planner::new(wide, PlannerConfig::default());
    let path = planner
        .plan(Vec3::new(0.0, 50.0, 30.0), Vec3::new(300.0, 50.0, 30.0))
        .unwrap()
        .path;
    assert!(path.len() > 2, "around or over the building: {path:?}");
    for format in [ExportFormat::Plan, ExportFormat::Waypoints] {
        let plan = path_mission(&f, &path, &MissionSettings::default(), format).unwrap();
        let d = clearance::check_written(&w, &f, &plan, format, None).unwrap();
        assert!(d >= w.buffer, "{d}");
    }
}

#[test]
fn plan_mission_renumbers_a_do_jump_past_the_added_waypoints() {
    let (w, f) = city();
    let dir = tempfile::tempdir().unwrap();
    let at = |x: f64, y: f64| {
        let g = f.to_global(&Vec3::new(x, y, 0.0)).unwrap();
        MissionFileItem::waypoint(g.lat, g.lon, 50.0)
    };
    let jump = MissionFileItem {
        command: DO_JUMP,
        frame: FRAME_MISSION,
        params: [2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        autocontinue: true,
    };
    // 1 and 2: south of the building, 3: north of it (the leg 2-3 crosses it),
    // 4: jump to 2 (its leg from 3 back to 2 crosses too: refused), then without the crossing.
    let plan = PlanFile {
        items: vec![at(30.0, 50.0), at(60.0, 50.0), at(250.0, 50.0), jump],
        home: Some(ZURICH),
        ..PlanFile::default()
    };
    let input = dir.path().join("in.plan");
    let out = dir.path().join("out.plan");
    plan_file::write(&input, &plan).unwrap();
    let run = |input: &Path| {
        mission::run(
            &w,
            &f,
            PlannerConfig::default(),
            input,
            &out,
            ExportFormat::Plan,
        )
    };
    let e = run(&input).unwrap_err().to_string();
    assert!(
        e.contains("item 4 (MAV_CMD 177): jumps to item 2: the straight leg from item 3"),
        "{e}"
    );
    let plan = PlanFile {
        items: vec![
            at(50.0, 50.0),
            at(250.0, 50.0),
            at(250.0, 150.0),
            MissionFileItem {
                params: [2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ..jump
            },
        ],
        ..plan
    };
    plan_file::write(&input, &plan).unwrap();
    let report = run(&input).unwrap();
    assert!(report.added >= 1, "{report}");
    let written = plan_file::read(&out).unwrap();
    let target = written.items.last().unwrap().params[0] as usize;
    assert_eq!(
        target,
        2 + report.added,
        "the jump still lands on the operator's item 2"
    );
    assert_eq!(written.items[target - 1].params[4], plan.items[1].params[4]);
}
