//! ArduPilot's mission (`mission_type` MISSION), read from `libraries/GCS_MAVLink/`
//! (`MissionItemProtocol.cpp`, `MissionItemProtocol_Waypoints.cpp`, `GCS_Common.cpp`) and
//! `libraries/AP_Mission/AP_Mission.cpp`:
//! - item 0 is home: uploaded and stored as any item (`MissionItemProtocol::handle_mission_item`
//!   replaces or appends by seq), but `AP_Mission::read_cmd_from_storage` answers index 0 with
//!   home from the AHRS, a NAV_WAYPOINT, and `MissionItemProtocol_Waypoints::get_item` always
//!   lets seq 0 be read;
//! - a MISSION_COUNT above `max_items()` (`AP_Mission::num_commands_max`, from the board's
//!   storage) is refused with MAV_MISSION_NO_SPACE and "Only N items are supported"; a whole
//!   upload ends with "Flight plan received" (`MissionItemProtocol_Waypoints::complete`);
//! - each item goes through `AP_Mission::mavlink_int_to_mission_cmd`: `sanity_check_params`
//!   (a NaN param, other than param4 of NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF, NAV_VTOL_TAKEOFF and
//!   params 3-4 of NAV_VTOL_LAND, or an infinite one: MAV_MISSION_INVALID_PARAMn), then the
//!   command switch (command 0 MAV_MISSION_INVALID, an unknown one MAV_MISSION_UNSUPPORTED), then
//!   for a command stored with a location: latitude and longitude in range
//!   (MAV_MISSION_INVALID_PARAM5_X / 6_Y), `z` not NaN and below `LOCATION_ALT_MAX_M`
//!   (MAV_MISSION_INVALID_PARAM7), a frame MISSION, GLOBAL, GLOBAL_RELATIVE_ALT, the terrain
//!   frames or their `_INT` forms (else MAV_MISSION_UNSUPPORTED_FRAME);
//! - no mission id: `GCS_MAVLINK::send_mission_current` fills `seq`, `total` (the commands less
//!   home), `mission_state` (`GCS_MAVLINK::mission_state`: NO_MISSION unless
//!   `AP_Mission::present`, more than home; NOT_STARTED while stopped) and `mission_mode` (1 only
//!   in a mode that runs the mission, AUTO, which the SITL does not fly), not `mission_id`;
//! - MISSION_SET_CURRENT (`GCS_MAVLINK::handle_mission_set_current`): when
//!   `AP_Mission::set_current_cmd` takes the seq, MISSION_CURRENT with the seq as sent; else
//!   nothing. MAV_CMD_DO_SET_MISSION_CURRENT (`GCS_MAVLINK::handle_command_do_set_mission_current`):
//!   an index outside the commands DENIED (`AP_Mission::is_valid_index`), a refusal of
//!   `set_current_cmd` FAILED, else ACCEPTED and MISSION_CURRENT. `set_current_cmd` refuses an
//!   index past the end or a mission of home alone, takes 0 as 1 and, on a stopped mission, moves
//!   to the next navigation command at or after the index.
//!
//! Part of the ArduPilot personality: imports as it does.

use mavlink::dialects::common::{
    MISSION_CURRENT_DATA, MavMessage, MavMissionResult, MavResult, MissionState,
};

use crate::codec::RawMissionItem;
use crate::stack::{CurrentAnswer, MissionRules, MissionStatus, SetCurrent};

/// The SITL's `num_commands_max`: ArduPilot's depends on the board's storage; this is the
/// SITL's choice, not a number read from the source.
pub const MAX_ITEMS: u16 = 700;

/// `MAV_CMD_NAV_LAST`: commands up to it are navigation commands (`AP_Mission::is_nav_cmd`).
const NAV_LAST: u16 = 95;

/// `LOCATION_ALT_MAX_M`, metres.
const ALT_MAX_M: f32 = 83_000.0;

/// ArduPilot's mission rules: home is item 0, no ids, its STATUSTEXTs.
pub fn rules() -> MissionRules {
    MissionRules {
        max_items: MAX_ITEMS,
        home_item: true,
        ids: false,
        texts: true,
    }
}

