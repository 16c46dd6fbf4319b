//! The MAV_CMD numbers a mission holds, by what skylane does with them: the ones it flies, the
//! ones that change nothing about where the vehicle goes or in what order (listed as "not
//! performed"), and, by elimination, every other one, which refuses the whole mission (an
//! unknown command is never taken as harmless). Numbers and names from MAVLink's
//! `common.xml` and `ardupilotmega.xml`.

/// MAV_CMD_NAV_WAYPOINT.
pub const NAV_WAYPOINT: u16 = 16;
/// MAV_CMD_NAV_LOITER_UNLIM.
pub const NAV_LOITER_UNLIM: u16 = 17;
/// MAV_CMD_NAV_LOITER_TIME.
pub const NAV_LOITER_TIME: u16 = 19;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
/// MAV_CMD_NAV_LAND.
pub const NAV_LAND: u16 = 21;
/// MAV_CMD_NAV_TAKEOFF.
pub const NAV_TAKEOFF: u16 = 22;
/// MAV_CMD_DO_CHANGE_SPEED.
pub const DO_CHANGE_SPEED: u16 = 178;

/// Commands that neither move the vehicle nor change the order of the items (camera, gimbal,
/// servo, relay, region of interest, ...): a mission holding them is flown and they are said
/// to be "not performed".
const HARMLESS: &[(u16, &str)] = &[
    (80, "NAV_ROI"),
    (112, "CONDITION_DELAY"),
    (114, "CONDITION_DISTANCE"),
    (115, "CONDITION_YAW"),
    (181, "DO_SET_RELAY"),
    (182, "DO_REPEAT_RELAY"),
    (183, "DO_SET_SERVO"),
    (184, "DO_REPEAT_SERVO"),
    (187, "DO_SET_ACTUATOR"),
    (195, "DO_SET_ROI_LOCATION"),
    (196, "DO_SET_ROI_WPNEXT_OFFSET"),
    (197, "DO_SET_ROI_NONE"),
    (198, "DO_SET_ROI_SYSID"),
    (200, "DO_CONTROL_VIDEO"),
    (201, "DO_SET_ROI"),
    (202, "DO_DIGICAM_CONFIGURE"),
    (203, "DO_DIGICAM_CONTROL"),
    (204, "DO_MOUNT_CONFIGURE"),
    (205, "DO_MOUNT_CONTROL"),
    (206, "DO_SET_CAM_TRIGG_DIST"),
    (211, "DO_GRIPPER"),
    (214, "DO_SET_CAM_TRIGG_INTERVAL"),
    (218, "DO_AUX_FUNCTION"),
    (530, "SET_CAMERA_MODE"),
    (531, "SET_CAMERA_ZOOM"),
    (532, "SET_CAMERA_FOCUS"),
    (1000, "DO_GIMBAL_MANAGER_PITCHYAW"),
    (1001, "DO_GIMBAL_MANAGER_CONFIGURE"),
    (2000, "IMAGE_START_CAPTURE"),
    (2001, "IMAGE_STOP_CAPTURE"),
    (2003, "DO_TRIGGER_CONTROL"),
    (2500, "VIDEO_START_CAPTURE"),
    (2501, "VIDEO_STOP_CAPTURE"),
];

/// Commands that change where the vehicle goes or the order of the items, named so the
/// refusal says which; any number in neither list refuses as well, by its number.
const REFUSED: &[(u16, &str)] = &[
    (18, "NAV_LOITER_TURNS"),
    (23, "NAV_LAND_LOCAL"),
    (24, "NAV_TAKEOFF_LOCAL"),
    (30, "NAV_CONTINUE_AND_CHANGE_ALT"),
    (31, "NAV_LOITER_TO_ALT"),
    (82, "NAV_SPLINE_WAYPOINT"),
    (84, "NAV_VTOL_TAKEOFF"),
    (85, "NAV_VTOL_LAND"),
    (92, "NAV_GUIDED_ENABLE"),
    (93, "NAV_DELAY"),
    (94, "NAV_PAYLOAD_PLACE"),
    (176, "DO_SET_MODE"),
    (177, "DO_JUMP"),
    (179, "DO_SET_HOME"),
    (186, "DO_CHANGE_ALTITUDE"),
    (189, "DO_LAND_START"),
    (191, "DO_GO_AROUND"),
    (192, "DO_REPOSITION"),
    (193, "DO_PAUSE_CONTINUE"),
    (207, "DO_FENCE_ENABLE"),
    (208, "DO_PARACHUTE"),
    (600, "JUMP_TAG"),
    (601, "DO_JUMP_TAG"),
    (3000, "DO_VTOL_TRANSITION"),
];

/// What skylane does with one command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Flown (a waypoint, loiter, take-off, landing, return, speed change).
    Flown,
    /// Changes nothing about the route: listed as not performed.
    Harmless,
    /// Changes the route or the order, or is unknown: the mission is refused.
    Refused,
}

/// What skylane does with command `cmd`.
pub fn kind(cmd: u16) -> Kind {
    match cmd {
        NAV_WAYPOINT | NAV_LOITER_UNLIM | NAV_LOITER_TIME | NAV_RETURN_TO_LAUNCH | NAV_LAND
        | NAV_TAKEOFF | DO_CHANGE_SPEED => Kind::Flown,
        _ if HARMLESS.iter().any(|(n, _)| *n == cmd) => Kind::Harmless,
        _ => Kind::Refused,
    }
}

/// The command's MAVLink name without `MAV_CMD_` (`DO_JUMP`), or `command N` if unknown here.
pub fn name(cmd: u16) -> String {
    let flown = [
        (NAV_WAYPOINT, "NAV_WAYPOINT"),
        (NAV_LOITER_UNLIM, "NAV_LOITER_UNLIM"),
        (NAV_LOITER_TIME, "NAV_LOITER_TIME"),
        (NAV_RETURN_TO_LAUNCH, "NAV_RETURN_TO_LAUNCH"),
        (NAV_LAND, "NAV_LAND"),
        (NAV_TAKEOFF, "NAV_TAKEOFF"),
        (DO_CHANGE_SPEED, "DO_CHANGE_SPEED"),
    ];
    flown
        .iter()
        .chain(HARMLESS)
        .chain(REFUSED)
        .find(|(n, _)| *n == cmd)
        .map_or_else(|| format!("command {cmd}"), |(_, s)| (*s).to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn route_changing_and_unknown_commands_refuse_camera_and_servo_do_not() {
        assert_eq!(kind(NAV_WAYPOINT), Kind::Flown);
        assert_eq!(kind(206), Kind::Harmless);
        assert_eq!(kind(183), Kind::Harmless);
        assert_eq!(kind(177), Kind::Refused, "DO_JUMP");
        assert_eq!(kind(192), Kind::Refused, "DO_REPOSITION");
        assert_eq!(kind(189), Kind::Refused, "DO_LAND_START");
        assert_eq!(kind(95), Kind::Refused, "an unknown NAV command");
        assert_eq!(kind(40000), Kind::Refused, "an unknown number");
        assert_eq!(name(206), "DO_SET_CAM_TRIGG_DIST");
        assert_eq!(name(177), "DO_JUMP");
        assert_eq!(name(95), "command 95");
    }
}
