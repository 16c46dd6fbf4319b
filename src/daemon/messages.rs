//! The messages the daemon sends. Every number is checked finite before it gets here.

use mavlink::dialects::ardupilotmega::*;

use crate::control::dialect::Stack;
use crate::control::streams::{
    ESTIMATOR_RATE_HZ, LEAN_RATE_HZ, VTOL_STATE_RATE_HZ, WANTED_RATE_HZ,
};
use crate::control::{StreamRequest, Track};
use crate::geometry::Vec3;

/// Our HEARTBEAT: an onboard controller, ACTIVE or CRITICAL.
pub fn heartbeat(healthy: bool) -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: if healthy {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_CRITICAL
        },
        mavlink_version: 3,
    })
}

/// Type mask of an acceleration-only setpoint: position, velocity, yaw and yaw rate ignored.
pub const ACCEL_MASK: u16 = 3135;
/// Type mask of a position, velocity and acceleration setpoint: yaw and yaw rate ignored.
pub const TRACK_MASK: u16 = 3072;

/// A setpoint (z-up input, sent NED): the acceleration alone (mask [`ACCEL_MASK`]), or with
/// the position and velocity it leads to (mask [`TRACK_MASK`]) for a fixed-wing.
pub fn setpoint(
    acc: &Vec3,
    track: Option<&Track>,
    time_boot_ms: u32,
    target: (u8, u8),
) -> MavMessage {
    let (p, v, mask) = match track {
        Some(t) => (t.pos, t.vel, TRACK_MASK),
        None => (Vec3::zeros(), Vec3::zeros(), ACCEL_MASK),
    };
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x: p.x as f32,
        y: p.y as f32,
        z: -p.z as f32,
        vx: v.x as f32,
        vy: v.y as f32,
        vz: -v.z as f32,
        afx: acc.x as f32,
        afy: acc.y as f32,
        afz: -acc.z as f32,
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: PositionTargetTypemask::from_bits_retain(mask),
        target_system: target.0,
        target_component: target.1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

/// `MAV_CMD_DO_REPOSITION` as COMMAND_INT (ArduPilot takes it only so) to latitude and
/// longitude (degrees) at altitude AMSL (metres): default speed, no mode change, the
/// default loiter radius. In `MAV_FRAME_GLOBAL_INT` (AMSL, as `MAV_FRAME_GLOBAL`): older
/// ArduPlane's `mavlink_coordinate_frame_to_location_alt_frame` knows only the `_INT` global
/// frames and DENIES the float ones; current ArduPlane takes both.
#[allow(deprecated)] // GLOBAL_INT: the frame every ArduPlane takes (common.xml prefers GLOBAL)
pub fn reposition(lat: f64, lon: f64, alt: f64, target: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: -1.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: alt as f32,
        command: MavCmd::MAV_CMD_DO_REPOSITION,
        target_system: target.0,
        target_component: target.1,
        frame: MavFrame::MAV_FRAME_GLOBAL_INT,
        current: 0,
        autocontinue: 0,
    })
}

/// STATUSTEXT (cut to 50 bytes).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut bytes = [0u8; 50];
    for (b, c) in bytes.iter_mut().zip(text.bytes()) {
        *b = c;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
        ..Default::default()
    })
}

/// COMMAND_ACK to the `requester` (system, component): MAVLink 2's target fields, so that a
/// ground station on a shared link knows the answer is its own.
pub fn ack(command: MavCmd, result: MavResult, requester: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: requester.0,
        target_component: requester.1,
        ..Default::default()
    })
}

/// MISSION_ACK (a mission, not a fence or rally) to the `requester`.
pub fn mission_ack(result: MavMissionResult, requester: (u8, u8)) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: requester.0,
        target_component: requester.1,
        mavtype: result,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

