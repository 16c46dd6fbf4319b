//! `--no-gps` through the SITL's core, per stack: local positions flow, GPS_GLOBAL_ORIGIN and
//! HOME_POSITION never come (not even on request: PX4 DENIES both requests, ArduPilot ACCEPTS
//! them and sends nothing), GLOBAL_POSITION_INT as the stack sends it without a fix (PX4: none;
//! ArduPilot: latitude and longitude 0).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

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
        system_id: 1,
        component_id: 191,
        sequence: 0,
    };
    let from: SocketAddr = "127.0.0.1:40000".parse().unwrap();
    Inbound {
        link: 0,
        from,
        bytes: encode(header, msg),
    }
}

fn request(id: u32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: id as f32,
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

/// What a core of `stack` (GPS or not) sends in 2 simulated seconds, asked for the origin
/// and home (and, ArduPilot, for its streams) at the start.
fn two_seconds(stack: Stack, no_gps: bool) -> Vec<MavMessage> {
    let cfg = SitlConfig {
        autopilot: stack,
        no_gps,
        ..SitlConfig::new(Vec::new(), vec![Vec3::zeros()], Profile::multicopter())
    };
    cfg.validate().unwrap();
    let mut core = Core::new(&cfg);
    #[allow(deprecated)] // ArduPilot's streams start on REQUEST_DATA_STREAM
    let streams = MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
        req_message_rate: 10,
        target_system: 1,
        target_component: 1,
        req_stream_id: MavDataStream::MAV_DATA_STREAM_ALL,
        start_stop: 1,
    });
    for m in [streams, request(49), request(242)] {
        core.offer(packet(&m));
    }
    let mut sent: Vec<Outgoing> = Vec::new();
    let steps = 2 * skylane_sitl::clock::PHYSICS_HZ;
    for _ in 0..steps {
        core.step(&mut |_, _| {}, &mut sent);
    }
    let mut msgs = Vec::new();
    for o in &sent {
        decode(&o.bytes, &mut msgs);
    }
    msgs.into_iter().map(|(_, m)| m).collect()
}

fn acks_of(msgs: &[MavMessage]) -> Vec<MavResult> {
    msgs.iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                Some(a.result)
            }
            _ => None,
        })
        .collect()
}

#[test]
fn without_gps_each_stack_sends_local_positions_and_never_an_origin_or_home() {
    for (stack, acks, zeroed) in [
        (
            Stack::Px4,
            [MavResult::MAV_RESULT_DENIED, MavResult::MAV_RESULT_DENIED],
            false,
        ),
        (
            Stack::ArduPilot,
            [
                MavResult::MAV_RESULT_ACCEPTED,
                MavResult::MAV_RESULT_ACCEPTED,
            ],
            true,
        ),
    ] {
        let msgs = two_seconds(stack, true);
        let count = |f: fn(&MavMessage) -> bool| msgs.iter().filter(|m| f(m)).count();
        assert!(
            count(|m| matches!(m, MavMessage::LOCAL_POSITION_NED(_))) > 10,
            "{stack:?}: local positions flow"
        );
        assert_eq!(
            count(|m| matches!(m, MavMessage::GPS_GLOBAL_ORIGIN(_))),
            0,
            "{stack:?}"
        );
        assert_eq!(
            count(|m| matches!(m, MavMessage::HOME_POSITION(_))),
            0,
            "{stack:?}"
        );
        assert_eq!(acks_of(&msgs), acks, "{stack:?}: origin, then home");
        let globals: Vec<_> = msgs
            .iter()
            .filter_map(|m| match m {
                MavMessage::GLOBAL_POSITION_INT(g) => Some((g.lat, g.lon)),
                _ => None,
            })
            .collect();
        if zeroed {
            assert!(
                !globals.is_empty() && globals.iter().all(|&g| g == (0, 0)),
                "{globals:?}"
            );
        } else {
            assert!(globals.is_empty(), "{stack:?}: {globals:?}");
        }
        // With GPS: the origin and home come, and GLOBAL_POSITION_INT is on the Earth.
        let msgs = two_seconds(stack, false);
        assert!(
            msgs.iter()
                .any(|m| matches!(m, MavMessage::GPS_GLOBAL_ORIGIN(_)))
        );
        assert!(
            msgs.iter()
                .any(|m| matches!(m, MavMessage::HOME_POSITION(_)))
        );
        assert!(
            msgs.iter()
                .any(|m| matches!(m, MavMessage::GLOBAL_POSITION_INT(g) if g.lat != 0))
        );
    }
}
