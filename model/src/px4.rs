//! PX4's custom flight modes, as HEARTBEAT's `custom_mode` carries them and MAV_CMD_DO_SET_MODE
//! sets them (param2 the main mode, param3 the sub mode), in one place for the daemon, the SITL
//! and the CLI. The numbers follow PX4-Autopilot's `src/modules/commander/px4_custom_mode.h`
//! (enums `PX4_CUSTOM_MAIN_MODE` and `PX4_CUSTOM_SUB_MODE_AUTO`); its union `px4_custom_mode`
//! puts a reserved `uint16_t` first, then the main mode byte, then the sub mode byte, so on the
//! (little-endian) wire `custom_mode = main << 16 | sub << 24`.

/// Main mode MANUAL.
pub const MAIN_MANUAL: u8 = 1;
/// Main mode ALTCTL (altitude control).
pub const MAIN_ALTCTL: u8 = 2;
/// Main mode POSCTL (position control).
pub const MAIN_POSCTL: u8 = 3;
/// Main mode AUTO; the sub mode says which (`SUB_AUTO_*`).
pub const MAIN_AUTO: u8 = 4;
/// Main mode ACRO.
pub const MAIN_ACRO: u8 = 5;
/// Main mode OFFBOARD: the companion's setpoint stream flies the vehicle.
pub const MAIN_OFFBOARD: u8 = 6;
/// Main mode STABILIZED.
pub const MAIN_STABILIZED: u8 = 7;

/// AUTO sub mode READY.
pub const SUB_AUTO_READY: u8 = 1;
/// AUTO sub mode TAKEOFF.
pub const SUB_AUTO_TAKEOFF: u8 = 2;
/// AUTO sub mode LOITER, which PX4's ground stations call HOLD.
pub const SUB_AUTO_LOITER: u8 = 3;
/// AUTO sub mode MISSION.
pub const SUB_AUTO_MISSION: u8 = 4;
/// AUTO sub mode RTL (return to launch).
pub const SUB_AUTO_RTL: u8 = 5;
/// AUTO sub mode LAND.
pub const SUB_AUTO_LAND: u8 = 6;
/// AUTO sub mode FOLLOW_TARGET (7 is retired, once RTGS).
pub const SUB_AUTO_FOLLOW_TARGET: u8 = 8;

/// The `custom_mode` of a main and a sub mode: `main << 16 | sub << 24`.
pub const fn custom_mode(main: u8, sub: u8) -> u32 {
    ((main as u32) << 16) | ((sub as u32) << 24)
}

/// OFFBOARD's `custom_mode` (`6 << 16`).
pub const OFFBOARD: u32 = custom_mode(MAIN_OFFBOARD, 0);
/// HOLD's `custom_mode`: AUTO with sub mode LOITER (`4 << 16 | 3 << 24`).
pub const HOLD: u32 = custom_mode(MAIN_AUTO, SUB_AUTO_LOITER);

/// The main mode byte of a `custom_mode`.
pub const fn main_mode(custom_mode: u32) -> u8 {
    (custom_mode >> 16) as u8
}

/// The sub mode byte of a `custom_mode`.
pub const fn sub_mode(custom_mode: u32) -> u8 {
    (custom_mode >> 24) as u8
}

/// The name PX4's ground stations show for a `custom_mode` (`OFFBOARD`, `HOLD`, `POSCTL`, ...);
/// `AUTO` for an AUTO sub mode not listed here, `-` for an unknown main mode. The reserved low
/// 16 bits are ignored, as PX4 does, and so is the sub mode outside AUTO.
pub fn mode_name(custom_mode: u32) -> &'static str {
    match main_mode(custom_mode) {
        MAIN_MANUAL => "MANUAL",
        MAIN_ALTCTL => "ALTCTL",
        MAIN_POSCTL => "POSCTL",
        MAIN_AUTO => match sub_mode(custom_mode) {
            SUB_AUTO_READY => "READY",
            SUB_AUTO_TAKEOFF => "TAKEOFF",
            SUB_AUTO_LOITER => "HOLD",
            SUB_AUTO_MISSION => "MISSION",
            SUB_AUTO_RTL => "RTL",
            SUB_AUTO_LAND => "LAND",
            SUB_AUTO_FOLLOW_TARGET => "FOLLOW_TARGET",
            _ => "AUTO",
        },
        MAIN_ACRO => "ACRO",
        MAIN_OFFBOARD => "OFFBOARD",
        MAIN_STABILIZED => "STABILIZED",
        _ => "-",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offboard_and_hold_are_px4s_numbers() {
        assert_eq!(OFFBOARD, 6 << 16);
        assert_eq!(HOLD, (4 << 16) | (3 << 24));
        assert_eq!(custom_mode(MAIN_POSCTL, 0), 0x0003_0000);
        assert_eq!(custom_mode(MAIN_AUTO, SUB_AUTO_MISSION), 0x0404_0000);
    }

    #[test]
    fn the_bytes_round_trip() {
        for main in [MAIN_MANUAL, MAIN_AUTO, MAIN_OFFBOARD, 255] {
            for sub in [0, SUB_AUTO_LOITER, 255] {
                let m = custom_mode(main, sub);
                assert_eq!((main_mode(m), sub_mode(m)), (main, sub));
            }
        }
    }

    #[test]
    fn modes_are_named_like_the_ground_stations() {
        assert_eq!(mode_name(OFFBOARD), "OFFBOARD");
        assert_eq!(mode_name(HOLD), "HOLD");
        assert_eq!(mode_name(custom_mode(MAIN_POSCTL, 0)), "POSCTL");
        assert_eq!(mode_name(custom_mode(MAIN_AUTO, SUB_AUTO_RTL)), "RTL");
        assert_eq!(mode_name(custom_mode(MAIN_AUTO, SUB_AUTO_LAND)), "LAND");
        assert_eq!(mode_name(custom_mode(MAIN_AUTO, 0)), "AUTO");
        assert_eq!(mode_name(OFFBOARD | 0xffff), "OFFBOARD");
        assert_eq!(mode_name(0), "-");
        assert_eq!(mode_name(custom_mode(42, 0)), "-");
    }
}
