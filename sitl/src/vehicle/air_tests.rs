//! The double integrator in wind, with lag and with estimator error.
use super::*;
use crate::air::Glitch;
use skylane_model::geometry::Aabb;

const DT: f64 = 1.0 / 250.0;

fn none() -> BoxIndex {
    BoxIndex::new(Vec::new())
}

/// Armed at 20 m in `air`, flying the acceleration `a` in offboard.
fn flying(air: AirConfig, a: Vec3) -> SimVehicle {
    let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 20.0), Profile::multicopter());
    v.armed = true;
    v.set_air(air, 7);
    v.set_setpoint(Setpoint::Accel(a), 0.0);
    v.set_mode(Mode::Offboard);
    v
}

/// Steps `v` from `from` for `seconds`, the setpoint refreshed; the events.
fn fly(v: &mut SimVehicle, from: f64, seconds: f64, buildings: &BoxIndex) -> Vec<Event> {
    let mut ev = Vec::new();
    let steps = (seconds / DT).round() as usize;
    for k in 0..steps {
        let t = from + k as f64 * DT;
        if let Some(sp) = v.setpoint {
            v.set_setpoint(sp, t);
        }
        v.step(t, DT, buildings, &mut ev);
    }
    ev
}

#[test]
fn with_drag_a_zero_acceleration_drifts_to_the_winds_velocity() {
    let air = AirConfig {
        wind: Vec3::new(0.0, 5.0, 0.0),
        drag: 0.5,
        ..AirConfig::default()
    };
    let mut v = flying(air, Vec3::zeros());
    assert!(fly(&mut v, 0.0, 20.0, &none()).is_empty());
    assert!((v.state.vel.y - 5.0).abs() < 0.01, "{:?}", v.state.vel);
    assert!(v.state.vel.x.abs() < 1e-9 && v.state.pos.y > 70.0);
    // Still air with drag: a vehicle at rest stays at rest.
    let mut calm = flying(
        AirConfig {
            drag: 0.5,
            ..AirConfig::default()
        },
        Vec3::zeros(),
    );
    fly(&mut calm, 0.0, 5.0, &none());
    assert_eq!(calm.state.vel, Vec3::zeros());
}

#[test]
fn holding_in_wind_it_leans_into_the_air_against_the_drag() {
    let air = AirConfig {
        wind: Vec3::new(0.0, 9.0, 0.0),
        drag: 0.3,
        lag_s: 0.3,
        ..AirConfig::default()
    };
    let mut v = flying(air, Vec3::zeros());
    v.set_mode(Mode::Hold);
    fly(&mut v, 0.0, 30.0, &none());
    // Settled: its thrust cancels the drag of 9 m/s of wind, 2.7 m/s² toward the west.
    assert!(v.state.vel.norm() < 0.01, "{:?}", v.state.vel);
    assert!(
        (v.thrust - Vec3::new(0.0, -2.7, 0.0)).norm() < 0.01,
        "{:?}",
        v.thrust
    );
    let (roll, pitch) = crate::telemetry::lean(&v.thrust);
    assert!((roll + (2.7f64 / 9.81).atan()).abs() < 1e-3 && pitch.abs() < 1e-6);
}

#[test]
fn the_commanded_acceleration_is_reached_through_the_lag() {
    let air = AirConfig {
        lag_s: 0.3,
        ..AirConfig::default()
    };
    let mut v = flying(air, Vec3::new(2.0, 0.0, 0.0));
    fly(&mut v, 0.0, 0.3, &none());
    let reached = v.acc.x / 2.0;
    assert!(
        (reached - (1.0 - (-1.0f64).exp())).abs() < 0.01,
        "{reached}"
    );
    fly(&mut v, 0.3, 3.0, &none());
    assert!((v.acc.x - 2.0).abs() < 1e-3, "{:?}", v.acc);
}

#[test]
fn a_glitch_moves_the_reported_position_and_the_hold_follows_it() {
    let air = AirConfig {
        glitch: Some(Glitch {
            at_s: 1.0,
            north: 5.0,
            east: 0.0,
        }),
        ..AirConfig::default()
    };
    let mut v = flying(air, Vec3::zeros());
    v.set_mode(Mode::Hold);
    let ev = fly(&mut v, 0.0, 2.0, &none());
    assert_eq!(ev, vec![Event::PositionReset(Vec3::new(5.0, 0.0, 0.0))]);
    assert!((v.sensed().pos - v.state.pos - Vec3::new(5.0, 0.0, 0.0)).norm() < 1e-9);
    // The hold keeps the place it believes it holds: the true vehicle moves 5 m south.
    fly(&mut v, 2.0, 20.0, &none());
    assert!((v.state.pos.x + 5.0).abs() < 0.1, "{:?}", v.state.pos);
    assert!(v.sensed().pos.x.abs() < 0.1);
}

#[test]
fn collisions_are_judged_on_the_true_position_not_the_reported_one() {
    // A step of 30 m north puts the reported position inside a building the vehicle is
    // nowhere near.
    let air = AirConfig {
        glitch: Some(Glitch {
            at_s: 0.5,
            north: 30.0,
            east: 0.0,
        }),
        ..AirConfig::default()
    };
    let block = BoxIndex::new(vec![Aabb::from_row([25.0, -10.0, 0.0, 35.0, 10.0, 50.0])]);
    let mut v = flying(air, Vec3::zeros());
    let ev = fly(&mut v, 0.0, 1.0, &block);
    assert!(block.box_containing(&v.sensed().pos).is_some());
    assert_eq!(ev, vec![Event::PositionReset(Vec3::new(30.0, 0.0, 0.0))]);
    assert!(!v.crashed);
}

#[test]
fn the_same_seed_flies_the_same_gusts() {
    let air = AirConfig {
        wind: Vec3::new(3.0, 0.0, 0.0),
        gust_rms: 2.0,
        drag: 0.3,
        position_noise_m: 0.5,
        ..AirConfig::default()
    };
    let run = || {
        let mut v = flying(air, Vec3::zeros());
        fly(&mut v, 0.0, 10.0, &none());
        (v.state, v.sensed())
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert!((a.1.pos - a.0.pos).norm() > 0.0, "the estimate wanders");
}
