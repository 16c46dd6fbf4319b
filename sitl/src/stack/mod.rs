//! The SITL's personalities: how it behaves as a given flight stack. One interface,
//! [`Personality`], holds every choice that differs between stacks and that the core asks
//! about: the heartbeat's autopilot and `custom_mode`, the answers to commands, which
//! setpoints an airframe refuses and how a setpoint message is read, the data-stream
//! requests, which streams a port sends unasked, the local frame's projection, the rules
//! and timeouts the vehicle flies by ([`Personality::fit`]), and what the stack holds for a
//! vehicle: its parameters and the fence limits they set, how it judges inclusion shapes, and
//! its mission protocol's timing; the mission (`mission_type` MISSION): the items it takes at
//! upload, its bounds, MISSION_CURRENT and the answers to a set-current. One file per stack
//! implements it (with its mission facts in a file beside it, `px4/mission.rs`,
//! `ardupilot/mission.rs`):
//! [`px4`] and [`ardupilot`]. [`Stack`] names them (the config's and the CLI's value) and is
//! the registration: [`Stack::personality`].
//!
//! Adding a personality (a third stack, a rover): a file here implementing [`Personality`],
//! a [`Stack`] variant and its arm in [`Stack::personality`] (and the binary's `--autopilot`
//! value). A stack whose vehicle needs a new mechanism adds it to `vehicle::Rules`, which the
//! personality chooses in [`Personality::fit`]. The mission server, a no-GPS
//! start or weather and airframe responses belong in this interface too, as methods.
//!
//! May import: `clock`, `setpoint`, `fixed_wing`, `vehicle`, `earth`, `telemetry`, `codec`
//! (the vehicle and the messages). Never the core, the run loop, the config or the links:
//! they call in here, not the other way round.

#[allow(deprecated)] // ArduPilot still serves REQUEST_DATA_STREAM
use mavlink::dialects::common::MavDataStream;
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavFrame, MavMessage, MavMissionResult, MavParamType, MavResult,
    MavSeverity, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use skylane_model::geo::Plane;

use crate::clock::PHYSICS_HZ;
use crate::codec::{ItemIn, RawMissionItem};
use crate::setpoint::Setpoint;
use crate::vehicle::SimVehicle;

pub mod ardupilot;
pub mod px4;

/// The flight stack the SITL behaves as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stack {
    /// PX4: OFFBOARD needs a stream, is lost after `COM_OF_LOSS_T` into Hold.
    #[default]
    Px4,
    /// ArduCopter or ArduPlane: GUIDED, take-off by command, streams only on request.
    ArduPilot,
}

impl Stack {
    /// The personality that behaves as this stack.
    pub fn personality(self) -> &'static dyn Personality {
        match self {
            Stack::Px4 => &px4::Px4,
            Stack::ArduPilot => &ardupilot::ArduPilot,
        }
    }
}

/// How the SITL behaves as one flight stack: everything the core asks a stack.
pub trait Personality: std::fmt::Debug + Send + Sync {
    /// Which stack this is.
    fn stack(&self) -> Stack;

    /// HEARTBEAT's `autopilot`.
    fn autopilot(&self) -> MavAutopilot;

    /// How the stack projects its local frame around the EKF origin.
    fn plane(&self) -> Plane;

    /// Fits a new vehicle (after [`SimVehicle::new`] or [`SimVehicle::new_fixed_wing`]):
    /// the rules its offboard mode flies by and the streams it sends from the start;
    /// `normal_link`: the link is a ground station's (MAVLink's `Normal` mode), not an
    /// onboard one.
    fn fit(&self, v: &mut SimVehicle, normal_link: bool);

    /// HEARTBEAT's `custom_mode` for `v`'s mode.
    fn custom_mode(&self, v: &SimVehicle) -> u32;

    /// Applies a command (COMMAND_LONG or COMMAND_INT, params 1-7; a COMMAND_INT's point
    /// already in params 5-7 in the local frame) to `v` at time `t`.
    fn command(&self, v: &mut SimVehicle, cmd: MavCmd, p: [f32; 7], t: f64) -> Outcome;

    /// The answer to a request for GPS_GLOBAL_ORIGIN before the EKF has its origin.
    fn origin_unknown(&self) -> MavResult;

