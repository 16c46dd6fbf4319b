//! The reference the MPC tracks: the plan's polyline sampled over the horizon at the speed
//! profile's speed, anchored each tick at the vehicle's projection onto the path (so a lagging
//! vehicle never chases a runaway target). Speed caps before corners keep the corner cut
//! inside the buffer zone; at the goal a multicopter stops and holds, a fixed-wing flies on
//! into a loiter circle through the goal, tangent to the last leg.
//!
//! Built once per plan (allocates); `horizon` is allocation-free.

use super::condensed::HZ;
use super::fillet::{Rounded, TurnTooSharp, round_corners};
use crate::geometry::{Vec3, point_segment_distance};
use crate::vehicle::{Profile, ProfileKind, State};

pub use super::fillet::TURN_SHARE;
/// How far ahead of the last projection the next one may be found (plus twice the vehicle's
/// distance from that projection), metres.
const LOOK_AHEAD: f64 = 80.0;
/// Share of `a_max` used to slow down along the path.
pub const BRAKE_SHARE: f64 = 0.5;
/// The least share of its speed profile below cruise a push of the air slows the reference
/// to ([`PathReference::set_authority`]).
pub const MIN_SLOW_SHARE: f64 = 0.5;

/// Reference positions and velocities at steps 1..=HZ ahead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Horizon {
    /// Positions, absolute, metres.
    pub pos: [Vec3; HZ],
    /// Velocities, m/s.
    pub vel: [Vec3; HZ],
}

impl Default for Horizon {
    fn default() -> Self {
        Horizon {
            pos: [Vec3::zeros(); HZ],
            vel: [Vec3::zeros(); HZ],
        }
    }
}

/// A loiter circle through the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loiter {
    /// Centre (at the goal's altitude).
    pub center: Vec3,
    /// Radius, metres.
    pub radius: f64,
    /// Speed on the circle, m/s.
    pub speed: f64,
    /// Unit tangent at the goal (direction of travel there).
    pub tangent: Vec3,
    /// Unit vector from the goal toward the centre.
    pub normal: Vec3,
}

impl Loiter {
    /// The loiter of `profile` through `goal` entered along `tangent` (horizontal), turning
    /// toward `side` (+1 = to the right of travel, -1 = left).
    pub fn new(profile: &Profile, goal: Vec3, tangent: Vec3, side: f64) -> Self {
        let speed = profile.v_min * 1.1;
        let radius = profile.turn_radius(speed, TURN_SHARE);
        let t = Vec3::new(tangent.x, tangent.y, 0.0);
        let t = if t.norm() > 1e-9 {
            t.normalize()
        } else {
            Vec3::x()
        };
        // Right of travel in x-north/y-east/z-up is (−t.y, t.x)·(−1) = (t.y, −t.x)... use z × t.
        let left = Vec3::z().cross(&t);
        let normal = if side >= 0.0 { -left } else { left };
        Loiter {
            center: goal + normal * radius,
            radius,
            speed,
            tangent: t,
            normal,
        }
    }

    /// Position at arc length `sigma` from the goal.
    pub fn at(&self, sigma: f64) -> (Vec3, Vec3) {
        let th = sigma / self.radius;
        let pos = self.center - self.normal * (self.radius * th.cos())
            + self.tangent * (self.radius * th.sin());
        let dir = self.normal * th.sin() + self.tangent * th.cos();
        (pos, dir * self.speed)
    }

    /// Arc length (mod one lap) of the point of the circle nearest to `p`.
    pub fn project(&self, p: &Vec3) -> f64 {
        let d = p - self.center;
        let (u, w) = (-d.dot(&self.normal), d.dot(&self.tangent));
        let th = w.atan2(u).rem_euclid(std::f64::consts::TAU);
        th * self.radius
    }

    /// Points around the circle (for clearance checks).
    pub fn polygon(&self, n: usize) -> Vec<Vec3> {
        let lap = std::f64::consts::TAU * self.radius;
        (0..=n)
            .map(|i| self.at(lap * i as f64 / n as f64).0)
            .collect()
    }
}

/// Path-following reference for one plan.
#[derive(Debug, Clone)]
pub struct PathReference {
    pts: Vec<Vec3>,
    cum: Vec<f64>,
    cap: Vec<f64>,
    cruise: f64,
    brake: f64,
    creep: f64,
    /// The share of the speed profile below cruise flown now ([`PathReference::set_authority`]).
    slow_share: f64,
    loiter: Option<Loiter>,
    seg: usize,
    s_last: f64,
    in_loiter: bool,
    /// The distance from the path at the last projection, metres.
    off_path: f64,
}

