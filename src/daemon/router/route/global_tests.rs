//! Goals and targets on the Earth: global frames, COMMAND_LONG's latitude and longitude,
//! guided MISSION_ITEM_INT, frames and commands we do not take, the EKF origin and home.

use mavlink::dialects::ardupilotmega::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, GPS_GLOBAL_ORIGIN_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionResult, MavResult,
};
use skylane_model::geo::{GeoFrame, GeoPoint, Plane};

use super::tests::{acks, decide_with, from, goto_config, surveil_config, world};
use super::*;
use crate::daemon::Telemetry;
use crate::daemon::router::effects::{Count, Effects, Reply, Report, Slot};
use crate::daemon::surveil::FleetTelemetry;
use crate::geometry::Vec3;
use crate::world::World;

pub(super) const ORIGIN: GeoPoint = GeoPoint {
    lat: 47.397742,
    lon: 8.545594,
    alt: 488.0,
};

/// The world with an origin.
pub(super) fn anchored_world() -> World {
    World {
        origin: Some(ORIGIN),
        ..world()
    }
}

/// Latitude and longitude × 1e7 and altitude AMSL of world point (north, east, up).
pub(super) fn on_earth(north: f64, east: f64, up: f64) -> (i32, i32, f32) {
    let g = GeoFrame::new(ORIGIN, Plane::World)
        .unwrap()
        .to_global(&Vec3::new(north, east, up))
        .unwrap();
    (
        (g.lat * 1e7).round() as i32,
        (g.lon * 1e7).round() as i32,
        g.alt as f32,
    )
}

/// A vehicle whose EKF origin is 50 m north of the world origin and 3 m higher, home 5 m
/// above the world origin.
pub(super) fn vehicle() -> Telemetry {
    let mut t = Telemetry::new(1, Some(ORIGIN));
    let (lat, lon, alt) = on_earth(50.0, 0.0, 3.0);
    t.apply(&Report::Origin(located_point(lat, lon, alt)), 0.0);
    t.home = Some(GeoPoint {
        alt: 493.0,
        ..ORIGIN
    });
    t
}

/// What the router does with `msg` from `h` for a goto mission over the anchored world,
/// with [`vehicle`] as the autopilot, unsigned.
pub(super) fn hear_anchored(h: MavHeader, msg: MavMessage) -> Effects {
    let fleet = FleetTelemetry::new(&[], None);
    decide_with(
        &goto_config(),
        &anchored_world(),
        (&fleet, &vehicle()),
        h,
        msg,
        Auth::Unsigned,
    )
}

pub(super) fn located_point(lat: i32, lon: i32, alt: f32) -> GeoPoint {
    GeoPoint {
        lat: f64::from(lat) * 1e-7,
        lon: f64::from(lon) * 1e-7,
        alt: f64::from(alt),
    }
}

pub(super) fn command_int(
    command: MavCmd,
    frame: MavFrame,
    (x, y, z): (i32, i32, f32),
) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command,
        frame,
        x,
        y,
        z,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    })
}

pub(super) fn goto(t: &Telemetry, msg: MavMessage) -> Effects {
    let cfg = goto_config();
    let fleet = FleetTelemetry::new(&[], None);
    decide_with(
        &cfg,
        &anchored_world(),
        (&fleet, t),
        from(255, 190),
        msg,
        Auth::Unsigned,
    )
}

pub(super) fn near(a: Option<Vec3>, b: Vec3) -> bool {
    a.is_some_and(|a| (a - b).norm() < 0.05)
}

#[test]
fn a_reposition_in_a_global_frame_flies_to_its_latitude_and_longitude() {
    let repo = MavCmd::MAV_CMD_DO_REPOSITION;
    let amsl = on_earth(300.0, -20.0, 40.0);
    let fx = goto(
        &vehicle(),
        command_int(repo, MavFrame::MAV_FRAME_GLOBAL, amsl),
    );
    assert!(near(fx.goal, Vec3::new(300.0, -20.0, 40.0)), "{fx:?}");
    assert_eq!(
        fx.replies[0],
        Reply::Ack(repo, MavResult::MAV_RESULT_ACCEPTED)
    );
    // Above home (5 m above the world origin): 35 m up is world z 40.
    let (x, y, _) = amsl;
    let rel = command_int(repo, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT, (x, y, 35.0));
    assert!(near(
        goto(&vehicle(), rel.clone()).goal,
        Vec3::new(300.0, -20.0, 40.0)
    ));
    // No home heard: a relative altitude cannot be placed.
    let no_home = Telemetry {
        home: None,
        ..vehicle()
    };
    let fx = goto(&no_home, rel);
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    // Inside the building (100..200 north and east): DENIED with the reason.
    let inside = command_int(
        repo,
        MavFrame::MAV_FRAME_GLOBAL,
        on_earth(150.0, 150.0, 10.0),
    );
    let fx = goto(&vehicle(), inside);
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    assert!(
        matches!(&fx.replies[1], Reply::Text(_, t) if t.contains("obstacle") || t.contains("inside")),
        "{fx:?}"
    );
}

