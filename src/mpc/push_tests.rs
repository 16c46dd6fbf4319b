//! The air's push centres the acceleration limit ([`Mpc::set_push`]): told the push, the MPC
//! plans with the authority it really has; limiting its plan afterwards, as if the push were
//! not there, costs tracking.

use super::*;
use crate::vehicle::Profile;

/// Flies an L (200 m north at 8 m/s, then 200 m east), the reference anchored at the
/// vehicle's projection as the daemon's is, under a steady push `push` of the air (known
/// exactly); the MPC told the push when `told`, else its acceleration less the push is
/// clamped to `a_max` afterwards. The largest distance from the polyline, and the largest
/// command sent.
fn fly(push: Vec3, told: bool) -> (f64, f64) {
    let profile = Profile::multicopter();
    let cfg = MpcConfig::default();
    let dt = cfg.dt;
    let mut mpc = Mpc::new(profile, cfg).unwrap_or_else(|e| panic!("{e}"));
    if told {
        mpc.set_push(push);
    }
    let path = [
        Vec3::new(0.0, 0.0, 10.0),
        Vec3::new(200.0, 0.0, 10.0),
        Vec3::new(200.0, 200.0, 10.0),
    ];
    let mut reference = super::reference::PathReference::new(&path, &profile, 7.5, None)
        .unwrap_or_else(|e| panic!("{e:?}"));
    let mut state = State {
        pos: path[0],
        vel: Vec3::zeros(),
    };
    let (mut worst, mut sent_max) = (0.0f64, 0.0f64);
    let mut h = Horizon::default();
    for _ in 0..(80.0 / dt) as usize {
        reference.horizon(&state, dt, &mut h);
        let cmd = mpc.control(&state, &h).acc;
        let sent = if told {
            cmd
        } else {
            safety::clamp_norm(cmd - push, profile.a_max)
        };
        sent_max = sent_max.max(sent.norm());
        state = state.step(&(sent + push), dt);
        let off = path
            .windows(2)
            .map(|w| crate::geometry::point_segment_distance(&state.pos, &w[0], &w[1]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(off);
    }
    (worst, sent_max)
}

#[test]
fn told_the_push_the_mpc_tracks_closer_within_the_limit() {
    let a_max = Profile::multicopter().a_max;
    for push in [
        Vec3::new(0.0, 3.5, 0.0),
        Vec3::new(-3.5, 0.0, 0.0),
        Vec3::new(2.5, -2.5, 0.0),
    ] {
        let (told, told_sent) = fly(push, true);
        let (blind, blind_sent) = fly(push, false);
        println!("push {push:?}: told {told:.2} m, limited afterwards {blind:.2} m");
        assert!(told_sent <= a_max + 1e-9 && blind_sent <= a_max + 1e-9);
        assert!(
            told <= blind + 0.05,
            "push {push:?}: told {told:.2} m, {blind:.2} m"
        );
        // Across the first leg and into the corner the gain is large (5.9 against 8.5 m).
        if push.x == 0.0 {
            assert!(told < 0.8 * blind, "told {told:.2} m, {blind:.2} m");
        }
    }
}

#[test]
fn a_push_beyond_the_limit_is_held_within_it() {
    let p = Profile::multicopter();
    let mut mpc = Mpc::new(p, MpcConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    mpc.set_push(Vec3::new(100.0, 0.0, 0.0));
    let h = Horizon::default();
    let state = State {
        pos: Vec3::zeros(),
        vel: Vec3::zeros(),
    };
    let cmd = mpc.control(&state, &h);
    assert!(cmd.acc.iter().all(|c| c.is_finite()) && cmd.acc.norm() <= p.a_max + 1e-9);
    mpc.set_push(Vec3::new(f64::NAN, 0.0, 0.0));
    let cmd = mpc.control(&state, &h);
    assert!(cmd.acc.iter().all(|c| c.is_finite()) && cmd.acc.norm() <= p.a_max + 1e-9);
}