/// What asks the autopilot for `req`'s telemetry at [`WANTED_RATE_HZ`]: SET_MESSAGE_INTERVAL
/// for LOCAL_POSITION_NED (and ATTITUDE), param3 0 (the stack's default target, which
/// ArduPilot requires: `GCS_MAVLINK::handle_command_set_message_interval`), and on ArduPilot
/// REQUEST_DATA_STREAM for the POSITION (and EXTRA1) group too, for firmware that ignores the
/// interval or a link with `MAVn_OPTIONS` stream overrides. No heap.
/// (REQUEST_DATA_STREAM is deprecated in common.xml, but ArduPilot's `SRn_*` groups are still
/// set by it: `GCS_MAVLINK::handle_request_data_stream`.) A VTOL's request, and a multicopter's
/// without a landed state, adds EXTENDED_SYS_STATE at [`VTOL_STATE_RATE_HZ`]; a request for
/// the estimator report adds it at [`ESTIMATOR_RATE_HZ`]: ODOMETRY, or ArduPilot's EKF_STATUS_REPORT by SET_MESSAGE_INTERVAL
/// alone (`GCS_MAVLINK::mavlink_id_to_ap_message_id` maps it; its EXTRA3 group at the
/// position's rate would flood the link); a request for a multicopter's lean adds ATTITUDE at
/// [`LEAN_RATE_HZ`] (by SET_MESSAGE_INTERVAL alone, for the same reason). Seven messages at
/// most.
#[allow(deprecated)]
pub fn stream_requests(req: StreamRequest, target: (u8, u8)) -> impl Iterator<Item = MavMessage> {
    const LOCAL_POSITION_NED: f32 = 32.0;
    const ATTITUDE: f32 = 30.0;
    const EXTENDED_SYS_STATE: f32 = 245.0;
    const ODOMETRY: f32 = 331.0;
    const EKF_STATUS_REPORT: f32 = 193.0;
    let every = |id: f32, hz: f64| {
        command(
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [id, (1e6 / hz) as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
            target,
        )
    };
    let interval = |id: f32| every(id, WANTED_RATE_HZ);
    let stream = |id: MavDataStream| {
        MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            req_message_rate: WANTED_RATE_HZ as u16,
            target_system: target.0,
            target_component: target.1,
            req_stream_id: id,
            start_stop: 1,
        })
    };
    let ardupilot = req.stack == Stack::ArduPilot;
    let estimator = if ardupilot {
        EKF_STATUS_REPORT
    } else {
        ODOMETRY
    };
    [
        Some(interval(LOCAL_POSITION_NED)),
        req.attitude.then(|| interval(ATTITUDE)),
        ardupilot.then(|| stream(MavDataStream::MAV_DATA_STREAM_POSITION)),
        (ardupilot && req.attitude).then(|| stream(MavDataStream::MAV_DATA_STREAM_EXTRA1)),
        req.extended_state
            .then(|| every(EXTENDED_SYS_STATE, VTOL_STATE_RATE_HZ)),
        req.estimator.then(|| every(estimator, ESTIMATOR_RATE_HZ)),
        req.lean.then(|| every(ATTITUDE, LEAN_RATE_HZ)),
    ]
    .into_iter()
    .flatten()
}

/// COMMAND_LONG to the autopilot.
pub fn command(command: MavCmd, params: [f32; 7], target: (u8, u8)) -> MavMessage {
    let [param1, param2, param3, param4, param5, param6, param7] = params;
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1,
        param2,
        param3,
        param4,
        param5,
        param6,
        param7,
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}

/// `MAV_CMD_REQUEST_MESSAGE` for the EKF origin (GPS_GLOBAL_ORIGIN, 49) and home
/// (HOME_POSITION, 242).
pub fn origin_requests(target: (u8, u8)) -> [MavMessage; 2] {
    let ask = |id: f32| {
        command(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [id, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            target,
        )
    };
    [ask(49.0), ask(242.0)]
}

/// MISSION_REQUEST_LIST for the geofence.
pub fn fence_request_list(target: (u8, u8)) -> MavMessage {
    request_list(MavMissionType::MAV_MISSION_TYPE_FENCE, target)
}

/// MISSION_REQUEST_INT for geofence item `seq`.
pub fn fence_request_item(seq: u16, target: (u8, u8)) -> MavMessage {
    request_item(MavMissionType::MAV_MISSION_TYPE_FENCE, seq, target)
}

/// MISSION_ACK (accepted) closing a geofence download.
pub fn fence_ack(target: (u8, u8)) -> MavMessage {
    download_ack(MavMissionType::MAV_MISSION_TYPE_FENCE, target)
}

/// MISSION_REQUEST_LIST of mission type `ty` (a download's first request).
pub fn request_list(ty: MavMissionType, target: (u8, u8)) -> MavMessage {
    MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: target.0,
        target_component: target.1,
        mission_type: ty,
    })
}

/// MISSION_REQUEST_INT for item `seq` of mission type `ty`.
pub fn request_item(ty: MavMissionType, seq: u16, target: (u8, u8)) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: target.0,
        target_component: target.1,
        mission_type: ty,
    })
}

