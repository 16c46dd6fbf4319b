//! Every command path of the router, without sockets.

use mavlink::dialects::ardupilotmega::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot,
    MavCmd, MavFrame, MavMessage, MavModeFlag, MavResult, MavSeverity, MavType,
};

use super::*;
use crate::config::Config;
use crate::config::{RawConfig, SigningConfig};
use std::sync::Arc;

use crate::daemon::Telemetry;
use crate::daemon::goal_index::GoalIndex;
use crate::daemon::router::effects::{Context, Count, Effects, Reply, Report, Slot};
use crate::daemon::surveil::{FleetTelemetry, TargetFix};
use crate::geometry::Aabb;
use crate::geometry::Vec3;
use crate::world::World;

pub(super) fn goto_config() -> Config {
    RawConfig::default().validate().unwrap()
}

pub(super) fn surveil_config() -> Config {
    let mut c = RawConfig::default();
    c.mission.kind = MissionKind::Surveil;
    c.surveil.fleet = vec![11, 12];
    c.surveil.target_velocity = [1.0, 2.0];
    c.validate().unwrap()
}

pub(super) fn world() -> World {
    World::from_boxes(
        0.0,
        [Aabb::from_row([100.0, 100.0, 0.0, 200.0, 200.0, 50.0])],
    )
}

pub(super) fn from(system: u32, component: u8) -> MavHeader {
    MavHeader {
        system_id: system,
        component_id: component,
        sequence: 0,
    }
}

/// The decision with the default world, an empty fleet and goto vehicle.
pub(super) fn decide(cfg: &Config, h: MavHeader, msg: MavMessage, auth: Auth) -> Effects {
    let w = world();
    let fleet = FleetTelemetry::new(&cfg.surveil.fleet, None);
    decide_with(cfg, &w, (&fleet, &Telemetry::default()), h, msg, auth)
}

/// The decision with this world, fleet and goto vehicle.
pub(super) fn decide_with(
    cfg: &Config,
    w: &World,
    (fleet, vehicle): (&FleetTelemetry, &Telemetry),
    h: MavHeader,
    msg: MavMessage,
    auth: Auth,
) -> Effects {
    let fence = crate::daemon::fence::Fence::default();
    let (w, goals) = (Arc::new(w.clone()), GoalIndex::default());
    let ctx = Context {
        config: cfg,
        world: &w,
        goals: &goals,
        fleet,
        vehicle,
        fence: &fence,
        now: 42.0,
    };
    route(&ctx, &h, &msg, auth)
}

fn position(x: f32) -> MavMessage {
    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        x,
        y: 2.0,
        z: -30.0,
        vx: 1.0,
        ..Default::default()
    })
}

fn waypoint_int(frame: MavFrame, north: f64, east: f64, up: f32) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame,
        x: (north * 1e4) as i32,
        y: (east * 1e4) as i32,
        z: -up,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    })
}

fn command_long(command: MavCmd, target_component: u8, p: [f32; 3]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command,
        param5: p[0],
        param6: p[1],
        param7: p[2],
        target_system: 1,
        target_component,
        ..Default::default()
    })
}

fn roi_int(frame: MavFrame, north: f64, east: f64) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        command: MavCmd::MAV_CMD_DO_SET_ROI_LOCATION,
        frame,
        x: (north * 1e4) as i32,
        y: (east * 1e4) as i32,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    })
}

pub(super) fn acks(fx: &Effects) -> Vec<MavResult> {
    fx.replies
        .iter()
        .filter_map(|r| match r {
            Reply::Ack(_, res) => Some(*res),
            _ => None,
        })
        .collect()
}

#[test]
fn the_autopilots_global_position_is_stored_when_it_is_on_the_earth() {
    let cfg = goto_config();
    let global = |lat: i32, lon: i32| {
        MavMessage::GLOBAL_POSITION_INT(
            mavlink::dialects::ardupilotmega::GLOBAL_POSITION_INT_DATA {
                lat,
                lon,
                alt: 488_000,
                ..Default::default()
            },
        )
    };
    let fx = decide(
        &cfg,
        from(1, 1),
        global(473_977_420, 85_455_940),
        Auth::Unsigned,
    );
    let Some((Slot::Autopilot, Report::Global { lat, lon, alt })) = fx.report else {
        panic!("{fx:?}");
    };
    assert!((lat - 47.397742).abs() < 1e-9 && (lon - 8.545594).abs() < 1e-9 && alt == 488.0);
    for bad in [global(0, 0), global(950_000_000, 0)] {
        let fx = decide(&cfg, from(1, 1), bad, Auth::Unsigned);
        assert_eq!((fx.count, fx.report), (Some(Count::BadTelemetry), None));
    }
}

