//! The geofence through the SITL's core: MISSION_CURRENT carries the fence id, an upload is
//! answered to its sender, and the breach judge counts entries, not steps, without stopping
//! the vehicle.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::SitlConfig;
use skylane_sitl::codec::{decode, encode};
use skylane_sitl::core::{Core, Outgoing, Target};
use skylane_sitl::fence::file::parse;
use skylane_sitl::link::Inbound;

fn from() -> SocketAddr {
    "127.0.0.1:40000".parse().unwrap()
}

fn packet(msg: &MavMessage) -> Inbound {
    let header = MavHeader {
        system_id: 245,
        component_id: 191,
        sequence: 0,
    };
    Inbound {
        link: 0,
        from: from(),
        bytes: encode(header, msg),
    }
}

fn decoded(out: &[Outgoing]) -> Vec<(Target, MavMessage)> {
    let mut all = Vec::new();
    for o in out {
        let mut msgs = Vec::new();
        decode(&o.bytes, &mut msgs);
        all.extend(msgs.into_iter().map(|(_, m)| (o.target, m)));
    }
    all
}

/// Two exclusion squares north of the start, 30..50 and 70..90 m (lat/lon of the default
/// origin, near enough: 1e-4 deg of latitude is 11.1 m).
fn two_squares() -> String {
    let (lat0, lon0) = (47.397742, 8.545594);
    let sq = |x0: f64, x1: f64| {
        let lat = |n: f64| lat0 + n / 111_195.0;
        let lon = |e: f64| lon0 + e / 75_250.0;
        format!(
            "[[{}, {}], [{}, {}], [{}, {}], [{}, {}]]",
            lat(x0),
            lon(-10.0),
            lat(x1),
            lon(-10.0),
            lat(x1),
            lon(10.0),
            lat(x0),
            lon(10.0)
        )
    };
    format!(
        "exclusion_polygons: [{}, {}]\n",
        sq(30.0, 50.0),
        sq(70.0, 90.0)
    )
}

#[test]
fn flying_through_two_exclusions_is_two_breaches_and_no_crash() {
    let cfg = SitlConfig {
        fence: parse(&two_squares()).unwrap(),
        ..SitlConfig::new(
            Vec::new(),
            vec![Vec3::new(0.0, 0.0, 20.0)],
            Profile::multicopter(),
        )
    };
    cfg.validate().unwrap();
    let mut core = Core::new(&cfg);
    let mut out = Vec::new();
    let (mut texts, mut fence_ids) = (Vec::new(), Vec::new());
    let cmd = |command, p1: f32, p2: f32| {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p1,
            param2: p2,
            command,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    };
    for step in 0..5000u32 {
        if step == 10 {
            core.offer(packet(&cmd(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)));
        }
        if step >= 20 && step % 5 == 0 {
            let sp = SET_POSITION_TARGET_LOCAL_NED_DATA {
                afx: 2.0,
                target_system: 1,
                target_component: 1,
                type_mask: PositionTargetTypemask::from_bits_retain(3135),
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                ..Default::default()
            };
            core.offer(packet(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)));
        }
        if step == 120 {
            core.offer(packet(&cmd(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 6.0)));
        }
        core.step(&mut |_, _| {}, &mut out);
        for (_, m) in decoded(&out) {
            match m {
                MavMessage::STATUSTEXT(s) => texts.push(s.text.to_str().unwrap().to_string()),
                MavMessage::MISSION_CURRENT(c) => fence_ids.push(c.fence_id),
                _ => {}
            }
        }
        out.clear();
        if core.vehicles()[0].state.pos.x > 100.0 {
            break;
        }
    }
    let v = &core.vehicles()[0];
    assert!(v.state.pos.x > 100.0 && !v.crashed, "{:?}", v.state);
    assert_eq!(core.counters().fence_breaches, 2);
    assert_eq!(core.counters().collisions, 0);
    assert_eq!(
        texts.iter().filter(|t| *t == "Geofence breach").count(),
        2,
        "{texts:?}"
    );
    assert!(
        fence_ids.len() >= 3 && fence_ids.iter().all(|&id| id != 0),
        "{fence_ids:?}"
    );
}

