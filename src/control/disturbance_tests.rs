//! The core flying against a steady push of the air (drag toward an 8 m/s wind), with and
//! without the disturbance estimate, in the same run: the estimate must cut the mean distance
//! from the path at least threefold, and every command stays within `a_max`.

use super::tests::{PX4_OFFBOARD, PX4_QUAD};
use super::*;
use crate::flight::{Scenario, prepare};
use crate::planner::PlannerConfig;
use crate::world::{Obstacle, World};
use skylane_model::geometry::Aabb;

/// Mean and largest distance of the flown track from the planned path, and the largest
/// command, with the estimate at `bandwidth` (0: none).
fn fly(bandwidth: f64) -> (f64, f64, f64) {
    // A block in the way: the path turns twice round it.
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
    let mut reference = plan.reference();
    let mpc = MpcConfig {
        disturbance_bandwidth: bandwidth,
        ..MpcConfig::default()
    };
    let profile = Profile::multicopter();
    let mut core = VehicleControl::new(ControlSettings::goto(profile, mpc, 0.5, false)).unwrap();
    let (wind, drag) = (Vec3::new(0.0, 8.0, 0.0), 0.2);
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
            let push = (wind - s.vel) * drag;
            s = s.step(&(acc + push), dt / sub as f64);
        }
        let off = path
            .windows(2)
            .map(|w| crate::geometry::point_segment_distance(&s.pos, &w[0], &w[1]))
            .fold(f64::INFINITY, f64::min);
        sum += off;
        n += 1.0;
        worst = worst.max(off);
        if tick.events.at_goal {
            break;
        }
    }
    (sum / n, worst, top)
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
    let mpc = MpcConfig {
        disturbance_bandwidth: 1.5,
        ..MpcConfig::default()
    };
    let profile = Profile::multicopter();
    let mut core = VehicleControl::new(ControlSettings::goto(profile, mpc, 0.5, false)).unwrap();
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
