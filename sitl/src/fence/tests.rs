use mavlink::dialects::common::{MavCmd, MavFrame, MavMissionResult};
use skylane_model::geo::Plane;
use skylane_model::geometry::Vec3;

use super::file::{Problem, parse};
use super::*;

const ZURICH: Home = Home {
    lat: 47.397742,
    lon: 8.545594,
    alt: 488.0,
};

pub(crate) fn earth() -> Earth {
    Earth::new(ZURICH, None, Plane::Px4, 0.0)
}

/// An item of `command` with `param1` at world point (north, east).
pub(crate) fn at(command: MavCmd, param1: f32, north: f64, east: f64) -> FenceItem {
    let g = earth()
        .global_of(&Vec3::new(north, east, 0.0))
        .expect("on the globe");
    FenceItem {
        command: cmd(command),
        frame: MavFrame::MAV_FRAME_GLOBAL,
        param1,
        x: (g.lat * 1e7).round() as i32,
        y: (g.lon * 1e7).round() as i32,
        z: 0.0,
    }
}

/// The exclusion square [x0, x1] x [y0, y1] (world metres).
pub(crate) fn square(cmd: MavCmd, x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<FenceItem> {
    [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        .iter()
        .map(|&(n, e)| at(cmd, 4.0, n, e))
        .collect()
}

const EXCL: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION;
const INCL: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;

fn p(x: f64, y: f64) -> Vec3 {
    Vec3::new(x, y, 30.0)
}

#[test]
fn even_odd_point_in_polygon() {
    // A U shape: the notch between its arms is outside.
    let u = [
        [0.0, 0.0],
        [10.0, 0.0],
        [10.0, 3.0],
        [2.0, 3.0],
        [2.0, 7.0],
        [10.0, 7.0],
        [10.0, 10.0],
        [0.0, 10.0],
    ];
    assert!(inside_polygon([1.0, 5.0], &u));
    assert!(inside_polygon([5.0, 1.0], &u));
    assert!(!inside_polygon([5.0, 5.0], &u));
    assert!(!inside_polygon([-1.0, 5.0], &u));
    assert!(!inside_polygon([11.0, 5.0], &u));
}

#[test]
fn an_exclusion_square_is_breached_inside_at_any_height() {
    let f = Fence::new(square(EXCL, 30.0, 50.0, -10.0, 10.0), &earth()).unwrap();
    assert!(f.breached(&p(40.0, 0.0), Stack::Px4));
    assert!(f.breached(&Vec3::new(40.0, 0.0, 900.0), Stack::Px4));
    assert!(!f.breached(&p(20.0, 0.0), Stack::Px4));
    assert!(!f.breached(&p(40.0, 15.0), Stack::Px4));
    assert_ne!(f.id(), 0);
    assert_eq!(f.items().len(), 4);
}

#[test]
fn inclusion_shapes_px4_needs_one_ardupilot_all() {
    let mut items = square(INCL, -100.0, 100.0, -100.0, 100.0);
    items.push(at(
        MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        30.0,
        0.0,
        0.0,
    ));
    let f = Fence::new(items, &earth()).unwrap();
    // In the square, outside the circle.
    let q = p(60.0, 0.0);
    assert!(!f.breached(&q, Stack::Px4));
    assert!(f.breached(&q, Stack::ArduPilot));
    assert!(!f.breached(&p(10.0, 0.0), Stack::ArduPilot));
    assert!(f.breached(&p(150.0, 0.0), Stack::Px4));
}

#[test]
fn an_exclusion_circle_is_judged_by_distance() {
    let c = at(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 20.0, 100.0, 0.0);
    let f = Fence::new(vec![c], &earth()).unwrap();
    assert!(f.breached(&p(100.0, 19.0), Stack::Px4));
    assert!(!f.breached(&p(100.0, 21.0), Stack::Px4));
}

#[test]
fn the_id_changes_with_the_items_and_is_0_without() {
    let a = Fence::new(square(EXCL, 30.0, 50.0, -10.0, 10.0), &earth()).unwrap();
    let b = Fence::new(square(EXCL, 30.0, 51.0, -10.0, 10.0), &earth()).unwrap();
    assert_ne!(a.id(), b.id());
    assert_eq!(Fence::new(Vec::new(), &earth()).unwrap().id(), 0);
    assert!(!Fence::default().breached(&p(0.0, 0.0), Stack::Px4));
}

#[test]
fn rejects_bad_items_with_the_mission_result() {
    let e = earth();
    let result = |items: Vec<FenceItem>| Fence::new(items, &e).unwrap_err().result;
    // Two vertices of a "2-vertex" polygon: PX4 needs 3 or more.
    let two: Vec<FenceItem> = square(EXCL, 0.0, 1.0, 0.0, 1.0)[..2]
        .iter()
        .map(|v| FenceItem { param1: 2.0, ..*v })
        .collect();
    assert_eq!(result(two), MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    // A 4-vertex polygon cut short, and one whose counts disagree.
    let sq = square(EXCL, 0.0, 1.0, 0.0, 1.0);
    assert_eq!(
        result(sq[..3].to_vec()),
        MavMissionResult::MAV_MISSION_INVALID_PARAM1
    );
    let mut odd = sq.clone();
    odd[2].param1 = 3.0;
    let err = Fence::new(odd, &e).unwrap_err();
    assert_eq!(
        (err.seq, err.result),
        (2, MavMissionResult::MAV_MISSION_INVALID_PARAM1)
    );
    let mut mixed = sq.clone();
    mixed[3].command = cmd(INCL);
    assert_eq!(result(mixed), MavMissionResult::MAV_MISSION_INVALID_PARAM1);
    let mut local = sq.clone();
    local[1].frame = MavFrame::MAV_FRAME_LOCAL_NED;
    assert_eq!(
        result(local),
        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
    );
    let mut north = sq.clone();
    north[0].x = 910_000_000;
    assert_eq!(
        result(north),
        MavMissionResult::MAV_MISSION_INVALID_PARAM5_X
    );
    for r in [0.0, -5.0, f32::NAN, f32::INFINITY] {
        let c = at(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, r, 0.0, 0.0);
        assert_eq!(
            result(vec![c]),
            MavMissionResult::MAV_MISSION_INVALID_PARAM1
        );
    }
    let wp = at(MavCmd::MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0);
    assert_eq!(result(vec![wp]), MavMissionResult::MAV_MISSION_UNSUPPORTED);
    // Every global frame is taken; the return point is stored, not a shape.
    #[allow(deprecated)]
    let frames = [
        MavFrame::MAV_FRAME_GLOBAL_INT,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ];
    for frame in frames {
        let items: Vec<FenceItem> = sq.iter().map(|v| FenceItem { frame, ..*v }).collect();
        assert!(Fence::new(items, &e).is_ok(), "{frame:?}");
    }
    let rp = at(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, 0.0, 0.0);
    let f = Fence::new(vec![rp], &e).unwrap();
    assert!(!f.breached(&p(0.0, 0.0), Stack::Px4));
}

#[test]
fn a_fence_file_becomes_mission_items() {
    let text = "exclusion_polygons: [[[47.398, 8.546], [47.398, 8.547], [47.3985, 8.5465]]]\n\
                inclusion_circles: [{lat: 47.3977, lon: 8.5456, radius: 500}]\n\
                return_point: [47.3977, 8.5456]\n";
    let items = parse(text).unwrap();
    assert_eq!(items.len(), 5);
    assert_eq!(items[0].command, cmd(EXCL));
    assert_eq!(
        (items[0].param1, items[0].x, items[0].y),
        (3.0, 473_980_000, 85_460_000)
    );
    assert_eq!(
        items[3].command,
        cmd(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
    );
    assert_eq!(items[3].param1, 500.0);
    assert_eq!(
        items[4].command,
        cmd(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT)
    );
    assert!(Fence::new(items, &earth()).is_ok());
    assert_eq!(parse("").unwrap(), Vec::new());
}

#[test]
fn a_fence_file_names_the_bad_item() {
    let item = |text: &str| match parse(text).unwrap_err() {
        Problem::Item(item, problem) => format!("{item} {problem}"),
        Problem::Syntax(s) => panic!("syntax: {s}"),
    };
    assert_eq!(
        item("exclusion_polygons: [[[47, 8], [47, 8.1]]]"),
        "exclusion_polygons[0] has 2 vertices; a polygon needs 3 or more"
    );
    assert!(
        item("inclusion_polygons: [[[47, 8], [47, 8.1], [95, 8]]]")
            .starts_with("inclusion_polygons[0][2] latitude 95 ")
    );
    assert!(
        item("exclusion_circles: [{lat: 47, lon: 8, radius: -1}]")
            .starts_with("exclusion_circles[0] radius -1 ")
    );
    assert!(item("inclusion_circles: [{lat: 47, lon: 181, radius: 1}]").contains("longitude 181"));
    assert!(matches!(
        parse("exclusion_polygon: []"),
        Err(Problem::Syntax(_))
    ));
    assert!(matches!(
        parse("exclusion_circles: [{lat: 1}]"),
        Err(Problem::Syntax(_))
    ));
}

#[test]
fn a_missing_fence_file_is_named() {
    let e = file::load(std::path::Path::new("/nonexistent/fence.yaml")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("cannot read fence file /nonexistent/fence.yaml: ")
    );
}

#[test]
fn a_fence_file_of_dev_zero_is_refused_not_read_until_memory_runs_out() {
    let e = super::file::load(std::path::Path::new("/dev/zero")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "cannot read fence file /dev/zero: not a regular file but a character device"
    );
}

#[test]
fn a_home_circle_is_served_as_ardupilot_serves_it_and_judged_around_home() {
    let items = parse("home_circle: {radius: 150}").unwrap();
    assert_eq!(items.len(), 1);
    let it = items[0];
    // MissionItemProtocol_Fence::get_item_as_mission_item: p1 = radius, x = y = 0, z = 0.
    assert_eq!(
        (it.command, it.param1, it.x, it.y, it.z),
        (HOME_CIRCLE_INCLUSION, 150.0, 0, 0, 0.0)
    );
    // Home (the EKF origin) 50 m north of the world's origin: the circle is around home.
    let north = Home {
        lat: ZURICH.lat + (50.0f64 / 6_371_008.8).to_degrees(),
        ..ZURICH
    };
    let e = Earth::new(ZURICH, Some(north), Plane::ArduPilot, 0.0);
    let home = e.to_world(&Vec3::zeros());
    let f = Fence::new(items.clone(), &e).unwrap();
    assert!(!f.breached(&p(home.x + 140.0, home.y), Stack::ArduPilot));
    assert!(f.breached(&p(home.x - 170.0, home.y), Stack::ArduPilot));
    assert!(
        f.breached(&p(-130.0, 0.0), Stack::ArduPilot),
        "130 m from the world's origin is 180 m from home"
    );
    assert!(parse("home_circle: {radius: 0}").is_err());
    // Served as MISSION_ITEM_INT by its wire layout: the common dialect lacks 5005.
    let mut server = crate::mission::FenceServer::new(f, Stack::ArduPilot);
    let ask = mavlink::dialects::common::MavMessage::MISSION_REQUEST_INT(
        mavlink::dialects::common::MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 1,
            target_component: 1,
            mission_type: mavlink::dialects::common::MavMissionType::MAV_MISSION_TYPE_FENCE,
        },
    );
    let mut out = Vec::new();
    server.handle(&ask, 0.0, 0u8, (245, 191), &e, &mut out);
    match &out[..] {
        [(_, w @ crate::codec::Wire::Raw { .. })] => {
            let (raw, _, _) = crate::codec::sent_mission_item(w).expect("an item");
            assert_eq!(
                (raw.command, raw.params, raw.x, raw.y, raw.z),
                (5005, [150.0, 0.0, 0.0, 0.0], 0, 0, 0.0)
            );
            assert_eq!((raw.seq, raw.frame, raw.mission_type), (0, 0, 1));
            assert_eq!((raw.target_system, raw.target_component), (245, 191));
        }
        other => panic!("not a raw item: {other:?}"),
    }
}

#[test]
fn a_home_circle_is_refused_at_the_door_under_px4() {
    let items = parse("home_circle: {radius: 150}").unwrap();
    let why = refused_by(&items, Stack::Px4).expect("PX4 has no 5005");
    assert!(
        why.starts_with("item 0: a home circle (command 5005) is ArduPilot's"),
        "{why}"
    );
    assert_eq!(refused_by(&items, Stack::ArduPilot), None);
}

#[test]
fn an_item_of_a_command_the_dialect_lacks_is_kept_as_it_came() {
    let items = parse(
        "unknown_items: [{command: 5999}]\n\
                       exclusion_circles: [{lat: 47.3977, lon: 8.5456, radius: 20}]",
    )
    .unwrap();
    assert_eq!(items.len(), 2);
    assert_eq!(
        (items[1].command, items[1].param1, items[1].x),
        (5999, 0.0, 0)
    );
    let f = Fence::new(items, &earth()).unwrap();
    assert_eq!(f.items().len(), 2, "stored and served");
    assert!(
        f.breached(&p(0.0, 0.0), Stack::ArduPilot),
        "the circle still counts"
    );
    assert!(
        !f.breached(&p(100.0, 0.0), Stack::ArduPilot),
        "the unknown item makes no shape"
    );
    // A command the dialect knows is no test of an unknown one.
    match parse("unknown_items: [{command: 16}]").unwrap_err() {
        Problem::Item(item, problem) => {
            assert_eq!(item, "unknown_items[0]");
            assert!(
                problem.starts_with("command 16 is one the dialect knows"),
                "{problem}"
            );
        }
        Problem::Syntax(s) => panic!("syntax: {s}"),
    }
}

#[test]
fn a_fence_of_more_than_65535_items_is_refused_at_the_door() {
    let one = "{command: 5999}, ";
    let text = format!("unknown_items: [{}]", one.repeat(MAX_ITEMS + 1));
    match parse(&text).unwrap_err() {
        Problem::Item(item, problem) => {
            assert_eq!(item, "file");
            assert_eq!(
                problem,
                "has 65536 items; the mission protocol counts at most 65535"
            );
        }
        Problem::Syntax(s) => panic!("syntax: {s}"),
    }
    let rp = at(MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, 0.0, 0.0);
    let e = Fence::new(vec![rp; MAX_ITEMS + 1], &earth()).unwrap_err();
    assert_eq!(e.result, MavMissionResult::MAV_MISSION_NO_SPACE);
    assert!(Fence::new(vec![rp; MAX_ITEMS], &earth()).is_ok());
}
