//! Which flight stack flies the vehicle, and what that stack needs from us: the mode that hands
//! control to a companion, how to ask for it, and the names its ground stations show. Detected
//! from the autopilot's HEARTBEAT (`autopilot`, `type`), or forced by `mavlink.autopilot`.
//! Never a mode number from another stack's table.
//!
//! Sources (read in the firmware, see ARCHITECTURE.md "Autopilots"):
//! - PX4: `src/modules/commander/px4_custom_mode.h` (`custom_mode = main << 16 | sub << 24`);
//!   `Commander::handle_command`, `VEHICLE_CMD_DO_SET_MODE`: param1 base mode, param2 main
//!   mode, param3 sub mode, each a byte.
//! - ArduCopter: `ArduCopter/mode.h`, `enum class Number` (GUIDED = 4); ArduPlane:
//!   `ArduPlane/mode.h`, `enum Number` (GUIDED = 15). `GCS_MAVLINK::_set_mode_common`: a
//!   DO_SET_MODE with `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` in param1 sets mode param2.

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};
use serde::{Deserialize, Serialize};
use skylane_model::px4;

/// `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`, DO_SET_MODE's param1 on both stacks.
const CUSTOM_MODE_ENABLED: f32 = 1.0;

/// ArduCopter's GUIDED (`ArduCopter/mode.h`).
pub const COPTER_GUIDED: u32 = 4;
/// ArduPlane's GUIDED (`ArduPlane/mode.h`).
pub const PLANE_GUIDED: u32 = 15;

/// What `mavlink.autopilot` (and `skylane run --autopilot`) asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutopilotChoice {
    /// From the autopilot's HEARTBEAT.
    #[default]
    Auto,
    /// PX4, whatever the HEARTBEAT says.
    Px4,
    /// ArduPilot, whatever the HEARTBEAT says.
    Ardupilot,
}

impl AutopilotChoice {
    /// The name as the config and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            AutopilotChoice::Auto => "auto",
            AutopilotChoice::Px4 => "px4",
            AutopilotChoice::Ardupilot => "ardupilot",
        }
    }
}

/// A flight stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stack {
    /// PX4 (HEARTBEAT autopilot 12).
    Px4,
    /// ArduPilot (HEARTBEAT autopilot 3).
    ArduPilot,
}

/// The controller class of the airframe, from HEARTBEAT `type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Airframe {
    /// Multirotors and helicopters (and a PX4 VTOL until the profile says which way it is
    /// flown: see [`Dialect::vtol`]).
    Copter,
    /// Fixed-wing aeroplanes.
    Plane,
}

/// A stack flying an airframe: the rules skylane follows with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dialect {
    /// The stack.
    pub stack: Stack,
    /// The airframe.
    pub airframe: Airframe,
    /// A PX4 VTOL: flown as the profile's airframe, and only in the `vtol_state` that airframe
    /// flies in ([`super::vtol`]).
    pub vtol: bool,
}

/// What a setpoint carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetpointKind {
    /// Acceleration only (type mask 3135).
    Acceleration,
    /// Position, velocity and acceleration (type mask 3072).
    Track,
    /// A point ahead on the reference, as `MAV_CMD_DO_REPOSITION` in latitude and longitude
    /// (ArduPlane's GUIDED flies straight to it and would circle it, so it is kept ahead).
    Carrot,
}

impl SetpointKind {
    /// The kind an airframe's controller flies.
    pub fn of(airframe: Airframe) -> Self {
        match airframe {
            Airframe::Copter => SetpointKind::Acceleration,
            Airframe::Plane => SetpointKind::Track,
        }
    }
}

/// What a HEARTBEAT says of the vehicle: its `autopilot` and `type`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Identity {
    /// HEARTBEAT `autopilot`.
    pub autopilot: MavAutopilot,
    /// HEARTBEAT `type`.
    pub mav_type: MavType,
}

