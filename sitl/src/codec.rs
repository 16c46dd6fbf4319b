//! MAVLink 2 framing: datagrams to messages (counting what is refused) and messages to bytes,
//! including a MISSION_ITEM_INT whose command the dialect lacks ([`RawMissionItem`]: ArduPilot's
//! `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION`, 5005, is only in development.xml, and the
//! crate's `MISSION_ITEM_INT_DATA` holds `command` as an enum), written by the message's wire
//! layout and framed here.
//!
//! A leaf: it imports nothing of the crate.

use mavlink::dialects::common::{
    COMMAND_ACK_DATA, MISSION_ITEM_INT_DATA, MavCmd, MavMessage, MavResult,
};
use mavlink::error::MessageReadError;
use mavlink::{
    MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message,
    MessageData,
};
use skylane_model::framing::{MAGIC_V2, crc};
pub use skylane_model::transport::mission_item::{
    MISSION_ITEM_INT_ID, MISSION_ITEM_INT_LEN, RawMissionItem,
};

/// A message to send: one the dialect holds, or a MISSION_ITEM_INT of a command it lacks.
#[derive(Debug, Clone, PartialEq)]
#[allow(
    clippy::large_enum_variant,
    reason = "almost every message is a dialect one: boxing would allocate for each"
)]
pub enum Wire {
    /// A message of the dialect.
    Msg(MavMessage),
    /// A message written by its wire layout: a MISSION_ITEM_INT of a command the dialect
    /// lacks (or with its `current` and `autocontinue` bytes), a COMMAND_ACK of a command
    /// number the crate's `MavCmd` cannot hold (ArduPilot acknowledges SET_MODE as 11).
    Raw {
        /// The message id.
        id: u32,
        /// Its CRC extra.
        extra: u8,
        /// The whole payload, before MAVLink 2 cuts its trailing zeros.
        payload: Vec<u8>,
    },
}

/// MISSION_ITEM_INT's `current` byte in its payload.
const CURRENT_AT: usize = 35;
/// MISSION_ITEM_INT's `autocontinue` byte in its payload.
const AUTOCONTINUE_AT: usize = 36;

/// Item `it` with its `current` and `autocontinue` bytes: the dialect's message if the dialect
/// knows its command and frame, else by its wire layout.
pub fn mission_item_wire(it: &RawMissionItem, current: u8, autocontinue: u8) -> Wire {
    let mut p = it.payload();
    p[CURRENT_AT] = current;
    p[AUTOCONTINUE_AT] = autocontinue;
    match MavMessage::parse(MavlinkVersion::V2, MISSION_ITEM_INT_ID, &p) {
        Ok(m) => Wire::Msg(m),
        Err(_) => Wire::Raw {
            id: MISSION_ITEM_INT_ID,
            extra: MISSION_ITEM_INT_DATA::EXTRA_CRC,
            payload: p.to_vec(),
        },
    }
}

/// A MISSION_ITEM_INT as it goes out: its numbers, `current` and `autocontinue`; `None` for
/// any other message.
pub fn sent_mission_item(w: &Wire) -> Option<(RawMissionItem, u8, u8)> {
    let p = match w {
        Wire::Msg(m @ MavMessage::MISSION_ITEM_INT(_)) => {
            let mut b = vec![0u8; MISSION_ITEM_INT_LEN];
            let n = m.ser(MavlinkVersion::V2, &mut b);
            b.truncate(n.max(1));
            b
        }
        Wire::Raw { id, payload, .. } if *id == MISSION_ITEM_INT_ID => payload.clone(),
        _ => return None,
    };
    let at = |i: usize| p.get(i).copied().unwrap_or(0);
    Some((
        RawMissionItem::parse(&p)?,
        at(CURRENT_AT),
        at(AUTOCONTINUE_AT),
    ))
}

/// COMMAND_ACK of command number `command` (any, the dialect's or not), by its wire layout:
/// command, result, then the extensions progress, result_param2, target system and component.
pub fn command_ack_raw(command: u16, result: MavResult, requester: (u8, u8)) -> Wire {
    let mut payload = vec![0u8; 10];
    payload[0..2].copy_from_slice(&command.to_le_bytes());
    payload[2] = result as u8;
    payload[8] = requester.0;
    payload[9] = requester.1;
    Wire::Raw {
        id: COMMAND_ACK_DATA::ID,
        extra: COMMAND_ACK_DATA::EXTRA_CRC,
        payload,
    }
}

