//! The engage state machine, step by step in simulated time.

use super::*;
use crate::control::dialect::{AutopilotChoice, Identity, detect};
use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};
use skylane_model::px4;

const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
const MODE: MavCmd = MavCmd::MAV_CMD_DO_SET_MODE;

fn dialect(autopilot: MavAutopilot, mav_type: MavType) -> Option<Result<Dialect, Refusal>> {
    Some(detect(
        AutopilotChoice::Auto,
        Identity {
            autopilot,
            mav_type,
        },
    ))
}

fn px4() -> Option<Result<Dialect, Refusal>> {
    dialect(MavAutopilot::MAV_AUTOPILOT_PX4, MavType::MAV_TYPE_QUADROTOR)
}

fn h(armed: bool, mode: u32) -> Heard {
    Heard {
        armed,
        mode,
        altitude: 10.0,
        climb_rate: 0.0,
        home_z: None,
    }
}

/// A plan's first altitude: without one nothing is commanded.
const PLAN: Option<f64> = Some(30.0);

const POSCTL: u32 = px4::custom_mode(px4::MAIN_POSCTL, 0);

#[test]
fn mode_first_then_arm_with_a_doubling_backoff() {
    let d = px4();
    let mut e = Engage::default();
    assert_eq!(
        e.step(0.0, d, h(false, POSCTL), PLAN),
        (None, Change::None),
        "idle"
    );
    e.request();
    let cmd = |r: (Option<EngageCommand>, Change)| r.0.map(|c| c.0);
    assert_eq!(
        e.step(10.0, d, h(false, POSCTL), PLAN).0,
        Some((MODE, [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    );
    assert_eq!(cmd(e.step(10.9, d, h(false, POSCTL), PLAN)), None);
    assert_eq!(
        cmd(e.step(11.0, d, h(false, POSCTL), PLAN)),
        Some(MODE),
        "after 1 s"
    );
    assert_eq!(cmd(e.step(12.9, d, h(false, px4::OFFBOARD), PLAN)), None);
    assert_eq!(
        cmd(e.step(13.0, d, h(false, px4::OFFBOARD), PLAN)),
        Some(ARM),
        "after 2 s"
    );
    let mut t = 13.0;
    for wait in [4.0, 8.0, 8.0] {
        assert_eq!(
            cmd(e.step(t + wait - 0.01, d, h(false, px4::OFFBOARD), PLAN)),
            None
        );
        t += wait;
        assert_eq!(
            cmd(e.step(t, d, h(false, px4::OFFBOARD), PLAN)),
            Some(ARM),
            "{wait} s"
        );
    }
    assert_eq!(
        e.step(t + 0.1, d, h(true, px4::OFFBOARD), PLAN),
        (None, Change::Engaged)
    );
    assert_eq!(
        e.step(t + 100.0, d, h(true, px4::OFFBOARD), PLAN),
        (None, Change::None)
    );
    assert_eq!(e.phase(), Phase::Engaged);
}

#[test]
fn a_pilots_mode_change_or_disarm_is_never_fought() {
    let d = px4();
    let mut e = Engage::default();
    e.request();
    e.step(0.0, d, h(true, px4::OFFBOARD), PLAN);
    assert_eq!(e.phase(), Phase::Engaged);
    // The pilot switches to Position mode: override, and no command for ever after.
    let r = e.step(1.0, d, h(true, POSCTL), PLAN);
    assert_eq!(r, (None, Change::ModeOverride(px4::OFFBOARD, POSCTL)));
    for t in 2..200 {
        assert_eq!(e.step(f64::from(t), d, h(true, POSCTL), PLAN).0, None);
    }
    // The pilot selects OFFBOARD again: ours again, without a command.
    assert_eq!(
        e.step(201.0, d, h(true, px4::OFFBOARD), PLAN),
        (None, Change::Resumed)
    );
    // A disarm: override; a disarmed vehicle is never re-armed.
    assert_eq!(
        e.step(202.0, d, h(false, px4::OFFBOARD), PLAN),
        (None, Change::Disarmed)
    );
    for t in 203..300 {
        assert_eq!(
            e.step(f64::from(t), d, h(false, px4::OFFBOARD), PLAN).0,
            None
        );
    }
    // Only a new request engages again.
    e.request();
    assert_eq!(
        e.step(301.0, d, h(false, px4::OFFBOARD), PLAN)
            .0
            .map(|c| c.0),
        Some(ARM)
    );
}

#[test]
fn a_mode_change_while_engaging_is_an_override_too() {
    let d = px4();
    let mut e = Engage::default();
    e.request();
    assert!(e.step(0.0, d, h(false, POSCTL), PLAN).0.is_some());
    let hold = px4::HOLD;
    assert_eq!(
        e.step(0.5, d, h(false, hold), PLAN),
        (None, Change::ModeOverride(POSCTL, hold))
    );
    assert_eq!(e.step(9.0, d, h(false, hold), PLAN).0, None);
}

#[test]
fn ardupilot_gets_guided_never_a_px4_number() {
    let copter = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    );
    let mut e = Engage::default();
    e.request();
    let loiter = 5;
    assert_eq!(
        e.step(0.0, copter, h(false, loiter), PLAN).0,
        Some((MODE, [1.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    );
    assert_eq!(
        e.step(1.0, copter, h(false, 4), Some(30.0)).0.map(|c| c.0),
        Some(ARM)
    );
    let takeoff = e.step(1.5, copter, h(true, 4), Some(12.2)).0;
    assert_eq!(takeoff.map(|c| c.0), Some(MavCmd::MAV_CMD_NAV_TAKEOFF));
    assert_eq!(
        e.step(
            1.6,
            copter,
            Heard {
                altitude: 12.0,
                ..h(true, 4)
            },
            Some(12.2)
        )
        .1,
        Change::Engaged
    );
    // RTL (6) is not GUIDED: an override, not ours.
    assert_eq!(
        e.step(2.0, copter, h(true, 6), PLAN).1,
        Change::ModeOverride(4, 6)
    );
}

#[test]
fn an_unknown_vehicle_or_a_plane_on_the_ground_is_not_engaged() {
    let mut e = Engage::default();
    e.request();
    assert_eq!(
        e.step(0.0, None, h(false, 12), PLAN),
        (None, Change::None),
        "no heartbeat yet"
    );
    assert_eq!(e.phase(), Phase::Engaging, "keeps listening");
    let plane = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_FIXED_WING,
    );
    let (cmd, change) = e.step(1.0, plane, h(false, 12), PLAN);
    assert!(cmd.is_none() && matches!(change, Change::Refused(Refusal::NotFlying(_))));
    assert_eq!(e.phase(), Phase::Idle, "said once, then nothing");
    assert_eq!(e.step(2.0, plane, h(false, 12), PLAN), (None, Change::None));
    // Flying (armed) in LOITER: GUIDED, never an arm; engaged once in GUIDED.
    e.request();
    let guided = (MODE, [1.0, 15.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(e.step(3.0, plane, h(true, 12), PLAN).0, Some(guided));
    assert_eq!(
        e.step(3.5, plane, h(true, 15), PLAN),
        (None, Change::Engaged)
    );
    let rover = dialect(
        MavAutopilot::MAV_AUTOPILOT_PX4,
        MavType::MAV_TYPE_GROUND_ROVER,
    );
    e.request();
    let (cmd, change) = e.step(4.0, rover, h(true, 0), PLAN);
    assert!(cmd.is_none() && matches!(change, Change::Refused(Refusal::Airframe(..))));
}

#[test]
fn arducopter_armed_on_the_ground_takes_off_before_it_is_engaged() {
    let copter = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    );
    const GUIDED: u32 = 4;
    let at = |armed, altitude| Heard {
        armed,
        mode: GUIDED,
        altitude,
        climb_rate: 2.5,
        home_z: None,
    };
    let mut e = Engage::default();
    e.request();
    assert_eq!(
        e.step(0.0, copter, at(false, 0.0), None),
        (None, Change::None),
        "no plan yet: not armed, as it would disarm itself without a take-off"
    );
    assert_eq!(
        e.step(0.1, copter, at(false, 0.0), Some(30.0))
            .0
            .map(|c| c.0),
        Some(ARM)
    );
    let takeoff = (
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 30.0],
    );
    assert_eq!(
        e.step(0.5, copter, at(true, 0.0), Some(30.0)).0,
        Some(takeoff),
        "at once"
    );
    assert!(e.taking_off());
    assert_eq!(e.step(1.0, copter, at(true, 0.0), Some(30.0)).0, None);
    // Not lifted when the retry is due: the take-off was refused, sent again.
    assert_eq!(e.step(2.4, copter, at(true, 0.0), Some(30.0)).0, None);
    assert_eq!(
        e.step(2.5, copter, at(true, 0.0), Some(30.0)).0,
        Some(takeoff),
        "after 2 s"
    );
    assert_eq!(
        e.step(7.0, copter, at(true, 5.0), Some(30.0)).0,
        None,
        "climbing"
    );
    assert_eq!(
        e.step(9.0, copter, at(true, 20.0), Some(30.0)).0,
        None,
        "still climbing"
    );
    assert!(e.taking_off());
    assert_eq!(
        e.step(12.0, copter, at(true, 29.6), Some(30.0)),
        (None, Change::Engaged)
    );
    assert!(!e.taking_off());
    // Already flying in GUIDED when asked: engaged without a take-off.
    let mut e = Engage::default();
    e.request();
    assert_eq!(
        e.step(0.0, copter, at(true, 40.0), Some(30.0)),
        (None, Change::Engaged)
    );
    // Home is not our origin: the take-off levels off short of our altitude. Lifted and no
    // longer climbing, it is over.
    let mut e = Engage::default();
    e.request();
    e.step(0.0, copter, at(false, 0.0), Some(30.0));
    e.step(0.5, copter, at(true, 0.0), Some(30.0));
    let level = Heard {
        climb_rate: 0.02,
        ..at(true, 28.0)
    };
    assert_eq!(
        e.step(20.0, copter, level, Some(30.0)),
        (None, Change::Engaged)
    );
    // A new goal while it climbs does not forget the take-off.
    let mut e = Engage::default();
    e.request();
    e.step(0.0, copter, at(false, 0.0), Some(30.0));
    e.step(0.5, copter, at(true, 0.0), Some(30.0));
    e.request();
    assert!(e.taking_off());
    assert_eq!(e.step(1.0, copter, at(true, 3.0), Some(30.0)).0, None);
    // A disarm during the take-off (ArduCopter's auto-disarm) is an override.
    let mut e = Engage::default();
    e.request();
    e.step(0.0, copter, at(false, 0.0), Some(30.0));
    e.step(0.5, copter, at(true, 0.0), Some(30.0));
    assert_eq!(
        e.step(0.6, copter, at(false, 0.0), Some(30.0)),
        (None, Change::Disarmed)
    );
    assert!(!e.taking_off());
}

/// Issue 25, item 3: a request without a plan commanded the mode and arm anyway. It waits,
/// on every stack, and goes on as before once the plan is there.
#[test]
fn a_request_waits_for_a_plan_on_every_stack() {
    let copter = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    );
    let plane = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_FIXED_WING,
    );
    let px4_plane = dialect(
        MavAutopilot::MAV_AUTOPILOT_PX4,
        MavType::MAV_TYPE_FIXED_WING,
    );
    // (stack, what it heard, the first command once planned)
    let cases = [
        (px4(), h(false, POSCTL), MODE),
        (px4(), h(false, px4::OFFBOARD), ARM),
        (px4_plane, h(true, POSCTL), MODE),
        (copter, h(false, 5), MODE),
        (copter, h(false, 4), ARM),
        (plane, h(true, 12), MODE),
    ];
    for (d, heard, first) in cases {
        let mut e = Engage::default();
        e.request();
        for t in 0..100 {
            let r = e.step(f64::from(t), d, heard, None);
            assert_eq!(r, (None, Change::None), "{d:?} {heard:?} at {t}");
        }
        assert_eq!(e.phase(), Phase::Engaging, "{d:?}");
        let r = e.step(100.0, d, heard, PLAN);
        assert_eq!(r.0.map(|c| c.0), Some(first), "{d:?} {heard:?}");
    }
}

#[test]
fn param7_is_measured_from_home_position_not_the_arming_point() {
    let copter = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    );
    const GUIDED: u32 = 4;
    // Home locked 12 m below where the copter stands (DO_SET_HOME in the valley, armed on a
    // roof): arming leaves it there, and ArduCopter climbs to param7 above it.
    let at = |armed| Heard {
        armed,
        mode: GUIDED,
        altitude: 0.0,
        climb_rate: 0.0,
        home_z: Some(-12.0),
    };
    let mut e = Engage::default();
    e.request();
    assert_eq!(
        e.step(0.0, copter, at(false), Some(30.0)).0.map(|c| c.0),
        Some(ARM)
    );
    let (cmd, _) = e.step(0.5, copter, at(true), Some(30.0));
    assert_eq!(
        cmd,
        Some((
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 42.0]
        )),
        "30 m is 42 m above home"
    );
}

#[test]
fn a_takeoff_arducopter_would_refuse_as_downwards_is_refused_with_a_reason() {
    let copter = dialect(
        MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        MavType::MAV_TYPE_QUADROTOR,
    );
    const GUIDED: u32 = 4;
    // Armed on the ground 20 m below a locked home, asked for 1 m above where it stands (or
    // a height that is not a number): ArduCopter would answer FAILED, again and again.
    let at = |armed| Heard {
        armed,
        mode: GUIDED,
        altitude: 0.0,
        climb_rate: 0.0,
        home_z: Some(20.0),
    };
    for to in [1.0, -5.0, f64::NAN] {
        let mut e = Engage::default();
        e.request();
        assert_eq!(
            e.step(0.0, copter, at(false), Some(to)).0.map(|c| c.0),
            Some(ARM)
        );
        let (cmd, change) = e.step(0.5, copter, at(true), Some(to));
        assert_eq!(cmd, None, "no NAV_TAKEOFF for {to}");
        assert_eq!(change, Change::Refused(Refusal::TakeoffTooLow), "{to}");
        assert_eq!(
            e.phase(),
            Phase::Idle,
            "the request is dropped, not retried"
        );
        assert!(Refusal::TakeoffTooLow.to_string().contains("home"));
    }
}
