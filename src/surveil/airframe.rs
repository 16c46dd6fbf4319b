//! The surveillance airframe as the vehicle-control core flies it: the MPC's limits for it
//! ([`airframe_profile`]), the command split into what a fixed-wing can fly ([`airframe_limit`]), and a
//! vehicle's measured state as the model's [`FwState`] ([`fw_state`]). Pure.

use skylane_model::fixed_wing::{FwControl, FwLimits, FwState, G};

use crate::geometry::Vec3;
use crate::vehicle::{Profile, ProfileKind, State};

/// Below this horizontal speed (m/s) the velocity has no usable direction and the heading
/// comes from ATTITUDE's yaw.
pub const MIN_TRACK_SPEED: f64 = 1.0;

/// The MPC's limits for the surveillance airframe: its speed band, and the largest
/// acceleration the split into along-track `u_a` and cross-track `g tan(bank)` allows
/// (each part is then limited on its own by [`airframe_limit`]).
pub fn airframe_profile(lim: &FwLimits) -> Profile {
    Profile {
        kind: ProfileKind::FixedWing,
        v_min: lim.v_min,
        v_max: lim.v_max,
        a_max: lim.accel_max.hypot(G * lim.bank_max.tan()),
        cruise: 0.5 * (lim.v_min + lim.v_max),
    }
}

/// The acceleration command limited to what the fixed-wing can fly: horizontal only, the
/// along-track part within `±accel_max`, the cross-track part within `±g tan(bank_max)`;
/// the track is the velocity's direction (or `heading` when slower than
/// [`MIN_TRACK_SPEED`]). Non-finite input gives zero.
pub fn airframe_limit(acc: &Vec3, vel: &Vec3, heading: f64, lim: &FwLimits) -> Vec3 {
    if !acc.iter().all(|c| c.is_finite()) {
        return Vec3::zeros();
    }
    let speed = vel.x.hypot(vel.y);
    let psi = if speed >= MIN_TRACK_SPEED && speed.is_finite() {
        vel.y.atan2(vel.x)
    } else if heading.is_finite() {
        heading
    } else {
        return Vec3::zeros();
    };
    let (s, c) = psi.sin_cos();
    let (t, n) = (Vec3::new(c, s, 0.0), Vec3::new(-s, c, 0.0));
    let cross_max = G * lim.bank_max.tan();
    let along = acc.dot(&t).clamp(-lim.accel_max, lim.accel_max);
    let cross = acc.dot(&n).clamp(-cross_max, cross_max);
    t * along + n * cross
}