impl From<MavMessage> for Wire {
    fn from(m: MavMessage) -> Wire {
        Wire::Msg(m)
    }
}

/// Item `it` as the dialect's message, if the dialect knows its command and frame.
pub fn dialect_message(it: &RawMissionItem) -> Option<MavMessage> {
    MavMessage::parse(MavlinkVersion::V2, MISSION_ITEM_INT_ID, &it.payload()).ok()
}

/// The dialect's MAV_CMD numbered `command`, if it has one.
pub fn mav_cmd(command: u16) -> Option<MavCmd> {
    let probe = RawMissionItem {
        params: [0.0; 4],
        x: 0,
        y: 0,
        z: 0.0,
        seq: 0,
        command,
        target_system: 0,
        target_component: 0,
        frame: 0,
        mission_type: 1,
    };
    match dialect_message(&probe) {
        Some(MavMessage::MISSION_ITEM_INT(d)) => Some(d.command),
        _ => None,
    }
}

/// Whether the dialect knows MAV_CMD `command` (a MISSION_ITEM_INT of it would decode).
pub fn dialect_knows(command: u16) -> bool {
    mav_cmd(command).is_some()
}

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

/// A received MISSION_ITEM_INT's numbers and the two bytes [`RawMissionItem`] leaves out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ItemIn {
    /// The item's numbers.
    pub raw: RawMissionItem,
    /// Its `current` byte.
    pub current: u8,
    /// Its `autocontinue` byte.
    pub autocontinue: u8,
}

impl ItemIn {
    /// The item of a MISSION_ITEM_INT payload (MAVLink 2 may have cut its trailing zeros).
    pub fn parse(payload: &[u8]) -> Option<ItemIn> {
        let at = |i: usize| payload.get(i).copied().unwrap_or(0);
        Some(ItemIn {
            raw: RawMissionItem::parse(payload)?,
            current: at(CURRENT_AT),
            autocontinue: at(AUTOCONTINUE_AT),
        })
    }
}

/// Decodes every MAVLink 2 message of a datagram. Garbage, bad CRCs and unknown ids are
/// skipped by the reader; a MISSION_ITEM_INT the dialect cannot decode is dropped here (see
/// [`decode_with_items`]).
pub fn decode(datagram: &[u8], out: &mut Vec<(MavHeader, MavMessage)>) -> DecodeStats {
    decode_inner(datagram, out, None)
}

/// [`decode`], and each CRC-checked MISSION_ITEM_INT whose command the dialect lacks (e.g.
/// ardupilotmega's 83, 215-218, 42702, 42703) read by its wire layout into `items`.
pub fn decode_with_items(
    datagram: &[u8],
    out: &mut Vec<(MavHeader, MavMessage)>,
    items: &mut Vec<(MavHeader, ItemIn)>,
) -> DecodeStats {
    decode_inner(datagram, out, Some(items))
}

