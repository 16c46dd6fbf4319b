//! The mission server through the SITL's core, by the wire: an ardupilotmega command the
//! crate's common dialect cannot decode is read by its wire layout and does not stall an
//! ArduPilot upload; ArduPilot acknowledges SET_MODE as command 11; PX4 ignores a
//! MISSION_SET_CURRENT during a transfer.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]
#![allow(
    deprecated,
    reason = "MISSION_SET_CURRENT, SET_MODE, GLOBAL_RELATIVE_ALT_INT: still sent"
)]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::SitlConfig;
use skylane_sitl::codec::{
    RawMissionItem, Wire, decode_with_items, encode, encode_wire, mission_item_wire,
};
use skylane_sitl::core::{Core, Outgoing};
use skylane_sitl::link::Inbound;
use skylane_sitl::stack::Stack;

fn from() -> SocketAddr {
    "127.0.0.1:40002".parse().unwrap()
}

const HEADER: MavHeader = MavHeader {
    system_id: 245,
    component_id: 190,
    sequence: 0,
};

fn inbound(bytes: Vec<u8>) -> Inbound {
    Inbound {
        link: 0,
        from: from(),
        bytes,
    }
}

fn core(stack: Stack) -> Core {
    let cfg = SitlConfig {
        autopilot: stack,
        ..SitlConfig::new(Vec::new(), vec![Vec3::zeros()], Profile::multicopter())
    };
    Core::new(&cfg)
}

fn step(core: &mut Core, steps: u32) -> Vec<Outgoing> {
    let mut out = Vec::new();
    for _ in 0..steps {
        core.step(&mut |_, _| {}, &mut out);
    }
    out
}

fn messages(out: &[Outgoing]) -> Vec<MavMessage> {
    let mut msgs = Vec::new();
    let mut items = Vec::new();
    for o in out {
        decode_with_items(&o.bytes, &mut msgs, &mut items);
    }
    msgs.into_iter().map(|(_, m)| m).collect()
}

fn raw(seq: u16, command: u16, frame: u8) -> RawMissionItem {
    RawMissionItem {
        params: [12.0, 3.0, 4.0, 0.0],
        x: 473_977_420,
        y: 85_455_940,
        z: 20.0,
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        mission_type: 0,
    }
}

#[test]
fn an_ardupilotmega_only_command_does_not_stall_an_ardupilot_upload() {
    let mut core = core(Stack::ArduPilot);
    // Home, a take-off, NAV_ALTITUDE_WAIT (83: ardupilotmega.xml only), a waypoint.
    let items = [raw(0, 16, 0), raw(1, 22, 3), raw(2, 83, 2), raw(3, 16, 3)];
    core.offer(inbound(encode(
        HEADER,
        &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 4,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    )));
    let mut acks = Vec::new();
    for _ in 0..50 {
        for m in messages(&step(&mut core, 1)) {
            match m {
                MavMessage::MISSION_REQUEST_INT(r) => {
                    let it = items[usize::from(r.seq)];
                    let w = mission_item_wire(&it, 0, 1);
                    if it.command == 83 {
                        assert!(matches!(w, Wire::Raw { .. }), "not in the dialect");
                    }
                    core.offer(inbound(encode_wire(HEADER, &w)));
                }
                MavMessage::MISSION_ACK(a) => acks.push(a.mavtype),
                _ => {}
            }
        }
    }
    assert_eq!(
        acks,
        [MavMissionResult::MAV_MISSION_ACCEPTED],
        "taken as ArduPilot takes it"
    );
    // And it downloads back by its wire layout.
    core.offer(inbound(encode(
        HEADER,
        &MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 2,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
    )));
    let out = step(&mut core, 2);
    let mut msgs = Vec::new();
    let mut back = Vec::new();
    for o in &out {
        decode_with_items(&o.bytes, &mut msgs, &mut back);
    }
    let [(_, it)] = back.as_slice() else {
        panic!("{back:?}")
    };
    assert_eq!((it.raw.command, it.raw.seq, it.autocontinue), (83, 2, 1));
    assert_eq!(
        it.raw.params,
        [12.0, 3.0, 4.0, 0.0],
        "altitude, rate, wiggle time"
    );
}

fn set_mode(core: &mut Core, custom_mode: u32) -> Vec<Outgoing> {
    core.offer(inbound(encode(
        HEADER,
        &MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode,
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        }),
    )));
    step(core, 2)
}

/// The COMMAND_ACKs in `out`, by their wire layout: (command, result).
fn acks(out: &[Outgoing]) -> Vec<(u16, u8)> {
    out.iter()
        .filter(|o| o.bytes.len() > 12 && o.bytes[0] == 0xfd && o.bytes[7..10] == [77, 0, 0])
        .map(|o| (u16::from_le_bytes([o.bytes[10], o.bytes[11]]), o.bytes[12]))
        .collect()
}

#[test]
fn arducopter_acknowledges_set_mode_as_command_11() {
    let mut core = core(Stack::ArduPilot);
    let out = set_mode(&mut core, 5); // LOITER
    assert_eq!(acks(&out), [(11, MavResult::MAV_RESULT_ACCEPTED as u8)]);
    // PX4 acknowledges it as DO_SET_MODE.
    let mut px4 = self::core(Stack::Px4);
    let out = set_mode(&mut px4, 4 << 16 | 3 << 24); // AUTO.LOITER
    assert_eq!(acks(&out).first().map(|a| a.0), Some(176));
}

#[test]
fn px4_set_current_during_an_upload_is_ignored_as_busy() {
    let mut core = core(Stack::Px4);
    core.offer(inbound(encode(
        HEADER,
        &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 3,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }),
    )));
    step(&mut core, 1);
    core.offer(inbound(encode(
        HEADER,
        &MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq: 1,
            target_system: 1,
            target_component: 1,
        }),
    )));
    let msgs = messages(&step(&mut core, 2));
    let busy = msgs.iter().any(|m| {
        matches!(m, MavMessage::STATUSTEXT(t) if t.text.to_str().is_ok_and(|s| s.starts_with("WPM: IGN WP CURR CMD: Busy")))
    });
    assert!(busy, "{msgs:?}");
    assert!(
        !msgs
            .iter()
            .any(|m| matches!(m, MavMessage::MISSION_CURRENT(c) if c.seq == 1)),
        "not moved"
    );
}