#[test]
fn the_autopilots_position_and_heartbeat_are_stored_and_others_counted() {
    let cfg = goto_config();
    let fx = decide(&cfg, from(1, 1), position(5.0), Auth::Unsigned);
    let Some((Slot::Autopilot, Report::Position(s))) = fx.report else {
        panic!("{fx:?}");
    };
    assert_eq!((s.pos.x, s.pos.z, s.vel.x), (5.0, 30.0, 1.0), "z up");
    let fx = decide(&cfg, from(1, 1), position(f32::NAN), Auth::Unsigned);
    assert_eq!((fx.count, fx.report), (Some(Count::BadTelemetry), None));
    let fx = decide(&cfg, from(2, 1), position(5.0), Auth::Unsigned);
    assert_eq!((fx.count, fx.report), (Some(Count::Foreign), None));
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        custom_mode: 6 << 16,
        ..Default::default()
    });
    let fx = decide(&cfg, from(1, 1), hb, Auth::Unsigned);
    assert_eq!(
        fx.report,
        Some((
            Slot::Autopilot,
            Report::Heartbeat {
                armed: true,
                custom_mode: 6 << 16,
                mav_type: MavType::MAV_TYPE_GENERIC,
                autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            }
        ))
    );
}

#[test]
fn a_local_goal_is_accepted_and_anything_unflyable_denied() {
    let cfg = goto_config();
    let gcs = from(255, 190);
    let local = MavFrame::MAV_FRAME_LOCAL_NED;
    let fx = decide(
        &cfg,
        gcs,
        waypoint_int(local, 300.0, -20.0, 40.0),
        Auth::Unsigned,
    );
    assert_eq!(fx.goal, Some(Vec3::new(300.0, -20.0, 40.0)));
    assert_eq!(fx.count, Some(Count::GoalsAccepted));
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_ACCEPTED]);
    assert!(!fx.save_streams, "unsigned: nothing to save");
    for (msg, why) in [
        (waypoint_int(local, 150.0, 150.0, 10.0), "inside a building"),
        (
            waypoint_int(MavFrame::MAV_FRAME_GLOBAL, 47.0, 8.0, 10.0),
            "x, y read as degrees e7 with no origin known",
        ),
        (waypoint_int(local, 10.0, 10.0, -5.0), "below ground"),
    ] {
        let fx = decide(&cfg, gcs, msg, Auth::Unsigned);
        assert_eq!(fx.goal, None, "{why}");
        assert_eq!(fx.count, Some(Count::GoalsDenied), "{why}");
        assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED], "{why}");
        assert!(
            matches!(&fx.replies[1], Reply::Text(MavSeverity::MAV_SEVERITY_WARNING, t) if t.starts_with("goal refused")),
            "{why}: {fx:?}"
        );
    }
    // COMMAND_LONG: params 5-7 are latitude, longitude, altitude; with no origin known at all
    // they cannot be placed (no longer read as local metres).
    let long = command_long(MavCmd::MAV_CMD_NAV_WAYPOINT, 0, [47.4, 8.5, 500.0]);
    let fx = decide(&cfg, gcs, long, Auth::Unsigned);
    assert_eq!(
        (fx.goal, acks(&fx)),
        (None, vec![MavResult::MAV_RESULT_DENIED])
    );
    // Another component's command is not ours to answer.
    let other = command_long(MavCmd::MAV_CMD_NAV_WAYPOINT, 1, [50.0, 60.0, -20.0]);
    assert_eq!(decide(&cfg, gcs, other, Auth::Unsigned), Effects::default());
}