/// Why skylane will not engage a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    /// HEARTBEAT `autopilot` is neither PX4 nor ArduPilot (and `mavlink.autopilot` is auto).
    Autopilot(MavAutopilot),
    /// HEARTBEAT `type` is not an airframe skylane flies on that stack.
    Airframe(Stack, MavType),
    /// A fixed-wing that is not flying (disarmed): skylane does not take a plane off.
    NotFlying(Dialect),
    /// The vehicle is not the airframe the profile describes (`true`: the profile is a
    /// fixed-wing).
    Profile(Dialect, bool),
    /// An ArduCopter take-off that would not climb [`super::MIN_TAKEOFF_M`] above where the
    /// vehicle is, measured above the autopilot's home (home locked above it, or a plan's
    /// altitude at or below it): `Mode::do_user_takeoff` would refuse it.
    TakeoffTooLow,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Refusal::Autopilot(a) => write!(
                f,
                "autopilot {} ({a:?}) is neither PX4 nor ArduPilot; set mavlink.autopilot if it \
                 is one of them",
                a as u32
            ),
            Refusal::Airframe(stack, t) => write!(
                f,
                "vehicle type {} ({t:?}) is not an airframe skylane flies on {} (multirotor, \
                 helicopter{} or fixed-wing)",
                t as u32,
                stack_name(stack),
                if stack == Stack::Px4 { ", VTOL" } else { "" }
            ),
            Refusal::NotFlying(d) => write!(
                f,
                "the {} is not flying (disarmed); take off in TAKEOFF or AUTO first, skylane \
                 does not take off a fixed-wing",
                d.name()
            ),
            Refusal::TakeoffTooLow => write!(
                f,
                "the take-off would not climb {} m above where the copter is, measured above \
                 the autopilot's home (ArduCopter refuses a take-off downwards: is home locked \
                 above it?)",
                super::MIN_TAKEOFF_M
            ),
            Refusal::Profile(d, fixed_wing) => write!(
                f,
                "the vehicle is a {} but the profile is a {}; set vehicle.profile to match",
                d.name(),
                if fixed_wing {
                    "fixed-wing"
                } else {
                    "multicopter"
                }
            ),
        }
    }
}

/// The dialect of a vehicle that says `id`, as `choice` asks, or why skylane will not engage
/// it (an unknown stack or airframe). Allocates nothing.
pub fn detect(choice: AutopilotChoice, id: Identity) -> Result<Dialect, Refusal> {
    let stack = stack_of(choice, id.autopilot).ok_or(Refusal::Autopilot(id.autopilot))?;
    use MavType::*;
    let airframe = match id.mav_type {
        MAV_TYPE_QUADROTOR
        | MAV_TYPE_HEXAROTOR
        | MAV_TYPE_OCTOROTOR
        | MAV_TYPE_TRICOPTER
        | MAV_TYPE_COAXIAL
        | MAV_TYPE_HELICOPTER
        | MAV_TYPE_DODECAROTOR
        | MAV_TYPE_DECAROTOR
        | MAV_TYPE_GENERIC_MULTIROTOR => Airframe::Copter,
        t if stack == Stack::Px4 && is_vtol(t) => Airframe::Copter,
        MAV_TYPE_FIXED_WING => Airframe::Plane,
        other => return Err(Refusal::Airframe(stack, other)),
    };
    let vtol = stack == Stack::Px4 && is_vtol(id.mav_type);
    Ok(Dialect {
        stack,
        airframe,
        vtol,
    })
}

/// True for HEARTBEAT types of a VTOL.
pub fn is_vtol(t: MavType) -> bool {
    use MavType::*;
    matches!(
        t,
        MAV_TYPE_VTOL_TAILSITTER_DUOROTOR
            | MAV_TYPE_VTOL_TAILSITTER_QUADROTOR
            | MAV_TYPE_VTOL_TILTROTOR
            | MAV_TYPE_VTOL_FIXEDROTOR
            | MAV_TYPE_VTOL_TAILSITTER
            | MAV_TYPE_VTOL_TILTWING
    )
}