impl PathReference {
    /// The reference along `path` (at least 2 points) for `profile`, keeping corner cuts
    /// within `clearance` metres. `loiter` is required for a fixed-wing.
    pub fn new(
        path: &[Vec3],
        profile: &Profile,
        clearance: f64,
        loiter: Option<Loiter>,
    ) -> Result<Self, TurnTooSharp> {
        let padded: Vec<Vec3>;
        let path = if path.len() >= 2 {
            path
        } else {
            padded = vec![path.first().copied().unwrap_or_default(); 2];
            &padded
        };
        let Rounded {
            points: pts,
            caps: mut cap,
        } = round_corners(path, profile, clearance)?;
        let n = pts.len();
        let mut cum = vec![0.0; n];
        for i in 1..n {
            cum[i] = cum[i - 1] + (pts[i] - pts[i - 1]).norm();
        }
        let brake = profile.a_max * BRAKE_SHARE;
        cap[n - 1] = match (&loiter, profile.kind) {
            (Some(l), ProfileKind::FixedWing) => l.speed,
            _ => 0.0,
        };
        for i in (0..n - 1).rev() {
            let reach = (cap[i + 1].powi(2) + 2.0 * brake * (cum[i + 1] - cum[i])).sqrt();
            cap[i] = cap[i].min(reach).min(profile.cruise);
        }
        Ok(PathReference {
            pts,
            cum,
            cap,
            cruise: profile.cruise,
            brake,
            creep: 0.3,
            slow_share: 1.0,
            loiter: if profile.kind == ProfileKind::FixedWing {
                loiter
            } else {
                None
            },
            seg: 0,
            s_last: 0.0,
            in_loiter: false,
            off_path: 0.0,
        })
    }

    /// Path length, metres.
    pub fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// Arc length of the vehicle's last projection.
    pub fn progress(&self) -> f64 {
        self.s_last
    }

    /// The vehicle's distance from the path at the last projection, metres: from the nearest
    /// of the projection's segment and its two neighbours (a corner cut short is near the next
    /// leg before the projection, which never goes back, reaches it).
    pub fn off_path(&self) -> f64 {
        self.off_path
    }

    /// The goal (last path point).
    pub fn goal(&self) -> Vec3 {
        self.pts[self.pts.len() - 1]
    }

    /// True once the vehicle has reached the end of the path (a fixed-wing is loitering).
    pub fn finished(&self) -> bool {
        self.in_loiter || self.s_last >= self.length() - 1e-6
    }

    /// The altitude (z) of the path's first point after the start: where a take-off climbs.
    pub fn first_altitude(&self) -> f64 {
        self.pts[1.min(self.pts.len() - 1)].z
    }

    /// The loiter circle, for a fixed-wing.
    pub fn loiter(&self) -> Option<&Loiter> {
        self.loiter.as_ref()
    }

    /// The acceleration (m/s²) left to the vehicle of its `a_max` after the air's push: the
    /// corners' speeds were set for `TURN_SHARE` of `a_max` sideways, and where less is left
    /// the speed profile below cruise (the corners, the stop, the braking to both) is flown at
    /// `sqrt(left / (TURN_SHARE a_max))` of itself (at least [`MIN_SLOW_SHARE`]): the arcs'
    /// sideways acceleration then fits in what is left. A fixed-wing keeps its profile (its
    /// corner speeds are bounded below by its stall).
    pub fn set_authority(&mut self, left: f64, a_max: f64, fixed_wing: bool) {
        let want = TURN_SHARE * a_max;
        self.slow_share = if fixed_wing || !(left.is_finite() && want > 0.0) || left >= want {
            1.0
        } else {
            (left.max(0.0) / want).sqrt().max(MIN_SLOW_SHARE)
        };
    }

    /// Speed the profile asks for at arc length `s`.
    pub fn speed_at(&self, s: f64) -> f64 {
        let i = self.segment_of(s);
        let v = self.slow_share
            * (self.cap[i + 1].powi(2) + 2.0 * self.brake * (self.cum[i + 1] - s).max(0.0)).sqrt();
        let v = v.min(self.cruise);
        if self.loiter.is_none() && s < self.length() {
            v.max(self.creep.min(self.cruise))
        } else {
            v
        }
    }

