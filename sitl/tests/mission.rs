//! The mission (`mission_type` MISSION) through the SITL's core: an upload is answered to its
//! sender and MISSION_CURRENT follows it (PX4's `mission_id`, ArduPilot's count without home),
//! and a set-current by COMMAND_LONG or MISSION_SET_CURRENT moves MISSION_CURRENT's `seq` or is
//! refused as each stack refuses it.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]
#![allow(
    deprecated,
    reason = "MISSION_SET_CURRENT, GLOBAL_RELATIVE_ALT_INT: still sent"
)]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::SitlConfig;
use skylane_sitl::codec::{decode, encode};
use skylane_sitl::core::{Core, Outgoing, Target};
use skylane_sitl::link::Inbound;
use skylane_sitl::stack::Stack;

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

fn from() -> SocketAddr {
    "127.0.0.1:40001".parse().unwrap()
}

fn packet(msg: &MavMessage) -> Inbound {
    let header = MavHeader {
        system_id: 245,
        component_id: 190,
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

fn item(seq: u16, command: MavCmd, frame: MavFrame, north: i32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        x: 473_977_420 + north,
        y: 85_455_940,
        z: 20.0,
        seq,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        mission_type: MISSION,
        autocontinue: 1,
        ..Default::default()
    }
}

fn items(north: i32) -> Vec<MISSION_ITEM_INT_DATA> {
    use MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as REL;
    vec![
        item(0, MavCmd::MAV_CMD_NAV_TAKEOFF, REL, 0),
        item(1, MavCmd::MAV_CMD_NAV_WAYPOINT, REL, north),
        item(2, MavCmd::MAV_CMD_NAV_WAYPOINT, REL, 2 * north),
        item(
            3,
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
            MavFrame::MAV_FRAME_MISSION,
            0,
        ),
    ]
}

/// A core of `stack` whose port streams (ArduPilot's once asked).
fn core(stack: Stack) -> Core {
    let cfg = SitlConfig {
        autopilot: stack,
        ..SitlConfig::new(Vec::new(), vec![Vec3::zeros()], Profile::multicopter())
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
    core
}

/// Runs `core` for `steps`, answering item requests from `upload`; every message out.
fn run(core: &mut Core, steps: u32, upload: &[MISSION_ITEM_INT_DATA]) -> Vec<(Target, MavMessage)> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for _ in 0..steps {
        core.step(&mut |_, _| {}, &mut out);
        for (target, m) in decoded(&out) {
            if let MavMessage::MISSION_REQUEST_INT(r) = &m {
                assert_eq!(target, Target::Peer(0, from()));
                let it = upload[usize::from(r.seq)].clone();
                core.offer(packet(&MavMessage::MISSION_ITEM_INT(it)));
            }
            seen.push((target, m));
        }
        out.clear();
    }
    seen
}

fn upload(
    core: &mut Core,
    items: &[MISSION_ITEM_INT_DATA],
) -> (MISSION_ACK_DATA, Vec<MISSION_CURRENT_DATA>) {
    core.offer(packet(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: items.len() as u16,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
        opaque_id: 0,
    })));
    let seen = run(core, 600, items);
    let ack = seen.iter().find_map(|(target, m)| match m {
        MavMessage::MISSION_ACK(a) if a.mission_type == MISSION => {
            assert_eq!(*target, Target::Peer(0, from()));
            Some(a.clone())
        }
        _ => None,
    });
    (ack.expect("an ack"), currents(&seen))
}

fn currents(seen: &[(Target, MavMessage)]) -> Vec<MISSION_CURRENT_DATA> {
    seen.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::MISSION_CURRENT(c) => Some(c.clone()),
            _ => None,
        })
        .collect()
}

fn command(core: &mut Core, cmd: MavCmd, p1: f32) -> (MavResult, Vec<MISSION_CURRENT_DATA>) {
    core.offer(packet(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        command: cmd,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })));
    let seen = run(core, 3, &[]);
    let ack = seen.iter().find_map(|(_, m)| match m {
        MavMessage::COMMAND_ACK(a) if a.command == cmd => Some(a.result),
        _ => None,
    });
    (ack.expect("a COMMAND_ACK"), currents(&seen))
}

#[test]
fn px4_mission_current_carries_the_mission_id_which_a_second_upload_changes() {
    let mut core = core(Stack::Px4);
    let before = currents(&run(&mut core, 300, &[]));
    assert!(
        before
            .iter()
            .all(|c| c.mission_id == 0 && c.total == u16::MAX),
        "{before:?}"
    );
    let (ack, after) = upload(&mut core, &items(900));
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_ne!(ack.opaque_id, 0);
    let last = after.last().expect("MISSION_CURRENT at 1 Hz");
    assert_eq!(
        (last.mission_id, last.total, last.seq),
        (ack.opaque_id, 4, 0)
    );
    let (second, after) = upload(&mut core, &items(1_800));
    assert_ne!(second.opaque_id, ack.opaque_id);
    assert_eq!(after.last().map(|c| c.mission_id), Some(second.opaque_id));
}

#[test]
fn a_set_current_moves_mission_current_or_is_refused_as_each_stack_does() {
    for (stack, past_end) in [
        (Stack::Px4, MavResult::MAV_RESULT_FAILED),
        (Stack::ArduPilot, MavResult::MAV_RESULT_DENIED),
    ] {
        let mut core = core(stack);
        let (ack, _) = upload(&mut core, &items(900));
        assert_eq!(
            ack.mavtype,
            MavMissionResult::MAV_MISSION_ACCEPTED,
            "{stack:?}"
        );
        let set = MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT;
        let (result, now) = command(&mut core, set, 2.0);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED, "{stack:?}");
        assert_eq!(
            now.last().map(|c| c.seq),
            Some(2),
            "{stack:?}: sent at once"
        );
        let (result, now) = command(&mut core, set, 9.0);
        assert_eq!(result, past_end, "{stack:?}");
        assert!(now.is_empty(), "{stack:?}");
        core.offer(packet(&MavMessage::MISSION_SET_CURRENT(
            MISSION_SET_CURRENT_DATA {
                seq: 1,
                target_system: 1,
                target_component: 1,
            },
        )));
        let now = currents(&run(&mut core, 3, &[]));
        assert_eq!(now.last().map(|c| c.seq), Some(1), "{stack:?}");
        let later = currents(&run(&mut core, 300, &[]));
        assert!(later.iter().all(|c| c.seq == 1), "{stack:?}: {later:?}");
        let total = if stack == Stack::Px4 { 4 } else { 3 };
        assert!(
            later.iter().all(|c| c.total == total),
            "{stack:?}: {later:?}"
        );
    }
}
