//! The orbit baseline: each UAV flies its own clockwise circle around the predicted target.

use skylane_model::fixed_wing::{FwControl, FwState, G, angle_diff};

use super::{Guidance, Scenario};

/// Orbit-following fleet guidance.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitBaseline {
    /// Orbit radius of each UAV, metres.
    pub radii: Vec<f64>,
    /// Hold speed of each UAV on its orbit, m/s.
    pub speeds: Vec<f64>,
    /// Vector-field convergence gain.
    pub k_field: f64,
    /// Bank per radian of course error.
    pub k_course: f64,
    /// Speed-hold gain, 1/s.
    pub k_speed: f64,
    /// Extra distance before the circle where braking starts, metres.
    pub brake_margin: f64,
    /// Speed to arrive at.
    pub arrive_speed: f64,
    /// Whether each UAV (by fleet index) has had the target in view: a chase of a target
    /// that runs from it ends there, for good.
    pub acquired: Vec<bool>,
}

/// Clearance kept between an orbit and a no-fly zone, metres.
pub const ZONE_MARGIN: f64 = 35.0;
/// Radius step between successive UAVs, metres.
pub const RADIUS_STEP: f64 = 60.0;
/// Preferred smallest orbit radius, metres.
pub const PREFERRED_RADIUS: f64 = 150.0;
/// The smallest radius [`preferred_radius`] tries, metres.
pub const MIN_RADIUS: f64 = 100.0;
/// Distance beyond the circle over which the course turns from the air mass's field to the
/// target frame's ([`OrbitBaseline`]'s lead), metres.
pub const LEAD_SPAN: f64 = 1000.0;
/// Speed (m/s) at which the target runs from a UAV along the line of sight above which the
/// UAV chases it at full speed until it sees it.
pub const CHASE_MPS: f64 = 1.0;
/// The camera margin (radians) an orbit keeps at its fastest point to be taken as it is.
pub const FIT_MARGIN: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The first orbit's radius: [`PREFERRED_RADIUS`], or smaller round a target that moves
/// through the air (a moving target, or wind). On an orbit round it the speed relative to
/// the target peaks at the airspeed plus the target's speed, and so does the bank the orbit
/// needs, `atan(v^2 / (g r))`, while the camera sees the target only while the bank is below
/// `atan(h / r) - depression + half_fov`: a smaller radius raises that ceiling faster than the
/// need. The largest radius (in 5 m steps, down to [`MIN_RADIUS`]) whose fastest point keeps
/// [`FIT_MARGIN`] under the ceiling and the bank within the airframe's; if none does, the one
/// that comes closest.
pub fn preferred_radius(sc: &Scenario) -> f64 {
    let margin = |r: f64| orbit_margin(sc, r);
    let mut best = (PREFERRED_RADIUS, f64::NEG_INFINITY);
    let mut r = PREFERRED_RADIUS;
    while r >= MIN_RADIUS {
        let m = margin(r);
        if m >= FIT_MARGIN {
            return r;
        }
        if m > best.1 {
            best = (r, m);
        }
        r -= 5.0;
    }
    best.0
}

/// How far (radians) the bank an orbit of radius `r` needs where it is fastest relative to
/// the target stays under the camera's ceiling there (negative: the camera loses the target
/// once a lap; minus infinity: the airframe cannot bank that far).
pub fn orbit_margin(sc: &Scenario, r: f64) -> f64 {
    let [tn, te] = sc.target_velocity;
    let v = hold_speed(sc, r) + tn.hypot(te);
    let need = (v * v / (G * r)).atan();
    let ceiling = (sc.altitude / r).atan() - sc.camera.depression + sc.camera.half_fov;
    if need <= sc.limits.bank_max {
        ceiling - need
    } else {
        f64::NEG_INFINITY
    }
}

/// How far (radians) the camera falls short of the target once a lap on the best orbit round
/// a target moving through the air as in `sc` (wind, or its own motion), when it does by more
/// than [`FIT_MARGIN`] (`None`: the orbit keeps it in view). Coverage falls steeply past it:
/// 90-95 % at 8 m/s of wind (0.06° short), 79-84 % at 8.5 m/s (1.1°), 73-76 % at 9 m/s.
pub fn camera_shortfall(sc: &Scenario) -> Option<f64> {
    let margin = orbit_margin(sc, preferred_radius(sc));
    (margin < -FIT_MARGIN).then_some(-margin)
}

impl OrbitBaseline {
    /// Seconds between the law's updates.
    pub const PERIOD: f64 = 0.1;

