//! ATTITUDE checked into reports: a goto mission's autopilot (a multicopter's lean, for the
//! air's push while the autopilot flies itself) and a surveil fleet's vehicles; implausible
//! or non-finite angles counted.

use mavlink::dialects::ardupilotmega::{ATTITUDE_DATA, MavMessage};

use super::tests::{decide, from, goto_config, surveil_config};
use super::*;
use crate::daemon::router::effects::{Count, Report, Slot};

#[test]
fn a_goto_autopilots_attitude_is_stored_and_anothers_is_not() {
    let cfg = goto_config();
    let lean = MavMessage::ATTITUDE(ATTITUDE_DATA {
        roll: -0.27,
        pitch: 0.1,
        yaw: 3.0,
        ..Default::default()
    });
    let fx = decide(&cfg, from(1, 1), lean, Auth::Unsigned);
    let Some((Slot::Autopilot, Report::Attitude(a))) = fx.report else {
        panic!("{fx:?}");
    };
    assert_eq!(
        (a.roll, a.pitch, a.yaw),
        (f64::from(-0.27f32), f64::from(0.1f32), 3.0)
    );
    let foreign = MavMessage::ATTITUDE(ATTITUDE_DATA::default());
    let fx = decide(&cfg, from(2, 1), foreign, Auth::Unsigned);
    assert_eq!(fx.report, None, "another system's attitude is not ours");
}

#[test]
fn a_fleet_vehicles_attitude_is_stored_and_an_absurd_one_counted() {
    let cfg = surveil_config();
    let att = |roll: f32| {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            roll,
            yaw: 1.0,
            ..Default::default()
        })
    };
    let fx = decide(&cfg, from(11, 1), att(0.3), Auth::Unsigned);
    assert!(matches!(
        fx.report,
        Some((Slot::Vehicle(0), Report::Attitude(_)))
    ));
    let fx = decide(&cfg, from(11, 1), att(2.0), Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::BadTelemetry), "roll beyond 90°");
    let nose_up = MavMessage::ATTITUDE(ATTITUDE_DATA {
        pitch: f32::NAN,
        ..Default::default()
    });
    let fx = decide(&cfg, from(11, 1), nose_up, Auth::Unsigned);
    assert_eq!(fx.count, Some(Count::BadTelemetry), "pitch not a number");
}