#[test]
fn a_local_goal_is_in_the_autopilots_frame_and_waits_for_its_origin() {
    let wp = MavCmd::MAV_CMD_NAV_WAYPOINT;
    // Local (250, -20, 37) from an EKF origin at world (50, 0, 3) is world (300, -20, 40).
    let local = command_int(
        wp,
        MavFrame::MAV_FRAME_LOCAL_NED,
        (2_500_000, -200_000, -37.0),
    );
    assert!(near(
        goto(&vehicle(), local.clone()).goal,
        Vec3::new(300.0, -20.0, 40.0)
    ));
    let waiting = Telemetry::new(1, Some(ORIGIN));
    let fx = goto(&waiting, local);
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    assert!(
        matches!(&fx.replies[1], Reply::Text(_, t) if t.contains("EKF origin")),
        "{fx:?}"
    );
    // A global goal needs only the world's origin.
    let global = command_int(wp, MavFrame::MAV_FRAME_GLOBAL, on_earth(300.0, -20.0, 40.0));
    assert!(near(
        goto(&waiting, global).goal,
        Vec3::new(300.0, -20.0, 40.0)
    ));
}

#[test]
fn command_long_params_5_to_7_are_latitude_longitude_altitude() {
    let (x, y, z) = on_earth(300.0, -20.0, 40.0);
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        param5: (f64::from(x) * 1e-7) as f32,
        param6: (f64::from(y) * 1e-7) as f32,
        param7: z,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    // f32 degrees are good to about a metre at this latitude.
    let g = goto(&vehicle(), msg).goal.unwrap();
    assert!((g - Vec3::new(300.0, -20.0, 40.0)).norm() < 1.5, "{g:?}");
}

#[test]
fn a_roi_with_latitude_and_longitude_is_taken_as_such() {
    let cfg = surveil_config();
    let w = anchored_world();
    let fleet = FleetTelemetry::new(&cfg.surveil.fleet, Some(ORIGIN));
    let (x, y, _) = on_earth(47.4, 8.5, 0.0);
    let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_ROI_LOCATION,
        param5: (f64::from(x) * 1e-7) as f32,
        param6: (f64::from(y) * 1e-7) as f32,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    let t = Telemetry::default();
    let fx = decide_with(&cfg, &w, (&fleet, &t), from(255, 190), msg, Auth::Unsigned);
    let Some(Some(fix)) = fx.target else {
        panic!("{fx:?}")
    };
    // 47.4 m north, 8.5 m east of the origin, not x = 47.4° taken as metres.
    assert!(
        (fix.pos[0] - 47.4).abs() < 1.5 && (fix.pos[1] - 8.5).abs() < 1.5,
        "{fix:?}"
    );
}

pub(super) fn item(current: u8, frame: MavFrame, (x, y, z): (i32, i32, f32)) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        current,
        frame,
        x,
        y,
        z,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    })
}

pub(super) fn mission_acks(fx: &Effects) -> Vec<MavMissionResult> {
    fx.replies
        .iter()
        .filter_map(|r| match r {
            Reply::MissionAck(m) => Some(*m),
            _ => None,
        })
        .collect()
}