/// The commands `mavlink_int_to_mission_cmd`'s switch takes (as in the stored source read,
/// which may lag ArduPilot's newest).
/// 176 `MAV_CMD_DO_SET_MODE` is in the switch too (`cmd.p1 = packet.param1`). 83, 215-218,
/// 42702 and 42703 are ardupilotmega commands the crate's common dialect lacks: their items are
/// read by the wire layout (`codec::decode_with_items`) and taken all the same.
const KNOWN: [u16; 53] = [
    16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 92, 93, 112, 114, 115, 176, 177, 178, 179, 181, 182,
    183, 184, 189, 191, 201, 202, 203, 205, 206, 207, 218, 208, 210, 211, 222, 212, 83, 84, 85,
    3000, 194, 223, 94, 213, 42600, 215, 216, 217, 42702, 42703, 193, 1000,
];

/// `AP_Mission::stored_in_location`: the commands whose x, y, z and frame are checked and
/// stored as a location (NAV_RETURN_TO_LAUNCH, 20, is not one).
const WITH_LOCATION: [u16; 17] = [
    16, 17, 18, 19, 21, 22, 30, 31, 82, 92, 179, 189, 191, 201, 84, 85, 94,
];

/// Commands whose `x`, `y` (and `z`) `mission_cmd_to_mavlink_int` writes from their content
/// rather than a location: DIGICAM_CONFIGURE, DIGICAM_CONTROL, NAV_SCRIPT_TIME,
/// NAV_ATTITUDE_TIME, GIMBAL_MANAGER_PITCHYAW (kept as uploaded).
const XYZ_CONTENT: [u16; 5] = [202, 203, 42702, 42703, 1000];

/// Commands stored with their param1 in `cmd.p1` (a uint16) and sent back as param1 alone.
const P1_ONLY: [u16; 13] = [16, 22, 30, 82, 92, 176, 179, 201, 207, 208, 210, 212, 85];

/// Item `it` as `MissionItemProtocol_Waypoints::get_item` sends it back:
/// `AP_Mission::mission_cmd_to_mavlink_int` sets `autocontinue` 1 and `current` 0 (set by the
/// caller), params 0 but those its command stores, and the frame 0 but for a command
/// `stored_in_location`: GLOBAL_RELATIVE_ALT (3) for a relative altitude, GLOBAL_TERRAIN_ALT
/// (10) above terrain, else GLOBAL (0), never an `_INT` frame; the altitude as stored, in
/// centimetres (`packet.z * 100.0f` into an int32, then `* 0.01f`). A command without a
/// location comes back with x, y, z 0 (frame 0). Copter's storage: NAV_WAYPOINT keeps its
/// delay (param1) only. The content fields not named here keep the uploaded values (their
/// storage types were not modelled).
pub fn download_item(it: &RawMissionItem) -> RawMissionItem {
    let p = it.params;
    let u16_of = |v: f32| f32::from(v as u16);
    let ccw = |v: f32| if v < 0.0 { -1.0 } else { 1.0 };
    let flag = |v: f32| if v > 0.0 { 1.0 } else { 0.0 };
    let params = match it.command {
        c if P1_ONLY.contains(&c) => [u16_of(p[0]), 0.0, 0.0, 0.0],
        17 => [0.0, 0.0, u16_of(p[2].abs()) * ccw(p[2]), 0.0],
        18 => {
            let r = p[2].abs();
            let radius = if r <= 255.0 {
                f32::from(r as u8)
            } else {
                f32::from((r * 0.1).min(255.0) as u8) * 10.0
            };
            [
                f32::from(p[0].min(255.0) as u8),
                0.0,
                radius * ccw(p[2]),
                flag(p[3]),
            ]
        }
        19 => [u16_of(p[0]), 0.0, ccw(p[2]), flag(p[3])],
        // `loiter_ccw = is_negative(param4)` unless NaN; sent as -1 or 1.
        21 => [u16_of(p[0]), 0.0, 0.0, if p[3] < 0.0 { -1.0 } else { 1.0 }],
        31 => [0.0, u16_of(p[1].abs()) * ccw(p[1]), 0.0, flag(p[3])],
        20 | 84 | 189 | 191 => [0.0; 4],
        112 | 114 => [p[0], 0.0, 0.0, 0.0],
        177 | 181 | 183 => [p[0], p[1], 0.0, 0.0],
        178 | 182 | 205 | 83 => [p[0], p[1], p[2], 0.0],
        206 => [p[0], 0.0, p[2], 0.0],
        _ => p,
    };
    let (x, y, z, frame) = if WITH_LOCATION.contains(&it.command) {
        let cm = (it.z * 100.0) as i32;
        let frame = match it.frame {
            10 | 11 => 10,
            3 | 6 => 3,
            _ => 0,
        };
        (it.x, it.y, cm as f32 * 0.01, frame)
    } else if XYZ_CONTENT.contains(&it.command) {
        (it.x, it.y, it.z, 0)
    } else {
        (0, 0, 0.0, 0)
    };
    RawMissionItem {
        params,
        x,
        y,
        z,
        frame,
        ..*it
    }
}