/// Issue 25, item 3: a fixed-wing goal below its ground clearance (which `simulate` refuses)
/// was ACCEPTED from a GCS, then never planned: it is DENIED with the reason.
#[test]
fn a_fixed_wing_goal_below_its_ground_clearance_is_denied_from_a_gcs() {
    let mut raw = RawConfig::default();
    raw.vehicle.profile = crate::vehicle::ProfileKind::FixedWing;
    let cfg = raw.validate().unwrap();
    let (gcs, local) = (from(255, 190), MavFrame::MAV_FRAME_LOCAL_NED);
    let fx = decide(
        &cfg,
        gcs,
        waypoint_int(local, 300.0, -20.0, 10.0),
        Auth::Unsigned,
    );
    assert_eq!(fx.goal, None);
    assert_eq!(fx.count, Some(Count::GoalsDenied));
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    assert!(
        matches!(&fx.replies[1], Reply::Text(MavSeverity::MAV_SEVERITY_WARNING, t)
            if t.starts_with("goal refused: fixed-wing goal at 10.0 m is below its ground clearance")),
        "{fx:?}"
    );
    let fx = decide(
        &cfg,
        gcs,
        waypoint_int(local, 300.0, -20.0, 60.0),
        Auth::Unsigned,
    );
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_ACCEPTED]);
    // A multicopter may fly there.
    let fx = decide(
        &goto_config(),
        gcs,
        waypoint_int(local, 300.0, -20.0, 10.0),
        Auth::Unsigned,
    );
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_ACCEPTED]);
}

#[test]
fn a_target_in_a_goto_mission_is_unsupported() {
    let cfg = goto_config();
    let msg = roi_int(MavFrame::MAV_FRAME_LOCAL_NED, 0.0, 0.0);
    let fx = decide(&cfg, from(255, 190), msg, Auth::Unsigned);
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_UNSUPPORTED]);
    assert_eq!((fx.target, fx.count), (None, None));
}

#[test]
fn commands_from_a_system_not_listed_are_denied() {
    let cfg = goto_config();
    let local = MavFrame::MAV_FRAME_LOCAL_NED;
    let fx = decide(
        &cfg,
        from(42, 190),
        waypoint_int(local, 300.0, 0.0, 40.0),
        Auth::Unsigned,
    );
    assert_eq!((fx.goal, fx.count), (None, Some(Count::CommandsRefused)));
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    assert!(fx.warn.is_some_and(|w| w.contains("system 42")));
    // Arm addressed to our component: ours to refuse; to the autopilot: not ours.
    let arm = command_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 191, [0.0; 3]);
    let fx = decide(&cfg, from(42, 190), arm, Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::CommandsRefused));
    let arm = command_long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1, [0.0; 3]);
    assert_eq!(
        decide(&cfg, from(42, 190), arm, Auth::Unsigned),
        Effects::default()
    );
}

#[test]
fn with_signing_on_only_valid_frames_and_unsigned_telemetry_pass() {
    let signed = |accept_unsigned_telemetry| {
        let mut raw = RawConfig::default();
        raw.mavlink.signing = Some(SigningConfig {
            key_file: "/k".into(),
            link_id: 0,
            accept_unsigned_telemetry,
        });
        raw.validate().unwrap()
    };
    let cfg = signed(true);
    let local = MavFrame::MAV_FRAME_LOCAL_NED;
    let goal = || waypoint_int(local, 300.0, 0.0, 40.0);
    let gcs = from(255, 190);
    for (auth, count) in [
        (Auth::Unsigned, Count::UnsignedRefused),
        (Auth::BadSignature, Count::BadSignatures),
        (Auth::Replayed, Count::Replayed),
    ] {
        let fx = decide(&cfg, gcs, goal(), auth);
        assert_eq!(fx, Effects::counted(count), "{auth:?}");
    }
    let fx = decide(&cfg, gcs, goal(), Auth::Valid);
    assert!(fx.goal.is_some() && fx.save_streams, "{fx:?}");
    let fx = decide(&cfg, from(1, 1), position(1.0), Auth::Unsigned);
    assert!(fx.report.is_some(), "unsigned telemetry by policy");
    assert!(!decide(&cfg, from(1, 1), position(1.0), Auth::Valid).save_streams);
    let fx = decide(&cfg, from(1, 1), position(1.0), Auth::BadSignature);
    assert_eq!(
        fx.count,
        Some(Count::BadSignatures),
        "a wrong signature never passes"
    );
    let cfg = signed(false);
    let fx = decide(&cfg, from(1, 1), position(1.0), Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::UnsignedRefused));
}