/// The stack `choice` names, or that HEARTBEAT `autopilot` says (`None`: neither PX4 nor
/// ArduPilot).
pub fn stack_of(choice: AutopilotChoice, autopilot: MavAutopilot) -> Option<Stack> {
    match (choice, autopilot) {
        (AutopilotChoice::Px4, _) | (AutopilotChoice::Auto, MavAutopilot::MAV_AUTOPILOT_PX4) => {
            Some(Stack::Px4)
        }
        (AutopilotChoice::Ardupilot, _)
        | (AutopilotChoice::Auto, MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA) => {
            Some(Stack::ArduPilot)
        }
        (AutopilotChoice::Auto, _) => None,
    }
}

fn stack_name(stack: Stack) -> &'static str {
    match stack {
        Stack::Px4 => "PX4",
        Stack::ArduPilot => "ArduPilot",
    }
}

impl Dialect {
    /// The name users know it by: `PX4 multicopter`, `PX4 fixed-wing`, `ArduCopter`,
    /// `ArduPlane`.
    pub fn name(&self) -> &'static str {
        if self.vtol {
            return "PX4 VTOL";
        }
        match (self.stack, self.airframe) {
            (Stack::Px4, Airframe::Copter) => "PX4 multicopter",
            (Stack::Px4, Airframe::Plane) => "PX4 fixed-wing",
            (Stack::ArduPilot, Airframe::Copter) => "ArduCopter",
            (Stack::ArduPilot, Airframe::Plane) => "ArduPlane",
        }
    }

    /// The mode in which the stack flies a companion's setpoints: `OFFBOARD` or `GUIDED`.
    pub fn control_mode_name(&self) -> &'static str {
        match self.stack {
            Stack::Px4 => "OFFBOARD",
            Stack::ArduPilot => "GUIDED",
        }
    }

    /// True when `custom_mode` is that mode (PX4 ignores the reserved low 16 bits and, outside
    /// AUTO, the sub mode).
    pub fn in_control(&self, custom_mode: u32) -> bool {
        match (self.stack, self.airframe) {
            (Stack::Px4, _) => px4::main_mode(custom_mode) == px4::MAIN_OFFBOARD,
            (Stack::ArduPilot, Airframe::Copter) => custom_mode == COPTER_GUIDED,
            (Stack::ArduPilot, Airframe::Plane) => custom_mode == PLANE_GUIDED,
        }
    }

    /// True when skylane must command the take-off of a vehicle it armed on the ground:
    /// ArduCopter ignores setpoints while landed and needs `MAV_CMD_NAV_TAKEOFF` in GUIDED
    /// (`ModeGuided::do_user_takeoff_start`); PX4 takes off from an upward acceleration.
    pub fn takes_off_by_command(&self) -> bool {
        matches!(
            (self.stack, self.airframe),
            (Stack::ArduPilot, Airframe::Copter)
        )
    }

    /// The setpoint kind the stack's controller flies: acceleration for multicopters, a
    /// position on the trajectory with its velocity (and the acceleration as feed-forward)
    /// for a fixed-wing, whose position controller flies no velocity- or acceleration-only
    /// setpoint (PX4 `FixedwingPositionControl`).
    pub fn setpoint_kind(&self) -> SetpointKind {
        match (self.stack, self.airframe) {
            // GCS_MAVLINK_Plane: SET_POSITION_TARGET_* move only the altitude; DO_REPOSITION
            // sets the guided waypoint (`Plane::set_guided_WP`).
            (Stack::ArduPilot, Airframe::Plane) => SetpointKind::Carrot,
            (_, airframe) => SetpointKind::of(airframe),
        }
    }

    /// True when the vehicle must already fly before skylane engages it (a fixed-wing on
    /// ArduPilot: ArduPlane takes off only in TAKEOFF or AUTO, NAV_TAKEOFF is QuadPlane's).
    pub fn must_be_flying(&self) -> bool {
        matches!(
            (self.stack, self.airframe),
            (Stack::ArduPilot, Airframe::Plane)
        )
    }

    /// DO_SET_MODE's params 1-3 that select that mode.
    pub fn set_mode_params(&self) -> [f32; 3] {
        match (self.stack, self.airframe) {
            (Stack::Px4, _) => [CUSTOM_MODE_ENABLED, f32::from(px4::MAIN_OFFBOARD), 0.0],
            (Stack::ArduPilot, Airframe::Copter) => {
                [CUSTOM_MODE_ENABLED, COPTER_GUIDED as f32, 0.0]
            }
            (Stack::ArduPilot, Airframe::Plane) => [CUSTOM_MODE_ENABLED, PLANE_GUIDED as f32, 0.0],
        }
    }

    /// [`Dialect::mode_name`], or for a mode not in the table its number as the stack writes
    /// it: PX4's in hex (`0x03040000`, `px4_custom_mode.h`'s main and sub mode bytes),
    /// ArduPilot's in decimal (`mode.h`'s numbers).
    pub fn mode_label(&self, custom_mode: u32) -> String {
        match (self.mode_name(custom_mode), self.stack) {
            ("-", Stack::Px4) => format!("{custom_mode:#010x}"),
            ("-", Stack::ArduPilot) => format!("{custom_mode}"),
            (name, _) => name.to_string(),
        }
    }

    /// The name the stack's ground stations show for `custom_mode`; `-` for one not in its
    /// table.
    pub fn mode_name(&self, custom_mode: u32) -> &'static str {
        match (self.stack, self.airframe) {
            (Stack::Px4, _) => px4::mode_name(custom_mode),
            (Stack::ArduPilot, Airframe::Copter) => copter_mode_name(custom_mode),
            (Stack::ArduPilot, Airframe::Plane) => plane_mode_name(custom_mode),
        }
    }
}