/// `mavlink_int_to_mission_cmd` for one item.
pub fn check_item(it: &RawMissionItem) -> Result<(), MavMissionResult> {
    use MavMissionResult::*;
    let nan_ok: [bool; 4] = match it.command {
        16 | 21 | 22 | 84 => [false, false, false, true],
        85 => [false, false, true, true],
        _ => [false; 4],
    };
    let invalid = [
        MAV_MISSION_INVALID_PARAM1,
        MAV_MISSION_INVALID_PARAM2,
        MAV_MISSION_INVALID_PARAM3,
        MAV_MISSION_INVALID_PARAM4,
    ];
    for (k, p) in it.params.iter().enumerate() {
        if (p.is_nan() && !nan_ok[k]) || p.is_infinite() {
            return Err(invalid[k]);
        }
    }
    if it.command == 0 {
        return Err(MAV_MISSION_INVALID);
    }
    if !KNOWN.contains(&it.command) {
        return Err(MAV_MISSION_UNSUPPORTED);
    }
    if WITH_LOCATION.contains(&it.command) {
        if it.x.unsigned_abs() > 900_000_000 {
            return Err(MAV_MISSION_INVALID_PARAM5_X);
        }
        if it.y.unsigned_abs() > 1_800_000_000 {
            return Err(MAV_MISSION_INVALID_PARAM6_Y);
        }
        if it.z.is_nan() || it.z.abs() >= ALT_MAX_M {
            return Err(MAV_MISSION_INVALID_PARAM7);
        }
        // MISSION 2, GLOBAL 0, GLOBAL_INT 5, RELATIVE_ALT 3 and 6, TERRAIN_ALT 10 and 11.
        if !matches!(it.frame, 0 | 2 | 3 | 5 | 6 | 10 | 11) {
            return Err(MAV_MISSION_UNSUPPORTED_FRAME);
        }
    }
    Ok(())
}

/// MISSION_CURRENT as `send_mission_current` fills it (`count` includes home).
pub fn mission_current(m: &MissionStatus) -> MavMessage {
    let state = if m.count > 1 {
        MissionState::MISSION_STATE_NOT_STARTED
    } else {
        MissionState::MISSION_STATE_NO_MISSION
    };
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: m.seq,
        total: m.count.saturating_sub(1),
        mission_state: state,
        mission_mode: 0,
        mission_id: 0,
        fence_id: 0,
        rally_points_id: 0,
    })
}

/// `AP_Mission::set_current_cmd` on a stopped mission: the item it makes current.
fn set_current_cmd(index: u16, items: &[RawMissionItem]) -> Option<u16> {
    if usize::from(index) >= items.len() || items.len() == 1 {
        return None;
    }
    let from = usize::from(index.max(1));
    let nav = items[from..].iter().position(|it| it.command <= NAV_LAST)?;
    u16::try_from(from + nav).ok()
}

