use skylane_model::geo::{GeoFrame, GeoPoint, Plane};

use super::commands::*;
use super::*;
use crate::geometry::Aabb;
use crate::vehicle::Profile;
use crate::world::World;

const ORIGIN: GeoPoint = GeoPoint {
    lat: 47.397742,
    lon: 8.545594,
    alt: 488.0,
};

/// One building: x 40..60, y -10..10, up to 30 m; buffer 2.
fn city() -> World {
    let mut w = World::from_boxes(2.0, [Aabb::from_row([40.0, -10.0, 0.0, 60.0, 10.0, 30.0])]);
    w.origin = Some(ORIGIN);
    w
}

fn frames() -> WorldFrames {
    WorldFrames::new(Some(ORIGIN), Some(ORIGIN))
}

/// An item at world point `p` in GLOBAL_RELATIVE_ALT_INT (home at the origin).
fn at(seq: u16, command: u16, p: [f64; 3]) -> RawMissionItem {
    let g = GeoFrame::new(ORIGIN, Plane::World)
        .unwrap()
        .to_global(&Vec3::new(p[0], p[1], 0.0))
        .unwrap();
    RawMissionItem {
        params: [0.0; 4],
        x: (g.lat * 1e7).round() as i32,
        y: (g.lon * 1e7).round() as i32,
        z: p[2] as f32,
        seq,
        command,
        target_system: 0,
        target_component: 0,
        frame: 6,
        mission_type: 0,
    }
}

fn plain(seq: u16, command: u16) -> RawMissionItem {
    RawMissionItem {
        x: 0,
        y: 0,
        frame: 2,
        ..at(seq, command, [0.0, 0.0, 0.0])
    }
}

fn read_city(items: &[RawMissionItem], zero: ItemZero) -> Result<Mission, MissionError> {
    let w = city();
    let p = Profile::multicopter();
    read(
        items,
        zero,
        &frames(),
        &Checks {
            world: &w,
            profile: &p,
            breach: None,
        },
    )
}

/// QGroundControl's nine: take-off, camera trigger distance, six waypoints, RTL.
fn nine() -> Vec<RawMissionItem> {
    let mut v = vec![
        RawMissionItem {
            z: 20.0,
            ..at(0, NAV_TAKEOFF, [0.0, 0.0, 20.0])
        },
        plain(1, 206),
    ];
    for (k, p) in [
        [20.0, 0.0, 20.0],
        [80.0, 0.0, 20.0],
        [80.0, 40.0, 20.0],
        [20.0, 40.0, 20.0],
        [20.0, 80.0, 25.0],
        [80.0, 80.0, 25.0],
    ]
    .into_iter()
    .enumerate()
    {
        v.push(at(2 + k as u16, NAV_WAYPOINT, p));
    }
    v.push(plain(8, NAV_RETURN_TO_LAUNCH));
    v
}

#[test]
fn a_qgc_mission_reads_into_steps_and_says_what_it_holds() {
    let m = read_city(&nine(), ItemZero::Flown).unwrap();
    assert_eq!(
        m.summary(),
        "mission 9 items: 6 waypoints flown by skylane, 1 take-off, 1 RTL, 1 not performed \
         (DO_SET_CAM_TRIGG_DIST)"
    );
    assert_eq!(m.steps.len(), 8);
    let Action::TakeOff { z } = m.steps[0].action else {
        panic!("{:?}", m.steps[0])
    };
    assert!((z - 20.0).abs() < 0.01, "{z}");
    let Action::Waypoint { to, hold_s, .. } = m.steps[2].action else {
        panic!()
    };
    assert!((to - Vec3::new(80.0, 0.0, 20.0)).norm() < 0.05, "{to:?}");
    assert_eq!((m.steps[2].seq, hold_s), (3, 0.0));
    assert_eq!(m.waypoint_number(2), Some((2, 6)));
    assert_eq!(m.waypoint_number(0), None);
    // RTL: above home at the height flown (25 m, above RTL_ALT's 15).
    let Action::ReturnHome { to } = m.steps[7].action else {
        panic!()
    };
    assert!(to.x.abs() < 0.01 && to.y.abs() < 0.01 && (to.z - 25.0).abs() < 0.01);
    assert!(m.steps[7].action.lands());
    assert_eq!(m.not_performed[0].seq, 1);
}

