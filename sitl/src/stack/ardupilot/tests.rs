//! Tests of the ArduPilot personality.
use super::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;

fn landed() -> SimVehicle {
    let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 0.0), Profile::multicopter());
    ArduPilot.fit(&mut v, false);
    v
}

fn send(v: &mut SimVehicle, cmd: MavCmd, p1: f32, p2: f32, p7: f32) -> MavResult {
    command(v, cmd, [p1, p2, 0.0, 0.0, 0.0, 0.0, p7], 0.0).result
}

#[test]
fn guided_then_arm_then_takeoff_as_arducopter_wants() {
    let mut v = landed();
    assert!(
        v.position_every.is_none(),
        "SRn rates 0: nothing but HEARTBEAT"
    );
    let takeoff = MavCmd::MAV_CMD_NAV_TAKEOFF;
    assert_eq!(
        send(&mut v, takeoff, 0.0, 0.0, 20.0),
        MavResult::MAV_RESULT_FAILED
    );
    assert_eq!(
        send(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 4.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(custom_mode(&v), GUIDED);
    assert_eq!(
        send(&mut v, takeoff, 0.0, 0.0, 20.0),
        MavResult::MAV_RESULT_FAILED,
        "disarmed"
    );
    let arm = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
    assert_eq!(
        send(&mut v, arm, 1.0, 0.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        send(&mut v, takeoff, 0.0, 0.0, -5.0),
        MavResult::MAV_RESULT_FAILED
    );
    assert_eq!(
        send(&mut v, takeoff, 0.0, 0.0, 20.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.takeoff_to, Some(20.0));
    assert_eq!(
        send(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 6.0, 0.0),
        MavResult::MAV_RESULT_UNSUPPORTED,
        "RTL is not modelled"
    );
    assert_eq!(
        send(&mut v, MavCmd::MAV_CMD_DO_SET_MODE, 1.0, 5.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(custom_mode(&v), LOITER);
    assert_eq!(v.takeoff_to, None, "LOITER ends the take-off");
}

#[test]
#[allow(deprecated)]
fn data_streams_set_the_rates() {
    let mut v = landed();
    data_stream(&mut v, MavDataStream::MAV_DATA_STREAM_POSITION, 50, true);
    assert_eq!(v.position_every, Some(5));
    data_stream(&mut v, MavDataStream::MAV_DATA_STREAM_EXTRA1, 10, true);
    assert_eq!(v.attitude_every, Some(25));
    data_stream(&mut v, MavDataStream::MAV_DATA_STREAM_ALL, 0, true);
    assert_eq!((v.position_every, v.attitude_every), (None, None));
}

#[test]
#[allow(deprecated)]
fn extended_sys_state_comes_only_when_asked_by_interval() {
    let mut v = landed();
    assert_eq!(v.extended_every, None, "in none of the SRn_ groups");
    data_stream(&mut v, MavDataStream::MAV_DATA_STREAM_ALL, 10, true);
    assert_eq!(v.extended_every, None);
    let interval = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
    assert_eq!(
        send(&mut v, interval, 245.0, 500_000.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.extended_every, Some(125), "2 Hz");
}

#[test]
fn arducopter_lands_by_mode_9_or_nav_land() {
    let mut v = landed();
    v.state.pos.z = 10.0;
    assert_eq!(v.landing, LANDING);
    let land = MavCmd::MAV_CMD_DO_SET_MODE;
    assert_eq!(
        send(&mut v, land, 1.0, 9.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!((v.mode, custom_mode(&v)), (Mode::Land, LAND));
    v.set_mode(Mode::Offboard);
    assert_eq!(
        send(&mut v, MavCmd::MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.mode, Mode::Land);
    assert_eq!(ArduPilot.set_mode_params(1, 9)[1], 9.0);
}
