//! PX4's mission (`mission_type` MISSION), read from `src/modules/mavlink/mavlink_mission.cpp`
//! (`MavlinkMissionManager`) and `src/modules/navigator/navigator_main.cpp`:
//! - upload: a MISSION_COUNT above `MAX_COUNT` is refused with MAV_MISSION_NO_SPACE
//!   (`handle_mission_count`; `NUM_MISSIONS_SUPPORTED`, 2000 on a flight controller,
//!   `src/modules/navigator/navigation.h`); each item goes through `parse_mavlink_mission_item`
//!   (global frames: NAV and ROI commands with a position; `MAV_FRAME_MISSION`: the listed DO and
//!   CONDITION commands; other frames MAV_MISSION_UNSUPPORTED_FRAME, other commands
//!   MAV_MISSION_UNSUPPORTED, a NAV_ROI / DO_SET_ROI of another mode MAV_MISSION_INVALID_PARAM1)
//!   and `handle_mission_item_both` (fence and rally commands in a mission: MAV_MISSION_ERROR);
//! - the mission id is a CRC-32 chained over the items (`crc32_for_mission_item`), taken only
//!   when it differs from the stored one; 0 with no mission;
//! - MISSION_CURRENT (`send_mission_current`): `total` the count or `UINT16_MAX` without a
//!   mission, `mission_id`, `fence_id`, `mission_state` from `get_mission_state` (UNKNOWN without
//!   a mission result, NOT_STARTED before an item is reached: the SITL flies no AUTO mission),
//!   `mission_mode` not set (0); at 1 Hz (`_slow_rate_limiter{1000 * 1000}`);
//! - MISSION_SET_CURRENT (`handle_mission_set_current`): a seq in the list becomes current, else
//!   the critical STATUSTEXT "WPM: WP CURR CMD: Not in list"; no acknowledgement;
//! - MAV_CMD_DO_SET_MISSION_CURRENT (`Navigator::run`): param1 finite and at least -1 (-1 keeps
//!   the current item), param2 0 or 1, else DENIED; an item outside the mission (or none) FAILED.
//!
//! Part of the PX4 personality: imports as it does.

use mavlink::dialects::common::{
    MISSION_CURRENT_DATA, MavMessage, MavMissionResult, MavResult, MavSeverity, MissionState,
};

use crate::codec::RawMissionItem;
use crate::stack::{CurrentAnswer, MissionRules, MissionStatus, SetCurrent};

/// `NUM_MISSIONS_SUPPORTED` on a flight controller (`navigation.h`, not the POSIX build's).
pub const MAX_ITEMS: u16 = 2000;

/// PX4's mission rules: ids, no home item, 2000 items.
pub fn rules() -> MissionRules {
    MissionRules {
        max_items: MAX_ITEMS,
        home_item: false,
        ids: true,
        texts: false,
    }
}

// MAV_FRAME numbers (`parse_mavlink_mission_item` reads the frame as a number).
const GLOBAL: u8 = 0;
const MISSION: u8 = 2;
const GLOBAL_RELATIVE_ALT: u8 = 3;
const GLOBAL_INT: u8 = 5;
const GLOBAL_RELATIVE_ALT_INT: u8 = 6;

/// Commands `parse_mavlink_mission_item` takes with a global position.
const WITH_POSITION: [u16; 14] = [
    16,   // NAV_WAYPOINT
    17,   // NAV_LOITER_UNLIM
    19,   // NAV_LOITER_TIME
    21,   // NAV_LAND
    22,   // NAV_TAKEOFF
    31,   // NAV_LOITER_TO_ALT
    195,  // DO_SET_ROI_LOCATION
    84,   // NAV_VTOL_TAKEOFF
    85,   // NAV_VTOL_LAND
    4501, // CONDITION_GATE
    5000, // NAV_FENCE_RETURN_POINT
    5001, // NAV_FENCE_POLYGON_VERTEX_INCLUSION
    5002, // NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    5100, // NAV_RALLY_POINT
];

