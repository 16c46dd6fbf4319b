//! The messages the daemon sends. Every number is checked finite before it gets here.

use mavlink::dialects::common::*;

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

/// An acceleration setpoint (z-up input, sent NED) with type mask 3135.
pub fn accel_setpoint(acc: &Vec3, time_boot_ms: u32, target: (u8, u8)) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        vx: 0.0,
        vy: 0.0,
        vz: 0.0,
        afx: acc.x as f32,
        afy: acc.y as f32,
        afz: -acc.z as f32,
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: PositionTargetTypemask::from_bits_retain(3135),
        target_system: target.0,
        target_component: target.1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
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
    })
}

/// COMMAND_ACK.
pub fn ack(command: MavCmd, result: MavResult) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA { command, result })
}

/// COMMAND_LONG to the autopilot.
pub fn command(command: MavCmd, params: [f32; 3], target: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: 0.0,
        param5: 0.0,
        param6: 0.0,
        param7: 0.0,
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}