    /// Reads a SET_POSITION_TARGET_LOCAL_NED as a setpoint in the z-up local frame.
    fn setpoint(&self, d: &SET_POSITION_TARGET_LOCAL_NED_DATA)
    -> Result<Setpoint, SetpointRefusal>;

    /// Whether `v`'s airframe refuses a (valid) setpoint the stack cannot fly.
    fn refuses(&self, v: &SimVehicle, sp: &Setpoint) -> bool;

    /// REQUEST_DATA_STREAM for `v`: `rate_hz` 0 or `start` false stops the stream.
    #[allow(deprecated)] // ArduPilot still serves REQUEST_DATA_STREAM
    fn data_stream(&self, v: &mut SimVehicle, stream: MavDataStream, rate_hz: u16, start: bool);

    /// Whether `v` sends GLOBAL_POSITION_INT, SYS_STATUS, EXTENDED_SYS_STATE and
    /// MISSION_CURRENT (else only HEARTBEAT and the streams asked for).
    fn streams(&self, v: &SimVehicle) -> bool;

    /// The parameters the stack holds, with their defaults (`plane`: a fixed-wing's).
    fn params(&self, plane: bool) -> Vec<Param>;

    /// The altitude limit above home and the distance limit from home in force, metres,
    /// given the parameters' values (`value`: by name, 0 for one not held).
    fn fence_limits(&self, value: &dyn Fn(&str) -> f64) -> (Option<f64>, Option<f64>);

    /// Which of a fence's inclusion shapes a vehicle must be inside.
    fn inclusions(&self) -> Inclusions;

    /// Whether the stack reports fence ids (MISSION_CURRENT.fence_id, opaque_id); else 0.
    fn fence_ids(&self) -> bool;

    /// How the mission protocol's upload waits for an item.
    fn mission_protocol(&self) -> MissionProtocol;

    /// The DO_SET_MODE params 1-7 a SET_MODE message of `base_mode` and `custom_mode` stands
    /// for (PX4 `MavlinkReceiver::handle_message_set_mode`: main and sub mode from the custom
    /// mode's bytes; ArduPilot `GCS_MAVLINK::handle_set_mode`: the custom mode itself).
    fn set_mode_params(&self, base_mode: u8, custom_mode: u32) -> [f32; 7];

    /// What the stack's mission (`mission_type` MISSION) holds to.
    fn mission_rules(&self) -> MissionRules;

    /// Checks one uploaded mission item as the stack does at upload: `Err` is the
    /// MISSION_ACK result that ends the upload.
    fn check_mission_item(&self, it: &RawMissionItem) -> Result<(), MavMissionResult>;

    /// MISSION_CURRENT as the stack fills it for mission `m`.
    fn mission_current(&self, m: &MissionStatus) -> MavMessage;

    /// Stored item `it` (uploaded with `autocontinue`; `current`: it is the current item) as
    /// the stack's download sends it back: PX4 `format_mavlink_mission_item`, ArduPilot
    /// `AP_Mission::mission_cmd_to_mavlink_int` (see each stack's `mission.rs`).
    fn download_item(&self, it: &RawMissionItem, autocontinue: u8, current: bool) -> ItemIn;

    /// The answer to a request to make another item current, for mission `items` whose
    /// current item is `current`.
    fn set_current(&self, req: SetCurrent, items: &[RawMissionItem], current: u16)
    -> CurrentAnswer;
    /// What the stack sends without a global position (`--no-gps`).
    fn without_gps(&self) -> WithoutGps;

    /// A command as the core meets it: a request for GPS_GLOBAL_ORIGIN is answered from
    /// whether the EKF has its origin (`origin_known`), any other by [`Personality::command`].
    fn answer(
        &self,
        v: &mut SimVehicle,
        cmd: MavCmd,
        p: [f32; 7],
        t: f64,
        origin_known: bool,
    ) -> Outcome {
        if cmd == MavCmd::MAV_CMD_REQUEST_MESSAGE && p[0] as u32 == GPS_GLOBAL_ORIGIN_ID {
            return if origin_known {
                Outcome {
                    result: MavResult::MAV_RESULT_ACCEPTED,
                    text: None,
                    reply: Some(Reply::Origin),
                }
            } else {
                outcome(self.origin_unknown(), None)
            };
        }
        self.command(v, cmd, p, t)
    }
}