    /// Writes the reference for the next HZ steps of `dt` for a vehicle in `state`.
    pub fn horizon(&mut self, state: &State, dt: f64, out: &mut Horizon) {
        let len = self.length();
        if !self.in_loiter {
            self.project(&state.pos);
            if self.loiter.is_some() && self.s_last >= len - 1.0 {
                self.in_loiter = true;
            }
        }
        if let (true, Some(l)) = (self.in_loiter, self.loiter) {
            let mut sigma = l.project(&state.pos);
            for k in 0..HZ {
                sigma += l.speed * dt;
                let (p, v) = l.at(sigma);
                out.pos[k] = p;
                out.vel[k] = v;
            }
            return;
        }
        let mut s = self.s_last;
        for k in 0..HZ {
            let v = self.speed_at(s);
            s += v * dt;
            if s >= len {
                if let Some(l) = self.loiter {
                    let (p, vv) = l.at(s - len);
                    out.pos[k] = p;
                    out.vel[k] = vv;
                    continue;
                }
                s = len;
            }
            let (p, dir) = self.point_at(s);
            out.pos[k] = p;
            out.vel[k] = dir
                * self
                    .speed_at(s)
                    .min(if s >= len { 0.0 } else { f64::INFINITY });
        }
    }

    /// Moves the projection forward to the point of the path nearest `p` (never backward,
    /// looking at most `LOOK_AHEAD` metres ahead so a path that doubles back is not skipped).
    fn project(&mut self, p: &Vec3) {
        let n = self.pts.len();
        let mut best = (f64::INFINITY, self.seg, self.s_last);
        // A vehicle far from its last projection may have moved far along: look further.
        let limit = self.s_last + LOOK_AHEAD + 2.0 * (self.point_at(self.s_last).0 - p).norm();
        for i in self.seg..n - 1 {
            if i > self.seg + 1 && self.cum[i] > limit {
                break;
            }
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let ab = b - a;
            let l2 = ab.norm_squared();
            let len = l2.sqrt();
            // Never behind the last projection: a vehicle that fell back behind it (the
            // estimate's noise, a gust) projects onto it, not onto a far segment ahead.
            let t = if l2 > 0.0 {
                let behind = ((self.s_last - self.cum[i]) / len).clamp(0.0, 1.0);
                ((p - a).dot(&ab) / l2).clamp(behind, 1.0)
            } else {
                0.0
            };
            let d = (a + ab * t - p).norm();
            let s = self.cum[i] + t * len;
            if d < best.0 - 1e-9 {
                best = (d, i, s);
            }
        }
        self.seg = best.1;
        self.s_last = best.2.max(self.s_last);
        let near = self.seg.saturating_sub(1)..=(self.seg + 1).min(n - 2);
        self.off_path = near
            .map(|i| point_segment_distance(p, &self.pts[i], &self.pts[i + 1]))
            .fold(best.0, f64::min);
    }

    fn segment_of(&self, s: f64) -> usize {
        let n = self.pts.len();
        let mut i = self.seg.min(n - 2);
        while i + 2 < n && s > self.cum[i + 1] {
            i += 1;
        }
        while i > 0 && s < self.cum[i] {
            i -= 1;
        }
        i
    }