fn decode_inner(
    datagram: &[u8],
    out: &mut Vec<(MavHeader, MavMessage)>,
    mut items: Option<&mut Vec<(MavHeader, ItemIn)>>,
) -> DecodeStats {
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
                    Err(_) => {
                        let header = MavHeader {
                            system_id: raw.system_id(),
                            component_id: raw.component_id(),
                            sequence: raw.sequence(),
                        };
                        let it = (raw.message_id() == MISSION_ITEM_INT_ID)
                            .then(|| ItemIn::parse(raw.payload()))
                            .flatten();
                        match (it, items.as_deref_mut()) {
                            (Some(it), Some(items)) => {
                                items.push((header, it));
                                stats.decoded += 1;
                            }
                            _ => stats.undecodable += 1,
                        }
                    }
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

/// Serialises `w` as one MAVLink 2 frame.
pub fn encode_wire(header: MavHeader, w: &Wire) -> Vec<u8> {
    match w {
        Wire::Msg(m) => encode(header, m),
        Wire::Raw { id, extra, payload } => frame_v2(header, *id, payload, *extra),
    }
}

/// An unsigned MAVLink 2 frame of message `id` with `payload` (trailing zeros cut, at least
/// one byte kept, as MAVLink 2 sends it), its CRC made with `extra`.
fn frame_v2(header: MavHeader, id: u32, payload: &[u8], extra: u8) -> Vec<u8> {
    let used = payload.iter().rposition(|&b| b != 0).map_or(1, |i| i + 1);
    let payload = &payload[..used.min(payload.len())];
    let [a, b, c, _] = id.to_le_bytes();
    let len = u8::try_from(payload.len()).unwrap_or(u8::MAX);
    let sysid = u8::try_from(header.system_id).unwrap_or(u8::MAX);
    let mut f = vec![
        MAGIC_V2,
        len,
        0,
        0,
        header.sequence,
        sysid,
        header.component_id,
        a,
        b,
        c,
    ];
    f.extend_from_slice(&payload[..usize::from(len)]);
    let sum = crc(&f[1..], extra);
    f.extend_from_slice(&sum.to_le_bytes());
    f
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

    fn raw(command: u16) -> RawMissionItem {
        RawMissionItem {
            params: [150.0, 0.0, 0.0, 0.0],
            x: 473_977_420,
            y: 85_455_940,
            z: 0.0,
            seq: 3,
            command,
            target_system: 245,
            target_component: 191,
            frame: 0,
            mission_type: 1,
        }
    }

    #[test]
    fn a_raw_mission_item_frames_as_the_dialect_frames_it() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 9,
        };
        let it = raw(5003);
        let msg = dialect_message(&it).expect("5003 is in the dialect");
        let raw_wire = Wire::Raw {
            id: MISSION_ITEM_INT_ID,
            extra: MISSION_ITEM_INT_DATA::EXTRA_CRC,
            payload: it.payload().to_vec(),
        };
        assert_eq!(
            encode_wire(h, &raw_wire),
            encode(h, &msg),
            "same bytes as the crate's own framing"
        );
        // A command the dialect lacks frames all the same, and decodes as undecodable.
        let home = raw(5005);
        assert!(dialect_message(&home).is_none() && !dialect_knows(5005) && dialect_knows(5003));
        let mut out = Vec::new();
        let home_wire = mission_item_wire(&home, 0, 1);
        assert!(matches!(home_wire, Wire::Raw { .. }));
        let s = decode(&encode_wire(h, &home_wire), &mut out);
        assert_eq!(
            (s.decoded, s.undecodable),
            (0, 1),
            "a valid CRC, an unknown enum"
        );
        // Read by its wire layout, it is an item.
        let mut items = Vec::new();
        let s = decode_with_items(&encode_wire(h, &home_wire), &mut out, &mut items);
        assert_eq!((s.decoded, s.undecodable, out.len()), (1, 0, 0));
        assert_eq!(items[0].1.raw, home);
        assert_eq!((items[0].1.current, items[0].1.autocontinue), (0, 1));
        assert_eq!(sent_mission_item(&home_wire), Some((home, 0, 1)));
    }

    #[test]
    fn a_command_ack_of_a_command_the_dialect_lacks_frames_as_the_dialect_would() {
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 2,
        };
        // 176 is in the dialect: the raw writer gives the crate's bytes.
        let ours = command_ack_raw(176, MavResult::MAV_RESULT_ACCEPTED, (245, 190));
        let crate_ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_DO_SET_MODE,
            result: MavResult::MAV_RESULT_ACCEPTED,
            target_system: 245,
            target_component: 190,
            ..Default::default()
        });
        assert_eq!(encode_wire(h, &ours), encode(h, &crate_ack));
        // 11 (SET_MODE's message id, as ArduPilot acknowledges it) is not a MavCmd.
        let eleven = encode_wire(
            h,
            &command_ack_raw(11, MavResult::MAV_RESULT_ACCEPTED, (245, 190)),
        );
        let mut out = Vec::new();
        let s = decode(&eleven, &mut out);
        assert_eq!(
            (s.decoded, s.undecodable),
            (0, 1),
            "valid CRC, a command the crate lacks"
        );
        assert_eq!(eleven[10..12], 11u16.to_le_bytes());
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
