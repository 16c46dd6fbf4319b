//! A fixed-wing's limits in airspeed ([`Mpc::set_wind`]): in a tailwind it keeps `v_min`
//! through the air however slow the reference's ground speed, in a headwind it asks for no
//! more than `v_max` through the air however fast the reference.

use super::*;
use crate::vehicle::Profile;

/// Flies a straight reference along x at `ground` m/s for 20 s in the wind `wind` (the MPC
/// told it when `told`): the airspeeds flown, least and most.
fn fly(ground: f64, wind: f64, told: bool) -> (f64, f64) {
    let profile = Profile::fixed_wing();
    let cfg = MpcConfig::default();
    let dt = cfg.dt;
    let mut mpc = Mpc::new(profile, cfg).unwrap_or_else(|e| panic!("{e}"));
    let air = Vec3::new(wind, 0.0, 0.0);
    if told {
        mpc.set_wind(air);
    }
    let mut state = State {
        pos: Vec3::new(0.0, 0.0, 60.0),
        vel: Vec3::new(25.0 + wind, 0.0, 0.0),
    };
    let (mut least, mut most) = (f64::INFINITY, 0.0f64);
    let mut h = Horizon::default();
    for _ in 0..(20.0 / dt) as usize {
        for (k, (p, v)) in h.pos.iter_mut().zip(h.vel.iter_mut()).enumerate() {
            *p = Vec3::new(state.pos.x + ground * dt * (k + 1) as f64, 0.0, 60.0);
            *v = Vec3::new(ground, 0.0, 0.0);
        }
        let a = mpc.control(&state, &h).acc;
        state = state.step(&a, dt);
        let airspeed = (state.vel - air).norm();
        least = least.min(airspeed);
        most = most.max(airspeed);
    }
    (least, most)
}

#[test]
fn in_a_tailwind_the_airspeed_stays_above_v_min() {
    let p = Profile::fixed_wing();
    // 12 m/s behind, a reference at 20 m/s over the ground: 8 m/s through the air.
    let (least, _) = fly(20.0, 12.0, true);
    assert!(least >= p.v_min - 0.05, "{least}");
    // Not told the wind, it slows to the ground speed asked: below the stall.
    let (blind, _) = fly(20.0, 12.0, false);
    assert!(blind < p.v_min - 5.0, "{blind}");
}

#[test]
fn in_a_headwind_the_airspeed_stays_below_v_max() {
    let p = Profile::fixed_wing();
    // 12 m/s ahead, a reference at 33 m/s over the ground: 45 m/s through the air.
    let (_, most) = fly(33.0, -12.0, true);
    assert!(most <= p.v_max + 0.05, "{most}");
    let (_, blind) = fly(33.0, -12.0, false);
    assert!(blind > p.v_max + 5.0, "{blind}");
}

#[test]
fn a_wind_not_finite_is_no_wind() {
    let mut mpc =
        Mpc::new(Profile::fixed_wing(), MpcConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    mpc.set_wind(Vec3::new(f64::NAN, 0.0, 0.0));
    assert_eq!(mpc.wind, Vec3::zeros());
}

#[test]
fn a_vehicle_above_v_max_gets_a_feasible_program_that_slows_it() {
    for (profile, speed) in [
        (Profile::multicopter(), 19.0),
        (Profile::fixed_wing(), 42.0),
    ] {
        let cfg = MpcConfig::default();
        let dt = cfg.dt;
        let mut mpc = Mpc::new(profile, cfg).unwrap_or_else(|e| panic!("{e}"));
        let mut state = State {
            pos: Vec3::new(0.0, 0.0, 60.0),
            vel: Vec3::new(speed, 0.0, 0.0),
        };
        let mut h = Horizon::default();
        for _ in 0..30 {
            for (k, (p, v)) in h.pos.iter_mut().zip(h.vel.iter_mut()).enumerate() {
                let ahead = profile.cruise * dt * (k + 1) as f64;
                *p = Vec3::new(state.pos.x + ahead, 0.0, 60.0);
                *v = Vec3::new(profile.cruise, 0.0, 0.0);
            }
            let cmd = mpc.control(&state, &h);
            assert_ne!(
                cmd.source,
                Source::Fallback,
                "{profile:?} at {:?}",
                state.vel
            );
            state = state.step(&cmd.acc, dt);
        }
        assert!(
            state.vel.norm() < speed - 5.0,
            "{profile:?}: {:?}",
            state.vel
        );
    }
}
