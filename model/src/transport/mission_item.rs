//! A MISSION_ITEM_INT by its wire layout, for a command or frame a dialect does not know
//! (ArduPilot's `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION`, 5005, is only in the `mavlink`
//! crate's development.xml, whose `MISSION_ITEM_INT_DATA` holds `command` as an enum): the
//! daemon reads such an item's numbers from a CRC-checked frame, the SITL writes one. One
//! layout for both: fields by size (params, x, y, z, seq, command, targets, frame, current,
//! autocontinue), then the `mission_type` extension; MAVLink 2 cuts trailing zeros, which
//! [`RawMissionItem::parse`] restores.
//!
//! It imports nothing (std only).

/// MISSION_ITEM_INT's message id.
pub const MISSION_ITEM_INT_ID: u32 = 73;

/// MISSION_ITEM_INT's payload length with its `mission_type` extension.
pub const MISSION_ITEM_INT_LEN: usize = 38;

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

impl RawMissionItem {
    /// The numbers of a MISSION_ITEM_INT payload; `None` if it is longer than the message.
    pub fn parse(payload: &[u8]) -> Option<RawMissionItem> {
        if payload.len() > MISSION_ITEM_INT_LEN {
            return None;
        }
        let mut p = [0u8; MISSION_ITEM_INT_LEN];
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

    /// The whole payload (`current` and `autocontinue` 0), before MAVLink 2 cuts its
    /// trailing zeros.
    pub fn payload(&self) -> [u8; MISSION_ITEM_INT_LEN] {
        let mut p = [0u8; MISSION_ITEM_INT_LEN];
        for (k, v) in self.params.iter().enumerate() {
            p[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        p[16..20].copy_from_slice(&self.x.to_le_bytes());
        p[20..24].copy_from_slice(&self.y.to_le_bytes());
        p[24..28].copy_from_slice(&self.z.to_le_bytes());
        p[28..30].copy_from_slice(&self.seq.to_le_bytes());
        p[30..32].copy_from_slice(&self.command.to_le_bytes());
        p[32] = self.target_system;
        p[33] = self.target_component;
        p[34] = self.frame;
        p[37] = self.mission_type;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_reads_back_whole_or_with_its_trailing_zeros_cut() {
        let it = RawMissionItem {
            params: [150.0, 0.0, 0.0, 0.0],
            x: -473_977_420,
            y: 85_455_940,
            z: 12.5,
            seq: 65_535,
            command: 5005,
            target_system: 255,
            target_component: 190,
            frame: 6,
            mission_type: 1,
        };
        let p = it.payload();
        assert_eq!(RawMissionItem::parse(&p), Some(it));
        let used = p.iter().rposition(|&b| b != 0).map_or(1, |i| i + 1);
        assert_eq!(RawMissionItem::parse(&p[..used]), Some(it));
        let fence_zero = RawMissionItem {
            mission_type: 0,
            ..it
        };
        assert_eq!(RawMissionItem::parse(&p[..35]), Some(fence_zero));
        assert_eq!(
            RawMissionItem::parse(&[0u8; 39]),
            None,
            "longer than the message"
        );
    }
}
