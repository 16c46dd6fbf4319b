//! The disturbance the air puts on the vehicle, estimated from what was commanded and what the
//! telemetry shows: per axis, the double integrator `v' = u + d` with `d` constant between
//! samples, and a Luenberger observer on the measured velocity whose two error poles sit at
//! `exp(-omega dt)` for every sample interval `dt` (exact pole placement for the discrete
//! pair, so an uneven telemetry rate keeps the bandwidth). The disturbance enters as the input
//! does (matched), so the offset-free MPC of Muske & Badgwell (2002) and Pannocchia & Rawlings
//! (2003) reduces to the nominal MPC plus a `-d` feed-forward: the MPC keeps its own model,
//! and the command sent is its output less the estimate (ARCHITECTURE.md, "A controller that
//! knows the air").
//!
//! While the autopilot flies its own controller the command it flies is read from its lean
//! ([`super::lean`], horizontal only), so the estimate is ready when skylane takes over.
//!
//! Velocity only: a position glitch or an EKF reset does not kick the estimate. Pure, no
//! allocation.

use crate::geometry::Vec3;

/// A sample interval longer than this (seconds) restarts the observer: the telemetry had a
/// gap, and what was flown across it is not known.
pub const MAX_SAMPLE_GAP_S: f64 = 1.0;

/// The estimator of the acceleration the air adds to the command.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceObserver {
    omega: f64,
    limit: f64,
    velocity: Vec3,
    estimate: Vec3,
    last_at: Option<f64>,
    /// The last sample was taken under the autopilot's lean, not skylane's command.
    leaning: bool,
    /// The first sample under skylane's command after leaning came: not yet taken.
    handed: bool,
}

impl DisturbanceObserver {
    /// An observer of bandwidth `omega` (rad/s) whose estimate is held within `limit` (m/s²)
    /// in norm.
    pub fn new(omega: f64, limit: f64) -> Self {
        DisturbanceObserver {
            omega,
            limit,
            velocity: Vec3::zeros(),
            estimate: Vec3::zeros(),
            last_at: None,
            leaning: false,
            handed: false,
        }
    }

    /// The estimate, m/s² (zero until two samples have been seen).
    pub fn estimate(&self) -> Vec3 {
        self.estimate
    }

    /// Forgets the estimate (the vehicle is handed over, or the telemetry went stale).
    pub fn reset(&mut self) {
        self.estimate = Vec3::zeros();
        self.last_at = None;
        self.leaning = false;
        self.handed = false;
    }

    /// Takes the velocity `vel` measured at `at` while the autopilot flies its own controller,
    /// of whose command only the horizontal thrust its lean shows (`thrust`) is known: as
    /// [`Self::update`], the vertical estimate held at zero. Returns the estimate.
    pub fn update_leaning(&mut self, at: f64, vel: &Vec3, thrust: &Vec3) -> Vec3 {
        self.observe(at, vel, thrust, true);
        self.estimate.z = 0.0;
        self.estimate
    }

    /// The estimate skylane took over with, once: `Some` on the first sample under its
    /// command after samples under the autopilot's lean ([`Self::update_leaning`]).
    pub fn take_handover(&mut self) -> Option<Vec3> {
        std::mem::take(&mut self.handed).then_some(self.estimate)
    }

    /// Takes the velocity `vel` measured at `at` (seconds), after `applied` (m/s², the
    /// command the autopilot flew since the last sample); a sample no newer than the last is
    /// ignored. Returns the estimate.
    pub fn update(&mut self, at: f64, vel: &Vec3, applied: &Vec3) -> Vec3 {
        self.observe(at, vel, applied, false);
        self.estimate
    }