/// The fence circles, also taken with a global position (then refused in a mission).
const CIRCLES: [u16; 2] = [5003, 5004];

/// Commands `parse_mavlink_mission_item` takes in `MAV_FRAME_MISSION` (besides DO_JUMP and the
/// ROI modes).
const WITHOUT_POSITION: [u16; 31] = [
    177,   // DO_JUMP
    42600, // DO_WINCH
    211,   // DO_GRIPPER
    178,   // DO_CHANGE_SPEED
    179,   // DO_SET_HOME
    189,   // DO_LAND_START
    2003,  // DO_TRIGGER_CONTROL
    203,   // DO_DIGICAM_CONTROL
    204,   // DO_MOUNT_CONFIGURE
    205,   // DO_MOUNT_CONTROL
    1000,  // DO_GIMBAL_MANAGER_PITCHYAW
    532,   // SET_CAMERA_FOCUS
    1001,  // DO_GIMBAL_MANAGER_CONFIGURE
    2000,  // IMAGE_START_CAPTURE
    2001,  // IMAGE_STOP_CAPTURE
    2500,  // VIDEO_START_CAPTURE
    2501,  // VIDEO_STOP_CAPTURE
    200,   // DO_CONTROL_VIDEO
    206,   // DO_SET_CAM_TRIGG_DIST
    260,   // OBLIQUE_SURVEY
    214,   // DO_SET_CAM_TRIGG_INTERVAL
    530,   // SET_CAMERA_MODE
    534,   // SET_CAMERA_SOURCE
    3000,  // DO_VTOL_TRANSITION
    93,    // NAV_DELAY
    20,    // NAV_RETURN_TO_LAUNCH
    196,   // DO_SET_ROI_WPNEXT_OFFSET
    197,   // DO_SET_ROI_NONE
    112,   // CONDITION_DELAY
    114,   // CONDITION_DISTANCE
    187,   // DO_SET_ACTUATOR
];

/// NAV_ROI and DO_SET_ROI: taken by their mode (param1).
const ROI: [u16; 2] = [80, 201];

/// Fence and rally commands: parsed, then refused in a mission (`handle_mission_item_both`).
const NOT_IN_A_MISSION: [u16; 5] = [5001, 5002, 5003, 5004, 5100];

/// `parse_mavlink_mission_item` and `handle_mission_item_both` for one item.
pub fn check_item(it: &RawMissionItem) -> Result<(), MavMissionResult> {
    let global = matches!(
        it.frame,
        GLOBAL | GLOBAL_RELATIVE_ALT | GLOBAL_INT | GLOBAL_RELATIVE_ALT_INT
    );
    let roi_mode = it.params[0] as i32;
    if global {
        if ROI.contains(&it.command) {
            // MAV_ROI_NONE 0, MAV_ROI_LOCATION 3.
            if roi_mode != 0 && roi_mode != 3 {
                return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1);
            }
        } else if !WITH_POSITION.contains(&it.command) && !CIRCLES.contains(&it.command) {
            return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
        }
    } else if it.frame == MISSION {
        if ROI.contains(&it.command) {
            // MAV_ROI_NONE 0, MAV_ROI_WPNEXT 1, MAV_ROI_WPINDEX 2.
            if !(0..=2).contains(&roi_mode) {
                return Err(MavMissionResult::MAV_MISSION_INVALID_PARAM1);
            }
        } else if !WITHOUT_POSITION.contains(&it.command) {
            return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED);
        }
    } else {
        return Err(MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
    }
    if NOT_IN_A_MISSION.contains(&it.command) {
        return Err(MavMissionResult::MAV_MISSION_ERROR);
    }
    Ok(())
}

