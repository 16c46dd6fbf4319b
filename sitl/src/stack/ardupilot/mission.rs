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
const KNOWN: [u16; 52] = [
    16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 92, 93, 112, 114, 115, 177, 178, 179, 181, 182, 183,
    184, 189, 191, 201, 202, 203, 205, 206, 207, 218, 208, 210, 211, 222, 212, 83, 84, 85, 3000,
    194, 223, 94, 213, 42600, 215, 216, 217, 42702, 42703, 193, 1000,
];

/// Commands whose x, y, z and frame are checked as a location: the SITL's reading of which
/// commands `AP_Mission::stored_in_location` names (that function was not in the source read).
const WITH_LOCATION: [u16; 18] = [
    16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 92, 179, 189, 191, 201, 84, 85, 94,
];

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
