//! ArduCopter's and ArduPlane's answers to commands and data-stream requests, the SITL's own
//! reading of their source (not the daemon's table). ArduPlane (`ArduPlane/mode.h`: GUIDED
//! 15, LOITER 12): GUIDED flies to the point of `MAV_CMD_DO_REPOSITION` (COMMAND_INT, FAILED
//! outside GUIDED; `GCS_MAVLINK_Plane::handle_command_int_do_reposition`) and circles it, no
//! take-off command. ArduCopter: `ArduCopter/mode.h` (GUIDED 4, LOITER 5, BRAKE 17);
//! `GCS_MAVLINK_Copter::handle_MAV_CMD_NAV_TAKEOFF` and `Mode::do_user_takeoff` (armed,
//! landed, GUIDED, above the vehicle, else FAILED); `ModeGuided::allows_arming` (a GCS may
//! arm in GUIDED); `Copter::auto_disarm_check` (`DISARM_DELAY` 10 s landed); GUIDED's
//! setpoint rules are the vehicle's GUIDED ([`Rules::Guided`]), flown with the numbers here
//! ([`GUIDED_RULES`]). Streams: a port whose `SRn_*` rates are 0 sends only HEARTBEAT until
//! `REQUEST_DATA_STREAM` or `SET_MESSAGE_INTERVAL` asks
//! (`GCS_MAVLINK::handle_request_data_stream`). Setpoint messages are read as PX4 reads them
//! ([`px4::setpoint`]), message requests answered as PX4 answers them.
//!
//! May import: the interface (`super`) and its other personalities, `clock`, `setpoint`,
//! `vehicle` (see [`super`]).

#[allow(deprecated)] // ArduPilot still serves REQUEST_DATA_STREAM
use mavlink::dialects::common::MavDataStream;
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavFrame, MavParamType, MavResult, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use skylane_model::geo::Plane;

use super::{
    CurrentAnswer, Inclusions, MissionProtocol, MissionRules, MissionStatus, Outcome, Param,
    Personality, SetCurrent, SetpointRefusal, Stack, WithoutGps, message_interval, outcome, px4,
};
use crate::clock::PHYSICS_HZ;
use crate::codec::{ItemIn, RawMissionItem};
use crate::vehicle::{Guided, Landing, Mode, Rules, Setpoint, SimVehicle};
use mavlink::dialects::common::{MavMessage, MavMissionResult};

/// ArduCopter and ArduPlane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArduPilot;

impl Personality for ArduPilot {
    fn stack(&self) -> Stack {
        Stack::ArduPilot
    }

    fn autopilot(&self) -> MavAutopilot {
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
    }

    fn plane(&self) -> Plane {
        Plane::ArduPilot
    }

    /// GUIDED with [`GUIDED_RULES`]; no streams until asked, on any link.
    fn fit(&self, v: &mut SimVehicle, _normal_link: bool) {
        v.rules = Rules::Guided(GUIDED_RULES);
        v.landing = LANDING;
        v.position_every = None;
        v.attitude_every = None;
        v.estimator_every = None;
        // In none of its `SRn_` groups (`GCS_Mavlink.cpp`): sent only when asked by interval.
        v.extended_every = None;
    }

    fn custom_mode(&self, v: &SimVehicle) -> u32 {
        custom_mode(v)
    }

    fn command(&self, v: &mut SimVehicle, cmd: MavCmd, p: [f32; 7], t: f64) -> Outcome {
        command(v, cmd, p, t)
    }

