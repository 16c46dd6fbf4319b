//! MAVLink 2 framing: datagrams to messages (counting what is refused) and messages to bytes.
//!
//! A leaf: it imports nothing of the crate.

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{
    MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message,
};

/// What happened to the frames of one datagram.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct DecodeStats {
    /// MAVLink 2 messages decoded.
    pub decoded: u64,
    /// MAVLink 1 frames (refused: this peer speaks MAVLink 2 only, as PX4 does after it
    /// heard MAVLink 2).
    pub mavlink1: u64,
    /// Frames with a valid CRC whose payload did not decode (e.g. an unknown enum value).
    pub undecodable: u64,
}

/// Decodes every MAVLink 2 message of a datagram. Garbage, bad CRCs and unknown ids are
/// skipped by the reader.
pub fn decode(datagram: &[u8], out: &mut Vec<(MavHeader, MavMessage)>) -> DecodeStats {
    let mut stats = DecodeStats::default();
    let mut reader = MavlinkReader::new(datagram);
    loop {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(MAVLinkMessageRaw::V1(_)) => stats.mavlink1 += 1,
            Ok(MAVLinkMessageRaw::V2(raw)) => {
                match MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) {
                    Ok(msg) => {
                        let header = MavHeader {
                            system_id: raw.system_id(),
                            component_id: raw.component_id(),
                            sequence: raw.sequence(),
                        };
                        out.push((header, msg));
                        stats.decoded += 1;
                    }
                    Err(_) => stats.undecodable += 1,
                }
            }
            Err(MessageReadError::Io(_)) => break,
            Err(_) => stats.undecodable += 1,
        }
    }
    stats
}

/// Serialises `msg` as one MAVLink 2 frame.
pub fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, msg);
    raw.raw_bytes().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HEARTBEAT_DATA, MavAutopilot, MavModeFlag, MavState, MavType};

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 7,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    #[test]
    fn round_trips_and_skips_garbage() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 3,
        };
        let mut bytes = vec![0x00, 0x13, 0x37];
        bytes.extend(encode(h, &heartbeat()));
        bytes.extend([0xfd, 0x01, 0x02]);
        let mut out = Vec::new();
        let s = decode(&bytes, &mut out);
        assert_eq!(s.decoded, 1);
        assert_eq!(out[0].0.system_id, 1);
        assert_eq!(out[0].1, heartbeat());
    }

    #[test]
    fn counts_mavlink1_frames() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 3,
        };
        let mut v1 = Vec::new();
        mavlink::write_v1_msg(&mut v1, h, &heartbeat()).unwrap();
        let mut out = Vec::new();
        let s = decode(&v1, &mut out);
        assert_eq!((s.decoded, s.mavlink1), (0, 1));
    }
}
