//! Simulated time shared by a SITL and a daemon in one process (`skylane demo`): the SITL sets
//! it as it steps, the daemon reads it, so both see the same seconds however the machine
//! schedules their threads (a lockstep simulation, as PX4's SITL runs with its simulator).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A shared simulated clock, seconds (a cheap handle: clones read and set the same time).
#[derive(Debug, Clone, Default)]
pub struct SimClock(Arc<AtomicU64>);

impl SimClock {
    /// A clock at 0 s.
    pub fn new() -> Self {
        SimClock::default()
    }

    /// Sets the time (a non-finite `t` is ignored; the SITL's time only grows).
    pub fn set(&self, t: f64) {
        if t.is_finite() {
            self.0.store(t.to_bits(), Ordering::Release);
        }
    }

    /// The time last set, seconds.
    pub fn now(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Acquire))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_one_time_and_nonsense_is_ignored() {
        let c = SimClock::new();
        assert_eq!(c.now(), 0.0);
        let d = c.clone();
        d.set(12.5);
        assert_eq!(c.now(), 12.5);
        d.set(f64::NAN);
        assert_eq!(c.now(), 12.5);
    }
}
