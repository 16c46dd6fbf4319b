//! The estimator's own word on its accuracy: ODOMETRY's horizontal standard deviation (PX4)
//! against the planning buffer. While `mpc.estimate_sigmas` (default [`SIGMAS`]) deviations
//! are more than half the buffer
//! ([`FLY_ON_SHARE`]) the buffer no longer keeps the vehicle clear whichever way the estimate
//! is wrong: it is uncertain. A deviation that stops coming while uncertain keeps it
//! uncertain (not heard is not accurate); one never given is not judged (ArduPilot sends
//! none: its EKF_STATUS_REPORT's variances are test ratios, not metres). Pure, no allocation.

use super::jump::FLY_ON_SHARE;

/// The default standard deviations of the estimate the buffer's share must hold.
pub const SIGMAS: f64 = 3.0;

/// What the watch found on a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum UncertainChange {
    /// Nothing new.
    #[default]
    None,
    /// Uncertain from now: the deviation (metres) over the largest one the buffer holds.
    Started {
        /// The deviation reported, metres.
        sigma_m: f64,
        /// The largest the buffer holds, metres.
        limit_m: f64,
        /// How many of them half the buffer holds.
        sigmas: f64,
    },
    /// Accurate again: the deviation reported (metres).
    Ended {
        /// The deviation reported, metres.
        sigma_m: f64,
    },
}

/// Watches the estimator's reported deviation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UncertainWatch {
    uncertain: bool,
}

/// The largest deviation (metres) a planning buffer of `buffer_m` holds, `sigmas` of them
/// in its [`FLY_ON_SHARE`] (`None`: no buffer known, or `sigmas` 0: nothing judged).
pub fn limit_m(buffer_m: f64, sigmas: f64) -> Option<f64> {
    let judged = buffer_m.is_finite() && buffer_m > 0.0 && sigmas.is_finite() && sigmas > 0.0;
    judged.then(|| FLY_ON_SHARE * buffer_m / sigmas)
}

impl UncertainWatch {
    /// Judges the deviation `sigma` (metres; `None`: not given now) for a plan of buffer
    /// `buffer_m`, `sigmas` of them to be held in half of it (0: not judged).
    pub fn judge(&mut self, sigma: Option<f64>, buffer_m: f64, sigmas: f64) -> UncertainChange {
        let Some(limit) = limit_m(buffer_m, sigmas) else {
            return UncertainChange::None;
        };
        match (self.uncertain, sigma) {
            (false, Some(s)) if s.is_nan() || s > limit => {
                self.uncertain = true;
                UncertainChange::Started {
                    sigma_m: s,
                    limit_m: limit,
                    sigmas,
                }
            }
            (true, Some(s)) if s <= limit => {
                self.uncertain = false;
                UncertainChange::Ended { sigma_m: s }
            }
            _ => UncertainChange::None,
        }
    }

    /// Whether the estimate is uncertain now.
    pub fn uncertain(&self) -> bool {
        self.uncertain
    }

    /// Forgets the judgement (a new goal: judged afresh on the next sample).
    pub fn reset(&mut self) {
        self.uncertain = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_deviations_over_half_the_buffer_are_uncertain_until_they_fit_again() {
        let mut w = UncertainWatch::default();
        // Buffer 15 m: 7.5 m hold 3 deviations of 2.5 m.
        assert_eq!(limit_m(15.0, SIGMAS), Some(2.5));
        assert_eq!(w.judge(Some(0.5), 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(
            w.judge(Some(3.0), 15.0, SIGMAS),
            UncertainChange::Started {
                sigma_m: 3.0,
                limit_m: 2.5,
                sigmas: SIGMAS
            }
        );
        assert!(w.uncertain());
        // Not heard: still uncertain. Nonsense: still uncertain.
        assert_eq!(w.judge(None, 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(w.judge(Some(f64::NAN), 15.0, SIGMAS), UncertainChange::None);
        assert!(w.uncertain());
        assert_eq!(
            w.judge(Some(2.0), 15.0, SIGMAS),
            UncertainChange::Ended { sigma_m: 2.0 }
        );
        assert!(!w.uncertain());
        // A NaN deviation is not an accurate one.
        assert!(matches!(
            w.judge(Some(f64::NAN), 15.0, SIGMAS),
            UncertainChange::Started { .. }
        ));
    }

    #[test]
    fn without_a_buffer_or_a_deviation_nothing_is_judged() {
        let mut w = UncertainWatch::default();
        assert_eq!(w.judge(Some(100.0), 0.0, SIGMAS), UncertainChange::None);
        assert_eq!(w.judge(None, 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(w.judge(Some(100.0), 15.0, 0.0), UncertainChange::None);
        assert!(!w.uncertain());
    }
}
