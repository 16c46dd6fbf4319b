//! The estimator's own word on its accuracy, against the planning buffer: PX4's ODOMETRY
//! gives its horizontal standard deviation, and while `mpc.estimate_sigmas` (default
//! [`SIGMAS`]) of them are more than half the buffer ([`FLY_ON_SHARE`]) the buffer no longer
//! keeps the vehicle clear whichever way the estimate is off; ArduPilot's EKF_STATUS_REPORT
//! gives no metres (its variances are innovation test ratios) but says when the EKF has no
//! horizontal position at all. Either makes the estimate uncertain. A deviation that stops
//! coming while uncertain keeps it uncertain (not heard is not accurate); one never given is
//! not judged. Pure, no allocation.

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
    /// Uncertain from now: the autopilot's EKF reports no horizontal position.
    Lost,
    /// Accurate again: the deviation reported (metres; `None`: none given).
    Ended {
        /// The deviation reported, metres.
        sigma_m: Option<f64>,
    },
}

/// Why the estimate is uncertain.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cause {
    Deviation,
    NoPosition,
}

/// Watches the estimator's reported accuracy.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UncertainWatch {
    cause: Option<Cause>,
}

/// The largest deviation (metres) a planning buffer of `buffer_m` holds, `sigmas` of them
/// in its [`FLY_ON_SHARE`] (`None`: no buffer known, or `sigmas` 0: nothing judged).
pub fn limit_m(buffer_m: f64, sigmas: f64) -> Option<f64> {
    let judged = buffer_m.is_finite() && buffer_m > 0.0 && sigmas.is_finite() && sigmas > 0.0;
    judged.then(|| FLY_ON_SHARE * buffer_m / sigmas)
}

impl UncertainWatch {
    /// Judges the deviation `sigma` (metres; `None`: not given now) and the EKF's word that it
    /// has no horizontal position (`lost`; `None`: not said now) for a plan of buffer
    /// `buffer_m`, `sigmas` deviations to be held in half of it (0: nothing judged).
    pub fn judge(
        &mut self,
        sigma: Option<f64>,
        lost: Option<bool>,
        buffer_m: f64,
        sigmas: f64,
    ) -> UncertainChange {
        if !(sigmas.is_finite() && sigmas > 0.0) {
            return UncertainChange::None;
        }
        let limit = limit_m(buffer_m, sigmas);
        let fits = |s: f64| limit.is_some_and(|l| s <= l);
        match self.cause {
            None if lost == Some(true) => {
                self.cause = Some(Cause::NoPosition);
                UncertainChange::Lost
            }
            None => match (sigma, limit) {
                (Some(s), Some(l)) if !fits(s) => {
                    self.cause = Some(Cause::Deviation);
                    UncertainChange::Started {
                        sigma_m: s,
                        limit_m: l,
                        sigmas,
                    }
                }
                _ => UncertainChange::None,
            },
            Some(Cause::NoPosition) if lost == Some(false) => {
                self.cause = None;
                UncertainChange::Ended { sigma_m: sigma }
            }
            Some(Cause::Deviation) if sigma.is_some_and(fits) => {
                self.cause = None;
                UncertainChange::Ended { sigma_m: sigma }
            }
            Some(_) => UncertainChange::None,
        }
    }

    /// Whether the estimate is uncertain now.
    pub fn uncertain(&self) -> bool {
        self.cause.is_some()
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
        assert_eq!(
            w.judge(Some(0.5), None, 15.0, SIGMAS),
            UncertainChange::None
        );
        assert_eq!(
            w.judge(Some(3.0), None, 15.0, SIGMAS),
            UncertainChange::Started {
                sigma_m: 3.0,
                limit_m: 2.5,
                sigmas: SIGMAS
            }
        );
        assert!(w.uncertain());
        // Not heard: still uncertain. Nonsense: still uncertain.
        assert_eq!(w.judge(None, None, 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(
            w.judge(Some(f64::NAN), None, 15.0, SIGMAS),
            UncertainChange::None
        );
        assert!(w.uncertain());
        assert_eq!(
            w.judge(Some(2.0), None, 15.0, SIGMAS),
            UncertainChange::Ended { sigma_m: Some(2.0) }
        );
        assert!(!w.uncertain());
        // A NaN deviation is not an accurate one.
        assert!(matches!(
            w.judge(Some(f64::NAN), None, 15.0, SIGMAS),
            UncertainChange::Started { .. }
        ));
    }

    #[test]
    fn an_ekf_without_a_horizontal_position_is_uncertain_until_it_has_one() {
        let mut w = UncertainWatch::default();
        assert_eq!(
            w.judge(None, Some(false), 15.0, SIGMAS),
            UncertainChange::None
        );
        assert_eq!(
            w.judge(None, Some(true), 15.0, SIGMAS),
            UncertainChange::Lost
        );
        // Its report stops: still uncertain; a buffer unknown does not end it either.
        assert_eq!(w.judge(None, None, 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(
            w.judge(None, Some(true), 0.0, SIGMAS),
            UncertainChange::None
        );
        assert!(w.uncertain());
        assert_eq!(
            w.judge(None, Some(false), 15.0, SIGMAS),
            UncertainChange::Ended { sigma_m: None }
        );
        // Without a buffer a lost position is still judged.
        assert_eq!(
            w.judge(None, Some(true), 0.0, SIGMAS),
            UncertainChange::Lost
        );
    }

    #[test]
    fn without_a_buffer_or_a_deviation_nothing_is_judged() {
        let mut w = UncertainWatch::default();
        assert_eq!(
            w.judge(Some(100.0), None, 0.0, SIGMAS),
            UncertainChange::None
        );
        assert_eq!(w.judge(None, None, 15.0, SIGMAS), UncertainChange::None);
        assert_eq!(
            w.judge(Some(100.0), Some(true), 15.0, 0.0),
            UncertainChange::None
        );
        assert!(!w.uncertain());
    }
}
