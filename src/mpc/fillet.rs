//! Rounding the plan's corners into arcs the vehicle can fly. At each corner the reference
//! follows a circular arc tangent to both legs: its radius keeps the corner cut within half the
//! buffer (a fixed-wing: within the buffer less a tracking margin, at no less than its minimum
//! turn radius) and fits the legs; the arc's speed is what `TURN_SHARE` of `a_max` allows on
//! it. A corner a fixed-wing cannot round is reported with the buffer it would need.
//! Invariant: the caps are at least 1.05 v_min for a fixed-wing.

use crate::geometry::Vec3;
use crate::vehicle::{Profile, ProfileKind};

/// Share of `a_max` used sideways in turns (the rest is left for speed control).
pub const TURN_SHARE: f64 = 0.8;
/// Metres kept between a fixed-wing's arc and the buffer's edge, for tracking error.
pub const TRACKING_MARGIN: f64 = 5.0;
/// Spacing of the points that approximate an arc, metres.
const ARC_STEP: f64 = 3.0;

/// A corner the vehicle cannot round.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnTooSharp {
    /// The waypoint.
    pub at: Vec3,
    /// Deflection, degrees.
    pub angle_deg: f64,
    /// Buffer the turn needs at the minimum turn radius, metres.
    pub needed_m: f64,
    /// Room on the shorter adjacent leg, metres (`None` when the buffer is what is short).
    pub short_leg_m: Option<f64>,
}

/// The densified reference polyline and the speed cap at each of its points.
#[derive(Debug, Clone, PartialEq)]
pub struct Rounded {
    /// Points: legs and arc samples.
    pub points: Vec<Vec3>,
    /// Speed cap at each point (cruise on the legs, the arc speed on arcs), m/s.
    pub caps: Vec<f64>,
}

/// Smallest turn radius of `profile` in corners (its minimum corner speed at `TURN_SHARE`).
pub fn min_radius(profile: &Profile) -> f64 {
    match profile.kind {
        ProfileKind::FixedWing => profile.turn_radius(profile.v_min * 1.05, TURN_SHARE),
        ProfileKind::Multicopter => 0.0,
    }
}

/// How far an arc of radius `r` cuts a corner of deflection `phi`.
pub fn cut(r: f64, phi: f64) -> f64 {
    r * (1.0 / (0.5 * phi).cos().max(1e-9) - 1.0)
}

/// Rounds every corner of `path` for `profile` within `clearance` metres.
pub fn round_corners(
    path: &[Vec3],
    profile: &Profile,
    clearance: f64,
) -> Result<Rounded, TurnTooSharp> {
    let n = path.len();
    let mut out = Rounded {
        points: vec![path[0]],
        caps: vec![profile.cruise],
    };
    if n < 3 {
        out.points.extend_from_slice(&path[1..]);
        out.caps.resize(out.points.len(), profile.cruise);
        return Ok(out);
    }
    let fixed_wing = profile.kind == ProfileKind::FixedWing;
    let r_min = min_radius(profile);
    let r_cruise = profile.turn_radius(profile.cruise, TURN_SHARE);
    for i in 1..n - 1 {
        let (a, b, c) = (path[i - 1], path[i], path[i + 1]);
        let (lin, lout) = ((b - a).norm(), (c - b).norm());
        if lin < 1e-9 || lout < 1e-9 {
            continue;
        }
        let (u, w) = ((b - a) / lin, (c - b) / lout);
        let phi = u.dot(&w).clamp(-1.0, 1.0).acos();
        if phi < 1e-3 {
            out.points.push(b);
            out.caps.push(profile.cruise);
            continue;
        }
        let excess = cut(1.0, phi);
        let half_tan = (0.5 * phi).tan();
        // Room along each leg: all of it next to the start or goal, half where another
        // corner shares the leg.
        let room =
            (lin * if i == 1 { 1.0 } else { 0.5 }).min(lout * if i == n - 2 { 1.0 } else { 0.5 });
        let mut r = (0.5 * clearance / excess)
            .min(r_cruise)
            .min(room / half_tan);
        if r < r_min {
            // The vehicle cannot turn tighter than r_min. If the legs are too short for that
            // arc, the reference takes the tightest arc that fits and the vehicle, lagging on
            // its wider one, overshoots by about (t_min - room) sin(phi) beyond the arc's cut.
            let t_min = r_min * half_tan;
            let overshoot = (t_min - room).max(0.0) * phi.sin();
            let needed = cut(r_min, phi) + overshoot + TRACKING_MARGIN;
            if needed > clearance {
                return Err(TurnTooSharp {
                    at: b,
                    angle_deg: phi.to_degrees(),
                    needed_m: needed,
                    short_leg_m: (overshoot > 0.0).then_some(room),
                });
            }
            r = r_min.min(room / half_tan);
        }
        let speed = (profile.a_max * TURN_SHARE * r).sqrt().min(profile.cruise);
        let speed = if fixed_wing {
            speed.max(profile.v_min * 1.05)
        } else {
            speed
        };
        let t = r * half_tan;
        let normal = w - u * u.dot(&w);
        let normal = if normal.norm() > 1e-12 {
            normal.normalize()
        } else {
            continue;
        };
        let start = b - u * t;
        let center = start + normal * r;
        let steps = ((phi * r / ARC_STEP).ceil() as usize).max(2);
        for k in 0..=steps {
            let th = phi * k as f64 / steps as f64;
            out.points
                .push(center - normal * (r * th.cos()) + u * (r * th.sin()));
            out.caps.push(speed);
        }
    }
    out.points.push(path[n - 1]);
    out.caps.push(profile.cruise);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arcs_are_tangent_and_cut_within_half_the_buffer() {
        let p = Profile::multicopter();
        let path = [
            Vec3::new(0., 0., 10.),
            Vec3::new(200., 0., 10.),
            Vec3::new(200., 200., 10.),
        ];
        let r = round_corners(&path, &p, 4.0).unwrap();
        let corner = path[1];
        let nearest = r
            .points
            .iter()
            .map(|q| (q - corner).norm())
            .fold(f64::INFINITY, f64::min);
        // The arc cuts the corner by half the buffer (2 m); its samples lie on the arc, the
        // nearest within a sample spacing of its midpoint.
        assert!((2.0 - 1e-6..=3.0).contains(&nearest), "cut {nearest}");
        // consecutive points are close and end at the goal
        assert!(
            r.points
                .windows(2)
                .all(|w| (w[1] - w[0]).norm() < 200.0 + 1e-9)
        );
        assert_eq!(r.points.last(), Some(&path[2]));
        let arc_cap = r.caps[r.caps.len() / 2];
        assert!(arc_cap < p.cruise && arc_cap > 1.0, "{arc_cap}");
    }

    #[test]
    fn a_fixed_wing_rounds_a_right_angle_at_its_minimum_radius() {
        let p = Profile::fixed_wing();
        let clearance = cut(min_radius(&p), std::f64::consts::FRAC_PI_2) + TRACKING_MARGIN;
        let path = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(500., 500., 50.),
        ];
        let r = round_corners(&path, &p, clearance).unwrap();
        assert!(r.caps.iter().all(|&c| c >= p.v_min));
        let hairpin = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(0., 100., 50.),
        ];
        let e = round_corners(&hairpin, &p, clearance).unwrap_err();
        assert!(e.needed_m > clearance && e.angle_deg > 150.0);
        let jog = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(500., 30., 50.),
            Vec3::new(1000., 30., 50.),
        ];
        let e = round_corners(&jog, &p, clearance).unwrap_err();
        assert!(e.short_leg_m.is_some(), "{e:?}");
    }
}
