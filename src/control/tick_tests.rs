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