#[test]
fn an_upload_is_answered_to_its_sender_and_changes_mission_current() {
    let cfg = SitlConfig::new(Vec::new(), vec![Vec3::zeros()], Profile::multicopter());
    let mut core = Core::new(&cfg);
    let mut out = Vec::new();
    let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let items = parse(
        "exclusion_circles: [{lat: 47.3981, lon: 8.5456, radius: 10}]\n\
         inclusion_circles: [{lat: 47.3977, lon: 8.5456, radius: 500}]\n",
    )
    .unwrap();
    core.offer(packet(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 2,
        target_system: 1,
        target_component: 1,
        mission_type: fence,
        opaque_id: 0,
    })));
    let mut acked = None;
    let mut ids = Vec::new();
    for _ in 0..1000 {
        core.step(&mut |_, _| {}, &mut out);
        for (target, m) in decoded(&out) {
            match m {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    assert_eq!(target, Target::Peer(0, from()));
                    assert_eq!((r.target_system, r.target_component), (245, 191));
                    let it = items[usize::from(r.seq)];
                    core.offer(packet(&MavMessage::MISSION_ITEM_INT(
                        MISSION_ITEM_INT_DATA {
                            param1: it.param1,
                            x: it.x,
                            y: it.y,
                            seq: r.seq,
                            command: skylane_sitl::codec::mav_cmd(it.command)
                                .expect("a fence command"),
                            target_system: 1,
                            target_component: 1,
                            frame: it.frame,
                            mission_type: fence,
                            ..Default::default()
                        },
                    )));
                }
                MavMessage::MISSION_ACK(a) => {
                    assert_eq!(target, Target::Peer(0, from()));
                    acked = Some(a);
                }
                MavMessage::MISSION_CURRENT(c) => ids.push(c.fence_id),
                _ => {}
            }
        }
        out.clear();
    }
    let ack = acked.expect("an ack");
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_ne!(ack.opaque_id, 0);
    assert_eq!(ids.first(), Some(&0));
    assert_eq!(ids.last(), Some(&ack.opaque_id));
    assert_eq!(core.counters().fence_breaches, 0);
}

/// One second of an ArduPilot core's steps, offering `msg` first: what it sent.
fn second_of(core: &mut Core, msg: Option<MavMessage>) -> Vec<MavMessage> {
    if let Some(m) = msg {
        core.offer(packet(&m));
    }
    let mut out = Vec::new();
    let mut all = Vec::new();
    for _ in 0..250 {
        out.clear();
        core.step(&mut |_, _| {}, &mut out);
        all.extend(decoded(&out).into_iter().map(|(_, m)| m));
    }
    all
}

fn fence_enable(p1: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        target_system: 1,
        target_component: 1,
        command: MavCmd::MAV_CMD_DO_FENCE_ENABLE,
        param1: p1,
        ..Default::default()
    })
}

/// The SYS_STATUS geofence bits (present, enabled, healthy) and whether FENCE_STATUS came.
fn published(msgs: &[MavMessage]) -> ((bool, bool, bool), bool) {
    let g = MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
    let bits = msgs
        .iter()
        .rev()
        .find_map(|m| match m {
            MavMessage::SYS_STATUS(s) => Some((
                s.onboard_control_sensors_present.contains(g),
                s.onboard_control_sensors_enabled.contains(g),
                s.onboard_control_sensors_health.contains(g),
            )),
            _ => None,
        })
        .expect("a SYS_STATUS a second");
    let status = msgs
        .iter()
        .any(|m| matches!(m, MavMessage::FENCE_STATUS(_)));
    (bits, status)
}

#[test]
fn ardupilot_publishes_a_fence_enabled_at_run_time_and_judges_its_limits() {
    let cfg = SitlConfig {
        autopilot: skylane_sitl::stack::Stack::ArduPilot,
        // 100 m up (FENCE_ALT_MAX 100 is the default): over the ceiling once it is on.
        ..SitlConfig::new(
            Vec::new(),
            vec![Vec3::new(0.0, 0.0, 110.0)],
            Profile::multicopter(),
        )
    };
    let mut core = Core::new(&cfg);
    #[allow(deprecated)] // ArduPilot still serves it
    let streams = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
        target_system: 1,
        target_component: 1,
        req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
        req_message_rate: 10,
        start_stop: 1,
    });
    let off = second_of(&mut core, Some(streams));
    assert_eq!(
        published(&off),
        ((true, false, true), false),
        "FENCE_ENABLE 0"
    );
    assert_eq!(core.counters().fence_breaches, 0, "no limit while off");
    let on = second_of(&mut core, Some(fence_enable(1.0)));
    assert!(on.iter().any(|m| matches!(m, MavMessage::COMMAND_ACK(a)
        if a.command == MavCmd::MAV_CMD_DO_FENCE_ENABLE && a.result == MavResult::MAV_RESULT_ACCEPTED)));
    let on = second_of(&mut core, None);
    assert_eq!(
        published(&on),
        ((true, true, false), true),
        "on, and breached"
    );
    assert_eq!(
        core.counters().fence_breaches,
        1,
        "FENCE_ALT_MAX judged once on"
    );
    second_of(&mut core, Some(fence_enable(0.0)));
    let off = second_of(&mut core, None);
    assert!(!published(&off).1, "no FENCE_STATUS while off");
    assert!(!published(&off).0.1);
}
