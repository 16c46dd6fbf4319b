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
    AUTOPILOT_VERSION_ID, HOME_POSITION_ID, Inclusions, MissionProtocol, Outcome, Param,
    Personality, Reply, SetpointRefusal, Stack, WithoutGps, message_interval, outcome,
};
use crate::clock::PHYSICS_HZ;
use crate::vehicle::{Mode, OFFBOARD_LOSS_S, Rules, Setpoint, SimVehicle};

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

    /// OFFBOARD with `COM_OF_LOSS_T`; a `Normal` link also gets LOCAL_POSITION_NED at 1 Hz.
    fn fit(&self, v: &mut SimVehicle, normal_link: bool) {
        v.rules = Rules::Offboard {
            loss_s: OFFBOARD_LOSS_S,
        };
        if normal_link {
            v.position_every = Some(u64::from(PHYSICS_HZ));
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

/// The magic param2 that forces a disarm in the air.
pub const FORCE_DISARM: f32 = 21196.0;

/// `custom_mode` of a heartbeat for `mode`.
pub fn custom_mode(mode: Mode) -> u32 {
    match mode {
        Mode::Offboard => OFFBOARD,
        Mode::Hold | Mode::Brake => HOLD,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stack::{ATTITUDE_ID, LOCAL_POSITION_NED_ID};
    use skylane_model::vehicle::Profile;

    fn accel_sp(ax: f32) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            afx: ax,
            afz: -0.5,
            type_mask: PositionTargetTypemask::from_bits_retain(3135),
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        }
    }

    /// Issue 25, item 8: the SITL could not present a VTOL, so no test could show what a PX4
    /// VTOL in forward flight does with skylane's setpoints.
    #[test]
    fn a_px4_vtol_says_its_vtol_state_and_in_forward_flight_flies_only_position_setpoints() {
        use crate::telemetry::{extended_sys_state, heartbeat};
        use mavlink::dialects::common::{MavMessage, MavType};
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 30.0), Profile::multicopter());
        let accel = setpoint(&accel_sp(1.0)).unwrap();
        let position = Setpoint::Position(Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
        assert!(!Px4.refuses(&v, &accel), "a quadrotor flies acceleration");
        use MavVtolState::*;
        for (state, fw) in [
            (MAV_VTOL_STATE_MC, false),
            (MAV_VTOL_STATE_TRANSITION_TO_MC, false),
            (MAV_VTOL_STATE_TRANSITION_TO_FW, true),
            (MAV_VTOL_STATE_FW, true),
        ] {
            v.vtol = Some(state);
            assert_eq!(Px4.refuses(&v, &accel), fw, "{state:?}");
            assert!(!Px4.refuses(&v, &position), "{state:?}");
            let MavMessage::EXTENDED_SYS_STATE(e) = extended_sys_state(&v) else {
                panic!()
            };
            assert_eq!(e.vtol_state, state);
            let MavMessage::HEARTBEAT(h) = heartbeat(&v, Px4.autopilot(), 0) else {
                panic!()
            };
            assert_eq!(h.mavtype, MavType::MAV_TYPE_VTOL_FIXEDROTOR);
        }
    }

    #[test]
    fn heartbeat_modes_are_pxs_wire_values() {
        // QGroundControl shows 0x00060000 as Offboard and 0x03040000 as Hold.
        assert_eq!(custom_mode(Mode::Offboard), 0x0006_0000);
        assert_eq!(custom_mode(Mode::Hold), 0x0304_0000);
    }

    #[test]
    fn set_message_interval_sets_the_position_and_attitude_periods() {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 10.0), Profile::multicopter());
        v.position_every = Some(250);
        let ask = |v: &mut SimVehicle, id: u32, us: f32| {
            command(
                v,
                MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                [id as f32, us, 0.0],
                0.0,
            )
            .result
        };
        assert_eq!(
            ask(&mut v, LOCAL_POSITION_NED_ID, 20_000.0),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(
            v.position_every,
            Some(5),
            "50 Hz is every 5th step at 250 Hz"
        );
        assert_eq!(
            ask(&mut v, ATTITUDE_ID, 100_000.0),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert_eq!(v.attitude_every, Some(25));
        ask(&mut v, LOCAL_POSITION_NED_ID, -1.0);
        assert_eq!(v.position_every, None, "-1 stops it");
        ask(&mut v, LOCAL_POSITION_NED_ID, 0.0);
        assert_eq!(v.position_every, Some(5), "0 is the default");
        assert_eq!(
            ask(&mut v, LOCAL_POSITION_NED_ID, f32::NAN),
            MavResult::MAV_RESULT_DENIED
        );
        assert_eq!(
            ask(&mut v, 1, 1000.0),
            MavResult::MAV_RESULT_ACCEPTED,
            "not modelled"
        );
    }

    #[test]
    fn mask_3135_is_an_acceleration_setpoint_in_z_up() {
        assert_eq!(
            setpoint(&accel_sp(1.0)).unwrap(),
            Setpoint::Accel(Vec3::new(1.0, 0.0, 0.5))
        );
        assert_eq!(setpoint(&accel_sp(f32::NAN)), Err(SetpointRefusal::Invalid));
        let mut body = accel_sp(1.0);
        body.coordinate_frame = MavFrame::MAV_FRAME_BODY_FRD;
        assert!(matches!(setpoint(&body), Err(SetpointRefusal::Frame(_))));
    }

    #[test]
    fn velocity_and_position_masks_are_honoured() {
        let mut d = accel_sp(0.0);
        d.vx = 2.0;
        d.vz = -1.0;
        d.type_mask = PositionTargetTypemask::from_bits_retain(0b1101_1100_0111); // velocity only (3527)
        assert_eq!(
            setpoint(&d).unwrap(),
            Setpoint::Velocity(Vec3::new(2.0, 0.0, 1.0), Vec3::zeros())
        );
        d.x = 10.0;
        d.z = -30.0;
        d.type_mask = PositionTargetTypemask::from_bits_retain(0b1101_1111_1000); // position only
        assert_eq!(
            setpoint(&d).unwrap(),
            Setpoint::Position(Vec3::new(10.0, 0.0, 30.0), Vec3::zeros(), Vec3::zeros())
        );
        d.type_mask = PositionTargetTypemask::from_bits_retain(0b1101_1111_1111);
        assert_eq!(setpoint(&d), Err(SetpointRefusal::Empty));
    }

    #[test]
    fn offboard_needs_a_fresh_stream() {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 10.0), Profile::multicopter());
        let o = command(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 6.0, 0.0], 5.0);
        assert_eq!(o.result, MavResult::MAV_RESULT_DENIED);
        v.set_setpoint(Setpoint::Accel(Vec3::zeros()), 4.5);
        let o = command(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 6.0, 0.0], 5.0);
        assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(v.mode, Mode::Offboard);
        let o = command(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 2.0, 0.0], 5.0);
        assert_eq!(o.result, MavResult::MAV_RESULT_UNSUPPORTED);
        assert_eq!(custom_mode(Mode::Offboard), 6 << 16);
        assert_eq!(custom_mode(Mode::Hold), (4 << 16) | (3 << 24));
    }

    #[test]
    fn arming_and_disarming_rules() {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 10.0), Profile::multicopter());
        assert_eq!(
            command(
                &mut v,
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0],
                0.0
            )
            .result,
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert!(v.armed);
        assert_eq!(
            command(
                &mut v,
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [0.0, 0.0, 0.0],
                0.0
            )
            .result,
            MavResult::MAV_RESULT_DENIED
        );
        assert_eq!(
            command(
                &mut v,
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [0.0, FORCE_DISARM, 0.0],
                0.0
            )
            .result,
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert!(!v.armed);
    }
}
