//! PX4's answers to commands and setpoints: the heartbeat's custom mode, arming, mode changes
//! with the offboard rule, message requests, and the type-mask/frame rules for
//! SET_POSITION_TARGET_LOCAL_NED. The mode numbers are the SITL's own reading of PX4's
//! `px4_custom_mode.h` (union `px4_custom_mode`: a reserved `uint16_t`, then the main and the
//! sub mode byte), not the daemon's table: the SITL judges the daemon, so a wrong number on
//! either side shows as a refused mode. The vehicle flies PX4's OFFBOARD rule
//! ([`Rules::Offboard`] with `COM_OF_LOSS_T`).
//!
//! May import: the interface (`super`), `clock`, `setpoint`, `vehicle` (see [`super`]).

#[allow(deprecated)] // ArduPilot still serves REQUEST_DATA_STREAM
use mavlink::dialects::common::MavDataStream;
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavFrame, MavParamType, MavResult, MavVtolState, PositionTargetTypemask,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use skylane_model::geo::Plane;
use skylane_model::geometry::Vec3;

use super::{
    AUTOPILOT_VERSION_ID, CurrentAnswer, HOME_POSITION_ID, Inclusions, MissionProtocol,
    MissionRules, MissionStatus, Outcome, Param, Personality, Reply, SetCurrent, SetpointRefusal,
    Stack, WithoutGps, message_interval, outcome,
};
use crate::clock::PHYSICS_HZ;
use crate::codec::{ItemIn, RawMissionItem};
use crate::vehicle::{Landing, Mode, OFFBOARD_LOSS_S, Rules, Setpoint, SimVehicle};
use mavlink::dialects::common::{MavMessage, MavMissionResult};

/// PX4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Px4;

/// A VTOL's state in which `FixedwingPositionControl` flies it: FW and the front transition
/// (`set_control_mode_current` is skipped only while rotary-wing and not transitioning).
pub fn forward(s: MavVtolState) -> bool {
    matches!(
        s,
        MavVtolState::MAV_VTOL_STATE_FW | MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_FW
    )
}

impl Personality for Px4 {
    fn stack(&self) -> Stack {
        Stack::Px4
    }

    fn autopilot(&self) -> MavAutopilot {
        MavAutopilot::MAV_AUTOPILOT_PX4
    }

    fn plane(&self) -> Plane {
        Plane::Px4
    }

    /// OFFBOARD with `COM_OF_LOSS_T`; a `Normal` link also gets LOCAL_POSITION_NED at 1 Hz and
    /// no ODOMETRY (Onboard streams it: `Mavlink::configure_streams_to_default`; at 10 Hz here).
    fn fit(&self, v: &mut SimVehicle, normal_link: bool) {
        v.rules = Rules::Offboard {
            loss_s: OFFBOARD_LOSS_S,
        };
        v.landing = LANDING;
        if normal_link {
            v.position_every = Some(u64::from(PHYSICS_HZ));
            v.estimator_every = None;
        }
    }

    fn custom_mode(&self, v: &SimVehicle) -> u32 {
        custom_mode(v.mode)
    }

    fn command(&self, v: &mut SimVehicle, cmd: MavCmd, p: [f32; 7], t: f64) -> Outcome {
        command(v, cmd, [p[0], p[1], p[2]], t)
    }

    /// DENIED: `MavlinkReceiver` acks whether the stream sent.
    fn origin_unknown(&self) -> MavResult {
        MavResult::MAV_RESULT_DENIED
    }

    fn setpoint(
        &self,
        d: &SET_POSITION_TARGET_LOCAL_NED_DATA,
    ) -> Result<Setpoint, SetpointRefusal> {
        setpoint(d)
    }

    /// PX4's fixed-wing, and a VTOL in forward flight or the front transition (where
    /// `FixedwingPositionControl` flies), fly no velocity- or acceleration-only setpoint.
    fn refuses(&self, v: &SimVehicle, sp: &Setpoint) -> bool {
        (v.fixed_wing.is_some() || v.vtol.is_some_and(forward))
            && !matches!(sp, Setpoint::Position(..))
    }