/// Item `it` (uploaded with `autocontinue`) as `send_mission_item` sends it back in int mode
/// after `parse_mavlink_mission_item` stored it and `format_mavlink_mission_item` wrote it:
/// a global item's frame from `altitude_is_relative` (GLOBAL_RELATIVE_ALT_INT 6 or GLOBAL_INT
/// 5, whichever global frame was uploaded), its params zero but those its command keeps
/// (NAV_WAYPOINT 1, 2, 4; LOITER_UNLIM 3, 4; LOITER_TIME 1, 2 and 4 as flags, 3; LAND 2, 4;
/// TAKEOFF and the VTOL ones 4; LOITER_TO_ALT 1 and 4 as flags, 2), a yaw (param4) through
/// `wrap_2pi(radians())` and back to degrees; a MISSION-frame item's params, x, y, z as
/// uploaded (DO_JUMP's 1 and 2 as the integers it keeps); NAV_ROI (80) stored and sent as
/// DO_SET_ROI (201); autocontinue as uploaded. `current` is set by the caller.
pub fn download_item(it: &RawMissionItem) -> RawMissionItem {
    let command = if ROI.contains(&it.command) {
        201
    } else {
        it.command
    };
    let p = it.params;
    if it.frame == MISSION {
        let mut params = p;
        if it.command == 177 {
            // `do_jump_mission_index` (int16) and `do_jump_repeat_count` (uint16).
            params[0] = f32::from(p[0] as i16);
            params[1] = f32::from(p[1] as u16);
        }
        return RawMissionItem {
            params,
            command,
            ..*it
        };
    }
    let relative = matches!(it.frame, GLOBAL_RELATIVE_ALT | GLOBAL_RELATIVE_ALT_INT);
    let flag = |v: f32| if v > 0.0 { 1.0 } else { 0.0 };
    let params = match it.command {
        16 => [p[0], p[1], 0.0, yaw(p[3])],
        17 => [0.0, 0.0, p[2], yaw(p[3])],
        19 => [p[0], flag(p[1]), p[2], flag(p[3])],
        21 => [0.0, p[1], 0.0, yaw(p[3])],
        22 | 84 | 85 => [0.0, 0.0, 0.0, yaw(p[3])],
        31 => [flag(p[0]), p[1], 0.0, flag(p[3])],
        _ => [0.0; 4],
    };
    RawMissionItem {
        params,
        command,
        frame: if relative {
            GLOBAL_RELATIVE_ALT_INT
        } else {
            GLOBAL_INT
        },
        ..*it
    }
}

/// A yaw in degrees as PX4 keeps it (`wrap_2pi(math::radians())`) and reports it
/// (`math::degrees`): in [0, 360); a NaN stays NaN.
fn yaw(deg: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let r = deg.to_radians();
    let wrapped = if (0.0..two_pi).contains(&r) {
        r
    } else {
        r - two_pi * (r / two_pi).floor()
    };
    wrapped.to_degrees()
}

/// MISSION_CURRENT as `send_mission_current` fills it.
pub fn mission_current(m: &MissionStatus) -> MavMessage {
    let state = if m.count == 0 {
        MissionState::MISSION_STATE_UNKNOWN
    } else {
        MissionState::MISSION_STATE_NOT_STARTED
    };
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: m.seq,
        total: if m.count > 0 { m.count } else { u16::MAX },
        mission_state: state,
        mission_mode: 0,
        mission_id: m.mission_id,
        fence_id: m.fence_id,
        rally_points_id: 0,
    })
}

