//! A spell without GPS (`--gps-loss T,D`): from simulated second T for D seconds the estimate
//! dead-reckons, as an EKF does without position aiding. Its error drifts at [`DRIFT_MPS`] in
//! a seeded horizontal direction, and the horizontal standard deviation it reports grows by
//! [`GROWTH_MPS`] per second of the spell on top of its usual one; when GPS is back the
//! estimate steps back onto it (one reset) and reports its usual deviation again.
//!
//! A leaf: it imports nothing of the crate.

use skylane_model::geometry::Vec3;

/// How fast the dead-reckoned estimate drifts from the truth, m/s.
pub const DRIFT_MPS: f64 = 0.3;
/// How fast the reported horizontal standard deviation grows without GPS, m/s.
pub const GROWTH_MPS: f64 = 0.5;
/// The longest spell taken, seconds.
pub const MAX_LOSS_S: f64 = 3600.0;

/// When GPS is lost and for how long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsLoss {
    /// Start, simulated seconds.
    pub at_s: f64,
    /// Length, seconds.
    pub for_s: f64,
}

impl GpsLoss {
    /// Whether the spell starts at a finite time `>= 0` and lasts more than 0 and at most
    /// [`MAX_LOSS_S`] seconds.
    pub fn is_valid(&self) -> bool {
        self.at_s.is_finite() && self.at_s >= 0.0 && self.for_s > 0.0 && self.for_s <= MAX_LOSS_S
    }
}

/// The estimate's dead reckoning through one spell.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeadReckoning {
    /// Unit horizontal direction of the drift.
    toward: Vec3,
    drift: Vec3,
    growth: f64,
    lost_s: f64,
    over: bool,
}

impl DeadReckoning {
    /// A dead reckoning whose error drifts toward the bearing `bearing` (radians from north).
    pub fn new(bearing: f64) -> Self {
        DeadReckoning {
            toward: Vec3::new(bearing.cos(), bearing.sin(), 0.0),
            ..DeadReckoning::default()
        }
    }

    /// Advances to time `t` after a step of `dt` through `loss`: the estimate's step back onto
    /// GPS (minus its drift) once, at the step GPS comes back.
    pub fn advance(&mut self, loss: &GpsLoss, t: f64, dt: f64) -> Option<Vec3> {
        if self.over || t < loss.at_s {
            return None;
        }
        if t < loss.at_s + loss.for_s {
            self.drift += self.toward * (DRIFT_MPS * dt);
            self.lost_s = t - loss.at_s;
            self.growth = GROWTH_MPS * self.lost_s;
            return None;
        }
        self.over = true;
        self.growth = 0.0;
        self.lost_s = 0.0;
        Some(-std::mem::replace(&mut self.drift, Vec3::zeros()))
    }

    /// The estimate's error from dead reckoning now, metres.
    pub fn drift(&self) -> Vec3 {
        self.drift
    }

    /// What the spell adds to the reported horizontal standard deviation now, metres.
    pub fn growth(&self) -> f64 {
        self.growth
    }

    /// How long GPS has been lost now, seconds (0 with GPS).
    pub fn lost_s(&self) -> f64 {
        self.lost_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_drifts_while_gps_is_lost_and_steps_back_once_when_it_returns() {
        let loss = GpsLoss {
            at_s: 10.0,
            for_s: 20.0,
        };
        let mut r = DeadReckoning::new(std::f64::consts::FRAC_PI_2);
        let dt = 0.1;
        let mut steps = Vec::new();
        for k in 0..400 {
            let t = k as f64 * dt;
            if let Some(s) = r.advance(&loss, t, dt) {
                steps.push((t, s));
            }
            if (t - 29.0).abs() < 1e-9 {
                // 19 s in: drifted about 5.7 m east, the deviation grown by 9.5 m.
                assert!(
                    (r.drift().y - DRIFT_MPS * 19.0).abs() < 0.1,
                    "{}",
                    r.drift()
                );
                assert!((r.growth() - GROWTH_MPS * 19.0).abs() < 1e-9);
            }
        }
        assert_eq!(steps.len(), 1);
        let (t, step) = steps[0];
        assert!(
            (t - 30.0).abs() < 1e-9 && (step.y + 6.0).abs() < 0.1,
            "{t} {step}"
        );
        assert_eq!((r.drift(), r.growth()), (Vec3::zeros(), 0.0));
        assert!(
            !GpsLoss {
                at_s: -1.0,
                for_s: 5.0
            }
            .is_valid()
        );
        assert!(
            !GpsLoss {
                at_s: 1.0,
                for_s: 0.0
            }
            .is_valid()
        );
        assert!(
            !GpsLoss {
                at_s: f64::NAN,
                for_s: 5.0
            }
            .is_valid()
        );
        assert!(loss.is_valid());
    }
}
