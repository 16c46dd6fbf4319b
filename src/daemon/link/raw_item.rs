//! A MISSION_ITEM_INT the dialect cannot decode: a command or a frame it does not know, such
//! as ArduPilot's `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION` (5005), which the `mavlink` crate
//! has only in development.xml, so its parse fails with `InvalidEnum`. The frame passed its
//! CRC check (with MISSION_ITEM_INT's CRC extra), so it is a MISSION_ITEM_INT: its numbers are
//! read from the payload by the message's wire layout (fields by size, MAVLink 2's trailing
//! zeros restored) and kept, so that the fence task can say which item it could not read and
//! hold, instead of the item being one more bad frame and the fence "empty".
//!
//! May import: nothing of the daemon (std only).

/// MISSION_ITEM_INT's message id.
pub const MISSION_ITEM_INT_ID: u32 = 73;

/// MISSION_ITEM_INT's payload length with its `mission_type` extension.
const LEN: usize = 38;

/// A MISSION_ITEM_INT's numbers, whatever its command and frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawMissionItem {
    /// param1 to param4.
    pub params: [f32; 4],
    /// Latitude, degrees × 1e7 (or local x).
    pub x: i32,
    /// Longitude, degrees × 1e7 (or local y).
    pub y: i32,
    /// Altitude.
    pub z: f32,
    /// The item's number.
    pub seq: u16,
    /// The MAV_CMD, as a number.
    pub command: u16,
    /// Addressed to this system.
    pub target_system: u8,
    /// Addressed to this component.
    pub target_component: u8,
    /// The MAV_FRAME, as a number.
    pub frame: u8,
    /// MAV_MISSION_TYPE (0 mission, 1 fence, 2 rally).
    pub mission_type: u8,
}

/// The numbers of a MISSION_ITEM_INT payload; `None` if it is longer than the message.
pub fn parse(payload: &[u8]) -> Option<RawMissionItem> {
    if payload.len() > LEN {
        return None;
    }
    let mut p = [0u8; LEN];
    p[..payload.len()].copy_from_slice(payload);
    let f32_at = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let i32_at = |i: usize| i32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
    Some(RawMissionItem {
        params: [f32_at(0), f32_at(4), f32_at(8), f32_at(12)],
        x: i32_at(16),
        y: i32_at(20),
        z: f32_at(24),
        seq: u16_at(28),
        command: u16_at(30),
        target_system: p[32],
        target_component: p[33],
        frame: p[34],
        mission_type: p[37],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::Message;
    use mavlink::dialects::ardupilotmega::{
        MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionType,
    };

    #[test]
    fn the_layout_reads_back_what_the_dialect_writes() {
        let d = MISSION_ITEM_INT_DATA {
            param1: 150.0,
            param2: 2.0,
            param3: 3.0,
            param4: 4.0,
            x: 473_977_420,
            y: 85_455_940,
            z: 12.5,
            seq: 7,
            command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            target_system: 1,
            target_component: 191,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            current: 0,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        };
        let mut buf = [0u8; 255];
        let n = MavMessage::MISSION_ITEM_INT(d.clone()).ser(mavlink::MavlinkVersion::V2, &mut buf);
        let r = parse(&buf[..n]).unwrap();
        assert_eq!(r.params, [150.0, 2.0, 3.0, 4.0]);
        assert_eq!((r.x, r.y, r.z, r.seq), (473_977_420, 85_455_940, 12.5, 7));
        assert_eq!((r.command, r.frame, r.mission_type), (5003, 0, 1));
        assert_eq!((r.target_system, r.target_component), (1, 191));
        assert_eq!(parse(&[0u8; 39]), None);
    }
}