    /// PX4 does not serve REQUEST_DATA_STREAM.
    #[allow(deprecated)]
    fn data_stream(&self, _: &mut SimVehicle, _: MavDataStream, _: u16, _: bool) {}

    fn streams(&self, _: &SimVehicle) -> bool {
        true
    }

    /// `src/modules/navigator/geofence_params.c`: `GF_MAX_VER_DIST` 0 and `GF_MAX_HOR_DIST` 0.
    fn params(&self, _plane: bool) -> Vec<Param> {
        let real = MavParamType::MAV_PARAM_TYPE_REAL32;
        vec![
            Param {
                name: "GF_MAX_VER_DIST",
                value: 0.0,
                kind: real,
            },
            Param {
                name: "GF_MAX_HOR_DIST",
                value: 0.0,
                kind: real,
            },
        ]
    }

    /// Metres above and from home, off at 0 (`Geofence::isBelowMaxAltitude`,
    /// `Geofence::isCloserThanMaxDistToHome`).
    fn fence_limits(&self, value: &dyn Fn(&str) -> f64) -> (Option<f64>, Option<f64>) {
        let positive = |name: &str| Some(value(name)).filter(|&v| v > 0.0);
        (positive("GF_MAX_VER_DIST"), positive("GF_MAX_HOR_DIST"))
    }

    /// `Geofence::isInsidePolygonOrCircle`: inside at least one.
    fn inclusions(&self) -> Inclusions {
        Inclusions::Any
    }

    fn fence_ids(&self) -> bool {
        true
    }

    /// `src/modules/mavlink/mavlink_mission.cpp`, `MavlinkMissionManager::send`: the request
    /// for the same seq again every `MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT` (250 ms), idle
    /// after `MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT` (5 s) with the STATUSTEXT "Operation
    /// timeout" and no MISSION_ACK.
    fn without_gps(&self) -> WithoutGps {
        // `streams/GLOBAL_POSITION_INT.hpp` sends only on a `vehicle_global_position` update;
        // `streams/HOME_POSITION.hpp` only with `home.valid_hpos`, and a request whose
        // stream sends nothing is DENIED (`handle_request_message_command`).
        WithoutGps {
            global_position_zeroed: false,
            home_unknown: MavResult::MAV_RESULT_DENIED,
        }
    }

    fn mission_protocol(&self) -> MissionProtocol {
        MissionProtocol {
            retry_s: 0.25,
            timeout_s: 5.0,
            ardupilot: false,
        }
    }