#[test]
fn a_guided_mission_item_is_a_goal_answered_with_mission_ack() {
    let at = on_earth(300.0, -20.0, 40.0);
    let fx = goto(&vehicle(), item(2, MavFrame::MAV_FRAME_GLOBAL, at));
    assert!(near(fx.goal, Vec3::new(300.0, -20.0, 40.0)), "{fx:?}");
    assert_eq!(
        mission_acks(&fx),
        vec![MavMissionResult::MAV_MISSION_ACCEPTED]
    );
    for (msg, want) in [
        (
            item(0, MavFrame::MAV_FRAME_GLOBAL, at),
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
        ),
        (
            item(2, MavFrame::MAV_FRAME_BODY_FRD, at),
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        (
            item(2, MavFrame::MAV_FRAME_GLOBAL, on_earth(150.0, 150.0, 10.0)),
            MavMissionResult::MAV_MISSION_DENIED,
        ),
    ] {
        let fx = goto(&vehicle(), msg);
        assert_eq!((fx.goal, mission_acks(&fx)), (None, vec![want]));
    }
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    let fx = goto(&vehicle(), count);
    assert_eq!(
        mission_acks(&fx),
        vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]
    );
}

#[test]
fn other_frames_and_commands_to_our_component_are_answered_unsupported() {
    let repo = MavCmd::MAV_CMD_DO_REPOSITION;
    let fx = goto(
        &vehicle(),
        command_int(repo, MavFrame::MAV_FRAME_BODY_FRD, (0, 0, 0.0)),
    );
    assert_eq!(
        acks(&fx),
        vec![MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME]
    );
    let servo = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_SERVO,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    assert_eq!(
        acks(&goto(&vehicle(), servo.clone())),
        vec![MavResult::MAV_RESULT_UNSUPPORTED]
    );
    // Broadcast to every component: not ours alone to answer.
    let MavMessage::COMMAND_LONG(mut c) = servo else {
        unreachable!()
    };
    c.target_component = 0;
    assert_eq!(
        goto(&vehicle(), MavMessage::COMMAND_LONG(c)),
        Effects::default()
    );
}

#[test]
fn the_autopilots_ekf_origin_is_a_report_when_it_is_on_the_earth() {
    let origin = |latitude, longitude| {
        MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
            latitude,
            longitude,
            altitude: 488_000,
            ..Default::default()
        })
    };
    let cfg = goto_config();
    let fleet = FleetTelemetry::new(&[], None);
    let t = Telemetry::default();
    let hear = |msg| {
        decide_with(
            &cfg,
            &world(),
            (&fleet, &t),
            from(1, 1),
            msg,
            Auth::Unsigned,
        )
    };
    let fx = hear(origin(473_977_420, 85_455_940));
    let Some((Slot::Autopilot, Report::Origin(o))) = fx.report else {
        panic!("{fx:?}")
    };
    assert!((o.lat - 47.397742).abs() < 1e-9 && (o.alt - 488.0).abs() < 1e-9);
    assert_eq!(
        hear(origin(0, 0)).count,
        Some(Count::BadTelemetry),
        "no origin yet"
    );
    assert_eq!(
        hear(origin(950_000_000, 0)).count,
        Some(Count::BadTelemetry)
    );
}

#[test]
fn new_goal_forms_keep_to_the_allowlist_and_to_our_component() {
    let repo = MavCmd::MAV_CMD_DO_REPOSITION;
    let at = on_earth(300.0, -20.0, 40.0);
    let hear = hear_anchored;
    // A system not in mavlink.gcs_systems (255 by default): DENIED, for both forms.
    let fx = hear(
        from(42, 190),
        command_int(repo, MavFrame::MAV_FRAME_GLOBAL, at),
    );
    assert_eq!(
        (fx.goal, acks(&fx)),
        (None, vec![MavResult::MAV_RESULT_DENIED])
    );
    let fx = hear(from(42, 190), item(2, MavFrame::MAV_FRAME_GLOBAL, at));
    assert_eq!(
        (fx.goal, mission_acks(&fx)),
        (None, vec![MavMissionResult::MAV_MISSION_DENIED])
    );
    // Broadcast to every component, the autopilot would fly it too: not ours.
    let MavMessage::COMMAND_INT(mut c) = command_int(repo, MavFrame::MAV_FRAME_GLOBAL, at) else {
        unreachable!()
    };
    c.target_component = 0;
    assert_eq!(
        hear(from(255, 190), MavMessage::COMMAND_INT(c)),
        Effects::default()
    );
    // The autopilot's fence answer to a ground station is not ours.
    let to_gcs = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 4,
        target_system: 255,
        target_component: 190,
        mission_type: mavlink::dialects::ardupilotmega::MavMissionType::MAV_MISSION_TYPE_FENCE,
        opaque_id: 1,
    });
    assert_eq!(hear(from(1, 1), to_gcs).fence, None);
}
