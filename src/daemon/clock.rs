//! The daemon's one clock. Every task reads time from a [`Clock`]: simulated seconds since
//! start (wall seconds times `control.time_scale`, or, in lockstep with a SITL in the same
//! process, the SITL's own time) for the cores, wall durations for pacing.
//! It is tokio's clock, so a test with `#[tokio::test(start_paused = true)]` drives the async
//! tasks in virtual time; the pure cores take `now` as an argument and need no clock at all.
//! The calendar (Unix time, for MAVLink signing timestamps) is read here too, and nowhere else
//! in the daemon.

use std::time::{Duration, SystemTime};

use skylane_model::sim_clock::SimClock;

use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// Simulated time since the daemon started.
#[derive(Debug, Clone)]
pub struct Clock {
    started: Instant,
    scale: f64,
    lockstep: Option<SimClock>,
}

impl Clock {
    /// A clock starting now, running `scale` simulated seconds per wall second (validated
    /// config: `control.time_scale` in `skylane_model::TIME_SCALES`).
    pub fn start(scale: f64) -> Self {
        let scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
        Clock {
            started: Instant::now(),
            scale,
            lockstep: None,
        }
    }

    /// A clock whose simulated time is `sim`'s (a SITL in this process sets it as it steps),
    /// `scale` still converting to wall time for pacing.
    pub fn lockstep(scale: f64, sim: SimClock) -> Self {
        Clock {
            lockstep: Some(sim),
            ..Clock::start(scale)
        }
    }

    /// Simulated seconds since start.
    pub fn now(&self) -> f64 {
        match &self.lockstep {
            Some(sim) => sim.now(),
            None => self.started.elapsed().as_secs_f64() * self.scale,
        }
    }

    /// Wall time since start (pacing, systemd's watchdog, latency measurements).
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// Blocks this (non-runtime) thread until simulated time `until`, in naps of at most
    /// 20 ms so that a cancellation is seen quickly. For the planner threads.
    pub fn sleep_until(&self, until: f64, cancel: &CancellationToken) {
        while !cancel.is_cancelled() {
            let left = until - self.now();
            if left <= 0.0 || left.is_nan() {
                break;
            }
            std::thread::sleep(self.wall(left).min(Duration::from_millis(20)));
        }
    }

    /// The wall duration of `sim_seconds` of simulated time (negative or non-finite: zero).
    pub fn wall(&self, sim_seconds: f64) -> Duration {
        Duration::try_from_secs_f64(sim_seconds / self.scale).unwrap_or(Duration::ZERO)
    }
}

/// Microseconds since the Unix epoch (0 if the system clock is before it).
pub fn unix_micros() -> u128 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_micros())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_divides_by_the_time_scale_and_refuses_nonsense() {
        let c = Clock::start(4.0);
        assert_eq!(c.wall(2.0), Duration::from_millis(500));
        assert_eq!(c.wall(-1.0), Duration::ZERO);
        assert_eq!(c.wall(f64::NAN), Duration::ZERO);
        assert_eq!(Clock::start(0.0).wall(1.0), Duration::from_secs(1));
        assert!(c.now() >= 0.0 && c.now() < 60.0);
    }
}
