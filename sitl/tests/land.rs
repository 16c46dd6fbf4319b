//! The stack's LAND through the SITL's core: MAV_CMD_NAV_LAND (COMMAND_LONG) or SET_MODE puts
//! the vehicle in LAND; the heartbeat shows the mode, EXTENDED_SYS_STATE says LANDING, then
//! ON_GROUND; on the ground it disarms itself, as each stack does.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]
#![allow(
    deprecated,
    reason = "SET_MODE: still sent by pymavlink and ground stations"
)]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::SitlConfig;
use skylane_sitl::codec::{decode, encode};
use skylane_sitl::core::{Core, Outgoing};
use skylane_sitl::link::Inbound;
use skylane_sitl::stack::Stack;

fn packet(msg: &MavMessage) -> Inbound {
    let header = MavHeader {
        system_id: 245,
        component_id: 190,
        sequence: 0,
    };
    let from: SocketAddr = "127.0.0.1:40002".parse().unwrap();
    Inbound {
        link: 0,
        from,
        bytes: encode(header, msg),
    }
}

fn decoded(out: &[Outgoing]) -> Vec<MavMessage> {
    let mut all = Vec::new();
    for o in out {
        let mut msgs = Vec::new();
        decode(&o.bytes, &mut msgs);
        all.extend(msgs.into_iter().map(|(_, m)| m));
    }
    all
}

fn long(command: MavCmd, p1: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        command,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

/// Arms a vehicle hovering at 15 m, sends `land`, runs 60 s: every message out.
fn land_from_15_m(stack: Stack, land: MavMessage) -> (Core, Vec<MavMessage>) {
    let cfg = SitlConfig {
        autopilot: stack,
        ..SitlConfig::new(
            Vec::new(),
            vec![Vec3::new(0.0, 0.0, 15.0)],
            Profile::multicopter(),
        )
    };
    let mut core = Core::new(&cfg);
    core.offer(packet(&MavMessage::REQUEST_DATA_STREAM(
        REQUEST_DATA_STREAM_DATA {
            req_message_rate: 10,
            target_system: 1,
            target_component: 1,
            req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
            start_stop: 1,
        },
    )));
    // EXTENDED_SYS_STATE is in none of ArduPilot's stream groups: asked by interval (1 Hz).
    let mut interval = long(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, 245.0);
    if let MavMessage::COMMAND_LONG(c) = &mut interval {
        c.param2 = 1e6;
    }
    core.offer(packet(&interval));
    core.offer(packet(&long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0)));
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for step in 0..(250 * 60) {
        if step == 250 {
            core.offer(packet(&land));
        }
        core.step(&mut |_, _| {}, &mut out);
        seen.extend(decoded(&out));
        out.clear();
    }
    (core, seen)
}

fn check(stack: Stack, land: MavMessage, land_mode: u32) {
    let (core, seen) = land_from_15_m(stack, land);
    let v = &core.vehicles()[0];
    assert!(
        !v.armed && !v.crashed && v.state.pos.z.abs() < 0.01,
        "{stack:?}: {v:?}"
    );
    let states: Vec<MavLandedState> = seen
        .iter()
        .filter_map(|m| match m {
            MavMessage::EXTENDED_SYS_STATE(e) => Some(e.landed_state),
            _ => None,
        })
        .collect();
    let landing = states
        .iter()
        .position(|&s| s == MavLandedState::MAV_LANDED_STATE_LANDING)
        .expect("LANDING said");
    assert_eq!(
        states[..landing].last(),
        Some(&MavLandedState::MAV_LANDED_STATE_IN_AIR),
        "{stack:?}"
    );
    assert_eq!(
        states.last(),
        Some(&MavLandedState::MAV_LANDED_STATE_ON_GROUND),
        "{stack:?}"
    );
    let beats: Vec<&HEARTBEAT_DATA> = seen
        .iter()
        .filter_map(|m| match m {
            MavMessage::HEARTBEAT(h) => Some(h),
            _ => None,
        })
        .collect();
    assert!(
        beats.iter().any(|h| h.custom_mode == land_mode),
        "{stack:?}"
    );
    let last = beats.last().expect("heartbeats");
    assert!(
        !last
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        "{stack:?}: still armed"
    );
    let said = seen.iter().any(|m| {
        matches!(m, MavMessage::STATUSTEXT(s) if s.text.to_str().is_ok_and(|t| t.starts_with("Landed: disarmed")))
    });
    assert!(said, "{stack:?}");
}

#[test]
fn nav_land_by_command_long_lands_and_disarms_as_each_stack_does() {
    check(Stack::Px4, long(MavCmd::MAV_CMD_NAV_LAND, 0.0), 0x0604_0000);
    check(Stack::ArduPilot, long(MavCmd::MAV_CMD_NAV_LAND, 0.0), 9);
}

#[test]
fn set_mode_to_land_lands_and_disarms_as_each_stack_does() {
    let set_mode = |custom_mode| {
        MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode,
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        })
    };
    check(Stack::Px4, set_mode(0x0604_0000), 0x0604_0000);
    check(Stack::ArduPilot, set_mode(9), 9);
}