/// ArduCopter's modes (`ArduCopter/mode.h`, `enum class Number`).
fn copter_mode_name(mode: u32) -> &'static str {
    match mode {
        0 => "STABILIZE",
        1 => "ACRO",
        2 => "ALT_HOLD",
        3 => "AUTO",
        4 => "GUIDED",
        5 => "LOITER",
        6 => "RTL",
        7 => "CIRCLE",
        9 => "LAND",
        11 => "DRIFT",
        13 => "SPORT",
        14 => "FLIP",
        15 => "AUTOTUNE",
        16 => "POSHOLD",
        17 => "BRAKE",
        18 => "THROW",
        19 => "AVOID_ADSB",
        20 => "GUIDED_NOGPS",
        21 => "SMART_RTL",
        22 => "FLOWHOLD",
        23 => "FOLLOW",
        24 => "ZIGZAG",
        25 => "SYSTEMID",
        26 => "AUTOROTATE",
        27 => "AUTO_RTL",
        28 => "TURTLE",
        _ => "-",
    }
}

/// ArduPlane's modes (`ArduPlane/mode.h`, `enum Number`).
fn plane_mode_name(mode: u32) -> &'static str {
    match mode {
        0 => "MANUAL",
        1 => "CIRCLE",
        2 => "STABILIZE",
        3 => "TRAINING",
        4 => "ACRO",
        5 => "FBWA",
        6 => "FBWB",
        7 => "CRUISE",
        8 => "AUTOTUNE",
        10 => "AUTO",
        11 => "RTL",
        12 => "LOITER",
        13 => "TAKEOFF",
        14 => "AVOID_ADSB",
        15 => "GUIDED",
        17 => "QSTABILIZE",
        18 => "QHOVER",
        19 => "QLOITER",
        20 => "QLAND",
        21 => "QRTL",
        22 => "QAUTOTUNE",
        23 => "QACRO",
        24 => "THERMAL",
        25 => "LOITER_ALT_QLAND",
        _ => "-",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(autopilot: MavAutopilot, mav_type: MavType) -> Identity {
        Identity {
            autopilot,
            mav_type,
        }
    }

    const PX4: MavAutopilot = MavAutopilot::MAV_AUTOPILOT_PX4;
    const AP: MavAutopilot = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;

    #[test]
    fn detects_the_stack_and_airframe_from_the_heartbeat() {
        let auto = AutopilotChoice::Auto;
        let quad = MavType::MAV_TYPE_QUADROTOR;
        let plane = MavType::MAV_TYPE_FIXED_WING;
        let d = |a, t| {
            detect(auto, id(a, t))
                .map(|d| d.name())
                .map_err(|e| e.to_string())
        };
        assert_eq!(d(PX4, quad), Ok("PX4 multicopter"));
        assert_eq!(d(PX4, plane), Ok("PX4 fixed-wing"));
        assert_eq!(d(AP, MavType::MAV_TYPE_HEXAROTOR), Ok("ArduCopter"));
        assert_eq!(d(AP, MavType::MAV_TYPE_HELICOPTER), Ok("ArduCopter"));
        assert_eq!(d(AP, plane), Ok("ArduPlane"));
        assert_eq!(d(PX4, MavType::MAV_TYPE_VTOL_TILTROTOR), Ok("PX4 VTOL"));
        // An ArduPilot VTOL is ArduPlane firmware (QuadPlane): not a copter.
        assert!(d(AP, MavType::MAV_TYPE_VTOL_TILTROTOR).is_err());
        let e = d(MavAutopilot::MAV_AUTOPILOT_GENERIC, quad).unwrap_err();
        assert!(
            e.contains("neither PX4 nor ArduPilot") && e.contains("mavlink.autopilot"),
            "{e}"
        );
        let e = d(PX4, MavType::MAV_TYPE_GROUND_ROVER).unwrap_err();
        assert!(e.contains("vehicle type 10"), "{e}");
    }

    #[test]
    fn the_config_forces_the_stack_but_not_the_airframe() {
        let generic = MavAutopilot::MAV_AUTOPILOT_GENERIC;
        let quad = MavType::MAV_TYPE_QUADROTOR;
        let forced = detect(AutopilotChoice::Ardupilot, id(generic, quad)).unwrap();
        assert_eq!(forced.name(), "ArduCopter");
        let forced = detect(AutopilotChoice::Px4, id(AP, quad)).unwrap();
        assert_eq!(forced.name(), "PX4 multicopter");
        assert!(detect(AutopilotChoice::Px4, id(PX4, MavType::MAV_TYPE_GCS)).is_err());
        let plane = detect(AutopilotChoice::Auto, id(AP, MavType::MAV_TYPE_FIXED_WING)).unwrap();
        assert_eq!(plane.setpoint_kind(), SetpointKind::Carrot);
        assert!(plane.must_be_flying() && !plane.takes_off_by_command());
    }

    #[test]
    fn each_stack_uses_its_own_mode_table() {
        let px4 = detect(AutopilotChoice::Auto, id(PX4, MavType::MAV_TYPE_QUADROTOR)).unwrap();
        let copter = detect(AutopilotChoice::Auto, id(AP, MavType::MAV_TYPE_QUADROTOR)).unwrap();
        let plane = detect(AutopilotChoice::Auto, id(AP, MavType::MAV_TYPE_FIXED_WING)).unwrap();
        // PX4's OFFBOARD is main mode 6; on ArduCopter 6 is RTL, on ArduPlane FBWB.
        assert_eq!(px4.set_mode_params(), [1.0, 6.0, 0.0]);
        assert_eq!(copter.set_mode_params(), [1.0, 4.0, 0.0]);
        assert_eq!(plane.set_mode_params(), [1.0, 15.0, 0.0]);
        assert_eq!(copter.mode_name(6), "RTL");
        assert_eq!(plane.mode_name(6), "FBWB");
        assert_eq!(px4.mode_name(px4::OFFBOARD), "OFFBOARD");
        assert!(px4.in_control(px4::OFFBOARD) && !px4.in_control(px4::HOLD));
        assert!(copter.in_control(4) && !copter.in_control(6) && !copter.in_control(px4::OFFBOARD));
        assert!(plane.in_control(15) && !plane.in_control(4));
        assert_eq!(
            (copter.mode_name(17), plane.mode_name(12)),
            ("BRAKE", "LOITER")
        );
        assert_eq!(copter.mode_name(8), "-");
        // Issue 25, item 9: a mode not in the table is its number as the stack writes it.
        assert_eq!(copter.mode_label(8), "8");
        assert_eq!(px4.mode_label(0x0908_0000), "0x09080000");
        assert_eq!(px4.mode_label(px4::OFFBOARD), "OFFBOARD");
        assert!(copter.takes_off_by_command() && !copter.must_be_flying());
    }
}