/// A parameter the stack holds: its name, default value and type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The name, as the stack spells it.
    pub name: &'static str,
    /// The value (the default until set).
    pub value: f32,
    /// The type it is sent as.
    pub kind: MavParamType,
}

/// Which inclusion shapes of a fence a vehicle must be inside (with none, it is never out).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inclusions {
    /// At least one (PX4).
    Any,
    /// Every one (ArduPilot).
    Every,
}

/// How a stack's upload waits for an item: it asks again every `retry_s` and drops the
/// upload `timeout_s` after the last item it took, then tells the peer (or not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionProtocol {
    /// Simulated seconds without the next item before the request is sent again.
    pub retry_s: f64,
    /// Simulated seconds after the last item taken before the upload is dropped.
    pub timeout_s: f64,
    /// ArduPilot: the retries are MISSION_REQUEST, the drop is acknowledged as cancelled.
    pub ardupilot: bool,
}

/// What a stack's mission (`mission_type` MISSION) holds to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionRules {
    /// The most items an upload may have: a larger MISSION_COUNT is refused with
    /// MAV_MISSION_NO_SPACE.
    pub max_items: u16,
    /// ArduPilot: item 0 is home. It is uploaded and stored like any item, but served as
    /// home (a NAV_WAYPOINT at home, frame GLOBAL) whatever was uploaded there.
    pub home_item: bool,
    /// PX4: the mission has an id (a CRC-32 of its items) in MISSION_CURRENT, MISSION_COUNT
    /// and the upload's MISSION_ACK; else 0 there.
    pub ids: bool,
    /// ArduPilot's STATUSTEXTs: "Flight plan received" after an upload, "Only N items are
    /// supported" with a refused count.
    pub texts: bool,
}

/// What MISSION_CURRENT reports, as the mission server knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissionStatus {
    /// The current item.
    pub seq: u16,
    /// The items stored (ArduPilot's include home, item 0).
    pub count: u16,
    /// The mission's id (0 for a stack without ids, or without a mission).
    pub mission_id: u32,
    /// The fence's id (0 for a stack without ids, or without a fence).
    pub fence_id: u32,
}

/// A request to make another mission item current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SetCurrent {
    /// MISSION_SET_CURRENT (deprecated; no acknowledgement).
    Message(u16),
    /// MAV_CMD_DO_SET_MISSION_CURRENT: param1 the item, param2 reset (a MAV_BOOL).
    Command(f32, f32),
}

/// A stack's answer to a [`SetCurrent`].
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentAnswer {
    /// The new current item (`None`: unchanged).
    pub current: Option<u16>,
    /// The `seq` of a MISSION_CURRENT to send now (`None`: none now).
    pub report: Option<u16>,
    /// The COMMAND_ACK result (for the command).
    pub result: MavResult,
    /// A STATUSTEXT to send.
    pub text: Option<(MavSeverity, &'static str)>,
}

/// What a stack sends without a global position (no GPS: motion capture, optical flow): never
/// GPS_GLOBAL_ORIGIN (PX4 DENIES the request, ArduPilot ACCEPTS it and sends nothing:
/// [`Personality::origin_unknown`]) nor HOME_POSITION (no home without a position fix).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WithoutGps {
    /// GLOBAL_POSITION_INT is sent all the same, its latitude and longitude 0 (ArduPilot);
    /// `false`: not sent (PX4).
    pub global_position_zeroed: bool,
    /// The answer to `MAV_CMD_REQUEST_MESSAGE` for HOME_POSITION while there is no home.
    pub home_unknown: MavResult,
}