/// `handle_mission_set_current` and `handle_command_do_set_mission_current`.
pub fn set_current(req: SetCurrent, items: &[RawMissionItem], _current: u16) -> CurrentAnswer {
    let none = |result| CurrentAnswer {
        current: None,
        report: None,
        result,
        text: None,
    };
    match req {
        SetCurrent::Message(seq) => match set_current_cmd(seq, items) {
            Some(to) => CurrentAnswer {
                current: Some(to),
                // The seq as sent: some ground stations take it as the acknowledgement.
                report: Some(seq),
                result: MavResult::MAV_RESULT_ACCEPTED,
                text: None,
            },
            None => none(MavResult::MAV_RESULT_FAILED),
        },
        SetCurrent::Command(seq, _reset) => {
            // `(uint32_t)packet.param1`: a NaN or negative one is 0 in practice; the SITL
            // refuses anything not finite and non-negative as an invalid index.
            if !(seq.is_finite() && seq >= 0.0) || seq as usize >= items.len() {
                return none(MavResult::MAV_RESULT_DENIED);
            }
            match set_current_cmd(seq as u16, items) {
                Some(to) => CurrentAnswer {
                    current: Some(to),
                    report: Some(to),
                    result: MavResult::MAV_RESULT_ACCEPTED,
                    text: None,
                },
                None => none(MavResult::MAV_RESULT_FAILED),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(command: u16, frame: u8) -> RawMissionItem {
        RawMissionItem {
            params: [0.0; 4],
            x: 473_977_420,
            y: 85_455_940,
            z: 20.0,
            seq: 0,
            command,
            target_system: 1,
            target_component: 1,
            frame,
            mission_type: 0,
        }
    }

    #[test]
    fn ardupilot_checks_params_commands_locations_and_frames_as_mavlink_int_to_mission_cmd() {
        use MavMissionResult::*;
        let mut nan4 = item(16, 6);
        nan4.params[3] = f32::NAN;
        let mut nan1 = item(16, 6);
        nan1.params[0] = f32::NAN;
        let mut far = item(16, 6);
        far.x = 900_000_001;
        let mut high = item(16, 6);
        high.z = 90_000.0;
        for (it, want) in [
            (item(16, 6), Ok(())),
            (item(20, 0), Ok(())),
            (item(20, 6), Ok(())),
            (item(178, 2), Ok(())),
            (item(206, 2), Ok(())),
            (nan4, Ok(())),
            (nan1, Err(MAV_MISSION_INVALID_PARAM1)),
            (item(0, 6), Err(MAV_MISSION_INVALID)),
            (item(5003, 6), Err(MAV_MISSION_UNSUPPORTED)),
            (far, Err(MAV_MISSION_INVALID_PARAM5_X)),
            (high, Err(MAV_MISSION_INVALID_PARAM7)),
            (item(16, 1), Err(MAV_MISSION_UNSUPPORTED_FRAME)),
            // A DO command's frame is not looked at.
            (item(178, 1), Ok(())),
        ] {
            assert_eq!(check_item(&it), want, "{it:?}");
        }
    }

    #[test]
    fn ardupilot_takes_do_set_mode_and_checks_no_location_of_an_rtl() {
        assert_eq!(
            check_item(&item(176, 2)),
            Ok(()),
            "DO_SET_MODE is in the switch"
        );
        // RTL is not `stored_in_location`: its x, y, z and frame are not looked at.
        let mut rtl = item(20, 1);
        rtl.x = 950_000_000;
        rtl.z = f32::NAN;
        assert_eq!(check_item(&rtl), Ok(()));
        // The ardupilotmega-only commands are in the switch.
        for c in [83, 215, 216, 217, 218, 42702, 42703] {
            assert_eq!(check_item(&item(c, 2)), Ok(()), "{c}");
        }
    }

    #[test]
    fn ardupilot_set_current_moves_to_the_next_navigation_command() {
        let items = vec![item(16, 0), item(22, 6), item(178, 2), item(16, 6)];
        let a = set_current(SetCurrent::Command(2.0, 0.0), &items, 0);
        assert_eq!((a.current, a.report), (Some(3), Some(3)));
        let a = set_current(SetCurrent::Command(0.0, 0.0), &items, 0);
        assert_eq!(a.current, Some(1), "0 restarts at 1");
        let a = set_current(SetCurrent::Message(2), &items, 0);
        assert_eq!(
            (a.current, a.report),
            (Some(3), Some(2)),
            "reports the seq sent"
        );
        let a = set_current(SetCurrent::Command(4.0, 0.0), &items, 0);
        assert_eq!((a.current, a.result), (None, MavResult::MAV_RESULT_DENIED));
        let home = [item(16, 0)];
        let a = set_current(SetCurrent::Command(0.0, 0.0), &home, 0);
        assert_eq!(a.result, MavResult::MAV_RESULT_FAILED, "home alone");
        let a = set_current(SetCurrent::Message(9), &items, 0);
        assert_eq!((a.current, a.report), (None, None));
    }
}
