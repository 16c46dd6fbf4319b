//! ArduPlane's answers to `DO_REPOSITION` through the SITL's core, as the firmware gives them
//! (`GCS_MAVLINK_Plane::handle_command_int_do_reposition`): DENIED for a point outside the
//! fence (`AC_Fence::check_destination_within_fence`), DENIED for a frame the firmware does
//! not know (older ArduPlane: `_INT` frames only, `SIM_REPOS_FRAMES` 1), COMMAND_INT_ONLY
//! for a COMMAND_LONG, FAILED outside GUIDED, ACCEPTED otherwise.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::codec::{decode, encode};
use skylane_sitl::core::{Core, Outgoing};
use skylane_sitl::fence::file::parse;
use skylane_sitl::fixed_wing::FwStart;
use skylane_sitl::link::Inbound;
use skylane_sitl::stack::Stack;
use skylane_sitl::stack::ardupilot::PLANE_GUIDED;
use skylane_sitl::{SitlConfig, VehicleModel};

/// The default origin (`SitlConfig::new`'s home).
const LAT0: f64 = 47.397742;
const LON0: f64 = 8.545594;

fn lat(north: f64) -> f64 {
    LAT0 + north / 111_195.0
}

fn lon(east: f64) -> f64 {
    LON0 + east / 75_250.0
}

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

/// An ArduPlane SITL flying at 100 m, inside an inclusion square of ±500 m around the
/// origin, with `params` set.
fn arduplane(params: &[(&str, f32)]) -> Core {
    let square = format!(
        "inclusion_polygons: [[[{}, {}], [{}, {}], [{}, {}], [{}, {}]]]\n",
        lat(-500.0),
        lon(-500.0),
        lat(500.0),
        lon(-500.0),
        lat(500.0),
        lon(500.0),
        lat(-500.0),
        lon(500.0)
    );
    let cfg = SitlConfig {
        model: VehicleModel::FixedWing(FwStart::default()),
        autopilot: Stack::ArduPilot,
        fence: parse(&square).unwrap(),
        params: params.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        ..SitlConfig::new(
            Vec::new(),
            vec![Vec3::new(0.0, 0.0, 100.0)],
            Profile::fixed_wing(),
        )
    };
    cfg.validate().unwrap();
    Core::new(&cfg)
}

/// The COMMAND_ACK results for `command` among the core's next steps.
fn acks_after(core: &mut Core, msg: &MavMessage, command: MavCmd) -> Vec<MavResult> {
    core.offer(packet(msg));
    let mut sent: Vec<Outgoing> = Vec::new();
    for _ in 0..5 {
        core.step(&mut |_, _| {}, &mut sent);
    }
    let mut results = Vec::new();
    for o in &sent {
        let mut msgs = Vec::new();
        decode(&o.bytes, &mut msgs);
        for (_, m) in msgs {
            if let MavMessage::COMMAND_ACK(a) = m {
                if a.command == command {
                    results.push(a.result);
                }
            }
        }
    }
    results
}

#[allow(deprecated)] // the _INT frames
fn reposition(frame: MavFrame, north: f64, east: f64, alt: f32) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: -1.0,
        x: (lat(north) * 1e7).round() as i32,
        y: (lon(east) * 1e7).round() as i32,
        z: alt,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: 1,
        target_component: 1,
        frame,
        ..Default::default()
    })
}

fn guided() -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: 1.0,
        param2: PLANE_GUIDED as f32,
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

#[test]
#[allow(deprecated)] // the _INT frames
fn a_reposition_outside_the_fence_is_denied_as_current_arduplane_does() {
    let mut core = arduplane(&[]);
    let cmd = MavCmd::MAV_CMD_DO_REPOSITION;
    let relative = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
    // The fence before the mode: DENIED even outside GUIDED.
    let out = reposition(relative, 800.0, 0.0, 100.0);
    assert_eq!(
        acks_after(&mut core, &out, cmd),
        [MavResult::MAV_RESULT_DENIED]
    );
    let inside = reposition(relative, 300.0, 0.0, 100.0);
    assert_eq!(
        acks_after(&mut core, &inside, cmd),
        [MavResult::MAV_RESULT_FAILED],
        "inside, not in GUIDED"
    );
    acks_after(&mut core, &guided(), MavCmd::MAV_CMD_DO_SET_MODE);
    assert_eq!(
        acks_after(&mut core, &inside, cmd),
        [MavResult::MAV_RESULT_ACCEPTED]
    );
    assert_eq!(
        acks_after(&mut core, &out, cmd),
        [MavResult::MAV_RESULT_DENIED]
    );
    let wp = core.vehicles()[0].guided_wp.unwrap();
    assert!(
        (wp.x - 300.0).abs() < 2.0,
        "the denied point is not flown: {wp:?}"
    );
    // A COMMAND_LONG is not executed (`try_command_long_as_command_int`).
    let long = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: cmd,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    assert_eq!(
        acks_after(&mut core, &long, cmd),
        [MavResult::MAV_RESULT_COMMAND_INT_ONLY]
    );
}

#[test]
#[allow(deprecated)] // the _INT frames
fn older_arduplane_denies_a_reposition_in_a_float_global_frame() {
    let cmd = MavCmd::MAV_CMD_DO_REPOSITION;
    let global = reposition(MavFrame::MAV_FRAME_GLOBAL, 300.0, 0.0, 588.0);
    let global_int = reposition(MavFrame::MAV_FRAME_GLOBAL_INT, 300.0, 0.0, 588.0);
    let local = reposition(MavFrame::MAV_FRAME_LOCAL_NED, 300.0, 0.0, 100.0);
    // Current ArduPlane: both global frames; never a local one.
    let mut now = arduplane(&[]);
    acks_after(&mut now, &guided(), MavCmd::MAV_CMD_DO_SET_MODE);
    assert_eq!(
        acks_after(&mut now, &global, cmd),
        [MavResult::MAV_RESULT_ACCEPTED]
    );
    assert_eq!(
        acks_after(&mut now, &local, cmd),
        [MavResult::MAV_RESULT_DENIED]
    );
    // Older ArduPlane: the _INT frames only.
    let mut old = arduplane(&[("SIM_REPOS_FRAMES", 1.0)]);
    acks_after(&mut old, &guided(), MavCmd::MAV_CMD_DO_SET_MODE);
    assert_eq!(
        acks_after(&mut old, &global, cmd),
        [MavResult::MAV_RESULT_DENIED]
    );
    assert_eq!(
        acks_after(&mut old, &global_int, cmd),
        [MavResult::MAV_RESULT_ACCEPTED]
    );
}