/// `handle_mission_set_current` and `Navigator::run`'s DO_SET_MISSION_CURRENT.
pub fn set_current(req: SetCurrent, items: &[RawMissionItem], current: u16) -> CurrentAnswer {
    let n = items.len();
    match req {
        SetCurrent::Message(seq) if usize::from(seq) < n => CurrentAnswer {
            current: Some(seq),
            report: Some(seq),
            result: MavResult::MAV_RESULT_ACCEPTED,
            text: None,
        },
        SetCurrent::Message(_) => CurrentAnswer {
            current: None,
            report: None,
            result: MavResult::MAV_RESULT_DENIED,
            text: Some((
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "WPM: WP CURR CMD: Not in list",
            )),
        },
        SetCurrent::Command(seq, reset) => {
            let reset_ok = reset.is_finite() && (reset == 0.0 || reset == 1.0);
            let refused = |result| CurrentAnswer {
                current: None,
                report: None,
                result,
                text: None,
            };
            if !(seq.is_finite() && seq >= -1.0 && reset_ok) {
                return refused(MavResult::MAV_RESULT_DENIED);
            }
            let to = if seq < 0.0 { current } else { seq as u16 };
            if seq >= 65_536.0 || usize::from(to) >= n {
                return refused(MavResult::MAV_RESULT_FAILED);
            }
            CurrentAnswer {
                current: Some(to),
                report: Some(to),
                result: MavResult::MAV_RESULT_ACCEPTED,
                text: None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(command: u16, frame: u8, p1: f32) -> RawMissionItem {
        RawMissionItem {
            params: [p1, 0.0, 0.0, 0.0],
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
    fn px4_takes_the_frames_and_commands_parse_mavlink_mission_item_knows() {
        use MavMissionResult::*;
        for (it, want) in [
            (item(16, GLOBAL_RELATIVE_ALT_INT, 0.0), Ok(())),
            (item(22, GLOBAL_INT, 0.0), Ok(())),
            (item(20, MISSION, 0.0), Ok(())),
            (item(206, MISSION, 25.0), Ok(())),
            // RTL with a position frame: not in the global switch.
            (
                item(20, GLOBAL_RELATIVE_ALT_INT, 0.0),
                Err(MAV_MISSION_UNSUPPORTED),
            ),
            (item(16, 1, 0.0), Err(MAV_MISSION_UNSUPPORTED_FRAME)),
            (item(16, 10, 0.0), Err(MAV_MISSION_UNSUPPORTED_FRAME)),
            (item(201, GLOBAL, 3.0), Ok(())),
            (item(201, GLOBAL, 2.0), Err(MAV_MISSION_INVALID_PARAM1)),
            (item(201, MISSION, 2.0), Ok(())),
            (item(5003, GLOBAL_INT, 30.0), Err(MAV_MISSION_ERROR)),
            (item(5100, GLOBAL_INT, 0.0), Err(MAV_MISSION_ERROR)),
            (item(183, MISSION, 0.0), Err(MAV_MISSION_UNSUPPORTED)),
        ] {
            assert_eq!(check_item(&it), want, "{it:?}");
        }
    }

    #[test]
    fn px4_set_current_refuses_out_of_range_items() {
        let items = vec![item(22, GLOBAL_INT, 0.0), item(16, GLOBAL_INT, 0.0)];
        let a = set_current(SetCurrent::Command(1.0, 0.0), &items, 0);
        assert_eq!(
            (a.current, a.result),
            (Some(1), MavResult::MAV_RESULT_ACCEPTED)
        );
        let a = set_current(SetCurrent::Command(-1.0, 0.0), &items, 1);
        assert_eq!(a.current, Some(1), "-1 keeps the current item");
        for (seq, reset, want) in [
            (2.0, 0.0, MavResult::MAV_RESULT_FAILED),
            (f32::NAN, 0.0, MavResult::MAV_RESULT_DENIED),
            (-2.0, 0.0, MavResult::MAV_RESULT_DENIED),
            (1.0, 0.5, MavResult::MAV_RESULT_DENIED),
            (1e9, 0.0, MavResult::MAV_RESULT_FAILED),
        ] {
            let a = set_current(SetCurrent::Command(seq, reset), &items, 0);
            assert_eq!((a.current, a.result), (None, want), "{seq} {reset}");
        }
        let a = set_current(SetCurrent::Message(5), &items, 0);
        assert_eq!((a.current, a.report), (None, None));
        assert!(a.text.is_some());
        assert_eq!(
            set_current(SetCurrent::Command(0.0, 0.0), &[], 0).result,
            MavResult::MAV_RESULT_FAILED,
            "no mission"
        );
    }
}
