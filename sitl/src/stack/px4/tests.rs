//! Tests of the PX4 personality.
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

#[test]
fn px4_lands_by_do_set_mode_auto_land_or_nav_land_and_says_so_in_its_heartbeat() {
    let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 10.0), Profile::multicopter());
    Px4.fit(&mut v, false);
    assert_eq!(v.landing, LANDING);
    let o = command(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 4.0, 6.0], 0.0);
    assert_eq!(
        (o.result, v.mode),
        (MavResult::MAV_RESULT_ACCEPTED, Mode::Land)
    );
    assert_eq!(
        custom_mode(Mode::Land),
        0x0604_0000,
        "AUTO in byte 3, LAND in byte 4"
    );
    v.set_mode(Mode::Hold);
    let o = command(&mut v, MavCmd::MAV_CMD_NAV_LAND, [0.0; 3], 0.0);
    assert_eq!(o.result, MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(o.text.as_deref(), Some("Landing at current position"));
    assert_eq!(v.mode, Mode::Land);
    assert_eq!(Px4.set_mode_params(1, 0x0604_0000)[1..3], [4.0, 6.0]);
}
