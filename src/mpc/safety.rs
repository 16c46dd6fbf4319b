//! The last word on every command: finite, `|a| <= a_max`, and (best effort within `a_max`)
//! a next velocity inside `[v_min, v_max]`. Used on the solver's answer and to project the
//! unconstrained fallback onto the limits.

use crate::geometry::Vec3;
use crate::vehicle::Profile;

/// Projects `acc` onto the limits of `profile` for a vehicle at velocity `vel` held for `dt`.
/// Always returns a finite acceleration with `|a| <= a_max`.
pub fn limit(acc: &Vec3, vel: &Vec3, profile: &Profile, dt: f64) -> Vec3 {
    limit_pushed(acc, &Vec3::zeros(), vel, profile, dt)
}

/// The command to send for the acceleration `acc` when the air adds `push` to whatever is
/// sent: `acc - push`, within `a_max`, and such that the velocity it leads to (under the
/// command plus the push, held for `dt` from `vel`) stays inside `[v_min, v_max]`. A
/// non-finite `acc` sends nothing, a non-finite `push` counts as none. Always finite, with
/// `|command| <= a_max`.
pub fn limit_pushed(acc: &Vec3, push: &Vec3, vel: &Vec3, profile: &Profile, dt: f64) -> Vec3 {
    let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
    let push = if finite(push) { *push } else { Vec3::zeros() };
    let mut a = if finite(acc) {
        clamp_norm(acc - push, profile.a_max)
    } else {
        Vec3::zeros()
    };
    if !finite(vel) || dt.is_nan() || dt <= 0.0 {
        return a;
    }
    let next = vel + (a + push) * dt;
    let speed = next.norm();
    if speed > profile.v_max {
        a = clamp_norm(
            (next * (profile.v_max / speed) - vel) / dt - push,
            profile.a_max,
        );
    } else if profile.v_min > 0.0 && speed < profile.v_min {
        let dir = if speed > 1e-6 {
            next / speed
        } else if vel.norm() > 1e-6 {
            vel.normalize()
        } else {
            Vec3::x()
        };
        a = clamp_norm((dir * profile.v_min - vel) / dt - push, profile.a_max);
    }
    a
}

/// `v` scaled down to length `max` if longer.
pub fn clamp_norm(v: Vec3, max: f64) -> Vec3 {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn never_non_finite_or_over_the_limit() {
        let p = Profile::multicopter();
        let v = Vec3::new(3.0, 0.0, 0.0);
        for a in [
            Vec3::new(f64::NAN, 0.0, 0.0),
            Vec3::new(1e300, -1e300, 0.0),
            Vec3::new(f64::INFINITY, 1.0, 1.0),
        ] {
            let out = limit(&a, &v, &p, 0.1);
            assert!(out.iter().all(|c| c.is_finite()));
            assert!(out.norm() <= p.a_max + 1e-12);
        }
        let out = limit(
            &Vec3::new(1.0, 1.0, 1.0),
            &Vec3::new(f64::NAN, 0.0, 0.0),
            &p,
            0.1,
        );
        assert!(out.norm() <= p.a_max + 1e-12);
    }

    #[test]
    fn keeps_the_next_speed_below_v_max() {
        let p = Profile::multicopter();
        let v = Vec3::new(14.9, 0.0, 0.0);
        let a = limit(&Vec3::new(5.0, 0.0, 0.0), &v, &p, 0.1);
        assert!((v + a * 0.1).norm() <= p.v_max + 1e-9);
    }

    #[test]
    fn keeps_a_fixed_wing_above_v_min() {
        let p = Profile::fixed_wing();
        let v = Vec3::new(18.0, 0.0, 0.0);
        let a = limit(&Vec3::new(-4.9, 0.0, 0.0), &v, &p, 0.1);
        assert!((v + a * 0.1).norm() >= p.v_min - 1e-9);
    }

    #[test]
    fn a_push_is_taken_off_the_command_within_the_limit() {
        let p = Profile::multicopter();
        let push = Vec3::new(3.0, 0.0, 0.0);
        let v = Vec3::zeros();
        // The air gives 3 of the 6 m/s² asked: 3 are sent.
        let a = limit_pushed(&Vec3::new(6.0, 0.0, 0.0), &push, &v, &p, 0.1);
        assert!((a - Vec3::new(3.0, 0.0, 0.0)).norm() < 1e-12, "{a}");
        // Against the push the command is what it takes, within the limit.
        let a = limit_pushed(&Vec3::new(-4.0, 0.0, 0.0), &push, &v, &p, 0.1);
        assert!((a - Vec3::new(-p.a_max, 0.0, 0.0)).norm() < 1e-12, "{a}");
        // The speed the push and the command lead to stays below v_max.
        let v = Vec3::new(p.v_max - 0.1, 0.0, 0.0);
        let a = limit_pushed(&Vec3::new(5.0, 0.0, 0.0), &push, &v, &p, 0.1);
        assert!((v + (a + push) * 0.1).norm() <= p.v_max + 1e-9, "{a}");
        // No push: as `limit`.
        let b = limit_pushed(&Vec3::new(9.0, 2.0, 0.0), &Vec3::zeros(), &v, &p, 0.1);
        assert_eq!(b, limit(&Vec3::new(9.0, 2.0, 0.0), &v, &p, 0.1));
    }
}