    fn set_mode_params(&self, base_mode: u8, custom_mode: u32) -> [f32; 7] {
        let main = (custom_mode >> 16) & 0xff;
        let sub = custom_mode >> 24;
        [
            f32::from(base_mode),
            main as f32,
            sub as f32,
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
        ItemIn {
            raw: mission::download_item(it),
            // `send_mission_item`: `wp.current = (_current_seq == seq)`.
            current: u8::from(current),
            autocontinue,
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

/// PX4's main mode AUTO (`PX4_CUSTOM_MAIN_MODE_AUTO`).
const MAIN_AUTO: u8 = 4;
/// PX4's main mode OFFBOARD (`PX4_CUSTOM_MAIN_MODE_OFFBOARD`).
const MAIN_OFFBOARD: u8 = 6;
/// AUTO's sub mode LOITER, shown as HOLD (`PX4_CUSTOM_SUB_MODE_AUTO_LOITER`).
const SUB_AUTO_LOITER: u8 = 3;
/// OFFBOARD's `custom_mode`: the main mode in the third byte.
const OFFBOARD: u32 = (MAIN_OFFBOARD as u32) << 16;
/// HOLD's `custom_mode`: AUTO in the third byte, LOITER in the fourth.
const HOLD: u32 = ((MAIN_AUTO as u32) << 16) | ((SUB_AUTO_LOITER as u32) << 24);
/// AUTO's sub mode LAND (`PX4_CUSTOM_SUB_MODE_AUTO_LAND`).
const SUB_AUTO_LAND: u8 = 6;
/// LAND's `custom_mode`: AUTO in the third byte, LAND in the fourth.
const LAND: u32 = ((MAIN_AUTO as u32) << 16) | ((SUB_AUTO_LAND as u32) << 24);

/// PX4's LAND (`FlightTaskAuto::_prepareLandSetpoints`: `math::gradual` from `MPC_Z_V_AUTO_DN`
/// 1.5 m/s above `MPC_LAND_ALT1` 10 m to `MPC_LAND_SPEED` 0.7 m/s below `MPC_LAND_ALT2` 5 m,
/// `mc_pos_control_params.c`), disarmed `COM_DISARM_LAND` 2 s after the land detector says
/// landed (`commander_params.c`).
pub const LANDING: Landing = Landing {
    slow_mps: 0.7,
    fast_mps: 1.5,
    slow_below_m: 5.0,
    fast_above_m: 10.0,
    disarm_after_s: 2.0,
};

/// AUTO.LAND for `v` (`Commander`: DO_SET_MODE AUTO/LAND or NAV_LAND, "Landing at current
/// position"); a fixed-wing's landing is not modelled.
fn land(v: &mut SimVehicle, text: Option<&str>) -> Outcome {
    if v.fixed_wing.is_some() {
        return outcome(
            MavResult::MAV_RESULT_UNSUPPORTED,
            Some("Land: a fixed-wing's landing is not modelled by the SITL".into()),
        );
    }
    v.set_mode(Mode::Land);
    outcome(MavResult::MAV_RESULT_ACCEPTED, text.map(str::to_string))
}

/// The magic param2 that forces a disarm in the air.
pub const FORCE_DISARM: f32 = 21196.0;

/// `custom_mode` of a heartbeat for `mode`.
pub fn custom_mode(mode: Mode) -> u32 {
    match mode {
        Mode::Offboard => OFFBOARD,
        Mode::Hold | Mode::Brake => HOLD,
        Mode::Land => LAND,
    }
}

/// Applies a command (COMMAND_LONG or COMMAND_INT, params 1-3) to `v` at time `t`.
pub fn command(v: &mut SimVehicle, cmd: MavCmd, p: [f32; 3], t: f64) -> Outcome {
    match cmd {
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
            if p[0] == 1.0 {
                if v.crashed {
                    return outcome(
                        MavResult::MAV_RESULT_DENIED,
                        Some("Arming denied: vehicle crashed".into()),
                    );
                }
                v.armed = true;
                v.armed_at = t;
                outcome(MavResult::MAV_RESULT_ACCEPTED, Some("Armed".into()))
            } else if p[0] == 0.0 {
                if !v.landed() && p[1] != FORCE_DISARM && !v.crashed {
                    return outcome(
                        MavResult::MAV_RESULT_DENIED,
                        Some("Disarming denied: not landed".into()),
                    );
                }
                v.armed = false;
                outcome(MavResult::MAV_RESULT_ACCEPTED, Some("Disarmed".into()))
            } else {
                outcome(
                    MavResult::MAV_RESULT_DENIED,
                    Some(format!(
                        "Arm/disarm: param1 {} is not 0 or 1",
                        skylane_model::show::num(f64::from(p[0]))
                    )),
                )
            }
        }
        MavCmd::MAV_CMD_DO_SET_MODE => {
            let (main, sub) = (p[1] as u32, p[2] as u32);
            match (main, sub) {
                (m, _) if m == u32::from(MAIN_OFFBOARD) => {
                    if !v.setpoints_fresh(t) {
                        return outcome(
                            MavResult::MAV_RESULT_DENIED,
                            Some("Switching to Offboard denied: no setpoint stream".into()),
                        );
                    }
                    v.set_mode(Mode::Offboard);
                    outcome(MavResult::MAV_RESULT_ACCEPTED, None)
                }
                (m, s) if m == u32::from(MAIN_AUTO) && s == u32::from(SUB_AUTO_LOITER) => {
                    v.set_mode(Mode::Hold);
                    outcome(MavResult::MAV_RESULT_ACCEPTED, None)
                }
                (m, s) if m == u32::from(MAIN_AUTO) && s == u32::from(SUB_AUTO_LAND) => {
                    land(v, None)
                }
                _ => outcome(
                    MavResult::MAV_RESULT_UNSUPPORTED,
                    Some(format!("Mode {main}/{sub} not supported by the SITL")),
                ),
            }
        }
        MavCmd::MAV_CMD_REQUEST_MESSAGE => match p[0] as u32 {
            HOME_POSITION_ID => Outcome {
                result: MavResult::MAV_RESULT_ACCEPTED,
                text: None,
                reply: Some(Reply::Home),
            },
            AUTOPILOT_VERSION_ID => Outcome {
                result: MavResult::MAV_RESULT_ACCEPTED,
                text: None,
                reply: Some(Reply::Version),
            },
            _ => outcome(MavResult::MAV_RESULT_UNSUPPORTED, None),
        },
        #[allow(deprecated)] // MAVSDK and QGroundControl still send it
        MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => Outcome {
            result: MavResult::MAV_RESULT_ACCEPTED,
            text: None,
            reply: Some(Reply::Version),
        },
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => message_interval(v, p),
        MavCmd::MAV_CMD_NAV_LAND => land(v, Some("Landing at current position")),
        _ => outcome(MavResult::MAV_RESULT_UNSUPPORTED, None),
    }
}

/// Turns a SET_POSITION_TARGET_LOCAL_NED into a setpoint in the z-up local frame, honouring
/// the type mask as PX4 does (position, else velocity, else acceleration).
pub fn setpoint(d: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> Result<Setpoint, SetpointRefusal> {
    if d.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED {
        return Err(SetpointRefusal::Frame(d.coordinate_frame));
    }
    let m = d.type_mask;
    let used = |flags: [PositionTargetTypemask; 3]| flags.iter().all(|f| !m.contains(*f));
    let up = |x: f32, y: f32, z: f32| Vec3::new(f64::from(x), f64::from(y), -f64::from(z));
    let ok = |v: &Vec3, max: f64| v.iter().all(|c| c.is_finite()) && v.norm() <= max;
    use PositionTargetTypemask as T;
    let pos = used([
        T::POSITION_TARGET_TYPEMASK_X_IGNORE,
        T::POSITION_TARGET_TYPEMASK_Y_IGNORE,
        T::POSITION_TARGET_TYPEMASK_Z_IGNORE,
    ]);
    let vel = used([
        T::POSITION_TARGET_TYPEMASK_VX_IGNORE,
        T::POSITION_TARGET_TYPEMASK_VY_IGNORE,
        T::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
    ]);
    let acc = used([
        T::POSITION_TARGET_TYPEMASK_AX_IGNORE,
        T::POSITION_TARGET_TYPEMASK_AY_IGNORE,
        T::POSITION_TARGET_TYPEMASK_AZ_IGNORE,
    ]);
    let (p, v, a) = (
        up(d.x, d.y, d.z),
        up(d.vx, d.vy, d.vz),
        up(d.afx, d.afy, d.afz),
    );
    let zero = Vec3::zeros();
    let checked = |used: bool, x: Vec3, max: f64| -> Result<Vec3, SetpointRefusal> {
        if !used {
            Ok(zero)
        } else if ok(&x, max) {
            Ok(x)
        } else {
            Err(SetpointRefusal::Invalid)
        }
    };
    let (pc, vc, ac) = (
        checked(pos, p, 1e6)?,
        checked(vel, v, 1000.0)?,
        checked(acc, a, 1000.0)?,
    );
    if pos {
        Ok(Setpoint::Position(pc, vc, ac))
    } else if vel {
        Ok(Setpoint::Velocity(vc, ac))
    } else if acc {
        Ok(Setpoint::Accel(ac))
    } else {
        Err(SetpointRefusal::Empty)
    }
}

pub mod mission;

#[cfg(test)]
mod tests;
