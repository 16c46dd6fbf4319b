//! The autopilot's answers to every command skylane sends: a refusal is journalled with the
//! command and its result, a refused carrot handed on for the control loop to act on.

use mavlink::dialects::ardupilotmega::{COMMAND_ACK_DATA, MavCmd, MavMessage, MavResult};

use super::tests::{from, goto_config};
use super::*;
use std::sync::Arc;

use crate::daemon::Telemetry;
use crate::daemon::fence::Fence;
use crate::daemon::goal_index::GoalIndex;
use crate::daemon::messages::SENT_COMMANDS;
use crate::daemon::router::effects::{Context, Effects};
use crate::daemon::surveil::FleetTelemetry;
use crate::world::World;

#[allow(
    clippy::needless_update,
    reason = "the MAVLink 2 extension fields, once built with them"
)]
fn ack(command: MavCmd, result: MavResult, to: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: to.0,
        target_component: to.1,
        ..Default::default()
    })
}

/// The goto router's decision on `msg` from the autopilot (system 1, component 1).
fn hear(msg: MavMessage) -> Effects {
    let cfg = goto_config();
    let w = World::from_boxes(0.0, []);
    let fleet = FleetTelemetry::new(&[], None);
    let (w, goals) = (Arc::new(w), GoalIndex::default());
    let ctx = Context {
        config: &cfg,
        world: &w,
        goals: &goals,
        fleet: &fleet,
        vehicle: &Telemetry::default(),
        fence: &Fence::default(),
        now: 1.0,
    };
    route(&ctx, &from(1, 1), &msg, Auth::Unsigned)
}

#[test]
fn a_denied_reposition_ack_is_handed_on_to_be_acted_on() {
    let reposition = MavCmd::MAV_CMD_DO_REPOSITION;
    let fx = hear(ack(reposition, MavResult::MAV_RESULT_DENIED, (1, 191)));
    assert_eq!(fx.refused, Some((reposition, MavResult::MAV_RESULT_DENIED)));
    // Said once per burst by the control loop, not once per carrot here.
    assert_eq!(fx.warn, None);
    for result in [
        MavResult::MAV_RESULT_FAILED,
        MavResult::MAV_RESULT_UNSUPPORTED,
        MavResult::MAV_RESULT_COMMAND_INT_ONLY,
    ] {
        assert_eq!(
            hear(ack(reposition, result, (0, 0))).refused,
            Some((reposition, result))
        );
    }
    let accepted = hear(ack(reposition, MavResult::MAV_RESULT_ACCEPTED, (1, 191)));
    assert_eq!(accepted.refused, None);
}

#[test]
fn a_refused_nav_takeoff_is_journalled_with_its_result() {
    let takeoff = MavCmd::MAV_CMD_NAV_TAKEOFF;
    let fx = hear(ack(takeoff, MavResult::MAV_RESULT_FAILED, (1, 191)));
    let warn = fx.warn.expect("a refused take-off is journalled");
    assert!(
        warn.contains("MAV_CMD_NAV_TAKEOFF") && warn.contains("MAV_RESULT_FAILED"),
        "{warn}"
    );
}

#[test]
fn every_command_skylane_sends_has_its_refusal_journalled() {
    for cmd in SENT_COMMANDS {
        let fx = hear(ack(cmd, MavResult::MAV_RESULT_DENIED, (1, 191)));
        assert_eq!(
            fx.refused,
            Some((cmd, MavResult::MAV_RESULT_DENIED)),
            "{cmd:?}"
        );
        if cmd != MavCmd::MAV_CMD_DO_REPOSITION {
            let warn = fx.warn.unwrap_or_default();
            assert!(warn.contains(&format!("{cmd:?}")), "{cmd:?}: {warn}");
        }
        let fine = hear(ack(cmd, MavResult::MAV_RESULT_IN_PROGRESS, (1, 191)));
        assert_eq!((fine.refused, fine.warn), (None, None), "{cmd:?}");
    }
}

#[test]
fn a_refusal_addressed_to_a_ground_station_is_not_ours() {
    // MAVLink 2's target fields: the answer to a GCS's reposition on a shared link.
    let fx = hear(ack(
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavResult::MAV_RESULT_DENIED,
        (255, 190),
    ));
    assert_eq!((fx.refused, fx.warn), (None, None));
}

#[test]
fn the_take_off_is_measured_from_the_home_position_heard_not_the_arming_point() {
    use mavlink::dialects::ardupilotmega::HOME_POSITION_DATA;

    use super::global_tests::{on_earth, vehicle};
    use crate::daemon::router::effects::Report;
    // Home 5 m up (where the copter booted), then reported down at world z 0 (DO_SET_HOME
    // there, locked): the take-off's param7 is measured from what HOME_POSITION says.
    let mut t = vehicle();
    let before = t.observation(0.5).home_z.expect("home placed in the world");
    assert!((before - 5.0).abs() < 0.01, "{before}");
    let (lat, lon, alt) = on_earth(0.0, 0.0, 0.0);
    let msg = MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: lat,
        longitude: lon,
        altitude: (alt * 1000.0).round() as i32,
        ..Default::default()
    });
    let fx = super::global_tests::hear_anchored(from(1, 1), msg);
    let Some((_, report @ Report::Home(_))) = fx.report else {
        panic!("HOME_POSITION is a report: {fx:?}");
    };
    t.apply(&report, 1.0);
    let home_z = t.observation(1.0).home_z.expect("home placed in the world");
    assert!(home_z.abs() < 0.01, "{home_z}");
}