/// The model state of a vehicle from its telemetry, `age` seconds (simulated) after it was
/// measured, dead-reckoned over `age` with its bank held. `V` is the horizontal speed clamped
/// to the airframe's band, `psi = atan2(ve, vn)` (ATTITUDE yaw below [`MIN_TRACK_SPEED`]),
/// `phi` the ATTITUDE roll clamped to the bank limit (level when `roll` is `None`, i.e. no
/// fresh attitude). `None` when a number is not finite.
pub fn fw_state(
    state: &State,
    roll: Option<f64>,
    yaw: Option<f64>,
    age: f64,
    limits: &FwLimits,
) -> Option<FwState> {
    let (vn, ve) = (state.vel.x, state.vel.y);
    let speed = vn.hypot(ve);
    let psi = if speed >= MIN_TRACK_SPEED {
        ve.atan2(vn)
    } else {
        yaw.unwrap_or(0.0)
    };
    let phi = roll.unwrap_or(0.0).clamp(-limits.bank_max, limits.bank_max);
    let s = FwState {
        x: state.pos.x,
        y: state.pos.y,
        v: speed.clamp(limits.v_min, limits.v_max),
        psi,
        phi,
    };
    if !(s.is_finite() && age.is_finite()) {
        return None;
    }
    if age > 0.0 {
        let hold = FwControl {
            accel: 0.0,
            bank: phi,
        };
        return Some(s.step(hold, limits, age.min(1.0)));
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(pos: [f64; 3], vel: [f64; 3]) -> State {
        State {
            pos: Vec3::new(pos[0], pos[1], pos[2]),
            vel: Vec3::new(vel[0], vel[1], vel[2]),
        }
    }

    #[test]
    fn fw_state_takes_speed_heading_from_velocity_and_bank_from_roll() {
        let lim = FwLimits::default();
        let s = fw_state(
            &state([10.0, -20.0, 100.0], [0.0, 22.0, 0.5]),
            Some(0.2),
            Some(1.0),
            0.0,
            &lim,
        )
        .unwrap();
        assert_eq!((s.x, s.y), (10.0, -20.0));
        assert!((s.v - 22.0).abs() < 1e-12, "horizontal speed only");
        assert!((s.psi - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "east");
        assert_eq!(s.phi, 0.2);
        // South-west: psi = atan2(ve, vn) in (-pi, pi].
        let s = fw_state(&state([0.0; 3], [-15.0, -15.0, 0.0]), None, None, 0.0, &lim).unwrap();
        assert!((s.psi + 0.75 * std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(s.phi, 0.0, "no attitude: level");
    }

    #[test]
    fn fw_state_clamps_to_the_airframe_and_uses_yaw_when_slow() {
        let lim = FwLimits::default();
        let s = fw_state(
            &state([0.0; 3], [0.1, 0.0, 0.0]),
            Some(1.2),
            Some(-2.0),
            0.0,
            &lim,
        )
        .unwrap();
        assert_eq!(s.v, lim.v_min);
        assert_eq!(s.psi, -2.0);
        assert_eq!(s.phi, lim.bank_max);
        let s = fw_state(
            &state([0.0; 3], [40.0, 0.0, 0.0]),
            Some(-1.0),
            None,
            0.0,
            &lim,
        )
        .unwrap();
        assert_eq!((s.v, s.phi), (lim.v_max, -lim.bank_max));
        assert!(
            fw_state(
                &state([f64::NAN, 0.0, 0.0], [20.0, 0.0, 0.0]),
                None,
                None,
                0.0,
                &lim
            )
            .is_none()
        );
        assert!(
            fw_state(
                &state([0.0; 3], [20.0, 0.0, 0.0]),
                Some(f64::NAN),
                None,
                0.0,
                &lim
            )
            .is_none()
        );
    }

    #[test]
    fn fw_state_dead_reckons_its_age() {
        let lim = FwLimits::default();
        let s = fw_state(
            &state([0.0; 3], [20.0, 0.0, 0.0]),
            Some(0.0),
            None,
            0.5,
            &lim,
        )
        .unwrap();
        assert!((s.x - 10.0).abs() < 1e-9 && s.y.abs() < 1e-9);
    }

    #[test]
    fn airframe_limit_splits_along_and_across_the_track() {
        let lim = FwLimits::default();
        let east = Vec3::new(0.0, 22.0, 0.0);
        // Heading east: +y is along, -x is to the right wing.
        let a = airframe_limit(&Vec3::new(-3.0, 1.0, 2.0), &east, 0.0, &lim);
        assert!((a - Vec3::new(-3.0, 1.0, 0.0)).norm() < 1e-12, "{a:?}");
        let a = airframe_limit(&Vec3::new(-50.0, 9.0, 0.0), &east, 0.0, &lim);
        let cross_max = G * 30f64.to_radians().tan();
        assert!(
            (a - Vec3::new(-cross_max, 1.5, 0.0)).norm() < 1e-12,
            "{a:?}"
        );
        assert!(a.norm() <= airframe_profile(&lim).a_max + 1e-12);
        // Too slow for a track: the heading decides.
        let a = airframe_limit(&Vec3::new(5.0, 0.0, 0.0), &Vec3::zeros(), 0.0, &lim);
        assert!((a - Vec3::new(1.5, 0.0, 0.0)).norm() < 1e-12);
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                airframe_limit(&Vec3::new(bad, 0.0, 0.0), &east, 0.0, &lim),
                Vec3::zeros()
            );
            assert_eq!(
                airframe_limit(&Vec3::new(1.0, 0.0, 0.0), &Vec3::zeros(), bad, &lim),
                Vec3::zeros()
            );
        }
    }

    #[test]
    fn the_mpc_profile_is_valid_and_covers_the_airframe() {
        let lim = FwLimits::default();
        let p = airframe_profile(&lim);
        assert!(p.validate().is_ok(), "{p:?}");
        assert_eq!((p.v_min, p.v_max), (18.0, 27.0));
        assert!(p.a_max > G * lim.bank_max.tan());
    }
}