#[test]
fn fleet_telemetry_goes_to_its_slot_and_strangers_are_counted() {
    let cfg = surveil_config();
    let fx = decide(&cfg, from(12, 1), position(3.0), Auth::Unsigned);
    assert!(
        matches!(fx.report, Some((Slot::Vehicle(1), Report::Position(_)))),
        "{fx:?}"
    );
    let fx = decide(&cfg, from(13, 1), position(3.0), Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::Foreign));
    let fx = decide(&cfg, from(11, 2), position(3.0), Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::Foreign), "wrong component");
}

#[test]
fn a_local_target_is_taken_at_now_with_the_configured_velocity() {
    let cfg = surveil_config();
    let gcs = from(255, 190);
    let fx = decide(
        &cfg,
        gcs,
        roi_int(MavFrame::MAV_FRAME_LOCAL_NED, 300.0, -20.5),
        Auth::Unsigned,
    );
    assert_eq!(
        fx.target,
        Some(Some(TargetFix {
            pos: [300.0, -20.5],
            vel: [1.0, 2.0],
            at: 42.0
        }))
    );
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_ACCEPTED]);
    let fx = decide(
        &cfg,
        gcs,
        roi_int(MavFrame::MAV_FRAME_BODY_FRD, 47.0, 8.0),
        Auth::Unsigned,
    );
    assert_eq!(
        (fx.target, acks(&fx)),
        (
            None,
            vec![MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME]
        )
    );
    let none = command_long(MavCmd::MAV_CMD_DO_SET_ROI_NONE, 191, [0.0; 3]);
    let fx = decide(&cfg, gcs, none, Auth::Unsigned);
    assert_eq!(fx.target, Some(None), "cleared");
    let goal = command_long(MavCmd::MAV_CMD_NAV_WAYPOINT, 191, [1.0, 2.0, -3.0]);
    let fx = decide(&cfg, gcs, goal, Auth::Unsigned);
    assert_eq!(
        (fx.goal, acks(&fx)),
        (None, vec![MavResult::MAV_RESULT_UNSUPPORTED])
    );
    // Any other command to our component is answered (the command protocol asks for it).
    let other = command_long(MavCmd::MAV_CMD_DO_SET_HOME, 191, [0.0; 3]);
    let fx = decide(&cfg, gcs, other, Auth::Unsigned);
    assert_eq!(
        (fx.target, acks(&fx)),
        (None, vec![MavResult::MAV_RESULT_UNSUPPORTED])
    );
}

#[test]
#[allow(
    clippy::needless_update,
    reason = "the MAVLink 2 extension fields, once built with them"
)]
fn the_autopilots_refusals_and_warnings_reach_the_journal() {
    use mavlink::dialects::ardupilotmega::{COMMAND_ACK_DATA, STATUSTEXT_DATA};
    let ack = |command, result| {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            ..Default::default()
        })
    };
    let text = |severity, s: &str| {
        let mut bytes = [0u8; 50];
        bytes[..s.len()].copy_from_slice(s.as_bytes());
        MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: bytes.into(),
            ..Default::default()
        })
    };
    let cfg = goto_config();
    let warn = |msg| decide(&cfg, from(1, 1), msg, Auth::Unsigned).warn;
    let denied = warn(ack(
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
    ))
    .unwrap();
    assert!(
        denied.contains("ARM_DISARM") && denied.contains("TEMPORARILY_REJECTED"),
        "{denied}"
    );
    let accepted = ack(MavCmd::MAV_CMD_DO_SET_MODE, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(warn(accepted), None);
    let prearm = warn(text(
        MavSeverity::MAV_SEVERITY_CRITICAL,
        "PreArm: Need 3D Fix",
    ))
    .unwrap();
    assert_eq!(prearm, "autopilot says: PreArm: Need 3D Fix");
    assert_eq!(warn(text(MavSeverity::MAV_SEVERITY_INFO, "Armed")), None);
    // The same from another system is not the autopilot's word.
    let other = decide(
        &cfg,
        from(7, 1),
        text(MavSeverity::MAV_SEVERITY_CRITICAL, "PreArm: spoof"),
        Auth::Unsigned,
    );
    assert_eq!(other.warn, None);
}