    /// Baseline for `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        Self::with_radii(scenario, preferred_radius(scenario), RADIUS_STEP)
    }

    /// Baseline with the smallest orbit radius `r0` and `step` metres between UAVs' orbits.
    pub fn with_radii(scenario: &Scenario, r0: f64, step: f64) -> Self {
        let m = scenario.starts.len();
        let mut radii = Vec::with_capacity(m);
        let mut r = r0;
        for _ in 0..m {
            r = clear_radius(scenario, r);
            radii.push(r);
            r += step;
        }
        let speeds = radii.iter().map(|&r| hold_speed(scenario, r)).collect();
        // A moving target needs a stiffer course loop and earlier braking (hand-tuned).
        let moving = scenario.target_velocity != [0.0, 0.0];
        OrbitBaseline {
            radii,
            speeds,
            k_field: 3.0,
            k_course: if moving { 4.0 } else { 1.5 },
            k_speed: 0.5,
            brake_margin: if moving { 20.0 } else { 0.0 },
            arrive_speed: 18.0,
            acquired: Vec::new(),
        }
    }

    /// The law's controls for `fleet` at `t`, each UAV chasing until [`OrbitBaseline::acquired`]
    /// says it has had the target in view; latches nothing.
    pub(super) fn fleet_controls(
        &self,
        t: f64,
        fleet: &[FwState],
        sc: &Scenario,
    ) -> Vec<FwControl> {
        fleet
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let chase = !self.acquired.get(i).copied().unwrap_or(false);
                self.control(i.min(self.radii.len() - 1), s, t, sc, chase)
            })
            .collect()
    }

    /// Latches [`OrbitBaseline::acquired`] for the UAVs of `fleet` that see the target at `t`
    /// (their real states, never predicted ones).
    pub(super) fn latch(&mut self, t: f64, fleet: &[FwState], sc: &Scenario) {
        if self.acquired.len() < fleet.len() {
            self.acquired.resize(fleet.len(), false);
        }
        for (seen, s) in self.acquired.iter_mut().zip(fleet) {
            *seen |= sc.sees(s, t);
        }
    }

    fn course(&self, x: f64, y: f64, c: [f64; 2], r: f64) -> f64 {
        let (dx, dy) = (x - c[0], y - c[1]);
        let d = dx.hypot(dy);
        let theta = dy.atan2(dx);
        theta + std::f64::consts::FRAC_PI_2 + (self.k_field * (d - r) / r).atan()
    }

    /// The field's course from `(x, y)` (airspeed `v`) round the circle of radius `r` at `c`,
    /// turned against the target's motion through the air `w` by the wind triangle, fully
    /// [`LEAD_SPAN`] beyond the circle and not at all on it: far out the field is then a course
    /// over the target's frame (the chaser leads a target that runs from it), on the circle
    /// the air-mass field that holds the settled orbit with the target in view.
    fn steer(&self, x: f64, y: f64, v: f64, c: [f64; 2], r: f64, w: [f64; 2]) -> f64 {
        let field = self.course(x, y, c, r);
        let beyond = ((x - c[0]).hypot(y - c[1]) - r) / LEAD_SPAN;
        let across = -w[0] * field.sin() + w[1] * field.cos();
        field + beyond.clamp(0.0, 1.0) * (across / v.max(1.0)).clamp(-1.0, 1.0).asin()
    }

    fn control(&self, i: usize, s: &FwState, t: f64, sc: &Scenario, chase: bool) -> FwControl {
        let (r, vh) = (self.radii[i], self.speeds[i]);
        let c = sc.target_at(t);
        let w = sc.target_velocity;
        let chi = self.steer(s.x, s.y, s.v, c, r, w);
        // Bank feed-forward: the turn rate that follows the field half a second ahead.
        let h = 0.5;
        let (vn, ve) = s.velocity();
        let ahead = [c[0] + w[0] * h, c[1] + w[1] * h];
        let chi_ahead = self.steer(s.x + vn * h, s.y + ve * h, s.v, ahead, r, w);
        let ff = (s.v * angle_diff(chi_ahead, chi) / h / G).atan();
        let bank = ff + self.k_course * angle_diff(chi, s.psi);
        let d = (s.x - c[0]).hypot(s.y - c[1]);
        let gap = d - r;
        let va = self.arrive_speed.max(vh);
        let brake = (s.v * s.v - va * va).max(0.0) / (2.0 * sc.limits.accel_max);
        // A target that runs from the UAV along the line of sight (one moving through the air:
        // wind, or its own motion) is not caught at hold speed, and the slower the chaser the
        // more it crabs, turning the camera off the target: until it first has the target in
        // view (`chase`) it keeps full speed. Not after: on a settled orbit more speed needs
        // more bank, which would take the camera further off a target lost for a moment.
        let receding = d > 1e-9 && (w[0] * (c[0] - s.x) + w[1] * (c[1] - s.y)) / d > CHASE_MPS;
        let accel = if gap > brake + self.brake_margin || (chase && receding && !sc.sees(s, t)) {
            sc.limits.accel_max
        } else {
            self.k_speed * (vh - s.v)
        };
        FwControl { accel, bank }
    }
}

