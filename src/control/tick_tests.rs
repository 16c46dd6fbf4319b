//! The core's tick in simulated time, beside the engage sequence: a held engage, and the
//! measured state carried to the tick.

use super::tests::{DT, ahead, hovering, settings};
use super::*;

#[test]
fn a_held_engage_streams_setpoints_but_commands_nothing_until_released() {
    let (mut r, g) = ahead();
    let mut c = VehicleControl::new(settings(true)).unwrap();
    c.hold_engage(true);
    let (mut setpoints, mut commands) = (0, 0);
    for k in 0..100 {
        let now = k as f64 * DT;
        let t = c.tick(now, &hovering(now), Guide::Path(&mut r, g));
        setpoints += usize::from(t.setpoint.is_some());
        commands += usize::from(t.command.is_some());
    }
    assert!(setpoints > 50, "{setpoints} setpoints while held");
    assert_eq!(commands, 0, "no mode or arm command while held");
    c.hold_engage(false);
    let first = (100..200).find(|&k| {
        let now = k as f64 * DT;
        c.tick(now, &hovering(now), Guide::Path(&mut r, g))
            .command
            .is_some()
    });
    assert!(first.is_some(), "an engage command once released");
}

#[test]
fn a_tick_starts_from_the_state_carried_to_it_under_the_last_setpoint() {
    // Moving at 5 m/s, holding (brake: -0.8 v). One core ticks on a fresh sample, the other
    // 40 ms after its sample: it starts from the velocity the last setpoint made since.
    let moving = |at: f64| Observation {
        state: State {
            pos: Vec3::new(0.0, 0.0, 20.0),
            vel: Vec3::new(5.0, 0.0, 0.0),
        },
        ..hovering(at)
    };
    let (mut a, mut b) = (
        VehicleControl::new(settings(false)).unwrap(),
        VehicleControl::new(settings(false)).unwrap(),
    );
    let sent = a.tick(0.0, &moving(0.0), Guide::None).setpoint.unwrap();
    assert_eq!(b.tick(0.0, &moving(0.0), Guide::None).setpoint, Some(sent));
    let on_time = a.tick(0.04, &moving(0.04), Guide::None).setpoint.unwrap();
    let late = b.tick(0.04, &moving(0.0), Guide::None).setpoint.unwrap();
    assert!((on_time.x - (-4.0)).abs() < 1e-9, "{on_time:?}");
    // v = 5 + 0.04 * (-4) = 4.84, braked at -0.8 v.
    assert!((late.x - (-0.8 * 4.84)).abs() < 1e-9, "{late:?}");
}

/// A hovering core told by `report(now)` (an observation's deviation and EKF word) about its
/// estimate for 15 s with a 15 m planning buffer: when it went uncertain, when accurate
/// again, and whether it held at each tick.
fn estimate_judged(
    report: impl Fn(f64) -> (Option<f64>, Option<bool>),
) -> (Vec<f64>, Vec<f64>, Vec<(f64, bool)>) {
    use super::tests::PX4_OFFBOARD;
    use super::uncertain::UncertainChange;
    let (mut r, g) = ahead();
    let mut c = VehicleControl::new(settings(false)).unwrap();
    c.set_planning_buffer(15.0);
    let (mut starts, mut ends, mut held) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..300 {
        let now = k as f64 * DT;
        let (position_sigma, position_lost) = report(now);
        let obs = Observation {
            armed: true,
            custom_mode: PX4_OFFBOARD,
            position_sigma,
            position_lost,
            ..hovering(now)
        };
        let t = c.tick(now, &obs, Guide::Path(&mut r, g));
        match t.events.uncertain {
            UncertainChange::Started { .. } | UncertainChange::Lost => starts.push(now),
            UncertainChange::Ended { .. } => ends.push(now),
            UncertainChange::None => {}
        }
        held.push((now, t.events.holding));
    }
    (starts, ends, held)
}

#[test]
fn an_uncertain_estimate_holds_until_it_is_accurate_again_for_five_seconds() {
    // A deviation of 3 m (over the 2.5 m that three of them in half of 15 m allow) from 2 s
    // to 6 s, else 0.5 m; then an EKF that says it has no horizontal position from 2 s to 6 s.
    let during = |t: f64| (2.0..6.0).contains(&t);
    let deviation = |t: f64| (Some(if during(t) { 3.0 } else { 0.5 }), None);
    let no_position = |t: f64| (None, Some(during(t)));
    for (starts, ends, held) in [estimate_judged(deviation), estimate_judged(no_position)] {
        assert_eq!(starts.len(), 1, "{starts:?}");
        assert_eq!(ends.len(), 1, "{ends:?}");
        assert!((starts[0] - 2.0).abs() < 1e-6 && (ends[0] - 6.0).abs() < 1e-6);
        // Held from the start of it to 5 s after its end, and not before or after.
        for (now, holding) in held {
            let want = (2.0..11.0 - 1e-6).contains(&now);
            assert_eq!(holding, want, "at {now:.2} s");
        }
    }
}