/// MISSION_ACK (accepted) closing a download of mission type `ty`.
pub fn download_ack(ty: MavMissionType, target: (u8, u8)) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: target.0,
        target_component: target.1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: ty,
        ..Default::default()
    })
}

/// MISSION_ITEM_REACHED: item `seq` of the autopilot's mission was reached (broadcast, as
/// the autopilots send it).
pub fn item_reached(seq: u16) -> MavMessage {
    MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq })
}

/// MISSION_SET_CURRENT: the autopilot's current mission item becomes `seq`.
#[allow(deprecated)] // superseded by MAV_CMD_DO_SET_MISSION_CURRENT; both stacks still take it
pub fn set_current(seq: u16, target: (u8, u8)) -> MavMessage {
    MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
        seq,
        target_system: target.0,
        target_component: target.1,
    })
}

/// PARAM_REQUEST_READ of parameter `name` (by name: index -1).
pub fn param_request_read(name: &str, target: (u8, u8)) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: target.0,
        target_component: target.1,
        param_id: name.into(),
    })
}

/// The commands skylane sends to an autopilot (COMMAND_LONG or COMMAND_INT), each of whose
/// COMMAND_ACK the router reads: a refusal is journalled with the command and its result.
/// (REQUEST_DATA_STREAM, PARAM_REQUEST_READ and the mission protocol are not commands: they
/// have no COMMAND_ACK.)
pub const SENT_COMMANDS: [MavCmd; 6] = [
    MavCmd::MAV_CMD_DO_SET_MODE,
    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
    MavCmd::MAV_CMD_NAV_TAKEOFF,
    MavCmd::MAV_CMD_DO_REPOSITION,
    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
    MavCmd::MAV_CMD_REQUEST_MESSAGE,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The (message id, interval µs) of every command `req` sends.
    fn intervals_asked(req: StreamRequest) -> Vec<(f32, f32)> {
        stream_requests(req, (1, 1))
            .filter_map(|m| match m {
                MavMessage::COMMAND_LONG(c) => Some((c.param1, c.param2)),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_vtols_stream_request_asks_for_extended_sys_state_at_2_hz() {
        let req = StreamRequest {
            stack: Stack::Px4,
            attitude: false,
            extended_state: true,
            estimator: false,
            lean: false,
        };
        assert_eq!(
            intervals_asked(req),
            vec![(32.0, 20_000.0), (245.0, 500_000.0)]
        );
        let plain = StreamRequest {
            extended_state: false,
            ..req
        };
        assert_eq!(stream_requests(plain, (1, 1)).count(), 1);
    }

    #[test]
    fn a_missing_estimator_report_is_asked_for_at_2_hz_by_its_stacks_id() {
        let asked = |stack| -> Vec<_> {
            let req = StreamRequest {
                stack,
                attitude: false,
                extended_state: false,
                estimator: true,
                lean: false,
            };
            intervals_asked(req)
        };
        assert_eq!(
            asked(Stack::Px4),
            vec![(32.0, 20_000.0), (331.0, 500_000.0)]
        );
        assert_eq!(
            asked(Stack::ArduPilot),
            vec![(32.0, 20_000.0), (193.0, 500_000.0)]
        );
    }

    #[test]
    fn a_missing_lean_is_asked_for_at_10_hz_by_the_interval_alone() {
        let req = StreamRequest {
            stack: Stack::ArduPilot,
            attitude: false,
            extended_state: false,
            estimator: false,
            lean: true,
        };
        let asked: Vec<_> = stream_requests(req, (1, 1))
            .map(|m| match m {
                MavMessage::COMMAND_LONG(c) => Some((c.param1, c.param2)),
                _ => None,
            })
            .collect();
        // The position's interval, its POSITION group, and ATTITUDE (30) at 100 ms; no EXTRA1.
        assert_eq!(
            asked,
            vec![Some((32.0, 20_000.0)), None, Some((30.0, 100_000.0))]
        );
    }

    #[test]
    #[allow(deprecated)] // GLOBAL_INT: what older ArduPlane takes
    fn the_carrot_frame_is_global_int() {
        let MavMessage::COMMAND_INT(c) = reposition(47.4, 8.5, 520.0, (1, 1)) else {
            panic!("a reposition is a COMMAND_INT");
        };
        assert_eq!(c.frame, MavFrame::MAV_FRAME_GLOBAL_INT);
        assert_eq!(
            (c.x, c.y, c.z),
            (474_000_000, 85_000_000, 520.0),
            "AMSL, as GLOBAL"
        );
    }
}