/// Message id of GPS_GLOBAL_ORIGIN.
pub const GPS_GLOBAL_ORIGIN_ID: u32 = 49;
/// Message id of HOME_POSITION.
pub const HOME_POSITION_ID: u32 = 242;
/// Message id of AUTOPILOT_VERSION.
pub const AUTOPILOT_VERSION_ID: u32 = 148;
/// Message id of LOCAL_POSITION_NED.
pub const LOCAL_POSITION_NED_ID: u32 = 32;
/// Message id of ATTITUDE.
pub const ATTITUDE_ID: u32 = 30;
/// Message id of EXTENDED_SYS_STATE.
pub const EXTENDED_SYS_STATE_ID: u32 = 245;
/// Message id of ODOMETRY (PX4's estimator report).
pub const ODOMETRY_ID: u32 = 331;
/// Message id of EKF_STATUS_REPORT (ArduPilot's estimator report).
pub const EKF_STATUS_REPORT_ID: u32 = 193;

/// A message the command asks the vehicle to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// HOME_POSITION.
    Home,
    /// GPS_GLOBAL_ORIGIN.
    Origin,
    /// AUTOPILOT_VERSION.
    Version,
}

/// The outcome of a command: the ACK result, an optional STATUSTEXT and message to send.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// COMMAND_ACK result.
    pub result: MavResult,
    /// Why, for a STATUSTEXT (denials and events).
    pub text: Option<String>,
    /// A message to send back.
    pub reply: Option<Reply>,
}

/// An outcome without a reply.
pub fn outcome(result: MavResult, text: Option<String>) -> Outcome {
    Outcome {
        result,
        text,
        reply: None,
    }
}

/// Why a setpoint was not taken.
#[derive(Debug, Clone, PartialEq)]
pub enum SetpointRefusal {
    /// Not MAV_FRAME_LOCAL_NED.
    Frame(MavFrame),
    /// NaN, infinity or absurd magnitude in a used field.
    Invalid,
    /// The mask ignores everything.
    Empty,
}

/// MAV_CMD_SET_MESSAGE_INTERVAL (both stacks): param1 the message id, param2 the interval in
/// µs (-1 stop, 0 default). Either estimator report's id sets the period of the stack's own;
/// EXTENDED_SYS_STATE's is set too (ArduPilot sends it only so).
pub fn message_interval(v: &mut SimVehicle, p: [f32; 3]) -> Outcome {
    let every = match p[1] {
        -1.0 => None,
        0.0 => Some(5),
        i if i.is_finite() && i > 0.0 => {
            let steps = (f64::from(i) * 1e-6 * f64::from(PHYSICS_HZ)).round();
            Some(steps.clamp(1.0, 60.0 * f64::from(PHYSICS_HZ)) as u64)
        }
        _ => return outcome(MavResult::MAV_RESULT_DENIED, None),
    };
    match p[0] as u32 {
        LOCAL_POSITION_NED_ID => v.position_every = every,
        ATTITUDE_ID => v.attitude_every = every,
        ODOMETRY_ID | EKF_STATUS_REPORT_ID => v.estimator_every = every,
        EXTENDED_SYS_STATE_ID => v.extended_every = every,
        // Other streams are not modelled; MAVSDK asks for many.
        _ => {}
    }
    outcome(MavResult::MAV_RESULT_ACCEPTED, None)
}

#[cfg(test)]
mod tests {
    use mavlink::dialects::common::{MavCmd, MavResult};
    use skylane_model::geometry::Vec3;
    use skylane_model::vehicle::Profile;

    use super::*;

    #[test]
    fn an_origin_request_before_the_origin_is_denied_by_px4_and_accepted_by_ardupilot() {
        let mut v = SimVehicle::new(1, Vec3::zeros(), Profile::multicopter());
        let ask = [GPS_GLOBAL_ORIGIN_ID as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let cmd = MavCmd::MAV_CMD_REQUEST_MESSAGE;
        for (stack, unknown) in [
            (Stack::Px4, MavResult::MAV_RESULT_DENIED),
            (Stack::ArduPilot, MavResult::MAV_RESULT_ACCEPTED),
        ] {
            let p = stack.personality();
            assert_eq!(p.stack(), stack);
            let o = p.answer(&mut v, cmd, ask, 0.0, false);
            assert_eq!((o.result, o.reply), (unknown, None), "{stack:?}");
            let o = p.answer(&mut v, cmd, ask, 0.0, true);
            assert_eq!(o.reply, Some(Reply::Origin), "{stack:?}");
        }
    }
}
