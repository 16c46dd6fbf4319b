//! The core flying against a steady push of the air (drag toward an 8 m/s wind), with and
//! without the disturbance estimate, in the same run: the estimate must cut the mean distance
//! from the path at least threefold, and every command stays within `a_max`. Taking over from
//! the autopilot's own hover, the push its lean showed is flown from the first tick.

use super::tests::{PX4_OFFBOARD, PX4_QUAD};
use super::*;
use crate::flight::{Scenario, prepare};
use crate::mpc::reference::PathReference;
use crate::planner::PlannerConfig;
use crate::world::{Obstacle, World};
use skylane_model::geometry::Aabb;

/// The path round a block in the way (it turns twice round it): the scenario, the planned
/// path and its reference.
fn round_the_block() -> (Scenario, Vec<Vec3>, PathReference) {
    let world = World {
        obstacles: vec![Obstacle {
            name: None,
            bounds: Aabb::from_row([150.0, -100.0, 0.0, 250.0, 60.0, 200.0]),
        }],
        ..World::from_boxes(5.0, [])
    };
    let sc = Scenario {
        world,
        start: Vec3::new(0.0, 0.0, 20.0),
        goal: Vec3::new(400.0, 0.0, 20.0),
        initial_velocity: None,
    };
    let plan = prepare(&sc, Profile::multicopter(), &PlannerConfig::default()).unwrap();
    let path = plan.plan.path.clone();
    let reference = plan.reference();
    (sc, path, reference)
}

/// A multicopter's core with the estimate at `bandwidth` (0: none).
fn multicopter(bandwidth: f64) -> VehicleControl {
    let mpc = MpcConfig {
        disturbance_bandwidth: bandwidth,
        ..MpcConfig::default()
    };
    VehicleControl::new(ControlSettings::goto(
        Profile::multicopter(),
        mpc,
        0.5,
        false,
    ))
    .unwrap()
}

/// Distance from `p` to the polyline `path`.
fn off(path: &[Vec3], p: &Vec3) -> f64 {
    path.windows(2)
        .map(|w| crate::geometry::point_segment_distance(p, &w[0], &w[1]))
        .fold(f64::INFINITY, f64::min)
}

/// An 8 m/s wind from the west.
const WIND: Vec3 = Vec3::new(0.0, 8.0, 0.0);

/// The air's push on a vehicle at velocity `v` in `wind`: drag, 0.2/s.
fn push(v: &Vec3, wind: &Vec3) -> Vec3 {
    (wind - v) * 0.2
}

/// Mean and largest distance of the flown track from the planned path, and the largest
/// command, with the estimate at `bandwidth` (0: none).
fn fly(bandwidth: f64) -> (f64, f64, f64) {
    let (sc, path, mut reference) = round_the_block();
    let mut core = multicopter(bandwidth);
    let mut s = State {
        pos: sc.start,
        vel: Vec3::zeros(),
    };
    let (mut sum, mut worst, mut n, mut top) = (0.0, 0.0f64, 0.0, 0.0f64);
    let dt = core.dt();
    // Physics at 10x the control rate; telemetry every physics step.
    let sub = 10;
    let mut acc = Vec3::zeros();
    for k in 0..(120.0 / dt) as usize {
        let t = k as f64 * dt;
        let obs = Observation {
            state: s,
            at: Some(t),
            identity: Some(PX4_QUAD),
            armed: true,
            custom_mode: PX4_OFFBOARD,
            position_rate_hz: Some(50.0),
            ..Observation::default()
        };
        let tick = core.tick(t, &obs, Guide::Path(&mut reference, sc.goal));
        if let Some(a) = tick.setpoint {
            acc = a;
        }
        top = top.max(acc.norm());
        for _ in 0..sub {
            s = s.step(&(acc + push(&s.vel, &WIND)), dt / sub as f64);
        }
        let off = off(&path, &s.pos);
        sum += off;
        n += 1.0;
        worst = worst.max(off);
        if tick.events.at_goal {
            break;
        }
    }
    (sum / n, worst, top)
}

/// Hovering 10 s in the wind under the autopilot's own position hold (PX4 POSCTL: a PD on
/// the spot it was left at, its integrator settled on the drag), leaning against the drag as a multicopter does (its ATTITUDE
/// given when `lean`, as `skylane-sitl` leans), then switched to OFFBOARD: the largest
/// distance from the path over the first 5 s of skylane's flight in `wind`, and the push it
/// took over with.
fn hover_then_fly(lean: bool, wind: Vec3) -> (f64, Option<Vec3>) {
    let (sc, path, mut reference) = round_the_block();
    let mut core = multicopter(1.5);
    let mut s = State {
        pos: sc.start,
        vel: Vec3::zeros(),
    };
    let dt = core.dt();
    let (sub, g) = (10, skylane_model::fixed_wing::G);
    let (mut acc, mut thrust, mut worst, mut taken) = (Vec3::zeros(), Vec3::zeros(), 0.0, None);
    for k in 0..(15.0 / dt) as usize {
        let t = k as f64 * dt;
        let hovering = t < 10.0;
        let total = (thrust.x.powi(2) + thrust.y.powi(2) + g * g).sqrt();
        let obs = Observation {
            state: s,
            at: Some(t),
            identity: Some(PX4_QUAD),
            armed: true,
            custom_mode: if hovering {
                skylane_model::px4::custom_mode(skylane_model::px4::MAIN_POSCTL, 0)
            } else {
                PX4_OFFBOARD
            },
            position_rate_hz: Some(50.0),
            home_z: Some(0.0),
            attitude: lean.then(|| Attitude {
                roll: (thrust.y / total).asin(),
                pitch: (-thrust.x).atan2(g),
                yaw: 0.0,
            }),
            ..Observation::default()
        };
        let tick = core.tick(t, &obs, Guide::Path(&mut reference, sc.goal));
        taken = taken.or(tick.events.push_at_takeover);
        if let Some(a) = tick.setpoint {
            acc = a;
        }
        for _ in 0..sub {
            thrust = if hovering {
                (sc.start - s.pos) * 1.0 - s.vel * 2.0 - push(&Vec3::zeros(), &wind)
            } else {
                acc
            };
            s = s.step(&(thrust + push(&s.vel, &wind)), dt / sub as f64);
        }
        if !hovering {
            worst = off(&path, &s.pos).max(worst);
        }
    }
    (worst, taken)
}