/// The hold speed on a circle of radius `r`: the slowest that keeps the target centred in
/// the camera, within the airframe's speed range.
pub fn hold_speed(sc: &Scenario, r: f64) -> f64 {
    let want = (sc.altitude / r).atan() - sc.camera.depression;
    let v = (G * r * want.max(0.0).tan()).sqrt();
    v.clamp(sc.limits.v_min, sc.limits.v_max)
}

/// Smallest radius `>= r` whose circle around the target keeps [`ZONE_MARGIN`] off every zone.
pub fn clear_radius(sc: &Scenario, mut r: f64) -> f64 {
    let t = sc.target;
    loop {
        let hit = sc.zones.iter().find_map(|z| {
            let near = z.signed_distance(t[0], t[1]).0.max(0.0);
            let far = [z.min[0], z.max[0]]
                .iter()
                .flat_map(|&x| [z.min[1], z.max[1]].map(|y| (x - t[0]).hypot(y - t[1])))
                .fold(0.0, f64::max);
            (near <= r + ZONE_MARGIN && far >= r - ZONE_MARGIN).then_some(far + ZONE_MARGIN)
        });
        match hit {
            Some(next) if next > r => r = next,
            _ => return r,
        }
    }
}

impl Guidance for OrbitBaseline {
    fn period(&self) -> f64 {
        Self::PERIOD
    }

