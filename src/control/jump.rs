//! A step in the position estimate: a GPS glitch or an EKF reset moves the reported position
//! by metres between two samples while the vehicle itself moved as its velocity says. Which of
//! the two estimates is right cannot be told from here, and the buffer was sized for an
//! estimate that is right. So a multicopter holds where it is now said to be (the truth does
//! not move) and the daemon says so. A step of at most [`FLY_ON_SHARE`] of the planning buffer
//! leaves, whichever estimate is wrong, at least the rest of the buffer as margin: after
//! [`STEADY_S`] without a further step the path is flown on from the new estimate. A larger
//! one holds until a new goal or the pilot decides.
//!
//! Pure and allocation-free; a leaf of `control`.

use crate::geometry::Vec3;
use crate::vehicle::State;

/// A sample further than this (metres) from where the previous one and the velocities put it
/// is a step of the estimate, not motion (a multicopter at `a_max` over a 20 ms sample
/// interval moves 1 mm off its velocity's line; 3 m is far beyond noise and lost samples).
pub const JUMP_M: f64 = 3.0;
/// Samples further apart than this (seconds) are not compared: over a long gap the velocity
/// no longer says where the vehicle went.
pub const MAX_GAP_S: f64 = 1.0;

/// A step of at most this share of the planning buffer is flown on from once the estimate
/// holds still ([`StepHold::UntilSteady`]).
pub const FLY_ON_SHARE: f64 = 0.5;
/// Seconds without a further step before a small step's hold ends: an EKF that reset to a
/// glitching GPS may reset back when it recovers, within a few seconds.
pub const STEADY_S: f64 = 5.0;

/// How a vehicle holds after a step of its position estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepHold {
    /// Not held: the vehicle cannot stop (a fixed-wing); the pilot should judge.
    NotHeld,
    /// Held for [`STEADY_S`] without a further step, then the path is flown on.
    UntilSteady,
    /// Held until a new goal or a hand-over: the step was too large to fly on from.
    UntilPilot,
}

impl StepHold {
    /// The hold for a multicopter's `step` (metres) through a plan buffered by `buffer_m`.
    pub fn for_step(step: f64, buffer_m: f64) -> Self {
        if step <= FLY_ON_SHARE * buffer_m {
            StepHold::UntilSteady
        } else {
            StepHold::UntilPilot
        }
    }
}

/// A step of the position estimate as a tick saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionStep {
    /// The step beyond what the velocity explains, metres (z up).
    pub step: Vec3,
    /// What the vehicle does for it.
    pub hold: StepHold,
    /// The stack reported an estimator reset near it (ODOMETRY's `reset_counter`).
    pub reported: bool,
}

/// A step and the stack's report of an estimator reset (ODOMETRY `reset_counter`) at most
/// this far apart (seconds) are one reset: the counter comes at its own rate (PX4: ODOMETRY
/// beside LOCAL_POSITION_NED), before or after the step is seen.
pub const REPORTED_WITHIN_S: f64 = 1.0;

/// Watches consecutive telemetry samples for a step, and the stack's reset counter.
#[derive(Debug, Clone, Default)]
pub struct JumpWatch {
    last: Option<(f64, State)>,
    /// The reset counter last seen, and when it last changed.
    resets: Option<u8>,
    reset_at: Option<f64>,
}

impl JumpWatch {
    /// The sample `state` measured at `at`: the step beyond what the velocities explain since
    /// the previous sample, if it is more than [`JUMP_M`]. The same sample twice, or an older
    /// one, is not a new sample.
    pub fn sample(&mut self, at: f64, state: &State) -> Option<Vec3> {
        let step = match self.last {
            Some((t, _)) if at <= t => return None,
            Some((t, prev)) if at - t <= MAX_GAP_S => {
                let moved = (prev.vel + state.vel) * (0.5 * (at - t));
                Some(state.pos - prev.pos - moved)
            }
            _ => None,
        };
        self.last = Some((at, *state));
        step.filter(|s| s.norm() > JUMP_M && s.iter().all(|c| c.is_finite()))
    }

    /// The stack's reset counter as of a sample at `at` (`None`: it sends none): true when
    /// it just changed, an estimator reset the stack itself reports.
    pub fn resets(&mut self, at: f64, count: Option<u8>) -> bool {
        let Some(n) = count else { return false };
        let changed = self.resets.is_some_and(|was| was != n);
        self.resets = Some(n);
        if changed {
            self.reset_at = Some(at);
        }
        changed
    }

    /// Whether the stack reported a reset within [`REPORTED_WITHIN_S`] of `at`.
    pub fn reported_near(&self, at: f64) -> bool {
        self.reset_at
            .is_some_and(|r| (r - at).abs() <= REPORTED_WITHIN_S)
    }

    /// Forgets the previous sample (stale telemetry: the next one is not compared).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, vx: f64) -> State {
        State {
            pos: Vec3::new(x, 0.0, 30.0),
            vel: Vec3::new(vx, 0.0, 0.0),
        }
    }

    #[test]
    fn motion_at_speed_is_not_a_step_and_a_glitch_is() {
        let mut w = JumpWatch::default();
        assert_eq!(w.sample(0.0, &at(0.0, 15.0)), None);
        // 15 m/s for 20 ms, and accelerating: motion.
        assert_eq!(w.sample(0.02, &at(0.3, 15.1)), None);
        // The same sample again: nothing new.
        assert_eq!(w.sample(0.02, &at(0.3, 15.1)), None);
        // A 20 m step east at the next sample.
        let mut s = at(0.602, 15.1);
        s.pos.y += 20.0;
        let step = w.sample(0.04, &s).unwrap_or_default();
        assert!((step - Vec3::new(0.0, 20.0, 0.0)).norm() < 0.01, "{step:?}");
        // After a long gap nothing is compared.
        assert_eq!(w.sample(2.0, &at(500.0, 0.0)), None);
    }

    #[test]
    fn a_reset_counter_that_changes_is_a_reported_reset_near_its_step() {
        let mut w = JumpWatch::default();
        assert!(!w.resets(0.0, None));
        assert!(
            !w.resets(0.1, Some(0)),
            "the first count heard is no change"
        );
        assert!(!w.resets(0.2, Some(0)));
        let mut s = at(0.0, 0.0);
        w.sample(0.2, &s);
        s.pos.x += 20.0;
        assert!(w.sample(0.22, &s).is_some());
        // The counter comes 80 ms after the step.
        assert!(w.resets(0.3, Some(1)));
        assert!(w.reported_near(0.22) && w.reported_near(0.3));
        assert!(!w.reported_near(2.0));
    }

    #[test]
    fn a_step_within_half_the_buffer_is_flown_on_from_and_a_larger_one_waits() {
        assert_eq!(StepHold::for_step(5.0, 15.0), StepHold::UntilSteady);
        assert_eq!(StepHold::for_step(7.5, 15.0), StepHold::UntilSteady);
        assert_eq!(StepHold::for_step(7.6, 15.0), StepHold::UntilPilot);
        // No plan's buffer known: nothing is flown on from.
        assert_eq!(StepHold::for_step(3.1, 0.0), StepHold::UntilPilot);
    }
}