    /// One sample, `leaning` when `applied` is read from the autopilot's lean. The sample
    /// that spans a change between the lean and skylane's command (the mode switched at some
    /// instant between two samples: which command was flown is not known) only takes the
    /// velocity, as after a gap; the estimate is carried across.
    fn observe(&mut self, at: f64, vel: &Vec3, applied: &Vec3, leaning: bool) {
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        if !at.is_finite() || !finite(vel) || !finite(applied) {
            return;
        }
        let Some(last) = self.last_at else {
            self.velocity = *vel;
            self.last_at = Some(at);
            self.leaning = leaning;
            return;
        };
        let dt = at - last;
        if dt <= 0.0 {
            return;
        }
        self.last_at = Some(at);
        let switched = leaning != std::mem::replace(&mut self.leaning, leaning);
        self.handed |= switched && !leaning;
        if dt > MAX_SAMPLE_GAP_S || switched {
            self.velocity = *vel;
            return;
        }
        // Both error poles at rho: k1 = 1 - rho^2, k2 dt = (1 - rho)^2.
        let rho = (-self.omega * dt).exp();
        let (k1, k2) = (1.0 - rho * rho, (1.0 - rho).powi(2) / dt);
        let predicted = self.velocity + (applied + self.estimate) * dt;
        let innovation = vel - predicted;
        self.velocity = predicted + innovation * k1;
        self.estimate += innovation * k2;
        let n = self.estimate.norm();
        if n > self.limit {
            self.estimate *= self.limit / n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flies `v' = u + d` exactly for `seconds`, the observer sampling every `dt`.
    fn observe(obs: &mut DisturbanceObserver, d: Vec3, u: Vec3, dt: f64, seconds: f64) -> Vec3 {
        let mut v = Vec3::zeros();
        let steps = (seconds / dt).round() as usize;
        obs.update(0.0, &v, &u);
        for k in 1..=steps {
            v += (u + d) * dt;
            obs.update(k as f64 * dt, &v, &u);
        }
        obs.estimate()
    }

    #[test]
    fn a_constant_disturbance_is_found_within_a_few_time_constants() {
        let d = Vec3::new(1.5, -0.8, 0.2);
        for dt in [0.02, 0.1, 0.25] {
            let mut obs = DisturbanceObserver::new(1.0, 5.0);
            let est = observe(&mut obs, d, Vec3::new(0.5, 0.0, -0.3), dt, 10.0);
            assert!((est - d).norm() < 0.01, "dt {dt}: {est:?}");
        }
    }

    #[test]
    fn an_autopilot_holding_against_the_air_shows_the_push_in_its_lean() {
        // Holding still against a push d: its thrust is -d; climbing, vertically unknown.
        let d = Vec3::new(0.0, 2.7, 0.0);
        let mut obs = DisturbanceObserver::new(1.5, 5.0);
        let climbing = Vec3::new(0.0, 0.0, 1.0);
        for k in 0..=100 {
            let est = obs.update_leaning(f64::from(k) * 0.1, &climbing, &-d);
            assert_eq!(est.z, 0.0);
        }
        let leant = obs.estimate();
        assert!((leant - d).norm() < 0.01, "{leant:?}");
        assert_eq!(obs.take_handover(), None, "not handed over yet");
        // skylane takes over (levelling off): the sample across the switch keeps the
        // estimate, which is said once.
        obs.update(10.1, &Vec3::zeros(), &Vec3::new(5.0, 0.0, 0.0));
        assert_eq!(obs.take_handover(), Some(leant));
        assert_eq!(obs.take_handover(), None);
        obs.update(10.2, &Vec3::zeros(), &-d);
        assert_eq!(obs.take_handover(), None);
        assert!((obs.estimate() - d).norm() < 0.05, "{:?}", obs.estimate());
        // A reset between the lean and skylane's command: nothing to hand over.
        obs.update_leaning(10.3, &Vec3::zeros(), &-d);
        obs.reset();
        obs.update(10.4, &Vec3::zeros(), &Vec3::zeros());
        assert_eq!(obs.take_handover(), None);
    }

    #[test]
    fn still_air_gives_no_disturbance() {
        let mut obs = DisturbanceObserver::new(1.0, 5.0);
        let est = observe(&mut obs, Vec3::zeros(), Vec3::new(2.0, 1.0, 0.0), 0.1, 10.0);
        assert!(est.norm() < 1e-12, "{est:?}");
    }

    #[test]
    fn the_estimate_is_held_within_its_limit_and_forgets_on_reset() {
        let mut obs = DisturbanceObserver::new(2.0, 3.0);
        let est = observe(
            &mut obs,
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::zeros(),
            0.1,
            10.0,
        );
        assert!((est.norm() - 3.0).abs() < 1e-9, "{est:?}");
        obs.reset();
        assert_eq!(obs.estimate(), Vec3::zeros());
    }

    #[test]
    fn bad_or_old_samples_and_gaps_do_not_move_the_estimate() {
        let mut obs = DisturbanceObserver::new(1.0, 5.0);
        let d = observe(&mut obs, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 0.1, 10.0);
        let nan = Vec3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(obs.update(11.0, &nan, &Vec3::zeros()), d);
        assert_eq!(obs.update(9.0, &Vec3::zeros(), &Vec3::zeros()), d);
        // After a 5 s gap the velocity is taken as it is, not differenced across the gap.
        assert_eq!(
            obs.update(15.0, &Vec3::new(50.0, 0.0, 0.0), &Vec3::zeros()),
            d
        );
    }
}