    fn point_at(&self, s: f64) -> (Vec3, Vec3) {
        let i = self.segment_of(s);
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        let l = self.cum[i + 1] - self.cum[i];
        if l <= 0.0 {
            return (a, Vec3::zeros());
        }
        let dir = (b - a) / l;
        (a + dir * (s - self.cum[i]).clamp(0.0, l), dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At rest at (x, y), 10 m up.
    fn at(x: f64, y: f64) -> State {
        State {
            pos: Vec3::new(x, y, 10.0),
            vel: Vec3::zeros(),
        }
    }

    fn l_path() -> Vec<Vec3> {
        vec![
            Vec3::new(0., 0., 10.),
            Vec3::new(100., 0., 10.),
            Vec3::new(100., 100., 10.),
        ]
    }

    /// Found in issue 28's weather: a vehicle a few centimetres behind its last projection
    /// (the estimate's noise) was projected onto the next corner, 100 m ahead, and the
    /// reference ran away from it.
    #[test]
    fn a_vehicle_that_falls_back_behind_its_projection_is_not_projected_far_ahead() {
        let p = Profile::multicopter();
        let mut r = PathReference::new(&l_path(), &p, 10.0, None).unwrap();
        let mut h = Horizon::default();
        r.horizon(&at(5.0, 0.0), 0.02, &mut h);
        assert!((r.progress() - 5.0).abs() < 1e-6, "{}", r.progress());
        r.horizon(&at(4.9, 0.3), 0.02, &mut h);
        assert!((r.progress() - 5.0).abs() < 1e-6, "{}", r.progress());
        r.horizon(&at(-0.2, 0.0), 0.02, &mut h);
        assert!((r.progress() - 5.0).abs() < 1e-6, "{}", r.progress());
    }

    #[test]
    fn with_less_authority_left_the_corners_are_slower_and_the_legs_are_not() {
        let p = Profile::multicopter();
        let mut r = PathReference::new(&l_path(), &p, 10.0, None).unwrap();
        let corner = r.speed_at(100.0);
        // Enough left: as it was.
        r.set_authority(TURN_SHARE * p.a_max, p.a_max, false);
        assert!((r.speed_at(100.0) - corner).abs() < 1e-12);
        // A quarter of the turn's share left: half the corner's speed, cruise on the leg.
        r.set_authority(0.25 * TURN_SHARE * p.a_max, p.a_max, false);
        assert!((r.speed_at(100.0) - 0.5 * corner).abs() < 1e-9);
        assert!((r.speed_at(0.0) - p.cruise).abs() < 1e-9);
        // Nothing left (or nonsense): never below the least share.
        for left in [-3.0, f64::NAN] {
            r.set_authority(left, p.a_max, false);
            assert!(r.speed_at(100.0) >= MIN_SLOW_SHARE * corner - 1e-9);
        }
        // A fixed-wing keeps its profile.
        r.set_authority(0.0, p.a_max, true);
        assert!((r.speed_at(100.0) - corner).abs() < 1e-12);
    }

    #[test]
    fn the_distance_from_the_path_counts_the_next_leg_before_the_projection_reaches_it() {
        let p = Profile::multicopter();
        let mut r = PathReference::new(&l_path(), &p, 10.0, None).unwrap();
        let mut h = Horizon::default();
        r.horizon(&at(50.0, 8.0), 0.02, &mut h);
        assert!((r.off_path() - 8.0).abs() < 1e-9, "{}", r.off_path());
        // Past the corner, beside the second leg: 3 m from it.
        r.horizon(&at(97.0, 60.0), 0.02, &mut h);
        assert!((r.off_path() - 3.0).abs() < 1e-6, "{}", r.off_path());
    }

    #[test]
    fn slows_before_a_right_angle_and_stops_at_the_goal() {
        let p = Profile::multicopter();
        let r = PathReference::new(&l_path(), &p, 10.0, None).unwrap();
        assert!((r.speed_at(0.0) - p.cruise).abs() < 1e-9);
        let corner = r.speed_at(100.0);
        assert!(corner < p.cruise && corner > 0.5, "{corner}");
        assert!(r.speed_at(r.length() - 0.1) < 1.0);
    }

    #[test]
    fn horizon_moves_forward_along_the_path_and_holds_at_the_end() {
        let p = Profile::multicopter();
        let mut r = PathReference::new(&l_path(), &p, 10.0, None).unwrap();
        let mut h = Horizon::default();
        r.horizon(
            &State {
                pos: Vec3::new(0., 0., 10.),
                vel: Vec3::zeros(),
            },
            0.1,
            &mut h,
        );
        assert!(h.pos[0].x > 0.0 && h.pos[HZ - 1].x > h.pos[0].x);
        assert!(h.vel.iter().all(|v| v.x > 0.0));
        r.horizon(
            &State {
                pos: Vec3::new(100., 100., 10.),
                vel: Vec3::zeros(),
            },
            0.1,
            &mut h,
        );
        assert!(r.finished());
        assert!(
            h.pos
                .iter()
                .all(|q| (q - Vec3::new(100., 100., 10.)).norm() < 1e-9)
        );
        assert!(h.vel.iter().all(|v| v.norm() == 0.0));
    }

    #[test]
    fn fixed_wing_flies_into_a_loiter_it_can_fly() {
        let p = Profile::fixed_wing();
        let goal = Vec3::new(100., 100., 10.);
        let l = Loiter::new(&p, goal, Vec3::y(), 1.0);
        assert!(l.speed >= p.v_min && l.speed * l.speed / l.radius <= p.a_max);
        assert!((l.at(0.0).0 - goal).norm() < 1e-9);
        assert!((l.at(0.0).1.normalize() - Vec3::y()).norm() < 1e-9);
        let mut r = PathReference::new(&l_path(), &p, 60.0, Some(l)).unwrap();
        assert!(r.speed_at(0.0) >= p.v_min);
        let mut h = Horizon::default();
        r.horizon(
            &State {
                pos: goal,
                vel: Vec3::y() * l.speed,
            },
            0.1,
            &mut h,
        );
        for k in 0..HZ {
            assert!(((h.pos[k] - l.center).norm() - l.radius).abs() < 1e-6);
            assert!((h.vel[k].norm() - l.speed).abs() < 1e-9);
        }
    }
}