    /// ACCEPTED, with nothing sent.
    fn origin_unknown(&self) -> MavResult {
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn setpoint(
        &self,
        d: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    ) -> Result<Setpoint, SetpointRefusal> {
        px4::setpoint(d)
    }

    /// ArduPlane takes only an altitude offset (LOCAL_OFFSET_NED) from it.
    fn refuses(&self, v: &SimVehicle, _: &Setpoint) -> bool {
        v.fixed_wing.is_some()
    }

    #[allow(deprecated)]
    fn data_stream(&self, v: &mut SimVehicle, stream: MavDataStream, rate_hz: u16, start: bool) {
        data_stream(v, stream, rate_hz, start);
    }

    /// Only once a stream was asked for.
    fn streams(&self, v: &SimVehicle) -> bool {
        v.position_every.is_some()
    }

    /// `libraries/AC_Fence/AC_Fence.cpp`: `FENCE_ENABLE` 0, `FENCE_AUTOENABLE` 0, `FENCE_TYPE`
    /// 7 (ArduPlane 4: polygons only), `FENCE_ALT_MAX` 100, `FENCE_RADIUS` 300. Integers go
    /// out cast to float, as ArduPilot sends them.
    fn params(&self, plane: bool) -> Vec<Param> {
        let p = |name, value, kind| Param { name, value, kind };
        let (real, int8) = (
            MavParamType::MAV_PARAM_TYPE_REAL32,
            MavParamType::MAV_PARAM_TYPE_INT8,
        );
        vec![
            p("FENCE_ENABLE", 0.0, int8),
            p("FENCE_AUTOENABLE", 0.0, int8),
            p("FENCE_TYPE", if plane { 4.0 } else { 7.0 }, int8),
            p("FENCE_ALT_MAX", 100.0, real),
            p("FENCE_RADIUS", 300.0, real),
            // `AC_Fence.cpp`: ACTION 1 (RTL or land); 0, report only, clears SYS_STATUS's
            // geofence `enabled` bit (`AC_Fence::sys_status_enabled`).
            p("FENCE_ACTION", 1.0, int8),
            // `AC_FENCE_OPTIONS_DEFAULT`: ArduPlane DISABLE_MODE_CHANGE (bit 0), else 0; bit 1
            // (the union of inclusion zones) is not judged by the SITL.
            p("FENCE_OPTIONS", if plane { 1.0 } else { 0.0 }, int8),
            // The SITL's own: which DO_REPOSITION frames ArduPlane takes.
            p(REPOSITION_FRAMES, 0.0, int8),
        ]
    }

    /// The altitude limit with `FENCE_TYPE` bit 0, the circle with bit 1, each only with the
    /// fence on (`AC_Fence::check_fence_alt_max`, `AC_Fence::check_fence_circle`).
    fn fence_limits(&self, value: &dyn Fn(&str) -> f64) -> (Option<f64>, Option<f64>) {
        let positive = |name: &str| Some(value(name)).filter(|&v| v > 0.0);
        let on = value("FENCE_ENABLE") != 0.0 || value("FENCE_AUTOENABLE") != 0.0;
        let kinds = value("FENCE_TYPE") as u32;
        let with = |bit: u32, name: &str| (on && kinds & bit != 0).then(|| positive(name));
        (
            with(1, "FENCE_ALT_MAX").flatten(),
            with(2, "FENCE_RADIUS").flatten(),
        )
    }

    /// `AC_PolyFence_loader::breached`: inside every one.
    fn inclusions(&self) -> Inclusions {
        Inclusions::Every
    }

    /// ArduPilot has no fence ids.
    fn fence_ids(&self) -> bool {
        false
    }

    /// `libraries/GCS_MAVLink/MissionItemProtocol.cpp`, `MissionItemProtocol::update`: the
    /// request again after `wp_recv_timeout_ms` (1 s on an unthrottled link), as the
    /// deprecated MISSION_REQUEST; after `upload_timeout_ms` (8 s) MISSION_ACK
    /// MAV_MISSION_OPERATION_CANCELLED.
    fn without_gps(&self) -> WithoutGps {
        // `GCS_MAVLINK::send_global_position_int` ignores `get_location`'s result ("we send
        // stale data": a never-set Location is 0, 0); `send_home_position` returns without
        // `home_is_set()`, and `handle_command_request_message` ACCEPTS all the same.
        WithoutGps {
            global_position_zeroed: true,
            home_unknown: MavResult::MAV_RESULT_ACCEPTED,
        }
    }

    fn mission_protocol(&self) -> MissionProtocol {
        MissionProtocol {
            retry_s: 1.0,
            timeout_s: 8.0,
            ardupilot: true,
        }
    }

    fn set_mode_params(&self, base_mode: u8, custom_mode: u32) -> [f32; 7] {
        [
            f32::from(base_mode),
            custom_mode as f32,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ]
    }

    fn mission_rules(&self) -> MissionRules {
        mission::rules()
    }

    fn check_mission_item(&self, it: &RawMissionItem) -> Result<(), MavMissionResult> {
        mission::check_item(it)
    }

    fn mission_current(&self, m: &MissionStatus) -> MavMessage {
        mission::mission_current(m)
    }

    fn download_item(&self, it: &RawMissionItem, autocontinue: u8, current: bool) -> ItemIn {
        // `mission_cmd_to_mavlink_int`: `current` 0, `autocontinue` 1 whatever was uploaded.
        let _ = (autocontinue, current);
        ItemIn {
            raw: mission::download_item(it),
            current: 0,
            autocontinue: 1,
        }
    }

    fn set_current(
        &self,
        req: SetCurrent,
        items: &[RawMissionItem],
        current: u16,
    ) -> CurrentAnswer {
        mission::set_current(req, items, current)
    }
}

/// ArduCopter's GUIDED.
pub const GUIDED: u32 = 4;
/// ArduCopter's LOITER.
pub const LOITER: u32 = 5;
/// ArduCopter's BRAKE (MAVSDK v4's Hold for a copter).
pub const BRAKE: u32 = 17;
/// ArduCopter's LAND.
pub const LAND: u32 = 9;
/// ArduCopter's LAND (`Mode::land_run_vertical_control`: from `WPNAV_SPEED_DN` 1.5 m/s, as
/// `LAND_SPEED_HIGH` is 0, to `LAND_SPEED` 0.5 m/s below `LAND_ALT_LOW` 10 m, its
/// `sqrt_controller` taken as its linear part with `PSC_POSZ_P` 1: fast from 1 m above), disarmed
/// once the land detector says landed (`ModeLand::gps_run`, `LAND_DETECTOR_TRIGGER_SEC` 1 s).
pub const LANDING: Landing = Landing {
    slow_mps: 0.5,
    fast_mps: 1.5,
    slow_below_m: 10.0,
    fast_above_m: 11.0,
    disarm_after_s: 1.0,
};
/// The rules ArduPilot's GUIDED flies by.
pub const GUIDED_RULES: Guided = Guided {
    timeout_s: GUIDED_TIMEOUT_S,
    disarm_delay_s: DISARM_DELAY_S,
    takeoff_climb_mps: TAKEOFF_CLIMB_MPS,
    loiter_radius_m: LOITER_RADIUS_M,
};
/// `GUID_TIMEOUT`: GUIDED stops after this long (seconds) without a setpoint.
pub const GUIDED_TIMEOUT_S: f64 = 3.0;
/// `DISARM_DELAY`: landed and armed this long (seconds) without a take-off, it disarms.
pub const DISARM_DELAY_S: f64 = 10.0;
/// `WPNAV_SPEED_UP`: GUIDED's take-off climb rate, m/s.
pub const TAKEOFF_CLIMB_MPS: f64 = 2.5;
/// The magic param2 that forces a disarm in the air (as PX4's).
const FORCE_DISARM: f32 = 21196.0;

/// ArduPlane's GUIDED.
pub const PLANE_GUIDED: u32 = 15;
/// ArduPlane's LOITER.
pub const PLANE_LOITER: u32 = 12;
/// `WP_LOITER_RAD`: ArduPlane circles a guided point at this radius, metres.
pub const LOITER_RADIUS_M: f64 = 60.0;

/// `custom_mode` of `v`'s heartbeat.
pub fn custom_mode(v: &SimVehicle) -> u32 {
    match (v.fixed_wing.is_some(), v.mode) {
        (true, Mode::Offboard) => PLANE_GUIDED,
        (true, _) => PLANE_LOITER,
        (false, Mode::Offboard) => GUIDED,
        (false, Mode::Hold) => LOITER,
        (false, Mode::Brake) => BRAKE,
        (false, Mode::Land) => LAND,
    }
}

/// ArduPlane's answer to `cmd`, if it differs from ArduCopter's. DO_REPOSITION's params 5-7
/// are the point in the local frame (north, east, up), converted by the caller.
fn plane_command(v: &mut SimVehicle, cmd: MavCmd, p: [f32; 7]) -> Option<Outcome> {
    let accepted = outcome(MavResult::MAV_RESULT_ACCEPTED, None);
    Some(match cmd {
        MavCmd::MAV_CMD_DO_SET_MODE => match p[1] as u32 {
            PLANE_GUIDED => {
                v.set_mode(Mode::Offboard);
                v.guided_wp = Some(v.state.pos);
                accepted
            }
            PLANE_LOITER => {
                v.set_mode(Mode::Hold);
                accepted
            }
            m => outcome(
                MavResult::MAV_RESULT_UNSUPPORTED,
                Some(format!(
                    "Mode {m} not modelled by the SITL (GUIDED 15, LOITER 12)"
                )),
            ),
        },
        MavCmd::MAV_CMD_DO_REPOSITION if v.mode != Mode::Offboard => outcome(
            MavResult::MAV_RESULT_FAILED,
            Some("Reposition: not in GUIDED".into()),
        ),
        MavCmd::MAV_CMD_DO_REPOSITION => {
            let to = [p[4], p[5], p[6]].map(f64::from);
            if !to.iter().all(|c| c.is_finite()) {
                return Some(outcome(MavResult::MAV_RESULT_DENIED, None));
            }
            v.guided_wp = Some(skylane_model::geometry::Vec3::new(to[0], to[1], to[2]));
            accepted
        }
        MavCmd::MAV_CMD_NAV_TAKEOFF => outcome(
            MavResult::MAV_RESULT_UNSUPPORTED,
            Some("Takeoff: a plane takes off in TAKEOFF or AUTO".into()),
        ),
        MavCmd::MAV_CMD_NAV_LAND => outcome(
            MavResult::MAV_RESULT_UNSUPPORTED,
            Some("Land: ArduPlane's landing is not modelled by the SITL".into()),
        ),
        _ => return None,
    })
}

/// The SITL's parameter for which `DO_REPOSITION` frames ArduPlane takes: 0 (default) every
/// global frame, float or `_INT` (current `GCS_MAVLINK::mavlink_coordinate_frame_to_location_alt_frame`);
/// 1 only `GLOBAL_INT`, `GLOBAL_RELATIVE_ALT_INT` and `GLOBAL_TERRAIN_ALT_INT`, as older
/// ArduPlane.
pub const REPOSITION_FRAMES: &str = "SIM_REPOS_FRAMES";

/// ArduPlane's refusals of a `DO_REPOSITION` (COMMAND_INT of `frame`; `None`: a COMMAND_LONG)
/// that come before its mode is looked at, in `GCS_MAVLINK_Plane::handle_command_int_do_reposition`'s
/// order: not a COMMAND_INT (`try_command_long_as_command_int`: COMMAND_INT_ONLY, as
/// `mav_frame_for_command_long` has no frame for it); a frame
/// `mavlink_coordinate_frame_to_location_alt_frame` does not know (DENIED; `old_frames`: the
/// older function, `_INT` frames only); a point outside the fence
/// (`AC_Fence::check_destination_within_fence`, DENIED, logged as `DEST_OUTSIDE_FENCE`
/// with no STATUSTEXT). `None`: none of these.
#[allow(deprecated)] // the _INT frames: what older ArduPlane takes
pub fn reposition_refusal(
    frame: Option<MavFrame>,
    old_frames: bool,
    outside_fence: bool,
) -> Option<Outcome> {
    use MavFrame::*;
    let Some(frame) = frame else {
        return Some(outcome(MavResult::MAV_RESULT_COMMAND_INT_ONLY, None));
    };
    let ints = [
        MAV_FRAME_GLOBAL_INT,
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    ];
    let floats = [
        MAV_FRAME_GLOBAL,
        MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT,
    ];
    let known = ints.contains(&frame) || (!old_frames && floats.contains(&frame));
    if !known {
        return Some(outcome(MavResult::MAV_RESULT_DENIED, None));
    }
    outside_fence.then(|| outcome(MavResult::MAV_RESULT_DENIED, None))
}

/// Applies a command (COMMAND_LONG or COMMAND_INT, params 1-7) to `v` at time `t`.
pub fn command(v: &mut SimVehicle, cmd: MavCmd, p: [f32; 7], t: f64) -> Outcome {
    if v.fixed_wing.is_some() {
        if let Some(o) = plane_command(v, cmd, p) {
            return o;
        }
    }
    let denied = |text: &str| outcome(MavResult::MAV_RESULT_DENIED, Some(text.to_string()));
    let failed = |text: &str| outcome(MavResult::MAV_RESULT_FAILED, Some(text.to_string()));
    match cmd {
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM if p[0] == 1.0 => {
            if v.crashed {
                return denied("Arm: vehicle crashed");
            }
            if !v.armed {
                v.armed = true;
                v.armed_at = t;
            }
            outcome(MavResult::MAV_RESULT_ACCEPTED, None)
        }
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM if p[0] == 0.0 => {
            if !v.landed() && p[1] != FORCE_DISARM && !v.crashed {
                return denied("Disarm: not landed");
            }
            v.armed = false;
            v.takeoff_to = None;
            outcome(MavResult::MAV_RESULT_ACCEPTED, None)
        }
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
            denied(&format!("Arm: param1 {} is not 0 or 1", p[0]))
        }
        MavCmd::MAV_CMD_DO_SET_MODE => match p[1] as u32 {
            GUIDED => {
                v.set_mode(Mode::Offboard);
                outcome(MavResult::MAV_RESULT_ACCEPTED, None)
            }
            LAND => {
                v.takeoff_to = None;
                v.set_mode(Mode::Land);
                outcome(MavResult::MAV_RESULT_ACCEPTED, None)
            }
            LOITER | BRAKE => {
                v.takeoff_to = None;
                v.set_mode(if p[1] as u32 == LOITER {
                    Mode::Hold
                } else {
                    Mode::Brake
                });
                outcome(MavResult::MAV_RESULT_ACCEPTED, None)
            }
            m => outcome(
                MavResult::MAV_RESULT_UNSUPPORTED,
                Some(format!(
                    "Mode {m} not modelled by the SITL (GUIDED 4, LOITER 5, LAND 9, BRAKE 17)"
                )),
            ),
        },
        MavCmd::MAV_CMD_NAV_TAKEOFF => {
            let to = f64::from(p[6]);
            if v.mode != Mode::Offboard {
                failed("Takeoff: not in GUIDED")
            } else if !v.armed {
                failed("Takeoff: not armed")
            } else if !v.landed() {
                failed("Takeoff: already flying")
            } else if !(to.is_finite() && to > 0.0 && to < 10_000.0) {
                failed("Takeoff: altitude must be above home")
            } else {
                // Above home, which ArduCopter sets where it armed: where it stands now.
                v.takeoff_to = Some(v.state.pos.z + to);
                outcome(MavResult::MAV_RESULT_ACCEPTED, None)
            }
        }
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => message_interval(v, [p[0], p[1], p[2]]),
        // `GCS_MAVLINK_Copter::handle_command_int_packet` (a COMMAND_LONG goes through it):
        // LAND, whose `set_mode` a copter always takes.
        MavCmd::MAV_CMD_NAV_LAND => {
            v.takeoff_to = None;
            v.set_mode(Mode::Land);
            outcome(MavResult::MAV_RESULT_ACCEPTED, None)
        }
        // The common protocol's message requests, answered as PX4 does.
        #[allow(deprecated)]
        MavCmd::MAV_CMD_REQUEST_MESSAGE | MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
            px4::command(v, cmd, [p[0], p[1], p[2]], t)
        }
        _ => outcome(MavResult::MAV_RESULT_UNSUPPORTED, None),
    }
}

/// REQUEST_DATA_STREAM: `rate_hz` 0 or `start` false stops the stream. POSITION carries
/// LOCAL_POSITION_NED, EXTRA1 ATTITUDE, EXTRA3 EKF_STATUS_REPORT, ALL all three.
#[allow(deprecated)]
pub fn data_stream(v: &mut SimVehicle, stream: MavDataStream, rate_hz: u16, start: bool) {
    let every = (start && rate_hz > 0)
        .then(|| (u64::from(PHYSICS_HZ) / u64::from(rate_hz.min(250))).max(1));
    match stream {
        MavDataStream::MAV_DATA_STREAM_POSITION => v.position_every = every,
        MavDataStream::MAV_DATA_STREAM_EXTRA1 => v.attitude_every = every,
        MavDataStream::MAV_DATA_STREAM_EXTRA3 => v.estimator_every = every,
        MavDataStream::MAV_DATA_STREAM_ALL => {
            v.position_every = every;
            v.attitude_every = every;
            v.estimator_every = every;
        }
        _ => {}
    }
}

pub mod mission;

#[cfg(test)]
mod tests;