    fn controls(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl> {
        let out = self.fleet_controls(t, fleet, scenario);
        self.latch(t, fleet, scenario);
        out
    }

    fn predict(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl> {
        self.fleet_controls(t, fleet, scenario)
    }

    fn acquired(&self) -> Vec<bool> {
        self.acquired.clone()
    }

    fn keep_acquired(&mut self, acquired: &[bool]) {
        self.acquired = acquired.to_vec();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surveil::{Zone, fly, no_clock};

    fn case(zone: bool, moving: bool) -> Scenario {
        let mut sc = Scenario::new(
            2,
            [0.0; 2],
            [0.0; 2],
            &skylane_model::world::World::from_boxes(0.0, []),
        );
        if zone {
            sc.zones = vec![Zone {
                min: [-100.0, -100.0],
                max: [100.0, 100.0],
            }];
        }
        if moving {
            sc.target_velocity = [4.6, 0.0];
        }
        sc
    }

    #[test]
    fn only_a_real_sight_is_latched_and_a_rebuilt_law_keeps_it() {
        let sc = case(false, false);
        let mut law = OrbitBaseline::new(&sc);
        // 150 m west of the target, heading north: it is off the right wing, in view.
        let seeing = [FwState {
            x: 0.0,
            y: -150.0,
            v: 20.0,
            psi: 0.0,
            phi: 0.0,
        }];
        assert!(sc.sees(&seeing[0], 0.0));
        let _ = law.predict(0.0, &seeing, &sc);
        assert!(!law.acquired().contains(&true), "a predicted sight");
        let _ = law.controls(0.0, &seeing, &sc);
        assert_eq!(law.acquired(), vec![true]);
        let mut rebuilt = OrbitBaseline::new(&sc);
        rebuilt.keep_acquired(&law.acquired());
        assert_eq!(rebuilt.acquired(), vec![true]);
    }

    #[test]
    fn the_orbit_tightens_only_round_a_target_too_fast_through_the_air_for_the_camera() {
        let at = |v: f64| {
            let mut sc = case(false, false);
            sc.target_velocity = [v, 0.0];
            preferred_radius(&sc)
        };
        // Calm, the paper's 4.6 m/s and 7 m/s: the orbit keeps its camera margin at 150 m.
        assert_eq!(at(0.0), PREFERRED_RADIUS);
        assert_eq!(at(4.6), PREFERRED_RADIUS);
        assert_eq!(at(7.0), PREFERRED_RADIUS);
        // 8 m/s (a calm target's, or wind's): at 150 m the fastest point banks past the
        // camera's ceiling; the radius that comes closest is smaller.
        let r = at(8.0);
        assert!((MIN_RADIUS..PREFERRED_RADIUS).contains(&r), "{r}");
    }

    /// Speed at the first sample with the target in view, and the least speed flown from
    /// the first sample at top speed until then; and the last speed (after 90 s).
    fn speeds_until_first_sight(sc: &Scenario) -> (f64, f64, f64) {
        let run = fly(sc, &mut OrbitBaseline::new(sc), 90.0, &no_clock);
        let v = |s: &crate::surveil::Step| s.vehicles[0].speed;
        let top = run.trajectory.iter().position(|s| v(s) >= sc.limits.v_max);
        let seen = run.trajectory.iter().position(|s| s.vehicles[0].in_view);
        let (top, seen) = (top.unwrap(), seen.unwrap());
        let least = run.trajectory[top..=seen]
            .iter()
            .map(v)
            .fold(f64::INFINITY, f64::min);
        let last = run.trajectory.last().map_or(f64::NAN, v);
        (v(&run.trajectory[seen]), least, last)
    }

    #[test]
    fn a_target_that_runs_from_the_orbiter_is_chased_at_full_speed_until_seen() {
        let mut sc = case(false, false);
        sc.starts.truncate(1);
        // A target still on the ground is met at hold speed.
        let (at_sight, _, _) = speeds_until_first_sight(&sc);
        assert!(at_sight < 21.0, "{at_sight}");
        // One running north from the fleet at 8 m/s (a headwind, seen from the air) is
        // chased at the airframe's top speed until the camera has it.
        sc.target_velocity = [8.0, 0.0];
        let (at_sight, least, last) = speeds_until_first_sight(&sc);
        assert!(least >= sc.limits.v_max - 1e-9, "slowed to {least}");
        assert!(at_sight >= sc.limits.v_max - 1e-9, "{at_sight}");
        // Seen once, it is not chased again: the orbit settles at its hold speed.
        assert!(last < 20.0, "still at {last} m/s");
    }

    #[test]
    fn in_still_air_the_course_is_the_fields_and_far_out_it_leads_a_moving_target() {
        let law = OrbitBaseline::new(&case(false, false));
        let r = law.radii[0];
        let field = law.course(-800.0, 0.0, [0.0; 2], r);
        assert_eq!(law.steer(-800.0, 0.0, 27.0, [0.0; 2], r, [0.0; 2]), field);
        // A target moving east is led (the course turns east of the field's), fully a
        // LEAD_SPAN beyond the circle; on the circle the field is flown as it is.
        let field = law.course(-(r + LEAD_SPAN), 0.0, [0.0; 2], r);
        let lead = law.steer(-(r + LEAD_SPAN), 0.0, 27.0, [0.0; 2], r, [0.0, 8.0]) - field;
        assert!(lead > 0.25, "{lead}");
        assert!(
            (lead - (8.0 * field.cos() / 27.0).asin()).abs() < 1e-12,
            "{lead}"
        );
        let on = law.steer(-r, 0.0, 27.0, [0.0; 2], r, [0.0, 8.0]);
        assert_eq!(on, law.course(-r, 0.0, [0.0; 2], r));
    }

    #[test]
    fn a_target_too_fast_through_the_air_for_any_orbit_is_named() {
        let at = |v: f64| {
            let mut sc = case(false, false);
            sc.target_velocity = [0.0, v];
            camera_shortfall(&sc)
        };
        assert_eq!(at(0.0), None);
        assert_eq!(at(8.0), None, "8 m/s: within the margin");
        let short = at(9.0).unwrap();
        assert!(
            (2.0..2.5).contains(&short.to_degrees()),
            "{}",
            short.to_degrees()
        );
    }

    #[test]
    fn orbits_clear_the_zone_and_each_other() {
        let sc = case(true, false);
        let g = OrbitBaseline::new(&sc);
        assert!(g.radii[0] >= 100.0 * 2f64.sqrt() + ZONE_MARGIN - 1e-9);
        assert!(g.radii[1] >= g.radii[0] + RADIUS_STEP - 1e-9);
        assert!(g.speeds.iter().all(|v| (18.0..=27.0).contains(v)));
    }

    #[test]
    fn keeps_the_target_in_view_in_the_papers_cases() {
        for (zone, moving, floor) in [(true, false, 0.9), (false, true, 0.87), (false, false, 0.9)]
        {
            let sc = case(zone, moving);
            let run = fly(&sc, &mut OrbitBaseline::new(&sc), 300.0, &no_clock);
            let s = &run.summary;
            assert_eq!(s.no_fly_violations, 0);
            assert!(s.min_separation >= 30.0, "{}", s.min_separation);
            assert!(
                s.coverage >= floor,
                "zone {zone} moving {moving}: {}",
                s.coverage
            );
        }
    }
}