#[test]
fn ardupilots_item_zero_is_home_and_not_flown_nor_counted() {
    let mut items = vec![at(0, NAV_WAYPOINT, [0.0, 0.0, 0.0])];
    items.extend(nine().into_iter().map(|mut i| {
        i.seq += 1;
        i
    }));
    let m = read_city(&items, ItemZero::Home).unwrap();
    assert_eq!(m.items, 9);
    assert_eq!(m.steps[0].seq, 1, "the take-off is item 1");
    assert_eq!(m.resume_at(4), Some(2), "item 4 is the second waypoint");
    assert_eq!(m.resume_at(0), Some(0));
    assert_eq!(m.resume_at(99), None);
}

#[test]
fn a_waypoint_inside_a_building_refuses_the_whole_mission_with_its_number() {
    let mut items = nine();
    items[4] = at(4, NAV_WAYPOINT, [50.0, 0.0, 20.0]);
    let e = read_city(&items, ItemZero::Flown).unwrap_err();
    assert!(matches!(e, MissionError::Blocked { seq: 4, .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.starts_with("mission refused: item 4 waypoint") && text.contains("obstacles[0]"),
        "{text}"
    );
    // In the buffer only (41.5 is 1.5 m outside the raw box's face at 40, inside the 2 m).
    items[4] = at(4, NAV_WAYPOINT, [38.5, 0.0, 20.0]);
    assert!(read_city(&items, ItemZero::Flown).is_err());
}

#[test]
fn below_ground_and_fence_breaches_refuse_with_the_item_number() {
    let mut items = nine();
    items[3] = at(3, NAV_WAYPOINT, [20.0, 0.0, -5.0]);
    let e = read_city(&items, ItemZero::Flown).unwrap_err();
    assert!(
        matches!(e, MissionError::Blocked { seq: 3, ref why } if why.contains("below the ground")),
        "{e:?}"
    );
    let w = city();
    let p = Profile::multicopter();
    let fence = |v: &Vec3| (v.y > 60.0).then(|| "inside exclusion zone 1".to_string());
    let e = read(
        &nine(),
        ItemZero::Flown,
        &frames(),
        &Checks {
            world: &w,
            profile: &p,
            breach: Some(&fence),
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "mission refused: item 6 waypoint: inside exclusion zone 1"
    );
}

#[test]
fn route_changing_items_refuse_and_harmless_ones_are_not_performed() {
    let mut items = nine();
    items.insert(5, plain(5, 177));
    let e = read_city(&items, ItemZero::Flown).unwrap_err();
    assert_eq!(
        e,
        MissionError::NotFlown {
            seq: 5,
            name: "DO_JUMP".into()
        }
    );
    let mut items = nine();
    items[1] = plain(1, 95);
    assert!(matches!(
        read_city(&items, ItemZero::Flown),
        Err(MissionError::NotFlown { seq: 1, .. })
    ));
    let mut items = nine();
    items.push(plain(9, 183));
    let m = read_city(&items, ItemZero::Flown).unwrap();
    assert!(
        m.summary()
            .ends_with("2 not performed (DO_SET_CAM_TRIGG_DIST, DO_SET_SERVO)")
    );
}

#[test]
fn terrain_and_unknown_frames_are_refused_with_the_reason() {
    let mut items = nine();
    items[2].frame = 11;
    let e = read_city(&items, ItemZero::Flown).unwrap_err();
    assert_eq!(e, MissionError::Terrain { seq: 2, frame: 11 });
    assert!(e.to_string().contains("no terrain model"), "{e}");
    items[2].frame = 8;
    assert_eq!(
        read_city(&items, ItemZero::Flown).unwrap_err(),
        MissionError::Frame { seq: 2, frame: 8 }
    );
}

#[test]
fn global_local_and_relative_frames_place_the_same_point() {
    let p = [20.0, 30.0, 15.0];
    let rel = at(0, NAV_WAYPOINT, p);
    let amsl = RawMissionItem {
        frame: 5,
        z: (ORIGIN.alt + 15.0) as f32,
        ..rel
    };
    let local = RawMissionItem {
        frame: 1,
        x: 200_000,
        y: 300_000,
        z: -15.0,
        ..rel
    };
    for it in [rel, amsl, local] {
        let m = read_city(&[it], ItemZero::Flown).unwrap();
        let to = m.steps[0].action.point().unwrap();
        assert!(
            (to - Vec3::new(20.0, 30.0, 15.0)).norm() < 0.05,
            "{it:?}: {to:?}"
        );
    }
    // Without home a relative height cannot be placed; without an origin no latitude.
    let w = city();
    let pr = Profile::multicopter();
    let checks = Checks {
        world: &w,
        profile: &pr,
        breach: None,
    };
    let e = read(
        &[rel],
        ItemZero::Flown,
        &WorldFrames::new(Some(ORIGIN), None),
        &checks,
    );
    assert!(matches!(e, Err(MissionError::Unplaceable { seq: 0, .. })));
    let e = read(
        &[amsl],
        ItemZero::Flown,
        &WorldFrames::new(None, None),
        &checks,
    );
    assert!(matches!(e, Err(MissionError::Unplaceable { seq: 0, .. })));
}

#[test]
fn hold_loiter_speed_and_land_read_their_params_within_limits() {
    let mut wp = at(0, NAV_WAYPOINT, [20.0, 0.0, 20.0]);
    wp.params = [5.0, 1.5, 0.0, 0.0];
    let mut loiter = at(1, NAV_LOITER_TIME, [20.0, 40.0, 20.0]);
    loiter.params[0] = 12.0;
    let unlim = at(2, NAV_LOITER_UNLIM, [20.0, 60.0, 20.0]);
    let mut fast = plain(3, DO_CHANGE_SPEED);
    fast.params[1] = 99.0;
    let mut same = plain(4, DO_CHANGE_SPEED);
    same.params[1] = -1.0;
    let land = at(5, NAV_LAND, [20.0, 80.0, 0.0]);
    let m = read_city(&[wp, loiter, unlim, fast, same, land], ItemZero::Flown).unwrap();
    let a: Vec<Action> = m.steps.iter().map(|s| s.action).collect();
    assert!(matches!(
        a[0],
        Action::Waypoint {
            hold_s: 5.0,
            accept_m: Some(1.5),
            ..
        }
    ));
    assert!(matches!(
        a[1],
        Action::Loiter {
            seconds: Some(12.0),
            ..
        }
    ));
    assert!(matches!(a[2], Action::Loiter { seconds: None, .. }));
    assert_eq!(
        a[3],
        Action::Speed {
            m_s: Profile::multicopter().v_max
        },
        "clamped"
    );
    let Action::Land { over: Some(o) } = a[4] else {
        panic!("{:?}", a[4])
    };
    assert!(
        (o.z - 20.0).abs() < 0.01,
        "approached at the height flown: {o:?}"
    );
    assert_eq!(m.not_performed[0].name, "DO_CHANGE_SPEED (no change)");
    let mut bad = wp;
    bad.params[0] = f32::NAN;
    assert!(matches!(
        read_city(&[bad], ItemZero::Flown),
        Err(MissionError::BadNumber { seq: 0, .. })
    ));
    let mut bad = wp;
    bad.z = f32::INFINITY;
    assert!(matches!(
        read_city(&[bad], ItemZero::Flown),
        Err(MissionError::BadNumber { seq: 0, .. })
    ));
    let zero = RawMissionItem { x: 0, y: 0, ..wp };
    assert!(matches!(
        read_city(&[zero], ItemZero::Flown),
        Err(MissionError::Unplaceable { seq: 0, .. })
    ));
}

#[test]
fn an_rtl_below_rtl_alt_climbs_to_it_and_one_with_an_altitude_keeps_it() {
    let low = at(0, NAV_WAYPOINT, [20.0, 0.0, 5.0]);
    let rtl = plain(1, NAV_RETURN_TO_LAUNCH);
    let m = read_city(&[low, rtl], ItemZero::Flown).unwrap();
    assert_eq!(
        m.steps[1].action.point().map(|p| p.z.round()),
        Some(RTL_ALT_M)
    );
    let own = RawMissionItem {
        frame: 6,
        z: 33.0,
        ..rtl
    };
    let m = read_city(&[low, own], ItemZero::Flown).unwrap();
    assert_eq!(m.steps[1].action.point().map(|p| p.z.round()), Some(33.0));
    assert_eq!(
        read_city(&[], ItemZero::Home).unwrap().summary(),
        "mission 0 items: nothing to fly"
    );
}