#[test]
fn taking_over_from_a_hover_in_wind_the_lean_has_the_push_ready() {
    let (blind, none) = hover_then_fly(false, WIND);
    let (leaning, taken) = hover_then_fly(true, WIND);
    let (still, _) = hover_then_fly(true, Vec3::zeros());
    println!(
        "first 5 s off the path: {leaning:.2} m leaning, {blind:.2} m from zero, still {still:.2} m"
    );
    assert_eq!(none, None, "nothing read without an attitude");
    let truth = push(&Vec3::zeros(), &WIND);
    assert!(
        taken.is_some_and(|d| (d - truth).norm() < 0.1),
        "{taken:?} against {truth:?}"
    );
    // What is left leaning is the full command's share, which the crosswind leaves short
    // of the path's (still air: none).
    assert!(
        leaning <= 0.75 * blind,
        "{leaning:.2} m leaning, {blind:.2} m from zero"
    );
    assert!(still < 0.05, "{still}");
}

#[test]
fn the_estimate_cuts_the_tracking_error_in_a_steady_wind_at_least_threefold() {
    let (without, worst_without, _) = fly(0.0);
    let (with, worst_with, top) = fly(1.5);
    assert!(
        with * 3.0 <= without,
        "mean {with:.3} m with the estimate, {without:.3} m without"
    );
    assert!(
        worst_with < worst_without,
        "{worst_with} vs {worst_without}"
    );
    assert!(top <= Profile::multicopter().a_max * (1.0 + 1e-9), "{top}");
}

#[test]
fn nothing_is_estimated_while_the_autopilot_does_not_fly_the_setpoints() {
    // Disarmed on the ground: the path's command is not flown, the velocity stays zero.
    let mut core = multicopter(1.5);
    let dt = core.dt();
    for k in 0..200 {
        let t = k as f64 * dt;
        let obs = Observation {
            state: State {
                pos: Vec3::zeros(),
                vel: Vec3::zeros(),
            },
            at: Some(t),
            identity: Some(PX4_QUAD),
            position_rate_hz: Some(50.0),
            ..Observation::default()
        };
        // Asked to brake from rest, then nudged by a made-up command: still nothing flown.
        core.sent = Vec3::new(2.0, 0.0, 0.0);
        core.tick(t, &obs, Guide::None);
    }
    assert_eq!(core.disturbance(), Some(Vec3::zeros()));
}

/// Standing armed on a roof 10 m above home, tilted 5° as the roof is, under the autopilot's
/// own hold for 3 s, then switched to OFFBOARD: the push taken over with, the autopilot's land
/// detector saying `on_ground`.
fn push_taken_on_a_roof(on_ground: Option<bool>) -> Option<Vec3> {
    let (sc, _, mut reference) = round_the_block();
    let mut core = multicopter(1.5);
    let dt = core.dt();
    let mut taken = None;
    for k in 0..(4.0 / dt) as usize {
        let t = k as f64 * dt;
        let obs = Observation {
            state: State {
                pos: sc.start,
                vel: Vec3::zeros(),
            },
            at: Some(t),
            identity: Some(PX4_QUAD),
            armed: true,
            custom_mode: if t < 3.0 {
                skylane_model::px4::custom_mode(skylane_model::px4::MAIN_POSCTL, 0)
            } else {
                PX4_OFFBOARD
            },
            position_rate_hz: Some(50.0),
            home_z: Some(sc.start.z - 10.0),
            attitude: Some(Attitude {
                roll: 5f64.to_radians(),
                pitch: 0.0,
                yaw: 0.0,
            }),
            on_ground,
            ..Observation::default()
        };
        let tick = core.tick(t, &obs, Guide::Path(&mut reference, sc.goal));
        taken = taken.or(tick.events.push_at_takeover);
    }
    taken
}

#[test]
fn a_lean_on_the_ground_above_home_is_the_ground_s_not_the_air_s() {
    // Height above home alone reads the roof's tilt as a push of g tan 5° = 0.86 m/s².
    let unsaid = push_taken_on_a_roof(None);
    assert!(unsaid.is_some_and(|d| d.norm() > 0.5), "{unsaid:?}");
    assert_eq!(push_taken_on_a_roof(Some(true)), None, "on the ground");
    assert!(push_taken_on_a_roof(Some(false)).is_some(), "in the air");
}
